"""An actuator weight shaped from the measured additive uncertainty (the paper's Eqs. 5-6).

Eq. 6 asks ``sigma_max[Delta(jw)] <= sigma_max[W_a(jw)]`` for every w, Eq. 5
``||W_a T||_inf < 1`` (T: sensor noise -> control signal); together the small-gain theorem makes
the loop with ``P + Delta`` stable. ``covering_weight`` fits a rational ``W_a`` over a measured
magnitude, ``shaped_actuator_weight`` over ``|Delta| = |P_truth - P_nom|``.
"""

import functools

import control
import numpy as np
import pytest
from paper_case import paper_nominal, paper_truth

from acoustics_casadi.analysis.small_gain import (measured_delta, shaped_actuator_weight,
                                                  small_gain_check)
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis.errors import SynthesisError
from acoustics_casadi.synthesis.weight_fit import covering_weight, frequency_magnitude

F_PAPER = np.geomspace(1.0, 1000.0, 2000)


@functools.cache
def nominal_plant():
    """The paper's nominal model as a plant (primary, control source, microphone)."""
    return modal_plant(paper_nominal(), "primary", "control", "mic")


@functools.cache
def truth_plant():
    """The paper's 51-mode truth model as a plant."""
    return modal_plant(paper_truth(), "primary", "control", "mic")


def _python_control_gain(W, f_hz):
    """|W(j 2 pi f)| evaluated by python-control (independent of frequency_magnitude)."""
    return np.abs(np.asarray(W(2j * np.pi * np.asarray(f_hz)))).ravel()


def _lead_lag(f_hz, k=3.0, z=1.0, p=10.0):
    s = 2j * np.pi * np.asarray(f_hz)
    return k * np.abs((s + z) / (s + p))


def _two_modes(f_hz):
    """|G| of two lightly damped modes (20 and 120 rad/s, zeta 0.02 and 0.01) with a zero pair."""
    s = 2j * np.pi * np.asarray(f_hz)
    return np.abs(50 * (s + 1) * (s**2 + 0.2 * s + 900) / ((s**2 + 0.8 * s + 400)
                                                          * (s**2 + 2.4 * s + 14400) * (s + 30)))


def _assert_stable_minimum_phase_biproper(W, order):
    assert W.nstates == order
    assert np.all(np.linalg.eigvals(W.A).real < 0)
    assert np.all(np.real(control.zeros(W)) < 0) and control.zeros(W).size == order
    assert abs(W.D[0, 0]) > 0


# ----------------------------------------------------------------------------- covering_weight
def test_order_one_fit_recovers_a_lead_lag_exactly_without_envelope():
    """3 |(s + 1)/(s + 10)| on 200 log-spaced points, order 1, no envelope: the data are in the
    model class, so the fit returns them (zero at -1, pole at -10 rad/s, gain 3)."""
    f = np.geomspace(0.01, 100.0, 200)
    W, info = covering_weight(f, _lead_lag(f), order=1, envelope_octaves=0.0, full_output=True)
    _assert_stable_minimum_phase_biproper(W, 1)
    np.testing.assert_allclose(_python_control_gain(W, f), _lead_lag(f), rtol=1e-8)
    assert info["zeros_rad_s"][0] == pytest.approx(-1.0, rel=1e-6)
    assert info["poles_rad_s"][0] == pytest.approx(-10.0, rel=1e-6)
    assert W.D[0, 0] == pytest.approx(3.0, rel=1e-8)
    assert info["cover_ratio"] >= 1.0 and info["overbound_db_max"] < 1e-8


def test_order_one_fit_of_the_envelope_is_the_lead_lag_shifted_by_the_window():
    """The running maximum over +-h octaves of a rising magnitude on a log grid of ratio r is its
    value m steps up, m = floor(h log 2 / log r), i.e. the same lead-lag with zero and pole
    divided by r^m (h = 1/6, r = 1.047: m = 2, 9.7 %); the fit recovers them to 1 % (the top
    points, whose window is cut by the grid's end, excepted), and the magnitude lies within the
    window's rise (<= 8 %) above the data."""
    f = np.geomspace(0.01, 100.0, 200)
    h = 1.0 / 6.0
    W, info = covering_weight(f, _lead_lag(f), order=1, envelope_octaves=h, full_output=True)
    r = f[1] / f[0]
    shift = r ** np.floor(h * np.log(2.0) / np.log(r))
    assert info["zeros_rad_s"][0] == pytest.approx(-1.0 / shift, rel=0.01)
    assert info["poles_rad_s"][0] == pytest.approx(-10.0 / shift, rel=0.01)
    ratio = _python_control_gain(W, f) / _lead_lag(f)
    assert ratio.min() >= 1.0 and ratio.max() < 1.08


