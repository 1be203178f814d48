"""Reference P1 elements as CasADi expressions, and their element matrices as CasADi Functions.

For a linear simplex in ``d`` dimensions (triangle ``d = 2``, tetrahedron ``d = 3``) and for its
boundary facets (a segment in 2-D, a triangle in 3-D) this module builds

* the shape functions ``N(xi) = [1 - sum(xi), xi_1, ..., xi_k]`` as ``casadi.SX`` expressions of
  the reference coordinates ``xi`` (``k = d`` for a cell, ``k = d - 1`` for a facet);
* the isoparametric map ``x(xi) = sum_a N_a(xi) X_a`` and its Jacobian ``J = dx/dxi`` by
  ``casadi.jacobian`` (no hand-written determinant formulas);
* the element matrices, integrated with a quadrature rule on the reference simplex that is exact
  for polynomials of degree 2 (so exact for P1 mass matrices):

  ``mass``      ``M_e[a, b] = int_e N_a N_b dV``                 (the 1/c^2 factor is applied later)
  ``stiffness`` ``K_e[a, b] = int_e grad N_a . grad N_b dV``
  ``load``      ``f_e[a]    = int_e N_a dV``                     (source of uniform unit strength)
  ``facet_mass`` ``B_e[a, b] = int_f N_a N_b dS``                (boundary impedance term)

Every kernel is a ``casadi.Function`` with named inputs and outputs. The input ``"X"`` holds the
node coordinates of one element flattened node by node, ``[x_0, y_0, (z_0,) x_1, ...]``, a column
of length ``d * n_nodes``; so ``Function.map(n)`` evaluates all ``n`` elements of a mesh from one
``(d * n_nodes, n)`` array (in memory: a C-ordered numpy array ``(n, d * n_nodes)``). Symmetric
outputs are returned as their upper triangle, row by row (``a <= b``), see :func:`upper_pairs`.
"""

from __future__ import annotations

from functools import lru_cache
from itertools import combinations_with_replacement

import casadi as ca
import numpy as np

from acoustics_casadi.fem.errors import FEMError

__all__ = [
    "ReferenceSimplex", "reference_simplex", "upper_pairs", "quadrature",
    "mass_kernel", "stiffness_kernel", "load_kernel", "facet_mass_kernel", "mass_stiffness_kernel",
]


def upper_pairs(n_nodes: int) -> np.ndarray:
    """Local index pairs ``(a, b)``, ``a <= b``, in the order of a kernel's symmetric output."""
    return np.array(list(combinations_with_replacement(range(n_nodes), 2)), dtype=np.int64)


def quadrature(k: int):
    """Quadrature on the reference ``k``-simplex exact for degree 2.

    Returns points ``(n_q, k)`` and weights ``(n_q,)`` summing to the reference measure ``1/k!``.
    Rules: 2-point Gauss on the unit segment, the 3-point interior rule on the triangle
    (points 1/6, 2/3), the 4-point rule on the tetrahedron (a = 0.5854..., b = 0.1382...), the
    standard degree-2 simplex rules (``tests/test_elements.py`` checks their exactness).
    """
    if k == 1:
        g = 0.5 / np.sqrt(3.0)
        return np.array([[0.5 - g], [0.5 + g]]), np.array([0.5, 0.5])
    if k == 2:
        p = np.array([[1 / 6, 1 / 6], [2 / 3, 1 / 6], [1 / 6, 2 / 3]])
        return p, np.full(3, 1 / 6)
    if k == 3:
        a, b = (5 + 3 * np.sqrt(5)) / 20, (5 - np.sqrt(5)) / 20
        p = np.array([[b, b, b], [a, b, b], [b, a, b], [b, b, a]])
        return p, np.full(4, 1 / 24)
    raise FEMError(f"no quadrature rule for a {k}-simplex (supported: 1, 2, 3)")


class ReferenceSimplex:
    """A P1 simplex of topological dimension ``k`` embedded in ``d``-dimensional space.

    Attributes
    ----------
    xi : SX (k, 1)
        Reference coordinates.
    N : SX (k + 1, 1)
        Shape functions.
    X : SX (d * (k + 1), 1)
        Node coordinates, flattened node by node.
    x : SX (d, 1)
        The isoparametric map ``x(xi)``.
    J : SX (d, k)
        ``casadi.jacobian(x, xi)``.
    measure_factor : SX
        ``|det J|`` for a cell (``k = d``), ``sqrt(det(J^T J))`` for a facet (``k < d``).
    signed_det : SX or None
        ``det J`` for a cell (positive for a positively oriented cell), None for a facet.
    """

    def __init__(self, k: int, d: int):
        if not (1 <= k <= d <= 3):
            raise FEMError(f"unsupported simplex: dimension {k} in {d}-D space")
        self.k, self.d = k, d
        self.n_nodes = k + 1
        self.xi = ca.SX.sym("xi", k)
        self.N = ca.vertcat(1 - ca.sum1(self.xi), self.xi)
        self.X = ca.SX.sym("X", d * self.n_nodes)
        Xm = ca.reshape(self.X, d, self.n_nodes)  # column a = node a
        self.x = ca.mtimes(Xm, self.N)
        self.J = ca.jacobian(self.x, self.xi)
        self.dN_dxi = ca.jacobian(self.N, self.xi)  # (k+1, k)
        if k == d:
            self.signed_det = ca.det(self.J)
            self.measure_factor = ca.fabs(self.signed_det)
        else:
            self.signed_det = None
            self.measure_factor = ca.sqrt(ca.det(ca.mtimes(self.J.T, self.J)))

    def integrate(self, integrand: ca.SX) -> ca.SX:
        """``int_e integrand dV`` by the degree-2 rule (integrand an SX expression of xi, X)."""
        pts, wts = quadrature(self.k)
        total = 0
        for p, w in zip(pts, wts):  # a handful of quadrature points, at build time only
            total = total + w * ca.substitute(integrand * self.measure_factor, self.xi, ca.DM(p))
        return total

    def gradients(self) -> ca.SX:
        """Physical gradients of the shape functions, ``(k + 1, d)``, rows ``grad N_a`` (cells only)."""
        if self.k != self.d:
            raise FEMError("physical gradients need a full-dimensional cell")
        return ca.mtimes(self.dN_dxi, ca.inv(self.J))


