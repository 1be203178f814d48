"""Two halves of independent work at once: the second one in a forked child process.

The run's heavy stages are lists of independent jobs on data already in memory (E(t) of each
closed loop, the figures). On a POSIX machine with two or more cores :func:`fork_split` forks
one child that shares that memory, gives it the second half of the jobs and does the first half
itself; the child's results come back pickled through a pipe. Where fork is not available, on
one core, or with ``ACOUSTICS_CASADI_PROCESSES=1``, everything runs here; if the child fails,
its half is done again here, so the results never depend on the path taken. Ctrl-C ends the
child and is raised here.

The child leaves with ``os._exit`` whatever happens: it never runs its parent's clean-up
(``finally`` blocks, ``atexit`` handlers, the removal of a partial folder or a lock) and has the
default SIGINT/SIGTERM dispositions.
"""

from __future__ import annotations

import os
import pickle
import signal
import traceback

from acoustics_casadi.core.signals import flush_std, reset_in_child

__all__ = ["fork_split", "parallel_enabled"]


def parallel_enabled() -> bool:
    """Whether :func:`fork_split` forks (POSIX fork, >= 2 cores, not switched off)."""
    return (hasattr(os, "fork") and (os.cpu_count() or 1) >= 2
            and os.environ.get("ACOUSTICS_CASADI_PROCESSES", "2") != "1")


def _child(r, w, run_second):
    """The forked child: compute, send the result, and leave with ``os._exit`` whatever happens,
    so none of the parent's clean-up (``finally`` blocks of its frames, ``atexit`` handlers,
    the removal of its partial folder or lock) ever runs here."""
    code = 1
    try:
        os.close(r)
        reset_in_child()
        try:
            payload, code = pickle.dumps(("ok", run_second())), 0
        except BaseException:  # noqa: BLE001 - reported to the parent, which does the work again
            payload = pickle.dumps(("failed", traceback.format_exc()))
        with os.fdopen(w, "wb") as f:
            f.write(payload)
    except BaseException:  # noqa: BLE001 - a broken pipe, an interrupt: the parent redoes it
        code = 1
    finally:
        os._exit(code)


def _collect(pid, f):
    with f:
        data = f.read()
    os.waitpid(pid, 0)
    try:
        status, value = pickle.loads(data)
    except Exception:  # noqa: BLE001 - a child ended half-way: nothing usable came back
        return False, None
    return status == "ok", value


def fork_split(run_first, run_second):
    """``(run_first(), run_second())``, the second computed by a forked child at the same time.

    Parameters
    ----------
    run_first, run_second : callable
        Functions of no argument; ``run_second``'s result must be picklable. Both may write
        files (into folders of their own or with distinct names).
    """
    if not parallel_enabled():
        return run_first(), run_second()
    flush_std()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the child (its exit code is checked instead)
        _child(r, w, run_second)
    os.close(w)
    f = os.fdopen(r, "rb")
    try:
        first = run_first()
        ok, second = _collect(pid, f)
    except BaseException:
        _end_child(pid, f)
        raise
    return first, (second if ok else run_second())


def _end_child(pid, f):
    """End the child (SIGTERM: the default action, it has no handler) and reap it."""
    for step in (lambda: os.kill(pid, signal.SIGTERM), f.close,
                 lambda: os.waitpid(pid, 0)):
        try:
            step()
        except OSError:
            pass                                     # already gone, closed or reaped