@pytest.mark.parametrize("order", [2, 3, 4])
def test_cover_holds_on_the_grid_and_between_its_points(order):
    """Two resonances: |W| >= margin |G| at every grid point (the constant factor puts the worst
    point on the bound). Between grid points of ratio r a resonance of damping zeta can rise above
    its sampled values by at most sqrt(1 + (ln r / (2 zeta))^2) (its peak half a step from the
    nearest point; |H| ~ 1 / sqrt(1 + (dw / (zeta w))^2) near the peak): on a 10x denser grid
    the ratio stays above the reciprocal (2000 points over 3 decades, zeta = 0.01: 0.985), so the
    margin 1.1 covers the data there too."""
    f = np.geomspace(0.1, 100.0, 2000)
    W, info = covering_weight(f, _two_modes(f), order=order, margin=1.1, full_output=True)
    _assert_stable_minimum_phase_biproper(W, order)
    ratio = _python_control_gain(W, f) / (1.1 * _two_modes(f))
    assert ratio.min() >= 1.0 and ratio.min() == pytest.approx(1.0, abs=1e-9)
    assert info["cover_ratio"] == pytest.approx(ratio.min(), rel=1e-9)
    dense = np.geomspace(0.1, 100.0, 20000)
    between = 1.0 / np.sqrt(1.0 + (np.log(f[1] / f[0]) / (2 * 0.01)) ** 2)
    dense_ratio = _python_control_gain(W, dense) / (1.1 * _two_modes(dense))
    assert dense_ratio.min() >= between and 1.1 * between > 1.0
    over = 20 * np.log10(ratio)
    assert info["overbound_db_median"] == pytest.approx(np.median(over), abs=1e-9)
    assert info["overbound_db_max"] == pytest.approx(over.max(), abs=1e-9)


def test_higher_order_covers_tighter():
    """A richer model class fits the envelope at least as well: the median over-bound of order 4
    is below that of order 0 (a constant at the peak)."""
    f = np.geomspace(0.1, 100.0, 300)
    meds = [covering_weight(f, _two_modes(f), order=n, full_output=True)[1]["overbound_db_median"]
            for n in (0, 4)]
    assert meds[1] < meds[0] - 10.0
    W0 = covering_weight(f, _two_modes(f), order=0)
    assert W0.nstates == 0 and W0.D[0, 0] == pytest.approx(_two_modes(f).max(), rel=1e-9)


def test_frequency_magnitude_matches_python_control():
    W = covering_weight(np.geomspace(0.1, 100.0, 300), _two_modes(np.geomspace(0.1, 100.0, 300)),
                        order=3)
    f = np.geomspace(0.05, 200.0, 77)
    np.testing.assert_allclose(frequency_magnitude(W, f), _python_control_gain(W, f), rtol=1e-10)


def test_floor_keeps_the_weight_off_zero():
    """Data with an exact zero at one point: without a floor the target vanishes there (error);
    with one, W stays above the floor wherever the data are below it."""
    f = np.geomspace(1.0, 100.0, 100)
    mag = np.abs(np.sin(np.log(f)))          # zero at f = 1
    with pytest.raises(SynthesisError, match="floor"):
        covering_weight(f, mag, order=2, envelope_octaves=0.0)
    W = covering_weight(f, mag, order=2, floor=0.1, envelope_octaves=0.0)
    assert _python_control_gain(W, f).min() > 0.09
    assert np.all(_python_control_gain(W, f) >= mag)


@pytest.mark.parametrize("kwargs,match", [
    ({"magnitude": [1.0, np.nan, 1.0, 1.0]}, "NaN or inf"),
    ({"f_hz": [1.0, 2.0, np.inf, 4.0]}, "NaN or inf"),
    ({"order": -1}, "order must be >= 0"),
    ({"order": 1.5}, "integer"),
    ({"order": 2}, "5 parameters but the grid only 4"),
    ({"f_hz": [0.0, 1.0, 2.0, 3.0]}, "> 0 Hz"),
    ({"f_hz": [1.0, 2.0, 2.0, 3.0]}, "repeated"),
    ({"magnitude": [1.0, 2.0, 3.0]}, "one magnitude per frequency"),
    ({"margin": 0.0}, "margin"),
    ({"floor": -1.0}, "floor"),
    ({"envelope_octaves": -0.1}, "envelope_octaves"),
    ({"undercover_weight": 0.5}, "undercover_weight"),
])
def test_bad_input_is_an_input_error(kwargs, match):
    from acoustics_casadi.core.errors import InputError

    args = {"f_hz": [1.0, 2.0, 3.0, 4.0], "magnitude": [1.0, 2.0, 3.0, 2.0], "order": 1} | kwargs
    with pytest.raises(SynthesisError, match=match) as err:
        covering_weight(**args)
    assert isinstance(err.value, InputError)


# ----------------------------------------------------------------------------- the paper case
def test_measured_delta_is_the_difference_of_the_two_transfers():
    """Delta(jw) = P_truth - P_nom, one point solved directly; zero for the truth = nominal and
    antisymmetric in the two models."""
    nom, tr = nominal_plant(), truth_plant()
    f = np.array([37.0, 121.0, 512.0])
    d = measured_delta(nom, tr, f)
    np.testing.assert_allclose(measured_delta(nom, tr, f, "control", "mic"), d, rtol=0)

    def direct(model, fk):
        A, B, Cp, _ = model.state_matrices()
        return Cp[0] @ np.linalg.solve(2j * np.pi * fk * np.eye(A.shape[0]) - A,
                                       B[:, model.source_index("control")])

    np.testing.assert_allclose(d, [direct(paper_truth(), fk) - direct(paper_nominal(), fk)
                                   for fk in f], rtol=1e-9)
    np.testing.assert_allclose(measured_delta(tr, nom, f), -d, rtol=1e-14)
    assert np.all(measured_delta(nom, nom, f) == 0)