@lru_cache(maxsize=None)
def reference_simplex(k: int, d: int) -> ReferenceSimplex:
    """Cached :class:`ReferenceSimplex`.

    Parameters
    ----------
    k : int
        Topological dimension of the simplex (1, 2 or 3).
    d : int
        Dimension of the space it is embedded in (``k <= d <= 3``).
    """
    return ReferenceSimplex(k, d)


def _function(name, X, outputs, in_names, out_names) -> ca.Function:
    # common-subexpression elimination: 347 -> 248 instructions for the 3-D mass/stiffness kernel
    return ca.Function(name, [X], [ca.cse(o) for o in outputs], in_names, out_names)


def _upper(mat: ca.SX) -> ca.SX:
    n = mat.shape[0]
    return ca.vertcat(*[mat[a, b] for a, b in upper_pairs(n)])


@lru_cache(maxsize=None)
def mass_kernel(d: int) -> ca.Function:
    """``casadi.Function`` ``X -> M_e``: P1 cell mass ``int N_a N_b dV`` (upper triangle)."""
    s = reference_simplex(d, d)
    Me = s.integrate(ca.mtimes(s.N, s.N.T))
    return _function(f"p1_mass_{d}d", s.X, [_upper(Me)], ["X"], ["M_e"])


@lru_cache(maxsize=None)
def stiffness_kernel(d: int) -> ca.Function:
    """``casadi.Function`` ``X -> K_e``: P1 cell stiffness ``int grad N_a * grad N_b dV`` (dot product)."""
    s = reference_simplex(d, d)
    G = s.gradients()
    Ke = s.integrate(ca.mtimes(G, G.T))
    return _function(f"p1_stiffness_{d}d", s.X, [_upper(Ke)], ["X"], ["K_e"])


@lru_cache(maxsize=None)
def mass_stiffness_kernel(d: int) -> ca.Function:
    """One ``casadi.Function`` ``X -> (M_e, K_e, det_J)`` sharing the Jacobian (used by assembly)."""
    s = reference_simplex(d, d)
    G = s.gradients()
    Me = s.integrate(ca.mtimes(s.N, s.N.T))
    Ke = s.integrate(ca.mtimes(G, G.T))
    return _function(f"p1_mass_stiffness_{d}d", s.X, [_upper(Me), _upper(Ke), s.signed_det],
                       ["X"], ["M_e", "K_e", "det_J"])


@lru_cache(maxsize=None)
def load_kernel(d: int) -> ca.Function:
    """``casadi.Function`` ``X -> f_e``: P1 cell load ``int N_a dV`` for unit source strength."""
    s = reference_simplex(d, d)
    fe = s.integrate(s.N)
    return _function(f"p1_load_{d}d", s.X, [fe], ["X"], ["f_e"])


@lru_cache(maxsize=None)
def facet_mass_kernel(d: int) -> ca.Function:
    """``casadi.Function`` ``X -> B_e``: boundary-facet mass ``int_f N_a N_b dS`` (upper triangle).

    The facet of a ``d``-dimensional cell: a segment (2 nodes) in 2-D, a triangle (3 nodes) in 3-D.
    """
    s = reference_simplex(d - 1, d)
    Be = s.integrate(ca.mtimes(s.N, s.N.T))
    return _function(f"p1_facet_mass_{d}d", s.X, [_upper(Be)], ["X"], ["B_e"])


def expand_upper(values: np.ndarray, n_nodes: int) -> np.ndarray:
    """Full ``(n, n_nodes, n_nodes)`` element matrices from upper-triangle rows ``(n, n_pairs)``.

    Parameters
    ----------
    values : (n, n_pairs) array_like
        Upper triangles in the order of :func:`upper_pairs`.
    n_nodes : int
        Nodes per element.
    """
    values = np.atleast_2d(values)
    pairs = upper_pairs(n_nodes)
    out = np.empty((values.shape[0], n_nodes, n_nodes))
    out[:, pairs[:, 0], pairs[:, 1]] = values
    out[:, pairs[:, 1], pairs[:, 0]] = values
    return out
