"""The checks of a :class:`~acoustics_casadi.fem.mesh.Mesh`'s input arrays, as plain functions.

Each takes the raw ``points``, ``cells`` or facet groups and returns them as checked numpy
arrays, or raises a :class:`~acoustics_casadi.fem.errors.MeshError` that names the node, cell
or facet at fault and how to fix it. Orientation convention: see :mod:`acoustics_casadi.fem.mesh`.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.core.checks import type_error
from acoustics_casadi.fem.errors import MeshError
from acoustics_casadi.fem.simplices import boundary_facets, facet_positions, signed_measure

__all__ = ["real_array", "checked_points", "checked_cells", "checked_facets",
           "check_boundary_tags", "check_orientation"]


def real_array(value, name: str) -> np.ndarray:
    """``value`` as a numpy array of numbers (strings, bools and objects refused)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf" and arr.size:
        raise type_error(MeshError)(f"{name} must be an array of numbers, got dtype {arr.dtype}")
    return arr


def checked_points(points) -> np.ndarray:
    """Node coordinates as a float ``(n, 2)`` or ``(n, 3)`` array, all finite."""
    points = real_array(points, "points").astype(float)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise MeshError(f"points must be an (n, 2) or (n, 3) array, got shape {points.shape}")
    bad = ~np.all(np.isfinite(points), axis=1)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise MeshError(f"{idx.size} node(s) have NaN or infinite coordinates, e.g. node "
                        f"{idx[0]} at {points[idx[0]].tolist()}; fix the coordinates")
    return points


def checked_cells(cells, n: int, d: int) -> np.ndarray:
    """Cells as an int64 ``(m, d + 1)`` array, ``m >= 1``, of distinct node indices ``0..n-1``."""
    cells = real_array(cells, "cells")
    if cells.ndim != 2 or cells.shape[1] != d + 1 or cells.shape[0] == 0:
        kind = "triangles (m, 3)" if d == 2 else "tetrahedra (m, 4)"
        raise MeshError(f"a {d}-D mesh needs at least one cell of {kind}, got cells of shape "
                        f"{cells.shape}")
    if not np.issubdtype(cells.dtype, np.integer):
        if not np.all(np.equal(np.mod(cells, 1), 0)):
            raise MeshError("cells must hold integer node indices")
    cells = cells.astype(np.int64)
    if cells.min() < 0 or cells.max() >= n:
        i = int(np.flatnonzero(np.any((cells < 0) | (cells >= n), axis=1))[0])
        raise MeshError(f"cell {i} refers to node(s) {cells[i].tolist()} outside 0..{n - 1}")
    srt = np.sort(cells, axis=1)
    rep = np.any(srt[:, 1:] == srt[:, :-1], axis=1)
    if rep.any():
        i = int(np.flatnonzero(rep)[0])
        raise MeshError(f"cell {i} repeats a node ({cells[i].tolist()}): it has zero "
                        f"{'area' if d == 2 else 'volume'}; remove it")
    return cells


def checked_facets(facets, n: int, d: int) -> dict:
    """Wall tag (as str) -> int64 ``(k, d)`` facet array of node indices ``0..n-1``."""
    fac = {}
    for tag, f in ({} if facets is None else dict(facets)).items():
        f = np.asarray(f, dtype=np.int64).reshape(-1, d) if np.size(f) else np.zeros((0, d), np.int64)
        if f.size and (f.min() < 0 or f.max() >= n):
            raise MeshError(f"boundary tag {tag!r} refers to nodes outside 0..{n - 1}")
        fac[str(tag)] = f
    return fac


def check_boundary_tags(cells: np.ndarray, fac: dict) -> None:
    """Every facet of every wall tag in ``fac`` is a boundary facet of ``cells``."""
    if not fac:
        return
    bnd = boundary_facets(cells)
    for tag, f in fac.items():
        if not f.size:
            continue
        found = facet_positions(f, bnd) >= 0
        if not found.all():
            j = int(np.flatnonzero(~found)[0])
            raise MeshError(f"facet {j} {f[j].tolist()} of boundary tag {tag!r} is not a "
                            f"boundary facet of the mesh")


def check_orientation(points: np.ndarray, cells: np.ndarray) -> None:
    """No cell of zero measure (against the cube of its own size), none inverted."""
    det = signed_measure(points, cells)
    d = points.shape[1]
    # a cell is degenerate when its measure is tiny against the cube of its own size
    X = points[cells]
    h = np.max(np.linalg.norm(X[:, 1:, :] - X[:, :1, :], axis=2), axis=1)
    tol = 1e-12 * h ** d
    zero = np.abs(det) <= tol
    what = "area" if d == 2 else "volume"
    if zero.any():
        idx = np.flatnonzero(zero)
        raise MeshError(f"{idx.size} cell(s) have zero {what}, e.g. cell {idx[0]} with nodes "
                        f"{cells[idx[0]].tolist()}; remove or repair them")
    inv = det < 0
    if inv.any():
        idx = np.flatnonzero(inv)
        raise MeshError(f"{idx.size} cell(s) are inverted (negatively oriented), e.g. cell "
                        f"{idx[0]} with nodes {cells[idx[0]].tolist()}; swap two of their "
                        f"nodes, or read the file with Mesh.read which reorients")
