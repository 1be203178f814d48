"""Element kernels: CasADi shape functions/Jacobians and hand-derived P1 element matrices.

Reference values are derived by hand from the linear shape functions (e.g. Zienkiewicz, Taylor &
Zhu, The Finite Element Method, Vol. 1, ch. 6; Hughes, The Finite Element Method, sec. 3.I):
P1 mass ``int N_a N_b = |e| (1 + delta_ab) / ((d + 1)(d + 2))``, stiffness ``|e| grad N_a . grad N_b``.
"""

import casadi as ca
import numpy as np
import pytest

from acoustics_casadi.fem.assembly import evaluate_mapped
from acoustics_casadi.fem.elements import (expand_upper, facet_mass_kernel, load_kernel, mass_kernel,
                                       mass_stiffness_kernel, quadrature, reference_simplex,
                                       stiffness_kernel, upper_pairs)


def _eval(fn, X):
    return [np.array(v).ravel() for v in fn(np.asarray(X, float).ravel())] if fn.n_out() > 1 \
        else np.array(fn(np.asarray(X, float).ravel())).ravel()


def _full(fn, X):
    n = int(round((np.sqrt(8 * fn.size1_out(0) + 1) - 1) / 2))
    return expand_upper(_eval(fn, X)[None, :], n)[0]


RIGHT_TRI = [[0, 0], [1, 0], [0, 1]]
UNIT_TET = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]


def test_right_triangle_matrices_hand_derived():
    """Area 1/2; grad N = (-1,-1), (1,0), (0,1)."""
    M = _full(mass_kernel(2), RIGHT_TRI)
    K = _full(stiffness_kernel(2), RIGHT_TRI)
    np.testing.assert_allclose(M, np.array([[2, 1, 1], [1, 2, 1], [1, 1, 2]]) / 24, rtol=1e-14)
    np.testing.assert_allclose(K, 0.5 * np.array([[2, -1, -1], [-1, 1, 0], [-1, 0, 1]]),
                               atol=1e-15)
    np.testing.assert_allclose(_eval(load_kernel(2), RIGHT_TRI), np.full(3, 1 / 6))


def test_unit_tetrahedron_matrices_hand_derived():
    """Volume 1/6; grad N = (-1,-1,-1), e_x, e_y, e_z."""
    M = _full(mass_kernel(3), UNIT_TET)
    K = _full(stiffness_kernel(3), UNIT_TET)
    np.testing.assert_allclose(M, (np.ones((4, 4)) + np.eye(4)) / 120, rtol=1e-14)
    Kh = np.array([[3, -1, -1, -1], [-1, 1, 0, 0], [-1, 0, 1, 0], [-1, 0, 0, 1]]) / 6
    np.testing.assert_allclose(K, Kh, atol=1e-15)
    np.testing.assert_allclose(_eval(load_kernel(3), UNIT_TET), np.full(4, 1 / 24))


def test_facet_mass_segment_and_tilted_triangle():
    """Segment of length L: L/6 [[2,1],[1,2]]; triangle of area A: A/12 (1 + delta)."""
    seg = [[0.3, 0.1], [1.1, 0.7]]
    L = np.hypot(0.8, 0.6)
    np.testing.assert_allclose(_full(facet_mass_kernel(2), seg), L / 6 * np.array([[2, 1], [1, 2]]))
    tri = np.array([[0.1, 0.2, 0.3], [1.0, 0.4, -0.2], [0.3, 1.2, 0.9]])
    A = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
    np.testing.assert_allclose(_full(facet_mass_kernel(3), tri), A / 12 * (np.ones((3, 3)) + np.eye(3)))


def test_jacobian_from_casadi_is_edge_matrix():
    s = reference_simplex(3, 3)
    X = np.random.default_rng(0).normal(size=(4, 3))
    J = ca.Function("J", [s.X, s.xi], [s.J])(X.ravel(), [0.2, 0.3, 0.1])
    np.testing.assert_allclose(np.array(J), (X[1:] - X[0]).T, atol=1e-14)
    assert s.N.shape == (4, 1) and isinstance(s.N, ca.SX)


def test_kernels_have_named_io():
    f = mass_stiffness_kernel(3)
    assert f.name_in() == ["X"] and f.name_out() == ["M_e", "K_e", "det_J"]
    assert facet_mass_kernel(2).name_out() == ["B_e"] and load_kernel(2).name_out() == ["f_e"]


@pytest.mark.parametrize("k", [1, 2, 3])
def test_quadrature_exact_for_degree_two(k):
    """int over the reference simplex of x_1^2 = 2/(k+2)! and of x_1 x_2 = 1/(k+2)! (Dirichlet)."""
    from math import factorial
    p, w = quadrature(k)
    assert np.isclose(w.sum(), 1 / factorial(k))
    assert np.isclose(w @ p[:, 0] ** 2, 2 / factorial(k + 2))
    if k > 1:
        assert np.isclose(w @ (p[:, 0] * p[:, 1]), 1 / factorial(k + 2))


@pytest.mark.parametrize("d", [2, 3])
def test_random_elements_invariants_and_mapped_equals_single(d):
    """Row sums of K_e vanish (constants in the kernel), sum M_e = measure, rigid-motion invariance."""
    rng = np.random.default_rng(d)
    n = 50
    ref = np.eye(d + 1, d, k=-1)  # reference simplex nodes
    X = ref[None] + 0.2 * rng.normal(size=(n, d + 1, d))
    det = np.linalg.det(X[:, 1:] - X[:, :1])
    X[det < 0, 0], X[det < 0, 1] = X[det < 0, 1].copy(), X[det < 0, 0].copy()
    vol = np.abs(det) / (2 if d == 2 else 6)
    Me, Ke, dj = evaluate_mapped(mass_stiffness_kernel(d), X.reshape(n, -1))
    M, K = expand_upper(Me, d + 1), expand_upper(Ke, d + 1)
    np.testing.assert_allclose(K.sum(axis=2), 0, atol=1e-10 * np.abs(K).max())
    np.testing.assert_allclose(M.sum(axis=(1, 2)), vol, rtol=1e-12)
    np.testing.assert_allclose(dj.ravel(), np.abs(det), rtol=1e-12)
    # one element evaluated alone (DM path) equals its mapped row
    single = _eval(mass_stiffness_kernel(d), X[7])
    np.testing.assert_allclose(single[1], Ke[7], rtol=1e-13)
    # rotation + translation
    Q, _ = np.linalg.qr(rng.normal(size=(d, d)))
    if np.linalg.det(Q) < 0:
        Q[:, 0] *= -1
    Xr = X @ Q.T + rng.normal(size=d)
    Me2, Ke2, _ = evaluate_mapped(mass_stiffness_kernel(d), Xr.reshape(n, -1))
    np.testing.assert_allclose(Ke2, Ke, atol=1e-11 * np.abs(Ke).max())
    np.testing.assert_allclose(Me2, Me, rtol=1e-11)


def test_upper_pairs_order():
    assert upper_pairs(3).tolist() == [[0, 0], [0, 1], [0, 2], [1, 1], [1, 2], [2, 2]]
