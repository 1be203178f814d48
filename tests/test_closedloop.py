"""Tests of the closed-loop interconnection u = K y (sign convention, poles, stability)."""

import control
import numpy as np
import pytest

from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.analysis.loops import close_loop, controller_matrices, open_loop, pole_summary
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant

C, RHO = 340.0, 1.21


@pytest.fixture(scope="module")
def room():
    """Point control source at the microphone: pressure feedback u = -g p only removes energy,
    since the control source's power is u p (Nelson & Elliott, Active Control of Sound, ch. 4)."""
    r = [1.30, 1.05]
    return rectangle_modal_model(1.40, 1.17, C, RHO, 12, 0.01,
                                 {"primary": {"point": [0.05, 0.05]}, "control": {"point": r}},
                                 {"mic": r})


@pytest.fixture(scope="module")
def collocated(room):
    """The room as a plant: disturbance "primary", control "control", sensor "mic"."""
    return modal_plant(room, "primary", "control", "mic")


def test_open_loop_poles_are_modal(room, collocated):
    """Open-room poles are -zeta w +- j w sqrt(1 - zeta^2) (single-degree-of-freedom modes)."""
    p = open_loop(collocated).poles()
    w, z = room.omega, 0.01
    expect = np.concatenate([-z * w + 1j * w * np.sqrt(1 - z * z), -z * w - 1j * w * np.sqrt(1 - z * z)])
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(expect), rtol=1e-10)
    s = pole_summary(p)
    assert s.stable and abs(s.least_damped_zeta - 0.01) < 1e-10


def test_collocated_negative_feedback_adds_damping(collocated):
    """u = K p with K = -g < 0: every closed-loop pole better damped than the open room's 0.01;
    K = +g feeds energy in and the least-damped pole loses damping."""
    g = 2e-4
    neg = close_loop(collocated, -g).summary()
    pos = close_loop(collocated, +g).summary()
    assert neg.stable and neg.least_damped_zeta > 0.01 + 1e-4
    assert pos.least_damped_zeta < 0.01 - 1e-4


def test_matches_python_control_feedback(room, collocated):
    """Poles of close_loop equal those of control.feedback(P, K, sign=+1) (positive feedback, u = K y)."""
    A, B, Cp, _ = room.state_matrices()
    P = control.ss(A, B[:, [1]], Cp, 0)
    K = control.ss([[-800.0, 0], [0, -50.0]], [[1.0], [0.5]], [[-3e-3, 1e-3]], [[-1e-4]])
    ref = control.feedback(P, K, sign=+1)
    cl = close_loop(collocated, K)
    np.testing.assert_allclose(np.sort_complex(cl.poles()), np.sort_complex(ref.poles()), rtol=1e-8)
    # the control output row is u = Dc y + Cc x_c
    x = np.random.default_rng(1).normal(size=cl.n_states)
    u = cl.C[-1] @ x
    assert u == pytest.approx(K.D[0, 0] * (Cp @ x[:24])[0] + (K.C @ x[24:])[0], rel=1e-12)
    assert cl.output_names[-2:] == ("mic", "control")
    assert cl.to_statespace().nstates == 26


def test_energy_rows(collocated):
    cl = close_loop(collocated, control.ss(-10.0, 1.0, 1e-4, 0.0))
    x = np.random.default_rng(2).normal(size=cl.n_states)
    np.testing.assert_allclose(cl.energy(x), RHO / 2 * np.sum(x[:24] ** 2), rtol=1e-13)


def test_pole_summary_known_values():
    p = np.array([-1 + 10j, -1 - 10j, -5.0, 0.5 + 2j, 0.5 - 2j])
    s = pole_summary(p)
    assert not s.stable and s.max_real == 0.5
    assert s.least_damped_zeta == pytest.approx(-0.5 / np.hypot(0.5, 2))
    assert s.least_damped_hz == pytest.approx(2 / (2 * np.pi))


def test_least_damped_of_equally_damped_modes_is_the_slowest():
    """A room with one modal damping ratio for all modes: every pole has the same zeta (to
    round-off), and the least-damped pole reported is the lowest mode's (it decays slowest,
    ``exp(-zeta omega t)``), not whichever round-off makes smallest."""
    omega = 2 * np.pi * np.array([507.0, 121.4, 880.0, 145.3])
    zeta = 0.01 * (1 + 1e-12 * np.array([-1.0, 1.0, 0.5, 2.0]))  # round-off: 507 Hz "least"
    p = omega * (-zeta + 1j * np.sqrt(1 - zeta ** 2))
    p = np.concatenate([p, p.conj(), [-1.0]])                    # and the leak's real pole
    s = pole_summary(p)
    assert s.least_damped_hz == pytest.approx(121.4 * np.sqrt(1 - 0.01 ** 2), rel=1e-9)
    assert s.least_damped_zeta == pytest.approx(0.01, rel=1e-9)


def test_errors(room, collocated):
    with pytest.raises(AnalysisError, match="2 input"):
        close_loop(collocated, np.ones((1, 2)))
    with pytest.raises(KeyError, match="unknown source"):
        close_loop(modal_plant(room, "primary", "speaker", "mic"), 1.0)
    with pytest.raises(AnalysisError, match="NaN"):
        controller_matrices((np.array([[np.nan]]), [[1.0]], [[1.0]], [[0.0]]))
