"""Results files of a run: ``results.json``, CSV tables, ``systems/*.npz``, written atomically.

Everything of a run is written into a temporary folder next to the output folder and renamed into
place only when complete (:func:`atomic_output`, on :func:`acoustics_casadi.core.atomic.atomic_folder`), so an interrupted or failed run leaves no
half-written folder: the output folder either holds all files of one run or does not exist.

Safe replacement
----------------
A results folder holds the marker file ``.acoustics-casadi-run``: the package version on its first
line, then (JSON) the list of every file and folder the run wrote (:func:`manifest`). An existing
output folder is used only if it is empty, or, with ``force``, if it holds that marker, nothing
the run did not write (a user's ``my_notes.md`` is named in the refusal) and not the model file
being run (:func:`check_output`); anything else is refused before any work, with nothing
touched, and each refusal names a remedy that works for that folder. A replaced folder keeps its
place: its old entries are moved aside, the new ones moved in, and the old ones deleted only then
(a failure in between moves the old ones back; Ctrl-C and SIGTERM are held back during these
moves). The folder is locked while a run writes it (a second run is refused at once: "another
run, pid N, is writing DIR"), a full disk or a read-only one is one clear error, and the partial
folder is staged where the final rename never crosses a file system
(:mod:`acoustics_casadi.core.atomic`). Folders get mode ``0777 & ~umask`` (0755 with the usual
umask 022), files ``0666 & ~umask`` (0644).

System files (``systems/<name>.npz``)
-------------------------------------
One ``numpy.savez`` archive per system with the arrays ``A, B, C, D`` (continuous time, physical
time in s, SI units, unscaled), ``input_names`` and ``output_names`` (string arrays, one entry per
column of ``B`` / row of ``C``), ``state_names`` (may be empty) and ``description`` (a string).
Read it without this package::

    d = numpy.load("systems/truth_plant.npz")
    sys = control.ss(d["A"], d["B"], d["C"], d["D"])
"""

from __future__ import annotations

import csv
import json
import math
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from acoustics_casadi.core import folderlock
from acoustics_casadi.core.atomic import atomic_folder, is_staging, lock_output, probe_writable
from acoustics_casadi.core.errors import OutputBusyError, OutputWriteError
from acoustics_casadi.persistence.errors import PersistenceError

__all__ = ["OutputExistsError", "OutputExistsError", "OutputBusyError", "OutputWriteError",
           "MARKER", "atomic_output", "check_output", "manifest", "is_results_folder", "save_system", "load_system", "write_json", "write_csv", "write_text",
           "json_clean"]

MARKER = ".acoustics-casadi-run"


class OutputExistsError(PersistenceError):
    """The output folder exists and overwriting was not asked for (caught on purpose: the folder
    is there)."""


