"""A folder written completely or not at all: the one writer of every output folder.

:func:`atomic_folder` yields a temporary folder next to the destination; when the block ends
without an error the destination's check runs again and the temporary folder takes its place.
An existing destination keeps its place: its old entries are moved aside, the new ones moved in,
and the old ones deleted only then (a failure in between moves the old ones back; Ctrl-C is held
back during these moves). On any error the temporary folder and the parent folders this call
created are removed. Folders get mode ``0777 & ~umask``.

What may be replaced is the caller's policy, given as ``check(out)`` (raise to refuse): a run
replaces only a results folder with its marker file and only with ``--force``
(:func:`acoustics_casadi.persistence.files.atomic_output`), a DSP export only an earlier export
(:func:`acoustics_casadi.implement.export.write_export`).
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_folder"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _move_all(src: Path, dst: Path, moved: list):
    for p in sorted(src.iterdir()):
        os.replace(p, dst / p.name)
        moved.append((dst / p.name, p))


def _swap_into(tmp: Path, out: Path):
    """Replace the entries of the existing folder ``out`` by those of ``tmp`` (reversibly)."""
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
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


@contextmanager
def _sigint_deferred():
    """Hold Ctrl-C back while the folder is moved into place (KeyboardInterrupt is raised once
    the moves are done), so it never leaves a half-swapped folder or a stray temporary one."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    hit = []
    old = signal.signal(signal.SIGINT, lambda signum, frame: hit.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)
    if hit:
        raise KeyboardInterrupt


@contextmanager
def atomic_folder(out_dir, check=None, marker: tuple | None = None):
    """Yield a temporary folder; on success it becomes ``out_dir``, on any error it is removed.

    Parameters
    ----------
    out_dir : str or Path
        The final folder.
    check : callable ``(Path) -> None``, optional
        Raises when ``out_dir`` may not be written or replaced; called before the work and again
        just before the temporary folder takes its place.
    marker : (str, str), optional
        ``(file name, text)`` of a marker file written first into the folder.
    """
    out = Path(out_dir).absolute()
    if check is not None:
        check(out)
    made = [p for p in [out.parent, *out.parent.parents] if not p.exists()]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        os.chmod(tmp, 0o777 & ~_umask())
        if marker is not None:
            (tmp / marker[0]).write_text(marker[1], encoding="utf-8")
        yield tmp
        if check is not None:
            check(out)
        with _sigint_deferred():
            if out.exists():
                _swap_into(tmp, out)
            else:
                os.replace(tmp, out)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        for p in made:                              # parents this call created, deepest first
            try:
                p.rmdir()
            except OSError:
                break
        raise
