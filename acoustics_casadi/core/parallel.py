"""Two halves of independent work at once: the second one in a forked child process.

The run's heavy stages are lists of independent jobs on data already in memory (E(t) of each
closed loop, the figures). On a POSIX machine with two or more cores :func:`fork_split` forks
one child that shares that memory, gives it the second half of the jobs and does the first half
itself; the child's results come back pickled through a pipe. Where fork is not available, on
one core, or with ``ACOUSTICS_CASADI_PROCESSES=1``, everything runs here; if the child fails,
its half is done again here, so the results never depend on the path taken. Ctrl-C ends the
child and is raised here. :func:`fork_start` starts one such child and returns at once: the job
is collected later (:meth:`Forked.result`), this process doing other work meanwhile.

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

__all__ = ["CancelOnError", "Forked", "fork_split", "fork_start", "parallel_enabled"]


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


class CancelOnError:
    """A context manager that calls ``self.cancel()`` when its block is left by an exception
    (Ctrl-C included), so no child outlives its parent's error."""

    def cancel(self):
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.cancel()
        return False


class Forked(CancelOnError):
    """A job of no argument started by :func:`fork_start`: a forked child computes it while
    this process goes on; :meth:`result` collects it (or computes it here).

    Use it as a context manager (``with fork_start(job) as job: ...``): leaving the block by an
    exception (Ctrl-C included) ends the child, so no child outlives its parent's error.

    Parameters
    ----------
    run : callable
        The job; its result must be picklable.
    pid : int, optional
        The child computing it (None: nothing forked, :meth:`result` computes it here).
    pipe : file, optional
        The read end of the child's pipe.
    """

    def __init__(self, run, pid=None, pipe=None):
        self._run, self._pid, self._pipe = run, pid, pipe

    def result(self):
        """The job's result: the child's, or (not forked, the child failed) computed here."""
        if self._pid is None:
            return self._run()
        pid, pipe, self._pid, self._pipe = self._pid, self._pipe, None, None
        try:
            ok, value = _collect(pid, pipe)
        except BaseException:
            _end_child(pid, pipe)
            raise
        return value if ok else self._run()

    def cancel(self):
        """End the child (if one still runs) and reap it; :meth:`result` then computes here."""
        if self._pid is not None:
            pid, pipe, self._pid, self._pipe = self._pid, self._pipe, None, None
            _end_child(pid, pipe)


def fork_start(run) -> Forked:
    """Start ``run()`` in a forked child and return at once (see :class:`Forked`).

    Where :func:`parallel_enabled` says no, nothing is forked and :meth:`Forked.result` computes
    it here, when asked.

    Parameters
    ----------
    run : callable
        A function of no argument; its result must be picklable. It may write files (into a
        folder of its own or with names nothing else writes).

    Examples
    --------
    >>> with fork_start(lambda: sum(range(10))) as job:
    ...     here = 2 * 3                       # this process goes on meanwhile
    ...     job.result(), here
    (45, 6)
    """
    if not parallel_enabled():
        return Forked(run)
    flush_std()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the child (its exit code is checked instead)
        _child(r, w, run)
    os.close(w)
    return Forked(run, pid, os.fdopen(r, "rb"))


def fork_split(run_first, run_second):
    """``(run_first(), run_second())``, the second computed by a forked child at the same time.

    Parameters
    ----------
    run_first, run_second : callable
        Functions of no argument; ``run_second``'s result must be picklable. Both may write
        files (into folders of their own or with distinct names).
    """
    with fork_start(run_second) as second:
        return run_first(), second.result()


def _end_child(pid, f):
    """End the child (SIGTERM: the default action, it has no handler) and reap it."""
    for step in (lambda: os.kill(pid, signal.SIGTERM), f.close,
                 lambda: os.waitpid(pid, 0)):
        try:
            step()
        except OSError:
            pass                                     # already gone, closed or reaped
