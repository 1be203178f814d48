"""Progress lines on the terminal, the warnings of a run, and wall-clock timings per stage.

``quiet`` hides the progress lines only: a warning (:meth:`Progress.warning`) is always printed
and logged (logger ``"acoustics_casadi"``, :mod:`acoustics_casadi.core.log`).
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

from acoustics_casadi.core.log import log_warning
from acoustics_casadi.core.signals import checkpoint

__all__ = ["Progress"]

_LEGACY = "WARNING ("            # how run/pipeline.py noted a warning before Progress.warning


class Progress:
    """Times named stages and prints one line per stage to ``stream`` (stderr by default).

    Parameters
    ----------
    quiet : bool
        No progress lines (timings are still recorded); warnings are printed all the same.
    stream : file-like, optional
        Where the lines go (default ``sys.stderr``).

    Examples
    --------
    >>> p = Progress(quiet=True)
    >>> with p.stage("assembly", "FEM matrices"):
    ...     pass
    >>> sorted(p.timings)
    ['assembly']
    >>> try:
    ...     with p.stage("simulation"):
    ...         raise KeyboardInterrupt
    ... except KeyboardInterrupt:
    ...     pass
    >>> sorted(p.timings)
    ['assembly']
    """

    def __init__(self, quiet: bool = False, stream=None):
        self.quiet = quiet
        self.stream = stream
        self.timings: dict[str, float] = {}
        self.warnings: list[tuple[str, str]] = []      # (category, message) printed so far
        self._t0 = time.perf_counter()

    def _print(self, text: str):
        if not self.quiet:
            print(text, file=self.stream or sys.stderr, flush=True)

    def note(self, text: str):
        """An indented detail line (e.g. one design done).

        A note of the form ``"WARNING (category) message"`` is a warning (:meth:`warning`).
        """
        if text.startswith(_LEGACY) and ") " in text:
            category, message = text[len(_LEGACY):].split(") ", 1)
            self.warning(category, message)
            return
        self._print(f"      {text}")

    def warning(self, category: str, message: str):
        """A warning of the run: logged, and printed even when quiet.

        Parameters
        ----------
        category : str
            E.g. ``"increase"`` (see :mod:`acoustics_casadi.run.warn`).
        message : str
        """
        log_warning(category, message)
        self.warnings.append((category, message))
        print(f"      WARNING ({category}) {message}", file=self.stream or sys.stderr, flush=True)

    @contextmanager
    def stage(self, key: str, text: str = ""):
        """Time a stage; the time is added to ``timings[key]`` (stages may repeat).

        "done" is printed (and the time recorded) only when the stage finishes; a stage left by an
        exception or an interrupt prints nothing more. Its start and its end are checkpoints of
        the command line's interrupts (:func:`~acoustics_casadi.core.signals.checkpoint`): a
        Ctrl-C that an extension swallowed is raised there.
        """
        checkpoint()
        self._print(f"[{time.perf_counter() - self._t0:6.1f} s] {key}: {text}".rstrip(": "))
        t = time.perf_counter()
        yield self
        checkpoint()
        dt = time.perf_counter() - t
        self.timings[key] = self.timings.get(key, 0.0) + dt
        self.note(f"{key} done in {dt:.2f} s")

    @property
    def total(self) -> float:
        return time.perf_counter() - self._t0
