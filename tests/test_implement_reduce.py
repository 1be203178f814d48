"""Balanced truncation: the Hankel singular values, the H-inf error bound, the order checks."""

import control
import numpy as np
import pytest

from test_implement_case import paper_continuous, paper_route_b

from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.implement.reduce import balanced_truncation, hankel_singular_values
from acoustics_casadi.synthesis.hinf import hinf_norm


def _error_norm(K, red):
    A = np.block([[K.A, np.zeros((K.A.shape[0], red.order))],
                  [np.zeros((red.order, K.A.shape[0])), red.A]])
    B = np.vstack([K.B, red.B])
    C = np.hstack([K.C, -red.C])
    return hinf_norm(A, B, C, K.D - red.D, rtol=1e-7, method="hamiltonian")


@pytest.mark.parametrize("order", [4, 8, 12, 16])
def test_error_bound_paper_controller(order):
    """||K - K_r||_inf <= 2 sum of the discarded Hankel singular values (Glover 1984), with the
    singular values recomputed from the Gramians."""
    K = paper_continuous().controller
    hsv = hankel_singular_values(K)
    red = balanced_truncation(K, order)
    assert red.order == order and red.n_unstable == 0
    np.testing.assert_allclose(red.hsv[:19], hsv[:19], rtol=1e-6, atol=1e-9 * hsv[0])  # minimal order 19
    err = _error_norm(K, red)
    bound = 2 * hsv[order:].sum()
    assert err <= bound * (1 + 1e-6)
    # the bound is not loose by orders of magnitude: at least the first discarded value
    assert err >= hsv[order] * (1 - 1e-6)


def test_error_bound_random_and_discrete():
    np.random.seed(7)                   # control.rss draws from numpy's global generator
    sys = control.rss(12, 2, 2)
    sys = control.ss(sys.A - 0.1 * np.eye(12), sys.B, sys.C, sys.D)
    hsv = hankel_singular_values(sys)
    for r in (3, 6, 9):
        red = balanced_truncation(sys, r)
        assert _error_norm(sys, red) <= 2 * hsv[r:].sum() * (1 + 1e-6)
    # discrete: the same bound on the unit circle
    Kd, _ = paper_route_b(1)
    hsv_d = hankel_singular_values(Kd)
    red = balanced_truncation(Kd, 14)
    th = np.linspace(0, np.pi, 20001)
    from acoustics_casadi.implement.discrete_system import DiscreteSystem
    f = th / (2 * np.pi * Kd.dt)
    e = np.abs(Kd.response(f)[0, 0] - DiscreteSystem(red.A, red.B, red.C, red.D, Kd.dt)
               .response(f)[0, 0]).max()
    assert e <= 2 * hsv_d[14:].sum() * (1 + 1e-6)


def test_unstable_part_is_kept():
    # a controller with one unstable pole: it is kept, the stable part reduced
    rng = np.random.default_rng(1)
    A = np.diag([-1.0, -2.0, -5.0, -10.0, -30.0, 0.5])
    B, C = rng.standard_normal((6, 1)), rng.standard_normal((1, 6))
    red = balanced_truncation(control.ss(A, B, C, 0.0), 3)
    assert red.n_unstable == 1 and red.order == 3
    ev = np.linalg.eigvals(red.A)
    assert np.sum(ev.real > 0) == 1 and np.isclose(ev.real.max(), 0.5)
    with pytest.raises(ImplementError, match="2 unstable states.*at least 2"):
        balanced_truncation(control.ss(np.diag([0.5, 0.7, -1.0]), np.ones((3, 1)),
                                       np.ones((1, 3)), 0.0), 1)


@pytest.mark.parametrize("order", [0, 46, 2.5])
def test_order_out_of_range(order):
    with pytest.raises(ImplementError, match="order"):
        balanced_truncation(paper_continuous().controller, order)


def test_weighted_truncation_with_unit_weight_is_balanced_truncation():
    """Enns' method with the weight W = 1 balances the plain Gramians: the same reduced transfer
    function as SLICOT's balanced truncation."""
    from acoustics_casadi.implement.reduce import weighted_truncation

    K = paper_continuous().controller
    one = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)))
    f = np.linspace(1.0, 1500.0, 400)
    s = 2j * np.pi * f
    for r in (6, 12):
        a, b = balanced_truncation(K, r), weighted_truncation(K, r, one)
        Ha = control.ss(a.A, a.B, a.C, a.D)(s).ravel()
        Hb = control.ss(b.A, b.B, b.C, b.D)(s).ravel()
        np.testing.assert_allclose(Hb, Ha, rtol=1e-6, atol=1e-9 * np.abs(Ha).max())


def test_loop_weight_is_the_closed_loop_from_plant_input():
    """W = G / (1 - K G) at a few frequencies, from the transfer functions."""
    from acoustics_casadi.implement.reduce import loop_weight
    from test_implement_case import paper_gp

    gp, K = paper_gp(), paper_continuous().controller
    Aw, Bw, Cw, Dw = loop_weight(gp, K)
    s = 2j * np.pi * np.array([60.0, 121.0, 250.0])
    G = control.ss(gp.A, gp.B2, gp.C2, gp.D22)(s).ravel()
    Kf = K(s).ravel()
    W = control.ss(Aw, Bw, Cw, Dw)(s).ravel()
    np.testing.assert_allclose(W, G / (1 - Kf * G), rtol=1e-8)
