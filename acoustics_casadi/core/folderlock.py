"""One writer per output folder: an advisory lock (``fcntl.flock``) next to the folder.

The lock of ``DIR`` is the file ``.DIR.lock`` in the folder's parent, holding the pid of the
process that writes ``DIR``. :func:`acquire` takes it without waiting: when another process
holds it, :class:`~acoustics_casadi.core.errors.OutputBusyError` says "another run, pid N, is
writing DIR" and nothing is touched. The lock is re-entrant within a thread (the early check of
a run and its final write share it: :func:`keep_locks`, set by the command line), held until
:func:`release` (``full=True``) or the end of the process (the system drops a dead process's lock at once; the file it leaves is reused), and
its file is deleted when released. A lock file deleted by its holder while a second process
waited on it is detected (the inode changed) and taken again, so two writers never both hold it.
When the parent may not be written (a mount point in a read-only folder) the folder itself is
locked instead. A forked child forgets the locks of its parent (it never releases them).
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import os
import threading
from pathlib import Path

from acoustics_casadi.core.errors import OutputBusyError, OutputWriteError

__all__ = ["acquire", "release", "release_all", "lock_path", "held", "keep_locks", "keeping"]

_REGISTRY: dict = {}                       # (folder, thread id) -> [fd, lock file or None, count]
_GUARD = threading.Lock()
_NO_FILE = (errno.EACCES, errno.EPERM, errno.EROFS)
_KEEP = [False]


def keep_locks(on: bool = True):
    """Whether a check keeps the lock it took until the folder is written or the process ends
    (the command line: a second run is refused from the first check of the first one on), or
    gives it back at once (the default, for the Python API: no lock outlives a call)."""
    _KEEP[0] = bool(on)


def keeping() -> bool:
    """See :func:`keep_locks`."""
    return _KEEP[0]


def lock_path(out) -> Path:
    """The lock file of the folder ``out`` (``.NAME.lock`` beside it)."""
    out = Path(out).absolute()
    return out.parent / f".{out.name}.lock"


def _key(out: Path):
    return (str(out), threading.get_ident())


def held(out) -> bool:
    """Whether this thread holds the lock of ``out``."""
    return _key(Path(out).absolute()) in _REGISTRY


def _holder(fd) -> str:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return ""
    return text if text.isdigit() else ""


def _busy(out: Path, pid: str) -> OutputBusyError:
    who = f"another run, pid {pid}," if pid else "another run"
    return OutputBusyError(f"{who} is writing {str(out)!r}: wait until it has finished (or end "
                           f"it), or choose another --out")


def _lock_fd(fd, out: Path, pid_fd=None):
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pid = _holder(fd if pid_fd is None else pid_fd)
        os.close(fd)
        raise _busy(out, pid) from None


def _open_file_lock(out: Path, path: Path):
    """``fd`` of the locked lock file, or None when the parent may not be written."""
    for _ in range(100):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            if exc.errno in _NO_FILE and out.is_dir():
                return None
            from acoustics_casadi.core.atomic import write_error

            raise write_error(exc, path, out) from exc
        _lock_fd(fd, out)
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd
        os.close(fd)                         # its holder deleted it while we waited: again
    raise _busy(out, "")


def acquire(out):
    """Take (or take again) the lock of the folder ``out``; see the module docstring.

    Parameters
    ----------
    out : str or Path
        The output folder (its parent must exist).

    Raises
    ------
    OutputBusyError
        Another process (or thread) holds it.
    OutputWriteError
        The lock file cannot be made (and the folder does not exist to be locked instead).
    """
    out = Path(out).absolute()
    key = _key(out)
    with _GUARD:
        if key in _REGISTRY:
            _REGISTRY[key][2] += 1
            return
    path = lock_path(out)
    fd = _open_file_lock(out, path)
    if fd is None:                           # read-only parent: lock the folder itself
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        _lock_fd(fd, out)
        path = None
    with _GUARD:
        _REGISTRY[key] = [fd, path, 1]


def release(out, full: bool = False):
    """Give the lock of ``out`` back once (or entirely with ``full``); its file is deleted."""
    key = _key(Path(out).absolute())
    with _GUARD:
        entry = _REGISTRY.get(key)
        if entry is None:
            return
        entry[2] -= 1
        if entry[2] > 0 and not full:
            return
        del _REGISTRY[key]
    fd, path, _ = entry
    if path is not None:
        try:
            os.unlink(path)                  # while still held: a waiter sees a new inode
        except OSError:
            pass
    os.close(fd)


def release_all():
    """Give back every lock this process holds (at the end of a command, and at exit)."""
    with _GUARD:
        entries = list(_REGISTRY.values())
        _REGISTRY.clear()
    for fd, path, _ in entries:
        if path is not None:
            try:
                os.unlink(path)
            except OSError:
                pass
        try:
            os.close(fd)
        except OSError:
            pass


def _forget():
    """In a forked child: the parent's locks are not this process's to release (closing the
    child's copies leaves the parent's lock in place; only LOCK_UN or the last close drops it)."""
    for fd, _, _ in _REGISTRY.values():
        try:
            os.close(fd)
        except OSError:
            pass
    _REGISTRY.clear()


atexit.register(release_all)
os.register_at_fork(after_in_child=_forget)
