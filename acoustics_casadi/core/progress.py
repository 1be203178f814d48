"""Progress lines on the terminal and wall-clock timings per stage of a run."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager

__all__ = ["Progress"]


class Progress:
    """Times named stages and prints one line per stage to ``stream`` (stderr by default).

    Parameters
    ----------
    quiet : bool
        Print nothing (timings are still recorded).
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
        self._t0 = time.perf_counter()

    def _print(self, text: str):
        if not self.quiet:
            print(text, file=self.stream or sys.stderr, flush=True)

    def note(self, text: str):
        """An indented detail line (e.g. one design done)."""
        self._print(f"      {text}")

    @contextmanager
    def stage(self, key: str, text: str = ""):
        """Time a stage; the time is added to ``timings[key]`` (stages may repeat).

        "done" is printed (and the time recorded) only when the stage finishes; a stage left by an
        exception or an interrupt prints nothing more.
        """
        self._print(f"[{time.perf_counter() - self._t0:6.1f} s] {key}: {text}".rstrip(": "))
        t = time.perf_counter()
        yield self
        dt = time.perf_counter() - t
        self.timings[key] = self.timings.get(key, 0.0) + dt
        self.note(f"{key} done in {dt:.2f} s")

    @property
    def total(self) -> float:
        return time.perf_counter() - self._t0
