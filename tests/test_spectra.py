"""Tests of the energy spectra (one eigendecomposition / Schur form, no solve per frequency)."""

import control
import numpy as np
import pytest

from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid, open_loop_peak_hz,
                                      spectrum_metrics, to_db, transfer_response)
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant
from paper_case import paper_truth


@pytest.fixture(scope="module")
def truth():
    """The paper's 51-mode truth model as a plant: primary -> mic, control source "control"."""
    return modal_plant(paper_truth(), "primary", "control", "mic")


@pytest.mark.parametrize("method", ["eig", "schur"])
def test_against_direct_solve(truth, method):
    K = control.ss([[-900.0, 300.0], [-300.0, -900.0]], [[1.0], [0.0]], [[-2e-5, 1e-5]], [[-1e-6]])
    loop = close_loop(truth, K)
    f = np.linspace(0, 1000, 37)
    S = energy_spectrum(loop, f, method=method)
    ref = np.array([np.sum(np.abs(loop.Ce @ np.linalg.solve(2j * np.pi * fk * np.eye(loop.n_states)
                                                            - loop.A, loop.B[:, 0])) ** 2) for fk in f])
    np.testing.assert_allclose(S, ref, rtol=1e-9)


def test_single_mode_analytic():
    """One mode: xi = g / (w_n^2 - w^2 + 2 j zeta w_n w), x = [w_n xi; j w xi], so
    S = rho/2 g^2 (w_n^2 + w^2) / |w_n^2 - w^2 + 2 j zeta w_n w|^2."""
    m = rectangle_modal_model(1.0, 0.8, 340.0, 1.21, 1, 0.02, {"primary": {"point": [0.0, 0.0]}},
                              {"mic": [1.0, 0.8]})
    f = np.linspace(0, 400, 801)
    w, wn, g = 2 * np.pi * f, m.omega[0], m.source_coupling[0, 0]
    expect = 1.21 / 2 * g ** 2 * (wn ** 2 + w ** 2) / np.abs(wn ** 2 - w ** 2 + 2j * 0.02 * wn * w) ** 2
    ol = open_loop(modal_plant(m, "primary", sensors="mic"))
    np.testing.assert_allclose(energy_spectrum(ol, f), expect, rtol=1e-10)


def test_transfer_response_mimo_matches_python_control():
    np.random.seed(11)                 # control.rss draws from numpy's global generator
    sys = control.rss(6, 2, 3, strictly_proper=False)
    f = np.array([0.0, 0.1, 1.0, 3.0])
    G = transfer_response(sys.A, sys.B, sys.C, sys.D, f)
    ref = sys(2j * np.pi * f)
    np.testing.assert_allclose(G, ref, rtol=1e-8, atol=1e-12)


def test_parseval_energy_integral():
    """int_0^inf E dt = (1/pi) int_0^inf S(w) dw (Parseval) = B^T W B with the Lyapunov Gramian
    A^T W + W A + Ce^T Ce = 0 (paper Eq. 16)."""
    from scipy.linalg import solve_continuous_lyapunov
    m = rectangle_modal_model(1.0, 0.8, 340.0, 1.21, 3, 0.05, {"primary": {"point": [0.1, 0.0]}},
                              {"mic": [1.0, 0.8]})
    loop = open_loop(modal_plant(m, "primary", sensors="mic"))
    W = solve_continuous_lyapunov(loop.A.T, -loop.Ce.T @ loop.Ce)
    total = loop.B[:, 0] @ W @ loop.B[:, 0]
    f = np.linspace(0, 2e5, 2_000_001)
    S = energy_spectrum(loop, f)
    integral = 2 * np.trapezoid(S, f)                       # (1/pi) int dw = 2 int df
    assert integral == pytest.approx(total, rel=2e-3)


def test_grid_contains_pole_frequencies(truth):
    p = open_loop(truth).poles()
    f = frequency_grid(1000.0, 100, [p])
    fd = np.abs(p.imag) / (2 * np.pi)
    fd = fd[fd < 1000]
    assert np.all(np.isin(np.round(fd, 9), np.round(f, 9)))
    assert f[0] == 0 and f[-1] == 1000 and np.all(np.diff(f) > 0)


def test_metrics_zero_for_no_control(truth):
    ol = open_loop(truth)
    cl = close_loop(truth, 0.0)
    f = frequency_grid(1000.0, 500, [ol.poles()])
    od, cd = to_db(energy_spectrum(ol, f)), to_db(energy_spectrum(cl, f))
    mt = spectrum_metrics(f, od, cd, truth.modal_frequencies_hz, ol, cl)
    assert abs(mt.reduction_db_at_mode1) < 1e-9 and abs(mt.max_increase_db_residual) < 1e-9
    # the mode-1 peak of |G|^2 for a 0.01-damped mode lies within zeta of the natural frequency
    assert abs(mt.mode1_peak_hz / truth.modal_frequencies_hz[0] - 1) < 0.01
    assert open_loop_peak_hz(ol, truth.modal_frequencies_hz[0]) == pytest.approx(mt.mode1_peak_hz)


