"""Structured grids of a rectangle and a box: the arrays behind
:meth:`~acoustics_casadi.fem.mesh.Mesh.rectangle` and :meth:`~acoustics_casadi.fem.mesh.Mesh.box`.

Plain functions returning ``(points, cells)`` with positively oriented cells, and the wall tags
``"xmin"``, ``"xmax"``, ... ``"walls"`` of an axis-aligned box's boundary facets. Units: metres.
"""

from __future__ import annotations

from itertools import permutations

import numpy as np

from acoustics_casadi.core.checks import positive, positive_int
from acoustics_casadi.fem.simplices import boundary_facets

__all__ = ["check_dims", "rectangle_grid", "box_grid", "box_walls"]


def check_dims(lengths, counts):
    """The builders' side lengths (m, > 0) and cell counts (int >= 1), checked by name."""
    out = [positive(L, f"l{name}", "m") for name, L in zip("xyz", lengths)]
    out += [positive_int(k, f"n{name}") for name, k in zip("xyz", counts)]
    return out


def rectangle_grid(lx: float, ly: float, nx: int, ny: int):
    """``(points, cells)`` of ``[0, lx] x [0, ly]``: ``nx x ny`` rectangles, each cut along its
    lower-left to upper-right diagonal into two counter-clockwise triangles."""
    x = np.linspace(0.0, lx, nx + 1)
    y = np.linspace(0.0, ly, ny + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    cells = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return pts, cells


def box_grid(lx, ly, lz, nx: int, ny: int, nz: int):
    """``(points, cells)`` of ``[0, lx] x [0, ly] x [0, lz]``: each of the ``nx x ny x nz``
    bricks cut into the six right-handed Kuhn (Freudenthal) tetrahedra along its main diagonal."""
    g = [np.linspace(0.0, L, k + 1) for L, k in ((lx, nx), (ly, ny), (lz, nz))]
    G = np.meshgrid(*g, indexing="ij")
    pts = np.column_stack([a.ravel() for a in G])
    idx = np.arange(pts.shape[0]).reshape(nx + 1, ny + 1, nz + 1)
    corner = {}
    for ox in (0, 1):
        for oy in (0, 1):
            for oz in (0, 1):
                corner[(ox, oy, oz)] = idx[ox:nx + ox, oy:ny + oy, oz:nz + oz].ravel()
    tets = []
    for perm in permutations(range(3)):
        path = [(0, 0, 0)]
        cur = [0, 0, 0]
        for ax in perm:
            cur[ax] = 1
            path.append(tuple(cur))
        # orientation of this reference tet
        P = np.array(path, dtype=float)
        if np.linalg.det(P[1:] - P[0]) < 0:
            path[1], path[2] = path[2], path[1]
        tets.append(np.column_stack([corner[p] for p in path]))
    return pts, np.vstack(tets)


def box_walls(pts, cells, lengths) -> dict:
    """Wall tag -> boundary facets of the box ``[0, lengths[0]] x ...``: ``"xmin"``, ``"xmax"``,
    ``"ymin"``, ... by the facets' centroids, and ``"walls"`` (all of them)."""
    bnd = boundary_facets(cells)
    c = pts[bnd].mean(axis=1)
    names = "xyz"
    facets = {}
    tol = 1e-9 * lengths.max()
    for ax in range(pts.shape[1]):
        facets[names[ax] + "min"] = bnd[np.abs(c[:, ax]) <= tol]
        facets[names[ax] + "max"] = bnd[np.abs(c[:, ax] - lengths[ax]) <= tol]
    facets["walls"] = bnd
    return facets
