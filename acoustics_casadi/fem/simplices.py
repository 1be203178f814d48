"""Index arithmetic on simplicial meshes: signed measures, facets, boundary, edges.

Plain functions of a node array ``points`` ``(n, d)`` and a cell array ``cells`` ``(m, d + 1)``
(triangles for d = 2, tetrahedra for d = 3), shared by :mod:`acoustics_casadi.fem.mesh` and the
gmsh mesher. A facet is a boundary simplex of a cell (an edge of a triangle, a triangle of a
tetrahedron); two facets are the same when they hold the same nodes in any order.

Orientation: a cell is positively oriented when ``det[X_1 - X_0, ..., X_d - X_0] > 0``. The
local facets of :func:`local_faces` are then outward: in 2-D the cell lies on the left of each
edge, in 3-D the right-hand normal of each facet triangle points out of the cell.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.fem.errors import FEMError

__all__ = ["signed_measure", "local_faces", "facet_keys", "boundary_facets", "facet_positions",
           "unique_edges", "edge_lengths"]

_LOCAL_FACES = {
    2: np.array([[1, 2], [2, 0], [0, 1]]),
    3: np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]),
}


def signed_measure(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``det[X_1 - X_0, ..., X_d - X_0]`` per cell: ``d!`` times its signed area or volume.

    Parameters
    ----------
    points : (n, d) ndarray
        Node coordinates, m.
    cells : (m, d + 1) int ndarray
        Node indices of the cells.

    Returns
    -------
    (m,) ndarray
        Positive for a positively oriented cell, in m^d.
    """
    X = points[cells]
    return np.linalg.det(X[:, 1:, :] - X[:, :1, :])


def local_faces(d: int) -> np.ndarray:
    """Cell-local node indices of the ``d + 1`` facets of a d-simplex (facet i opposite node i).

    Outward for a positively oriented cell (see the module doc).
    """
    try:
        return _LOCAL_FACES[int(d)]
    except KeyError as exc:
        raise FEMError(f"no facets for a {d}-simplex (supported: 2, 3)") from exc


def facet_keys(facets: np.ndarray, n_nodes: int) -> np.ndarray:
    """One integer per facet, equal for two facets with the same nodes in any order.

    ``ravel_multi_index`` of the sorted node indices when ``n_nodes ** d`` fits an int64 (every
    mesh up to about two million nodes in 3-D); beyond that, the rank of the sorted row among
    the distinct rows of ``facets`` (keys then compare only within one call).

    Parameters
    ----------
    facets : (k, d) int ndarray
        Node indices.
    n_nodes : int
        An upper bound of the node indices plus one.
    """
    s = np.sort(np.asarray(facets, dtype=np.int64), axis=1)
    if s.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if float(n_nodes) ** s.shape[1] < 2.0 ** 62:
        return np.ravel_multi_index(tuple(s.T), (int(n_nodes),) * s.shape[1])
    _, rank = np.unique(s, axis=0, return_inverse=True)
    return rank.reshape(-1).astype(np.int64)


def boundary_facets(cells: np.ndarray) -> np.ndarray:
    """Facets that belong to exactly one cell, ``(k, d)``, outward for positively oriented cells.

    Ordered by their :func:`facet_keys` (a deterministic order).
    """
    cells = np.asarray(cells, dtype=np.int64)
    d = cells.shape[1] - 1
    faces = cells[:, local_faces(d)].reshape(-1, d)
    _, first, counts = np.unique(facet_keys(faces, int(cells.max()) + 1), return_index=True,
                                 return_counts=True)
    return faces[first[counts == 1]]


def facet_positions(facets: np.ndarray, among: np.ndarray) -> np.ndarray:
    """For each facet of ``facets``, the row of ``among`` with the same nodes, or -1.

    Parameters
    ----------
    facets : (k, d) int ndarray
        The facets to look up.
    among : (p, d) int ndarray
        The facets to find them in (e.g. :func:`boundary_facets`), each present once.

    Returns
    -------
    (k,) int ndarray
    """
    facets = np.asarray(facets, dtype=np.int64)
    among = np.asarray(among, dtype=np.int64)
    if facets.size == 0:
        return np.zeros(len(facets), dtype=np.int64)
    if among.size == 0:
        return np.full(len(facets), -1, dtype=np.int64)
    n = int(max(facets.max(), among.max())) + 1
    both = facet_keys(np.vstack([facets, among]), n)  # one call: comparable in either branch
    keys, ref = both[:len(facets)], both[len(facets):]
    order = np.argsort(ref)
    pos = np.minimum(np.searchsorted(ref[order], keys), ref.size - 1)
    found = ref[order][pos] == keys
    return np.where(found, order[pos], -1)


def unique_edges(cells: np.ndarray) -> np.ndarray:
    """The distinct edges ``(e, 2)`` of the cells (node pairs, smaller index first, sorted)."""
    cells = np.asarray(cells, dtype=np.int64)
    i, j = np.triu_indices(cells.shape[1], 1)
    e = np.sort(np.column_stack([cells[:, i].ravel(), cells[:, j].ravel()]), axis=1)
    return np.unique(e, axis=0)


def edge_lengths(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Lengths (m) of the distinct edges of the cells.

    Parameters
    ----------
    points : (n, d) ndarray
        Node coordinates, m.
    cells : (m, d + 1) int ndarray
        Node indices of the cells.
    """
    e = unique_edges(cells)
    points = np.asarray(points, dtype=float)
    return np.linalg.norm(points[e[:, 1]] - points[e[:, 0]], axis=1)
