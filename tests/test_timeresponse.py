"""Tests of E(t) by the CasADi CVODES integrator and of the decay time."""

import numpy as np
import pytest

from acoustics_casadi.analysis.loops import ClosedLoop, close_loop, open_loop
from acoustics_casadi.analysis.timeresponse import (decay_time, energy_matrix_exponential,
                                                    impulse_energy, modal_form, simulate_linear)
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant
from paper_case import paper_truth


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """Small dense matrices: BLAS threads only cost time on a shared machine."""
    from acoustics_casadi.run.pipeline import blas_threads
    with blas_threads(1):
        yield


@pytest.fixture(scope="module")
def truth():
    """The paper's 51-mode truth model as a plant: primary -> mic, control source "control"."""
    return modal_plant(paper_truth(), "primary", "control", "mic")


def test_integrator_equals_matrix_exponential(truth):
    """Issue 4: CVODES E(t) equals the exact expm solution to 1e-6 relative, on the 51-mode truth
    model closed by a 2-state controller (a 104-state loop), 1.5 s, 3000 samples."""
    import control
    K = control.ss([[-900.0, 300.0], [-300.0, -900.0]], [[1.0], [0.0]], [[-2e-5, 1e-5]], [[-1e-6]])
    # a 24-state controller given in a non-modal basis; 'adams' is the functional-iteration path
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(24, 24)))
    Ad = np.kron(np.eye(12), [[-300.0, 900.0], [-900.0, -300.0]])
    K24 = control.ss(Q @ Ad @ Q.T, Q @ rng.normal(size=(24, 1)), 1e-6 * rng.normal(size=(1, 24)) @ Q.T, -1e-6)
    cases = [(open_loop(truth), "auto", 1.5), (close_loop(truth, K), "auto", 1.5),
             (close_loop(truth, K), "adams", 0.3), (close_loop(truth, K24), "auto", 0.3)]
    for loop, method, T in cases:
        assert loop.summary().stable
        r = impulse_energy(loop, duration_s=T, n_samples=int(2000 * T), method=method)
        ref = energy_matrix_exponential(loop, r.t)
        assert np.max(np.abs(r.energy - ref)) <= 1e-6 * ref.max()
        big = ref >= 1e-6 * ref.max()                      # down to the 60 dB decay level
        assert np.max(np.abs(r.energy[big] - ref[big]) / ref[big]) <= 1e-6


def test_bdf_also_accurate():
    A = np.array([[0.0, 50.0], [-50.0, -1.0]])
    t = np.linspace(0, 2, 201)
    X = simulate_linear(A, [0.0, 1.0], t, method="bdf")
    X2 = simulate_linear(A, [0.0, 1.0], t, method="adams-newton")
    assert np.max(np.abs(X2 - X)) < 1e-6
    from scipy.linalg import expm
    ref = np.stack([expm(A * tk) @ [0.0, 1.0] for tk in t], axis=1)
    assert np.max(np.abs(X - ref)) < 1e-6


def test_single_mode_decay_time_is_reverberation_time():
    """One mode, zeta = 0.01 at 121.4 Hz: E(t) = E0 exp(-2 zeta w t) up to a ripple of relative
    size ~zeta, so T60 = ln(1e6) / (2 zeta w) (Kuttruff, Room Acoustics, Eq. 3.50 for one mode),
    to within ln(1 + 2 zeta) / (2 zeta w)."""
    m = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 1, 0.01, {"primary": {"point": [0.0, 0.0]}},
                              {"mic": [1.4, 1.17]})
    r = impulse_energy(open_loop(modal_plant(m, "primary", sensors="mic")), duration_s=1.5,
                       n_samples=6000)
    w, z = m.omega[0], 0.01
    t60 = np.log(1e6) / (2 * z * w)
    assert abs(r.decay_time_60db_s - t60) <= np.log(1 + 2 * z) / (2 * z * w)
    assert np.all(np.diff(r.energy) <= 1e-12 * r.peak)       # dE/dt = -rho 2 zeta w xi'^2 <= 0
    assert r.peak == pytest.approx(1.21 / 2 * m.source_coupling[0, 0] ** 2, rel=1e-12)


def test_decay_time_exact_for_exponential():
    """For E = exp(-t / tau) the log-linear interpolation is exact: T = tau ln(1e6)."""
    t = np.linspace(0, 3, 37)
    assert decay_time(t, np.exp(-t / 0.2)) == pytest.approx(0.2 * np.log(1e6), rel=1e-12)
    assert decay_time(t, np.exp(-t / 0.2), drop_db=30) == pytest.approx(0.2 * np.log(1e3), rel=1e-12)
    # last crossing counts: a late bump above the threshold
    e = np.exp(-t / 0.2)
    e[30] = 1e-3
    assert decay_time(t, e) > t[30]


def test_decay_not_reached_is_nan():
    t = np.linspace(0, 1, 11)
    assert np.isnan(decay_time(t, np.exp(-t)))


