"""Sparse assembly of P1 element kernels: mapped CasADi evaluation and a reusable CSR pattern.

Two pieces:

* :func:`evaluate_mapped` evaluates a kernel ``casadi.Function`` (see :mod:`.elements`) for all
  elements at once with ``Function.map``; arguments and results are handed to CasADi as numpy
  buffers (``Function.buffer``), so no ``DM`` <-> numpy conversion happens (that conversion alone
  cost ten times the kernel evaluation on 10^6 tetrahedra).
* :class:`SparsityPattern` is the CSR structure of a P1 mesh (the diagonal plus both directions
  of every mesh edge), built once per mesh. Element values arrive as upper triangles; diagonal
  terms are summed per node and off-diagonal terms per edge (``numpy.bincount``), then written
  into the CSR data array at precomputed positions. M, K and D share one pattern; D's boundary
  facets map onto the same edges.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .elements import facet_mass_kernel, load_kernel, mass_stiffness_kernel, upper_pairs

__all__ = ["SparsityPattern", "evaluate_mapped", "element_coordinates",
           "assemble_mass_stiffness", "assemble_facet_mass", "assemble_load"]


def element_coordinates(points: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """Kernel input ``(n_elem, d * n_nodes)``: node coordinates flattened node by node."""
    return np.ascontiguousarray(points[conn].reshape(conn.shape[0], -1))


def evaluate_mapped(fn: ca.Function, X: np.ndarray, parallelization: str = "serial",
                    n_threads: int = 2):
    """Evaluate the one-input kernel ``fn`` for every row of ``X`` with ``fn.map``.

    Parameters
    ----------
    fn : casadi.Function
        Kernel with one column-vector input of length ``p`` and column-vector outputs.
    X : (n, p) ndarray
        One row per element (C-ordered; CasADi reads it as the ``(p, n)`` column-major matrix).
    parallelization : {"serial", "thread"}
        Passed to ``Function.map``; ``"thread"`` uses ``n_threads`` threads.

    Returns
    -------
    list of (n, q_i) ndarray
        One array per output, row ``e`` = element ``e``.
    """
    X = np.ascontiguousarray(X, dtype=float)
    n = X.shape[0]
    if X.shape[1] != fn.size1_in(0):
        raise ValueError(f"{fn.name()} expects {fn.size1_in(0)} values per element, got {X.shape[1]}")
    outs = [np.empty((n, fn.size1_out(i))) for i in range(fn.n_out())]
    if n == 0:
        return outs
    if parallelization == "thread":
        fm = fn.map(n, "thread", int(n_threads))
    else:
        fm = fn.map(n, parallelization)
    buf, run = fm.buffer()
    buf.set_arg(0, memoryview(X))
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))
    run()
    return outs


class SparsityPattern:
    """CSR structure of the P1 matrices of a mesh (diagonal + every edge in both directions).

    Parameters
    ----------
    cells : (m, k) int ndarray
        Cell connectivity.
    n_nodes : int

    Attributes
    ----------
    indptr, indices : ndarray
        CSR structure (columns sorted within each row).
    edges : (E, 2) int ndarray
        Unique edges ``(lo, hi)``, ``lo < hi``, sorted.
    cell_edges : (m, n_off) int ndarray
        Edge id of each off-diagonal local pair (order of :func:`upper_pairs`) of each cell.
    """

    def __init__(self, cells: np.ndarray, n_nodes: int):
        cells = np.asarray(cells, dtype=np.int64)
        self.n = int(n_nodes)
        self.k = cells.shape[1]
        pairs = upper_pairs(self.k)
        self._diag_cols = np.flatnonzero(pairs[:, 0] == pairs[:, 1])
        self._off_cols = np.flatnonzero(pairs[:, 0] != pairs[:, 1])
        self._diag_local = pairs[self._diag_cols, 0]
        off = pairs[self._off_cols]
        a, b = cells[:, off[:, 0]], cells[:, off[:, 1]]
        key = np.minimum(a, b) * self.n + np.maximum(a, b)
        ekey, inv = np.unique(key.ravel(), return_inverse=True)
        self._ekey = ekey
        self.cell_edges = inv.reshape(key.shape)
        lo, hi = np.divmod(ekey, self.n)
        self.edges = np.column_stack([lo, hi])
        n, E = self.n, ekey.size
        rows = np.concatenate([np.arange(n), lo, hi])
        cols = np.concatenate([np.arange(n), hi, lo])
        order = np.argsort(rows * n + cols, kind="stable")
        self.indices = cols[order].astype(np.int32 if n < 2**31 else np.int64)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(
            self.indices.dtype)
        pos = np.empty(rows.size, dtype=np.int64)
        pos[order] = np.arange(rows.size)
        self._pos_diag, self._pos_up, self._pos_lo = pos[:n], pos[n:n + E], pos[n + E:]
        self.nnz = rows.size

    @property
    def n_edges(self) -> int:
        return self._ekey.size

    def edge_ids(self, conn: np.ndarray) -> np.ndarray:
        """Edge ids of the off-diagonal local pairs of other elements (e.g. boundary facets).

        Raises ValueError when a pair of nodes is not an edge of the mesh.
        """
        conn = np.asarray(conn, dtype=np.int64)
        off = upper_pairs(conn.shape[1])
        off = off[off[:, 0] != off[:, 1]]
        a, b = conn[:, off[:, 0]], conn[:, off[:, 1]]
        key = np.minimum(a, b) * self.n + np.maximum(a, b)
        ids = np.searchsorted(self._ekey, key)
        ids = np.minimum(ids, self._ekey.size - 1)
        if not np.all(self._ekey[ids] == key):
            raise ValueError("an element refers to a node pair that is not an edge of the mesh")
        return ids

    def assemble(self, values: np.ndarray, conn: np.ndarray, edge_ids: np.ndarray | None = None,
                 ) -> sp.csr_matrix:
        """Symmetric CSR matrix from element upper triangles.

        Parameters
        ----------
        values : (n_elem, n_pairs) ndarray
            Element matrices as upper triangles (order of :func:`upper_pairs`).
        conn : (n_elem, k) int ndarray
            Element connectivity (cells, or facets with ``edge_ids`` from :meth:`edge_ids`).
        edge_ids : (n_elem, n_off) int ndarray, optional
            Defaults to :attr:`cell_edges` (``conn`` is the cell array of the pattern).
        """
        k = conn.shape[1]
        pairs = upper_pairs(k)
        dcols = np.flatnonzero(pairs[:, 0] == pairs[:, 1])
        ocols = np.flatnonzero(pairs[:, 0] != pairs[:, 1])
        if edge_ids is None:
            edge_ids = self.cell_edges
        diag = np.bincount(conn[:, pairs[dcols, 0]].ravel(), weights=values[:, dcols].ravel(),
                           minlength=self.n)
        edge = np.bincount(edge_ids.ravel(), weights=values[:, ocols].ravel(),
                           minlength=self.n_edges)
        data = np.empty(self.nnz)
        data[self._pos_diag] = diag
        data[self._pos_up] = edge
        data[self._pos_lo] = edge
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))


def assemble_mass_stiffness(mesh, pattern: SparsityPattern | None = None,
                            parallelization: str = "serial"):
    """Unscaled P1 mass ``int N_i N_j`` and stiffness ``int grad N_i . grad N_j`` (CSR).

    Returns ``(M0, K, pattern)``; the acoustic mass matrix is ``M0 / c**2``.
    """
    if pattern is None:
        pattern = SparsityPattern(mesh.cells, mesh.n_nodes)
    X = element_coordinates(mesh.points, mesh.cells)
    Me, Ke, _ = evaluate_mapped(mass_stiffness_kernel(mesh.dim), X, parallelization)
    return pattern.assemble(Me, mesh.cells), pattern.assemble(Ke, mesh.cells), pattern


def assemble_facet_mass(mesh, facets: np.ndarray, weights: np.ndarray,
                        pattern: SparsityPattern) -> sp.csr_matrix:
    """``sum_f w_f int_f N_i N_j dS`` over boundary facets, in the mesh pattern (CSR)."""
    facets = np.asarray(facets, dtype=np.int64)
    if facets.size == 0:
        return pattern.assemble(np.zeros((0, upper_pairs(mesh.dim).shape[0])),
                                np.zeros((0, mesh.dim), np.int64), np.zeros((0, 1), np.int64))
    X = element_coordinates(mesh.points, facets)
    (Be,) = evaluate_mapped(facet_mass_kernel(mesh.dim), X)
    Be *= np.asarray(weights, dtype=float).reshape(-1, 1)
    return pattern.assemble(Be, facets, pattern.edge_ids(facets))


def assemble_load(mesh, cell_idx: np.ndarray) -> np.ndarray:
    """``f_i = int_{Omega_s} N_i dV`` over the cells ``cell_idx`` (uniform unit strength)."""
    conn = mesh.cells[np.asarray(cell_idx, dtype=np.int64)]
    (fe,) = evaluate_mapped(load_kernel(mesh.dim), element_coordinates(mesh.points, conn))
    return np.bincount(conn.ravel(), weights=fe.ravel(), minlength=mesh.n_nodes)