def json_clean(obj):
    """``obj`` with numpy scalars/arrays turned into Python types and NaN/inf into ``None``."""
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_clean(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_json(path, obj):
    """Write ``obj`` as indented JSON (strict: NaN and inf become ``null``).

    Parameters
    ----------
    path : str or Path
    obj : dict or list
        Data; numpy values are converted (:func:`json_clean`).
    """
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(json_clean(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_text(path, text: str):
    """Write ``text`` (UTF-8) to ``path``.

    Parameters
    ----------
    path : str or Path
    text : str
    """
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_csv(path, header, columns):
    """Write equal-length ``columns`` under a ``header`` row (full float precision).

    Parameters
    ----------
    path : str or Path
    header : list of str
        One name per column.
    columns : list of array_like
        Equal-length 1-D columns.
    """
    cols = [np.asarray(c, dtype=float).ravel() for c in columns]
    if len(header) != len(cols) or len({c.size for c in cols}) > 1:
        raise ValueError("write_csv needs one header entry per column and equal-length columns")
    data = np.column_stack(cols) if cols else np.zeros((0, 0))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        csv.writer(fh).writerow(header)          # numbers need no quoting: joined directly
        fh.write("".join(",".join(map(repr, row)) + "\r\n" for row in data.tolist()))


def save_system(path, A, B, C, D, input_names, output_names, description="", state_names=()):
    """Save a continuous-time state-space system as ``.npz`` (see the module docstring).

    Parameters
    ----------
    path : str or Path
    A, B, C, D : array_like
        State-space matrices (continuous time, s, SI units).
    input_names, output_names : list of str
        One per column of ``B`` / row of ``C``.
    description : str
    state_names : list of str, optional
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    n = A.shape[0] if A.size else 0
    A = A.reshape(n, n)
    B = B.reshape(n, -1) if n else B.reshape(0, D.shape[1])
    C = C.reshape(-1, n) if n else C.reshape(D.shape[0], 0)
    if B.shape[1] != len(input_names) or C.shape[0] != len(output_names) or D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(f"system {path}: matrix sizes A{A.shape} B{B.shape} C{C.shape} D{D.shape} do "
                         f"not match {len(input_names)} input and {len(output_names)} output names")
    np.savez(path, A=A, B=B, C=C, D=D, input_names=np.array(list(input_names), dtype=str),
             output_names=np.array(list(output_names), dtype=str),
             state_names=np.array(list(state_names), dtype=str), description=np.array(description))


def load_system(path):
    """Read a system file back as a named ``control.StateSpace``."""
    import control

    d = np.load(path)
    return control.ss(d["A"], d["B"], d["C"], d["D"], inputs=[str(s) for s in d["input_names"]],
                      outputs=[str(s) for s in d["output_names"]])


def is_results_folder(folder) -> bool:
    """``folder`` holds the marker file of a results folder this program wrote."""
    return (Path(folder) / MARKER).is_file()


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def _entries(folder: Path) -> list:
    """Every file and folder below ``folder`` (relative, folders with a trailing ``/``),
    without the marker and the staging entries of a writer."""
    out = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        if rel == Path("."):
            dirs[:] = [d for d in dirs if not is_staging(d)]
            files = [f for f in files if not is_staging(f) and f != MARKER]
        out += [f"{(rel / d).as_posix()}/" for d in dirs]
        out += [(rel / f).as_posix() for f in files]
    return sorted(out)


def manifest(folder):
    """The entries an earlier run wrote into ``folder`` (from its marker), or None when the
    marker lists none (a folder of an older version: everything in it counts as the run's)."""
    try:
        lines = (Path(folder) / MARKER).read_text(encoding="utf-8").splitlines()
        info = json.loads(lines[1]) if len(lines) > 1 else {}
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    files = info.get("files") if isinstance(info, dict) else None
    return set(files) if isinstance(files, list) else None


def _foreign(folder: Path):
    """The first entry of ``folder`` its run did not write (None: all are the run's)."""
    listed = manifest(folder)
    if listed is None:
        return None
    return next((e for e in _entries(folder) if e not in listed), None)


def _verdict(out: Path, force: bool, protect):
    """Raise unless the existing non-empty folder ``out`` may be replaced (with ``force``)."""
    held = [str(p) for p in protect if p is not None and _inside(Path(p), out)]
    if held:
        raise OutputExistsError(
            f"refusing to replace {str(out)!r}: it holds the model file {held[0]!r} being run; "
            f"choose another --out (a new folder)")
    if not is_results_folder(out):
        why = " and --force only replaces those" if force else ""
        raise OutputExistsError(
            f"refusing to replace {str(out)!r}: it is not a results folder of acoustics-casadi "
            f"(no {MARKER} file){why}; choose another --out (a new or empty folder)")
    other = _foreign(out)
    if other is not None:
        raise OutputExistsError(
            f"refusing to replace {str(out)!r}: it holds {other!r}, which the earlier run did "
            f"not write; move that out of the folder (then --force replaces it), or choose "
            f"another --out")
    if not force:
        raise OutputExistsError(f"the output folder {str(out)!r} exists: pass --force to replace "
                                f"it, or choose another --out")


def check_output(out_dir, force: bool = False, protect=()):
    """Refuse an output folder that may not be written (see the module docstring).

    The folder's lock (:mod:`acoustics_casadi.core.folderlock`) is taken: a folder another run
    writes is refused. With ``folderlock.keep_locks()`` (the command line) it stays held until
    the folder is written by :func:`atomic_output` or the process ends, so a second run on the
    same folder is refused from the first check of the first run on.

    Parameters
    ----------
    out_dir : str or Path
        The results folder.
    force : bool
        Replace an existing results folder.
    protect : iterable of str or Path
        Files that must not be inside ``out_dir`` (the model file being run).

    Raises
    ------
    OutputExistsError
        ``out_dir`` exists, is not empty and ``force`` is false, or it is not a folder.
    OutputExistsError
        ``out_dir`` holds files but no marker, a file its run did not write, or a protected
        file.
    OutputBusyError
        Another run is writing ``out_dir``.
    OutputWriteError
        ``out_dir`` (or where it would be made) cannot be written.
    """
    out = Path(out_dir).absolute()
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"the output path {str(out)!r} exists and is not a folder: "
                                f"choose another --out")
    if not out.parent.is_dir():
        probe_writable(out)                      # nobody writes there yet: nothing to lock
        return
    lock_output(out)
    try:
        if out.is_dir() and _entries(out) + ([MARKER] if is_results_folder(out) else []):
            _verdict(out, force, protect)
        probe_writable(out)
    except BaseException:
        folderlock.release(out, full=True)
        raise
    if not folderlock.keeping():
        folderlock.release(out)


@contextmanager
def atomic_output(out_dir, force: bool = False, protect=(), marker: str | None = None):
    """Yield a temporary folder; on success it becomes ``out_dir``, on any error it is removed.

    Parameters
    ----------
    out_dir : str or Path
        The final folder (see :func:`check_output`, checked before and after the work).
    force : bool
        Replace an existing results folder (only once the new one is complete).
    protect : iterable of Path
        Files that must not be inside ``out_dir`` (the model file).
    marker : str, optional
        Content of the marker file written into the folder (default: the package version).

    Raises
    ------
    OutputExistsError, OutputExistsError
        From :func:`check_output`.
    """
    from acoustics_casadi.core.version import __version__

    head = (marker or f"acoustics-casadi {__version__}").splitlines()[0]
    with atomic_folder(out_dir, lambda out: check_output(out, force, protect),
                       (MARKER, f"{head}\n{json.dumps({'pid': os.getpid()})}\n")) as tmp:
        yield tmp
        (tmp / MARKER).write_text(f"{head}\n{json.dumps({'files': _entries(tmp)})}\n",
                                  encoding="utf-8")
