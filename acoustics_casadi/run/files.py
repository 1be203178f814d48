"""Results files of a run: ``results.json``, CSV tables, ``systems/*.npz``, written atomically.

Everything of a run is written into a temporary folder next to the output folder and renamed into
place only when complete (:func:`atomic_output`), so an interrupted or failed run leaves no
half-written folder: the output folder either holds all files of one run or does not exist.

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
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from acoustics_casadi.core.errors import InputError

__all__ = ["OutputExistsError", "atomic_output", "save_system", "load_system", "write_json",
           "write_csv", "json_clean"]


class OutputExistsError(InputError):
    """The output folder exists and overwriting was not asked for."""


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
    """Write ``obj`` as indented JSON (strict: NaN and inf become ``null``)."""
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(json_clean(obj), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_csv(path, header, columns):
    """Write equal-length ``columns`` under a ``header`` row (full float precision)."""
    cols = [np.asarray(c, dtype=float).ravel() for c in columns]
    if len(header) != len(cols) or len({c.size for c in cols}) > 1:
        raise ValueError("write_csv needs one header entry per column and equal-length columns")
    data = np.column_stack(cols) if cols else np.zeros((0, 0))
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([[repr(float(v)) for v in row] for row in data])


def save_system(path, A, B, C, D, input_names, output_names, description="", state_names=()):
    """Save a continuous-time state-space system as ``.npz`` (see the module docstring)."""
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


@contextmanager
def atomic_output(out_dir, force: bool = False):
    """Yield a temporary folder; on success it becomes ``out_dir``, on any error it is removed.

    Parameters
    ----------
    out_dir : str or Path
        The final folder. It must not exist unless ``force``; with ``force`` an existing folder is
        replaced only after the new one is complete.
    force : bool
        Replace an existing ``out_dir``.

    Raises
    ------
    OutputExistsError
        ``out_dir`` exists (checked before and after the work) and ``force`` is false.
    """
    out = Path(out_dir).absolute()
    check_output(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
        check_output(out, force)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, old / "previous")
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def check_output(out_dir, force: bool = False):
    """Raise :class:`OutputExistsError` if ``out_dir`` exists and ``force`` is false."""
    out = Path(out_dir)
    if out.exists() and not force:
        raise OutputExistsError(f"the output folder {str(out)!r} exists: choose another --out, or "
                                f"pass --force to replace it")
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"the output path {str(out)!r} exists and is not a folder")
