"""A folder written completely or not at all: the one writer of every output folder.

:func:`atomic_folder` yields a temporary ("partial") folder; when the block ends without an error
the destination's check runs again and the partial folder takes the destination's place.

Where the partial folder lives
    Where a rename into the destination never crosses a file system: *inside* the destination
    when it exists (an empty folder, a mount point, an earlier result:
    ``DIR/.acoustics-casadi.partial-PID-*``), else *beside* it in the same parent
    (``.DIR.partial-PID-*``, renamed to ``DIR`` at the end). The ``PID`` in the name is the
    writer's: a partial folder of a process that is gone (killed with SIGKILL, a power cut) is
    removed by the next writer of the same destination (:func:`remove_stale`).
Replacing an existing destination
    The destination keeps its place (and inode): its old entries are moved aside into
    ``DIR/.acoustics-casadi.old-PID-*``, the new ones moved in, and the old ones deleted only
    then (a failure in between moves the old ones back; SIGINT and SIGTERM are held back during
    these moves, :func:`~acoustics_casadi.core.signals.interrupts_deferred`).
One writer
    The destination is locked (:mod:`acoustics_casadi.core.folderlock`) from the first check to
    the end: a second writer is refused at once and touches nothing.
Errors
    Any ``OSError`` while writing the folder (ENOSPC: the disk is full, EROFS: read-only, EACCES:
    no permission, ...) becomes one :class:`~acoustics_casadi.core.errors.OutputWriteError` that
    names the path, the cause and the fix (:func:`write_error`). On any error the partial folder
    and the parent folders this call created are removed; an existing destination is left as it
    was. A forked child of the writer never runs this clean-up (only the writer's own process
    does).

Folders get mode ``0777 & ~umask``. What may be replaced is the caller's policy, given as
``check(out)`` (raise to refuse; it must ignore :func:`is_staging` entries): a run replaces only
a results folder with ``--force`` (:func:`acoustics_casadi.persistence.files.atomic_output`), a
DSP export only an earlier export (:func:`acoustics_casadi.implement.export.write_export`).
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from acoustics_casadi.core import folderlock
from acoustics_casadi.core.errors import AcousticsError, OutputWriteError
from acoustics_casadi.core.signals import checkpoint, interrupts_deferred

__all__ = ["atomic_folder", "is_staging", "remove_stale", "write_error", "lock_output",
           "probe_writable", "STAGING_PREFIX"]

#: Prefix of the entries :func:`atomic_folder` makes inside an existing destination.
STAGING_PREFIX = ".acoustics-casadi."

#: errno values that always mean "this cannot be written here".
WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EFBIG,
                errno.EMLINK, errno.EXDEV, errno.EIO}

_FIX = {
    errno.ENOSPC: "the disk is full: free some space on it, or choose an --out on another disk",
    errno.EDQUOT: "the disk quota is used up: free some space, or choose an --out elsewhere",
    errno.EROFS: "the file system is read-only: choose an --out on a writable disk",
    errno.EACCES: "no permission to write there: choose an --out you may write, or change the "
                  "folder's permissions",
    errno.EFBIG: "the file is too large for that file system: choose an --out on another disk",
}
_FIX[errno.EPERM] = _FIX[errno.EACCES]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def is_staging(name: str) -> bool:
    """Whether ``name`` is an entry :func:`atomic_folder` made inside a destination."""
    return name.startswith(STAGING_PREFIX)


def write_error(exc: OSError, path, out=None) -> OutputWriteError:
    """The one-line :class:`OutputWriteError` of an ``OSError`` while writing ``path``.

    Parameters
    ----------
    exc : OSError
    path : str or Path
        What was being written (``exc.filename`` is named instead when it is set).
    out : str or Path, optional
        The destination folder (said to be left as it was).
    """
    where = exc.filename if getattr(exc, "filename", None) else path
    cause = exc.strerror or str(exc) or type(exc).__name__
    fix = _FIX.get(exc.errno, "check that folder and its disk, or choose another --out")
    kept = f"; {str(out)!r} was left as it was" if out is not None else ""
    err = OutputWriteError(f"cannot write {str(where)!r}: {cause} ({fix}){kept}")
    err.errno = exc.errno
    return err


def probe_writable(folder, what: str = "the output folder"):
    """Raise :class:`OutputWriteError` unless a file can be made in ``folder`` (or, when it
    does not exist, in its nearest existing parent, where it will be made)."""
    folder = Path(folder).absolute()
    here = next(p for p in (folder, *folder.parents) if p.exists())
    try:
        fd, name = tempfile.mkstemp(prefix=f"{STAGING_PREFIX}probe-", dir=here)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        err = write_error(exc, here)
        raise OutputWriteError(f"{what} {str(folder)!r} cannot be written: {err}") from exc


def _pid_of(name: str):
    tail = name.rsplit(".partial-", 1)[-1] if ".partial-" in name else name.rsplit(".old-", 1)[-1]
    head = tail.split("-", 1)[0]
    return int(head) if head.isdigit() else None


def _alive(pid) -> bool:
    if pid is None:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(out):
    """Delete the partial (and moved-aside) folders of ``out`` whose writer process is gone.

    Call it holding the lock of ``out``. Returns the removed paths.
    """
    out = Path(out).absolute()
    found = []
    if out.parent.is_dir():
        found += [p for p in out.parent.glob(f".{out.name}.partial-*")]
    if out.is_dir():
        found += [p for p in out.iterdir()
                  if is_staging(p.name) and (".partial-" in p.name or ".old-" in p.name)]
    gone = [p for p in found if p.is_dir() and not _alive(_pid_of(p.name))]
    for p in gone:
        shutil.rmtree(p, ignore_errors=True)
    if out.is_dir():                                  # probe files of a killed check
        for p in out.glob(f"{STAGING_PREFIX}probe-*"):
            p.unlink(missing_ok=True)
            gone.append(p)
    return gone


def lock_output(out):
    """Lock ``out`` for this thread (:func:`folderlock.acquire`) and remove its stale partial
    folders; the lock is held until ``folderlock.release(out, full=True)``."""
    out = Path(out).absolute()
    folderlock.acquire(out)
    try:
        remove_stale(out)
    except BaseException:
        folderlock.release(out)
        raise


def _move_all(src: Path, dst: Path, moved: list):
    for p in sorted(src.iterdir()):
        if is_staging(p.name):
            continue                                  # the partial and old folders stay put
        os.replace(p, dst / p.name)
        moved.append((dst / p.name, p))


def _swap_into(tmp: Path, out: Path):
    """Replace the entries of the existing folder ``out`` by those of ``tmp`` (reversibly)."""
    old = Path(tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}old-{os.getpid()}-", dir=out))
    moved = []
    try:
        _move_all(out, old, moved)
        _move_all(tmp, out, moved)
    except BaseException:
        for now, was in reversed(moved):
            os.replace(now, was)
        shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)
    tmp.rmdir()


def _stage(out: Path) -> Path:
    """The partial folder: inside an existing ``out``, else beside it (same file system)."""
    if out.is_dir():
        tmp = tempfile.mkdtemp(prefix=f"{STAGING_PREFIX}partial-{os.getpid()}-", dir=out)
    else:
        tmp = tempfile.mkdtemp(prefix=f".{out.name}.partial-{os.getpid()}-", dir=out.parent)
    tmp = Path(tmp)
    os.chmod(tmp, 0o777 & ~_umask())
    return tmp


def _is_write_fault(exc, out: Path, tmp) -> bool:
    if isinstance(exc, AcousticsError) or not isinstance(exc, OSError):
        return False
    if exc.errno in WRITE_ERRNOS:
        return True
    name = str(getattr(exc, "filename", "") or "")
    return bool(name) and (name.startswith(str(out)) or (tmp is not None
                                                         and name.startswith(str(tmp))))


def _put_in_place(tmp: Path, out: Path):
    checkpoint()                   # an interrupt an extension swallowed: the folder is not put
    with interrupts_deferred():
        if out.is_dir():
            _swap_into(tmp, out)
        else:
            os.replace(tmp, out)


def _undo(tmp, made):
    if tmp is not None:
        shutil.rmtree(tmp, ignore_errors=True)
    for p in made:                                    # parents this call created, deepest first
        try:
            p.rmdir()
        except OSError:
            break


@contextmanager
def atomic_folder(out_dir, check=None, marker: tuple | None = None):
    """Yield a partial folder; on success it becomes ``out_dir``, on any error it is removed.

    Parameters
    ----------
    out_dir : str or Path
        The final folder.
    check : callable ``(Path) -> None``, optional
        Raises when ``out_dir`` may not be written or replaced; called before the work and again
        just before the partial folder takes its place.
    marker : (str, str), optional
        ``(file name, text)`` of a marker file written first into the folder.

    Raises
    ------
    OutputBusyError
        Another process writes ``out_dir``.
    OutputWriteError
        An ``OSError`` while writing (see the module docstring).
    """
    out = Path(out_dir).absolute()
    owner, tmp, made, placing = os.getpid(), None, [], False
    try:
        if check is not None:
            check(out)
        made = [p for p in [out.parent, *out.parent.parents] if not p.exists()]
        out.parent.mkdir(parents=True, exist_ok=True)
        lock_output(out)
        tmp = _stage(out)
        if marker is not None:
            (tmp / marker[0]).write_text(marker[1], encoding="utf-8")
        yield tmp
        if check is not None:
            check(out)
        placing = True
        _put_in_place(tmp, out)
    except BaseException as exc:
        if os.getpid() != owner:                      # a forked child: not its folder to undo
            raise
        folderlock.release(out, full=True)
        _undo(tmp, made)
        if _is_write_fault(exc, out, tmp) or (placing and isinstance(exc, OSError)
                                               and not isinstance(exc, AcousticsError)):
            raise write_error(exc, tmp or out, out) from exc
        raise
    folderlock.release(out, full=True)
