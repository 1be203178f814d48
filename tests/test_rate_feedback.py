"""Direct collocated feedback (Clark et al., the paper's ref. [5]) as a design kind of the registry.

The checks: the law is passive for a point loudspeaker and a point microphone at the same place
(the loop's energy balance dE/dt = -g p^2 for a static gain), the mode-1 damping rises with the
gain on the paper's room (piston of 0.117 m x 0.117 m, microphone at its centre) and the gain
where the loop with the 51-mode truth model loses stability agrees with an independent root
locus (closed-loop matrices assembled here from the modal model's own arrays and a controller
realised by scipy.signal, not by the package's close_loop or control)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

from acoustics_casadi.analysis.loops import close_loop
from acoustics_casadi.config import load_model
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.run.build import build_truth
from acoustics_casadi.synthesis.designs import kind
from acoustics_casadi.synthesis.designs.rate_feedback import rate_feedback_controller

from helpers import MODELS

FC = 1000.0


@pytest.fixture(scope="module")
def truth():
    return build_truth(load_model(MODELS / "paper2d_rate.toml"))


def _root_locus_max_real(model, g, fc=FC):
    """Largest real part of the closed-loop poles, from the modal arrays and scipy.signal."""
    A, B, Cp, _ = model.state_matrices()
    bu = B[:, [model.source_index("control")]]
    cy = Cp[[model.sensor_index("mic")]]
    wc = 2 * np.pi * fc
    Ak, Bk, Ck, Dk = ss.tf2ss([-g * wc * wc], [1.0, np.sqrt(2) * wc, wc * wc])
    Acl = np.block([[A + bu @ Dk @ cy, bu @ Ck], [Bk @ cy, Ak]])
    return float(np.max(np.linalg.eigvals(Acl).real))


def _critical_gain(stable, lo=1e-3, hi=1.0, rtol=1e-3):
    """Bisection (in log g) for the gain where ``stable(g)`` turns False."""
    assert stable(lo) and not stable(hi)
    while hi / lo > 1 + rtol:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return np.sqrt(lo * hi)


def test_the_law_is_passive_for_a_point_pair():
    """Point loudspeaker and point microphone at one place, static gain u = -g p: the loop
    removes power g p^2, so every gain leaves the room stable and the least-damped pole more
    damped than the open room's."""
    src = {"primary": {"point": [0.1, 0.2]}, "control": {"point": [1.3, 1.0]}}
    model = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 20, 0.01, src, {"mic": [1.3, 1.0]})
    plant = modal_plant(model, "primary", "control", "mic")
    for g in np.geomspace(1e-4, 1e2, 13):
        assert close_loop(plant, -g).summary().stable, g
    # the energy balance: dE/dt = x^T (R A_cl + A_cl^T R) x <= 0 with R = rho/2 I, and without
    # modal damping it is exactly -g p^2 = -g x^T Cp^T Cp x
    undamped = model.with_modal_damping(0.0)
    A, B, Cp, _ = undamped.state_matrices()
    g = 0.05
    Acl = A + B[:, [1]] @ (-g * Cp)
    R = 0.5 * model.rho * np.eye(A.shape[0])
    np.testing.assert_allclose(R @ Acl + Acl.T @ R, -g * Cp.T @ Cp, atol=1e-12)


def test_mode1_damping_rises_with_the_gain(truth):
    """On the paper's room the mode-1 pole's damping ratio grows with g up to 0.02."""
    plant = modal_plant(truth, "primary", "control", "mic")
    w1 = 2 * np.pi * truth.frequencies_hz[0]
    zetas = []
    for g in (1e-4, 1e-3, 5e-3, 1e-2, 2e-2):
        p = close_loop(plant, rate_feedback_controller(g, cutoff_hz=FC)).poles()
        k = np.argmin(np.abs(p - 1j * w1))
        zetas.append(-p[k].real / abs(p[k]))
    assert np.all(np.diff(zetas) > 0), zetas
    assert zetas[0] == pytest.approx(0.01, rel=0.05) and zetas[-1] > 3 * zetas[0]


def test_the_critical_gain_agrees_with_an_independent_root_locus(truth):
    """The gain where the truth loop loses stability (the piston is not a point and the law is
    band-limited): by the package's loop and by the independent root locus, the same."""
    plant = modal_plant(truth, "primary", "control", "mic")
    ours = _critical_gain(lambda g: close_loop(
        plant, rate_feedback_controller(g, cutoff_hz=FC)).summary().stable)
    ref = _critical_gain(lambda g: _root_locus_max_real(truth, g) < 0)
    assert ours == pytest.approx(ref, rel=2e-3)
    assert 0.02 < ours < 0.1              # every gain of models/paper2d_rate.toml is below it


def test_the_kind_is_registered_with_its_table():
    """Registered beside H-infinity and LQG, with its own table in the model file."""
    cfg = load_model(MODELS / "paper2d_rate.toml")
    k = kind("rate_feedback")
    assert k.points(cfg.rate_feedback) == [0.005, 0.01, 0.02]
    assert k.design_name(0.01) == "rate_feedback_gain0.01"
    assert load_model(MODELS / "paper2d.toml").rate_feedback is None


def test_the_rate_law_with_transducers_differentiates():
    """With a loudspeaker in the plant the law is -g s L(s): zero at DC, -g j w at low w."""
    K = rate_feedback_controller(0.01, cutoff_hz=FC, rate=True)
    w = 2 * np.pi * 10.0
    assert abs(complex(K(0.0))) < 1e-12
    wc, s = 2 * np.pi * FC, 1j * w
    assert complex(K(s)) == pytest.approx(-0.01 * s * wc ** 2 / (s * s + np.sqrt(2) * wc * s
                                                                 + wc ** 2), rel=1e-12)