@functools.cache
def _paper_shaped(order=4, margin=1.25):
    return shaped_actuator_weight(nominal_plant(), truth_plant(), F_PAPER, order=order,
                                  margin=margin, full_output=True)


def test_shaped_weight_covers_the_paper_case_delta():
    """Eq. 6 on the paper case (7 FEM modes against the 51-mode analytic truth): the shaped W_a
    covers |Delta| with margin 1.25 on the grid and, the margin absorbing the peaks between grid
    points, on a 10x denser grid, where the paper's unit-gain Chebyshev high-pass (cut-off
    380 Hz) does not cover it (|Delta| reaches ~100 Pa s near 378 Hz). Stable, minimum phase,
    D != 0 (D12 full rank); W_a stays above the floor, 1 % of the peak of |Delta|."""
    from acoustics_casadi.synthesis import weights

    W, info = _paper_shaped()
    _assert_stable_minimum_phase_biproper(W, 4)
    K = control.ss([], [], [], [[0.0]])
    sg = small_gain_check(nominal_plant(), truth_plant(), K, W, F_PAPER)
    assert sg["covered"] and sg["worst_cover_ratio"] <= 1 / 1.25 + 1e-9
    dense = np.geomspace(1.0, 1000.0, 20000)
    assert small_gain_check(nominal_plant(), truth_plant(), K, W, dense)["covered"]
    cheb = small_gain_check(nominal_plant(), truth_plant(), K,
                            weights.chebyshev1_highpass(3, 380.0, 0.5), F_PAPER)
    assert not cheb["covered"]
    assert 80.0 < info["abs_delta"].max() < 120.0
    assert _python_control_gain(W, dense).min() >= 1.25 * 0.01 * info["abs_delta"].max() * 0.99
    assert info["overbound_db_median"] < 3.0            # a tight cover: median within 3 dB


def test_hinf_design_with_the_shaped_weight_is_robustly_stable_on_the_truth():
    """The H-infinity design with the shaped W_a (Eq. 20, W_s the paper's Butterworth): with
    gamma < 1 Eq. 5 holds, and since W_a covers Delta (Eq. 6) |Delta T| <= |W_a T| <= gamma < 1
    on the grid; the loop with the truth is stable (small-gain theorem, checked by its poles).
    At alpha = 200 (gamma > 1, Eq. 5 no longer guaranteed by the design) the small-gain
    condition is checked directly and still holds, with a mode-1 reduction above 10 dB."""
    from acoustics_casadi.analysis import spectra as sp
    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.synthesis import hinf, weights
    from acoustics_casadi.synthesis.generalized import generalized_plant

    W, _ = _paper_shaped()
    nom, tr = nominal_plant(), truth_plant()
    for alpha in (5.0, 200.0):
        gp = generalized_plant(nom, (W, weights.butterworth_lowpass(2, 500.0)), alpha)
        d = hinf.hinf_synthesis(gp)
        sg = small_gain_check(nom, tr, d.controller, W, F_PAPER)
        cl, ol = close_loop(tr, d.controller), open_loop(tr)
        assert cl.summary().stable and sg["covered"] and sg["small_gain_holds"]
        if alpha == 5.0:
            assert d.gamma < 1.0
            assert sg["small_gain_peak"] <= d.gamma * (1 + 1e-3)
        else:
            f = sp.frequency_grid(1000.0, 2000, [ol.poles(), cl.poles()])
            m = sp.spectrum_metrics(f, sp.to_db(sp.energy_spectrum(ol, f)),
                                    sp.to_db(sp.energy_spectrum(cl, f)), tr.modal_frequencies_hz,
                                    ol, cl)
            assert m.reduction_db_at_mode1 > 10.0


def test_shaped_weight_bad_input():
    from acoustics_casadi.core.errors import InputError

    nom = nominal_plant()
    with pytest.raises(InputError, match="zero on the whole grid"):
        shaped_actuator_weight(nom, nom, F_PAPER)
    with pytest.raises(InputError, match="> 0 Hz"):
        shaped_actuator_weight(nom, truth_plant(), np.linspace(0.0, 1000.0, 100))
    with pytest.raises(InputError, match="< 1"):
        shaped_actuator_weight(nom, truth_plant(), F_PAPER, floor=1.5)
    with pytest.raises(InputError, match="one name"):
        shaped_actuator_weight(nom, truth_plant(), F_PAPER, control=["control", "primary"])
    with pytest.raises(InputError, match="no control 'primary'"):
        shaped_actuator_weight(nom, truth_plant(), F_PAPER, control="primary")