def test_metrics_detect_added_damping(truth):
    """Collocated-like negative feedback lowers the mode-1 peak: positive reduction."""
    ol = open_loop(truth)
    cl = close_loop(truth, -1e-3)
    assert cl.summary().stable
    f = frequency_grid(1000.0, 500, [ol.poles(), cl.poles()])
    od, cd = to_db(energy_spectrum(ol, f)), to_db(energy_spectrum(cl, f))
    mt = spectrum_metrics(f, od, cd, truth.modal_frequencies_hz, ol, cl)
    assert mt.reduction_db_at_mode1 > 0.5 and mt.max_reduction_db_controlled > 0.5


def test_engine_schur_fallback_on_a_defective_matrix():
    """A Jordan block (defective A): "auto" falls back to the Schur form and matches dense solves;
    "eig" refuses with a NumericalError naming the fix, not a raw LinAlgError."""
    from acoustics_casadi.core.errors import NumericalError
    from acoustics_casadi.core.freqresp import FreqResp

    A = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -1.0]])
    B = np.array([[0.0], [0.0], [1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    D = np.zeros((1, 1))
    fr = FreqResp(A, B, C, D)
    assert fr.mode == "dense" and FreqResp(A, B, C, D, method="schur").mode == "schur"
    w = np.array([0.0, 0.5, 2.0])
    ref = np.array([C @ np.linalg.solve(1j * wk * np.eye(3) - A, B) for wk in w])
    np.testing.assert_allclose(fr(w), ref, rtol=1e-12)
    np.testing.assert_allclose(fr(w)[:, 0, 0], 1 / (1j * w + 1) ** 3, rtol=1e-12)
    np.testing.assert_allclose(FreqResp(A, B, C, D, method="schur")(w), ref, rtol=1e-12)
    with pytest.raises(NumericalError, match="schur"):
        transfer_response(A, B, C, D, [1.0], method="eig")


def test_avoid_poles_moves_frequencies_off_axis_poles():
    """Frequencies on a pole of the imaginary axis (s = 0 and s = 2j) are moved off it, others
    are kept; the resolvent there is then finite."""
    from acoustics_casadi.core.freqresp import FreqResp, avoid_poles

    lam = np.array([0.0, 2j, -2j, -1.0 + 5j])
    w = avoid_poles([0.0, 1.0, 2.0, 5.0], lam, rel=1e-6)
    assert w[1] == 1.0 and w[3] == 5.0
    assert w[0] > 0 and abs(w[2] - 2.0) > 1e-7 and abs(w[2] - 2.0) < 1e-4
    A = np.array([[0.0, 0, 0], [0, 0, 2.0], [0, -2.0, 0]])
    fr = FreqResp(A, np.ones((3, 1)), np.ones((1, 3)), np.zeros((1, 1)))
    assert np.all(fr.sigma_max([0.0, 2.0]) > 1e12)          # on the poles (rounding: huge)
    assert np.max(fr.sigma_max(w)) < 1e7
    assert np.all(np.isfinite(fr.sigma_max(w)))


@pytest.mark.parametrize("method", ["eig", "schur"])
def test_a_selection_is_the_response_of_the_sub_system(method):
    """FreqResp.select(rows, cols) on the factorisation of the whole system equals the response
    of the system with only those inputs and outputs (and the D given), to rounding; the loop's
    energy spectrum through its cached whole response equals the one forced through a fresh
    decomposition of the sub-system."""
    from acoustics_casadi.core.freqresp import FreqResp
    rng = np.random.default_rng(7)
    A = rng.normal(size=(9, 9)) - 4.0 * np.eye(9)
    B, C, D = rng.normal(size=(9, 3)), rng.normal(size=(5, 9)), rng.normal(size=(5, 3))
    w = np.linspace(0.0, 20.0, 41)
    whole = FreqResp(A, B, C, D, method=method)
    rows, cols = [4, 0], [2]
    sub = FreqResp(A, B[:, cols], C[rows], D[rows][:, cols], method=method)
    np.testing.assert_allclose(whole.select(rows, cols)(w), sub(w), rtol=1e-11, atol=1e-13)
    zero = whole.select(rows, cols, D=np.zeros((2, 1)))(w)
    np.testing.assert_allclose(zero + D[rows][:, cols], sub(w), rtol=1e-11, atol=1e-13)


def test_energy_spectrum_through_the_loops_cached_response(truth):
    from acoustics_casadi.analysis.loops import open_loop
    from acoustics_casadi.analysis.spectra import energy_spectrum
    ol = open_loop(truth)
    f = np.linspace(10.0, 600.0, 300)
    np.testing.assert_allclose(energy_spectrum(ol, f), energy_spectrum(ol, f, method="eig"),
                               rtol=1e-10)
    assert "response" in ol.__dict__                          # built once, kept by the loop
