"""LQG comparison controller: energy-weighted LQR + Kalman filter with the H-inf noise model."""

import functools

import control
import numpy as np
import pytest
import scipy.linalg as sla

from acoustics_casadi.plant.errors import SignalError
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis import lqg

from paper_case import C, RHO, SENSORS, SOURCES, paper_nominal as _paper_nominal  # noqa: F401


@functools.lru_cache(maxsize=None)
def _nominal_plant():
    return modal_plant(_paper_nominal(), controls="control", sensors="mic")


@functools.lru_cache(maxsize=None)
def _design(r=1e-3, qn=1.0, rn=1.0):
    return lqg.lqg_design(_nominal_plant(), r, qn, rn)


def _plant():
    A, B, Cp, _ = _paper_nominal().state_matrices()
    return A, B[:, [1]], Cp[[0]]


def test_riccati_residuals():
    """Regulator ARE A^T S + S A - S B R^-1 B^T S + Q = 0 with Q = rho/2 I (energy weight), and
    filter ARE A P + P A^T - P C^T Rn^-1 C P + Qn = 0 (Anderson & Moore, Optimal Control)."""
    d = _design()
    A, B, Cm = _plant()
    Q, r = 0.5 * RHO * np.eye(14), 1e-3
    S, P = d.S_lqr, d.P_kalman
    resS = A.T @ S + S @ A - S @ B @ B.T @ S / r + Q
    resP = A @ P + P @ A.T - P @ Cm.T @ Cm @ P + np.eye(14)
    assert np.linalg.norm(resS) < 1e-9 * (np.linalg.norm(Q) + 2 * np.linalg.norm(A) * np.linalg.norm(S))
    assert np.linalg.norm(resP) < 1e-9 * (1 + 2 * np.linalg.norm(A) * np.linalg.norm(P))
    np.testing.assert_allclose(d.K_lqr, B.T @ S / r, rtol=1e-8)
    np.testing.assert_allclose(d.L_kalman, P @ Cm.T, rtol=1e-8)


def test_lqr_cost_equals_x0_S_x0():
    """J = int (E(x) + r u^2) dt under u = -K x equals x0^T S x0 (Lyapunov identity)."""
    d = _design()
    A, B, _ = _plant()
    r = 1e-3
    Acl = A - B @ d.K_lqr
    Qcl = 0.5 * RHO * np.eye(14) + r * d.K_lqr.T @ d.K_lqr
    W = sla.solve_continuous_lyapunov(Acl.T, -Qcl)
    x0 = np.random.default_rng(3).standard_normal(14)
    assert x0 @ W @ x0 == pytest.approx(x0 @ d.S_lqr @ x0, rel=1e-8)


def test_separation_principle_and_sign_convention():
    """Closed loop of the nominal plant with u = K y has poles eig(A - B K) U eig(A - L C)."""
    d = _design()
    A, B, Cm = _plant()
    P = control.ss(A, B, Cm, 0)
    cl = control.feedback(P, d.controller, sign=+1)
    got = np.sort_complex(np.linalg.eigvals(cl.A))
    ref = np.sort_complex(d.closed_loop_poles)
    dist = np.max(np.min(np.abs(got[:, None] - ref[None, :]), axis=1) / np.abs(ref).max())
    assert dist < 1e-8
    assert np.all(got.real < 0)
    assert d.controller.input_labels == ["mic"] and d.controller.output_labels == ["control"]


def test_more_control_effort_damps_more():
    """A cheaper control (smaller r) moves the regulator poles further left (more damping)."""
    A, B, _ = _plant()
    d1, d2 = _design(r=1e-1), _design(r=1e-4)
    re1 = np.max(np.linalg.eigvals(A - B @ d1.K_lqr).real)
    re2 = np.max(np.linalg.eigvals(A - B @ d2.K_lqr).real)
    assert re2 < re1 < 0


@pytest.mark.parametrize("kw,err,match", [
    ({"control_weight": 0.0}, ValueError, "control_weight"),
    ({"sensor_noise": -1.0}, ValueError, "sensor_noise"),
    ({"process_noise": np.eye(3)}, ValueError, "process_noise"),
])
def test_bad_weights(kw, err, match):
    with pytest.raises(err, match=match):
        lqg.lqg_design(_nominal_plant(), **kw)


def test_unknown_names():
    with pytest.raises(SignalError):
        lqg.lqg_design(modal_plant(_paper_nominal(), controls="control", sensors="ear"))
