"""Signals: SIGTERM handled like Ctrl-C, interrupts held back during a folder swap, forked children.

* :func:`handle_sigterm` makes SIGTERM raise :class:`Terminated` (a ``KeyboardInterrupt``), so
  every clean-up that runs for Ctrl-C also runs for ``kill PID``; the command line exits with
  143 and one line ``terminated``.
* :func:`interrupts_deferred` holds SIGINT and SIGTERM back while a block runs (the moves that
  put a results folder in place) and delivers them once the block is done.
* :func:`exit_on_early_interrupt` is the SIGINT handler of the command line's first
  milliseconds (before :func:`acoustics_casadi.cli.main.main` takes over): it prints
  ``interrupted`` and ends the process with 130, so no traceback of a half-done import is shown.
* :func:`reset_in_child` gives a forked child the default dispositions (it never runs the
  parent's handlers).
* :func:`watching` and :func:`checkpoint`: an interrupt whose exception an extension swallowed
  (CasADi's argument conversion calls Python properties and clears the error they raise) is
  raised again at the next checkpoint (each stage of a run, each sample of a study, the swap of
  a results folder into place) while the command line watches.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

__all__ = ["Terminated", "handle_sigterm", "handle_sigint", "arrived", "interrupts_deferred",
           "exit_on_early_interrupt", "reset_in_child", "watching", "swallowed",
           "checkpoint", "INTERRUPT_EXIT", "TERMINATE_EXIT"]

#: Exit code after Ctrl-C (128 + SIGINT) and after SIGTERM (128 + SIGTERM).
INTERRUPT_EXIT = 130
TERMINATE_EXIT = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (raised by the handler :func:`handle_sigterm` installs)."""


#: The signals the handlers of :func:`handle_sigint` / :func:`handle_sigterm` have seen, in order.
_ARRIVED: list = []


def _raise_terminated(signum, frame):
    _ARRIVED.append(signal.SIGTERM)
    raise Terminated()


def _raise_interrupt(signum, frame):
    _ARRIVED.append(signal.SIGINT)
    signal.default_int_handler(signum, frame)


def handle_sigint() -> bool:
    """Make SIGINT raise ``KeyboardInterrupt`` in the main thread (as Python's default handler)
    and note it for :func:`arrived`; returns whether it was set."""
    if not _main_thread():
        return False
    signal.signal(signal.SIGINT, _raise_interrupt)
    return True


def arrived(since: int = 0):
    """The interrupt of the last SIGINT / SIGTERM the handlers saw after the first ``since`` (a
    ``KeyboardInterrupt`` or :class:`Terminated` to report), or None.

    An interrupt inside an extension module's import can surface as another exception (pyo3's
    ``PanicException`` when ``import datetime`` fails in Rust code, ``ImportError``): the
    command line asks this to tell an interrupted start-up from a bug.

    Examples
    --------
    >>> n = len(_ARRIVED)
    >>> arrived(n) is None
    True
    """
    hits = _ARRIVED[since:]
    if not hits:
        return None
    return Terminated() if hits[-1] == signal.SIGTERM else KeyboardInterrupt()


def seen() -> int:
    """How many signals the handlers have seen so far (the ``since`` of :func:`arrived`)."""
    return len(_ARRIVED)


#: While the command line watches (:func:`watching`): the first signal of ``_ARRIVED`` of its
#: command; None when nothing watches (a library call: :func:`checkpoint` does nothing).
_WATCH_SINCE: list = [None]


@contextmanager
def watching():
    """The command line's watch (around its command): inside it, a signal the handlers saw
    counts as swallowed, since its interrupt has not left the block.

    Examples
    --------
    An extension that clears the error of a Python frame it calls swallows an interrupt raised
    there (CasADi does, converting its arguments); the next checkpoint raises it again:

    >>> def extension():
    ...     try:
    ...         _raise_interrupt(signal.SIGINT, None)      # what Ctrl-C runs
    ...     except KeyboardInterrupt:
    ...         pass                                       # swallowed
    >>> try:
    ...     with watching():
    ...         extension()
    ...         checkpoint()
    ...         print("not reached")
    ... except KeyboardInterrupt:
    ...     print("raised again")
    raised again
    >>> extension()
    >>> checkpoint()                                       # nothing watches: nothing raised
    """
    previous = _WATCH_SINCE[0]
    _WATCH_SINCE[0] = len(_ARRIVED)
    try:
        yield
    finally:
        _WATCH_SINCE[0] = previous


def swallowed():
    """The interrupt of a signal seen while the command line watches that has not reached it
    (its exception was swallowed), or None; None too when nothing watches."""
    since = _WATCH_SINCE[0]
    return None if since is None else arrived(since)


def checkpoint():
    """Raise again an interrupt that an extension swallowed (see :func:`watching`).

    Called in the normal flow only (never in clean-up): the start and end of a stage
    (:class:`~acoustics_casadi.core.progress.Progress`), each sample of a study, the swap of a
    results folder into place. An interrupt that propagates reaches the command line before any
    checkpoint runs again, so this raises only one that was lost; while an exception is being
    handled (an ``except`` or ``finally`` block, an ``__exit__``) it does nothing."""
    intr = swallowed()
    if intr is not None and sys.exc_info()[1] is None:
        raise intr


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def handle_sigterm() -> bool:
    """Make SIGTERM raise :class:`Terminated` in the main thread; returns whether it was set."""
    if not _main_thread():
        return False
    signal.signal(signal.SIGTERM, _raise_terminated)
    return True


def _early(signum, frame):  # pragma: no cover - runs in a process that ends here
    term = signum == signal.SIGTERM
    try:
        os.write(2, b"terminated\n" if term else b"interrupted\n")
    finally:
        os._exit(TERMINATE_EXIT if term else INTERRUPT_EXIT)


def exit_on_early_interrupt():
    """SIGINT and SIGTERM end the process at once with one line (for the start-up of the CLI)."""
    if _main_thread():
        signal.signal(signal.SIGINT, _early)
        signal.signal(signal.SIGTERM, _early)


def reset_in_child():
    """Default SIGINT/SIGTERM dispositions in a forked child (no parent handler runs there)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextmanager
def interrupts_deferred():
    """Hold SIGINT and SIGTERM back during the block; once it is done the previous handlers are
    back and each held signal is delivered to them (Ctrl-C then raises ``KeyboardInterrupt``)."""
    if not _main_thread():
        yield
        return
    hit = []
    sigs = (signal.SIGINT, signal.SIGTERM)
    old = {s: signal.signal(s, lambda signum, frame: hit.append(signum)) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
    for s in dict.fromkeys(hit):
        if old[s] in (signal.default_int_handler, _raise_interrupt, _raise_terminated):
            old[s](s, None)                              # raise here, in this frame
        signal.raise_signal(s)


def flush_std():
    """Flush stdout and stderr (before a fork or an ``os._exit``)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