def test_bad_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        simulate_linear(np.eye(2), [1, 0], [0.0, 0.0])
    with pytest.raises(ValueError, match="zero everywhere"):
        decay_time([0, 1], [0.0, 0.0])
    with pytest.raises(ValueError, match="method"):
        simulate_linear(np.eye(2), [1, 0], [0.0, 1.0], method="rk4")


def test_modal_form_is_exact_and_defective_matrices_fall_back():
    """A = T A_b T^-1 with A_b's 2x2 blocks [[s, w], [-w, s]] at the eigenvalues s +- j w; a
    Jordan block has no modal form, and E(t) then comes from the original coordinates, still
    equal to expm's to 1e-6."""
    rng = np.random.default_rng(5)
    Q = np.linalg.qr(rng.normal(size=(4, 4)))[0]
    A = Q @ np.array([[-2.0, 40.0, 0, 0], [-40.0, -2.0, 0, 0], [0, 0, -7.0, 0], [0, 0, 0, -1.0]]) @ Q.T
    Ab, T, blocks = modal_form(A)
    np.testing.assert_allclose(T @ Ab @ np.linalg.inv(T), A, atol=1e-12)
    assert sorted(b.size for b in blocks) == [1, 1, 2]
    two = next(b for b in blocks if b.size == 2)
    s, w = Ab[two[0], two[0]], Ab[two[0], two[1]]
    assert s == pytest.approx(-2.0) and abs(w) == pytest.approx(40.0) and Ab[two[1], two[0]] == -w
    J = np.array([[-3.0, 1.0, 0.0], [0.0, -3.0, 1.0], [0.0, 0.0, -3.0]])
    assert modal_form(J) is None
    loop = ClosedLoop(A=J, B=np.array([[0.0], [0.0], [1.0]]), C=np.eye(3), D=np.zeros((3, 1)),
                      n_plant=3, input_names=("w",), output_names=("e0", "e1", "e2"),
                      energy_rows=slice(0, 3))
    r = impulse_energy(loop, duration_s=3.0, n_samples=600)
    ref = energy_matrix_exponential(loop, r.t)
    big = ref >= 1e-6 * ref.max()
    assert np.max(np.abs(r.energy[big] - ref[big]) / ref[big]) <= 1e-6


def test_ctrl_c_inside_the_integrator_is_a_keyboard_interrupt(truth, capsys):
    """SIGINT while CVODES runs: KeyboardInterrupt (not CasADi's 'rhs failed' RuntimeError),
    nothing printed, and the previous SIGINT handler back in place."""
    import os
    import signal
    import threading

    undamped = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 51, 1e-5,
                                     {"primary": {"box": [[0.0, 0.1167], [0.0, 0.117]]}},
                                     {"mic": [1.3417, 1.1115]})
    before = signal.getsignal(signal.SIGINT)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            impulse_energy(open_loop(modal_plant(undamped, "primary")), duration_s=60.0,
                           n_samples=1000)              # ~45 s of work: no block decays
    finally:
        timer.cancel()
    assert signal.getsignal(signal.SIGINT) is before
    assert capsys.readouterr().err == ""


def test_decayed_blocks_dropped_over_a_long_horizon_stay_exact():
    """With the room's 0 Hz mode (leak tau = 1 s) the open room decays 60 dB only after 4.7 s,
    long after its modes: the integration drops each group of decayed modal blocks at its own
    horizon (the blocks are decoupled) and carries on with the slow ones, and E(t) still equals the matrix exponential's to 1e-7 of
    itself down to 80 dB below the peak; the tail is the leak's exp(-2 t / tau)."""
    from acoustics_casadi.analysis import timeresponse as tr

    room = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 51, 0.01,
                                 {"primary": {"box": [[0.0, 0.1167], [0.0, 0.117]]}},
                                 {"mic": [1.3417, 1.1115]}, leak_time_s=1.0)
    ol = open_loop(modal_plant(room, "primary"))
    r = impulse_energy(ol, 7.0, 3501)
    from acoustics_casadi.analysis import modal_groups as mg
    job = mg.prepare(tr.modal_form(ol.A), ol.B[:, 0], ol.Ce, r.t[-1])
    groups = mg.plan([job], r.t)
    longest = max(groups, key=lambda g: g.k)
    assert longest.k == r.t.size - 1 and longest.n_states < job.w0.size // 4  # the rest dropped
    assert sum(g.k for g in groups) < len(groups) * r.t.size / 2
    ref = energy_matrix_exponential(ol, r.t)
    seen = ref > 1e-8 * ref.max()
    np.testing.assert_allclose(r.energy[seen], ref[seen], rtol=1e-7)
    late = r.t > 3.0
    slope = np.polyfit(r.t[late], np.log(r.energy[late]), 1)[0]
    assert slope == pytest.approx(-2.0, rel=1e-6)
    assert r.decay_time_60db_s == pytest.approx(4.68, abs=0.01)
