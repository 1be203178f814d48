"""Loudspeaker and microphone in the plant: physics of the coupling and a design with them.

Expected values are derived by hand (lumped-element loudspeaker model, e.g. Beranek & Mellow,
"Acoustics: Sound Fields and Transducers", 2012, ch. 4-5; Kinsler et al., "Fundamentals of
Acoustics", 4th ed., ch. 14), never taken from the code under test.
"""

import numpy as np
import pytest

from acoustics_casadi.core.errors import InputError
from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix
from acoustics_casadi.plant import transducers as td

from paper_case import SOURCES, paper_nominal, paper_truth

CONTROL_AREA = float(np.prod(np.diff(np.array(SOURCES["control"]), axis=1)))


def _one_mode(omega1, zeta, g, rho=1.21, c=340.0, psi_mic=30.0):
    """A one-mode room: primary and control couple with ``g``, the microphone sees ``psi_mic``."""
    return ModalModel(omega=np.array([omega1]), damping=modal_damping_matrix([omega1], zeta),
                      source_coupling=np.array([[g, g]]), source_names=("primary", "control"),
                      sensor_shapes=np.array([[psi_mic]]), sensor_names=("mic",), rho=rho, c=c)


def _sorted(p):
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, p.real.round(6)))]


def test_free_air_impedance_matches_the_lumped_formula():
    """Z(jw) = Re + jw Le + Bl^2 / (Rms + jw Mms + 1/(jw Cms)) (motional impedance of the
    mechanical branch seen through the gyrator Bl), with and without voice-coil inductance; the
    impedance peaks at fs = 1/(2 pi sqrt(Mms Cms)) with Z(fs) = Re + Bl^2/Rms when Le = 0."""
    f = np.geomspace(5.0, 5000.0, 300)
    w = 2 * np.pi * f
    for spk in (td.DEFAULT_WOOFER,
                td.Loudspeaker(Re=7.2, Le=0.0, Bl=9.0, Mms=0.03, Cms=0.6e-3, Rms=2.0, Sd=0.02)):
        expected = (spk.Re + 1j * w * spk.Le
                    + spk.Bl ** 2 / (spk.Rms + 1j * w * spk.Mms + 1 / (1j * w * spk.Cms)))
        np.testing.assert_allclose(spk.impedance(f), expected, rtol=1e-10)
    spk = td.Loudspeaker(Re=7.2, Le=0.0, Bl=9.0, Mms=0.03, Cms=0.6e-3, Rms=2.0, Sd=0.02)
    fs = 1 / (2 * np.pi * np.sqrt(0.03 * 0.6e-3))
    assert spk.fs_hz == pytest.approx(fs, rel=1e-12)
    assert abs(spk.impedance([fs])[0]) == pytest.approx(7.2 + 81.0 / 2.0, rel=1e-10)


def test_default_woofer_is_a_typical_6_5_inch_driver():
    """Qts = Qms Qes / (Qms + Qes) with Qms = w_s Mms / Rms, Qes = w_s Mms Re / Bl^2 (by hand:
    fs = 41.09 Hz, Qms = 3.873, Qes = 0.5135, Qts = 0.4534)."""
    w = td.DEFAULT_WOOFER
    assert w.fs_hz == pytest.approx(41.09, abs=0.01)
    assert w.Qms == pytest.approx(3.873, abs=2e-3)
    assert w.Qes == pytest.approx(0.5135, abs=1e-3)
    assert w.Qts == pytest.approx(0.4534, abs=1e-3)
    assert 0.011 < w.Sd < 0.014                      # 12-13 cm effective cone diameter


def test_one_mode_coupled_to_a_lossless_driver_hand_derived():
    """One room mode xi'' + w1^2 xi = beta x_d' (volume velocity Sd v / depth into the mode,
    beta = b Sd / depth, b = g / V_src) and the cone Mms x_d'' + x_d / Cms = -Sd rho b xi'
    (open circuit, Rms = 0). With e^{st}:

        (s^2 + w1^2)(Mms s^2 + 1/Cms) + kappa s^2 = 0,   kappa = rho b^2 Sd^2 / depth,

    i.e. Mms L^2 - (Mms w1^2 + 1/Cms + kappa) L + w1^2 / Cms = 0 in L = -s^2. Both roots are
    real and positive: two undamped modes, pushed apart from w1 and w_s = 1/sqrt(Mms Cms)."""
    w1, g, V, depth = 2 * np.pi * 120.0, 800.0 * 0.01, 0.01, 0.5
    spk = td.Loudspeaker(Re=np.inf, Le=0.0, Bl=6.0, Mms=0.012, Cms=0.2e-3, Rms=0.0, Sd=0.013)
    room = _one_mode(w1, 0.0, g)
    plant = td.transducer_plant(room, "primary", "control", "mic", V, spk, depth=depth)
    b, rho = g / V, room.rho
    kappa = rho * b ** 2 * spk.Sd ** 2 / depth
    L = np.roots([spk.Mms, -(spk.Mms * w1 ** 2 + 1 / spk.Cms + kappa), w1 ** 2 / spk.Cms])
    assert np.all(np.isreal(L)) and np.all(L.real > 0)
    expected_hz = np.sort(np.sqrt(L.real)) / (2 * np.pi)
    poles = np.linalg.eigvals(plant.A[:4, :4])           # room (2) and driver (2) states
    got_hz = np.sort(np.abs(poles.imag[poles.imag > 0])) / (2 * np.pi)
    np.testing.assert_allclose(got_hz, expected_hz, rtol=1e-10)
    np.testing.assert_allclose(poles.real, 0.0, atol=1e-9 * w1)
    # the coupling moves the frequencies away from the uncoupled ones, by far more than rtol
    uncoupled = np.sort([w1, 1 / np.sqrt(spk.Mms * spk.Cms)]) / (2 * np.pi)
    shift = got_hz - uncoupled
    assert shift[0] < -0.5 and shift[1] > 0.5           # Hz: level repulsion
    # a heavier cone lowers the driver's branch as Mms predicts (same polynomial)
    heavy = td.Loudspeaker(Re=np.inf, Le=0.0, Bl=6.0, Mms=0.024, Cms=0.2e-3, Rms=0.0, Sd=0.013)
    p2 = np.linalg.eigvals(td.transducer_plant(room, "primary", "control", "mic", V, heavy,
                                               depth=depth).A[:4, :4])
    L2 = np.roots([heavy.Mms, -(heavy.Mms * w1 ** 2 + 1 / heavy.Cms + kappa), w1 ** 2 / heavy.Cms])
    np.testing.assert_allclose(np.sort(np.abs(p2.imag[p2.imag > 0])), np.sort(np.sqrt(L2.real)),
                               rtol=1e-10)


def test_one_mode_with_all_losses_hand_derived_polynomial():
    """With modal damping, Rms, Re and Le (e = 0, current I = -Bl s X / (Le s + Re)):

        (s^2 + 2 zeta w1 s + w1^2) [(Mms s^2 + Rms s + 1/Cms)(Le s + Re) + Bl^2 s]
            + kappa s^2 (Le s + Re) = 0,

    a quintic, plus the microphone's high-pass pole s = -2 pi f_c."""
    w1, zeta, g, V, depth = 2 * np.pi * 90.0, 0.02, 5.0, 0.01, 1.0
    spk = td.Loudspeaker(Re=6.0, Le=0.8e-3, Bl=7.0, Mms=0.018, Cms=0.8e-3, Rms=1.5, Sd=0.0135)
    mic = td.Microphone(sensitivity=0.03, cutoff_hz=15.0, order=1)
    room = _one_mode(w1, zeta, g)
    plant = td.transducer_plant(room, "primary", "control", "mic", V, spk, mic, depth=depth)
    kappa = room.rho * (g / V) ** 2 * spk.Sd ** 2 / depth
    P = np.polymul([1, 2 * zeta * w1, w1 ** 2],
                   np.polyadd(np.polymul([spk.Mms, spk.Rms, 1 / spk.Cms], [spk.Le, spk.Re]),
                              [spk.Bl ** 2, 0]))
    P = np.polyadd(P, np.polymul([kappa, 0, 0], [spk.Le, spk.Re]))
    expected = np.concatenate([np.roots(P), [-2 * np.pi * 15.0]])
    got = np.linalg.eigvals(plant.A)
    np.testing.assert_allclose(_sorted(got), _sorted(expected), rtol=1e-8)


def test_lossless_coupled_room_conserves_energy():
    """Re -> inf (open circuit), Rms = 0 and undamped modes: the total energy
    W = depth rho/2 |x_room|^2 + Mms v^2 / 2 + x_d^2 / (2 Cms) is conserved, A^T P + P A = 0 for
    P = blkdiag(depth rho/2 I, 1/(2 Cms), Mms/2), and every pole of room and driver lies on the
    imaginary axis. With the losses back, A^T P + P A <= 0 (P with Le/2 for the current)."""
    nom = paper_nominal().with_modal_damping(0.0)
    depth = 0.3
    spk = td.Loudspeaker(Re=np.inf, Le=0.0, Bl=6.5, Mms=0.015, Cms=1e-3, Rms=0.0, Sd=0.0132)
    plant = td.transducer_plant(nom, "primary", "control", "mic", CONTROL_AREA, spk, depth=depth)
    n = nom.n_states
    A = plant.A[:n + 2, :n + 2]
    P = np.diag(np.concatenate([np.full(n, depth * nom.rho / 2), [1 / (2 * spk.Cms), spk.Mms / 2]]))
    np.testing.assert_allclose(A.T @ P + P @ A, 0.0, atol=1e-9 * np.abs(P @ A).max())
    p = np.linalg.eigvals(A)
    assert np.max(np.abs(p.real)) < 1e-8 * np.max(np.abs(p))
    assert np.abs(p.imag).min() > 0                      # no rigid motion: every pole oscillates
    lossy = td.transducer_plant(paper_nominal(), "primary", "control", "mic", CONTROL_AREA,
                                td.DEFAULT_WOOFER, depth=depth)
    w = td.DEFAULT_WOOFER
    Al = lossy.A[:n + 3, :n + 3]
    Pl = np.diag(np.concatenate([np.full(n, depth * nom.rho / 2),
                                 [1 / (2 * w.Cms), w.Mms / 2, w.Le / 2]]))
    assert np.linalg.eigvalsh(Al.T @ Pl + Pl @ Al).max() < 1e-9 * np.abs(Pl @ Al).max()


def test_microphone_high_pass_and_sensitivity():
    """|H| = S in the pass band, S/sqrt(2) at the corner (both orders: 1st order s/(s+wc) and
    2nd-order Butterworth), phase +90 deg x order far below the corner."""
    for order in (1, 2):
        mic = td.Microphone(sensitivity=0.02, cutoff_hz=20.0, order=order)
        A, B, C, D = mic.state_matrices()
        f = np.array([0.2, 20.0, 2e4])
        s = 2j * np.pi * f
        h = np.array([(C @ np.linalg.solve(sk * np.eye(A.shape[0]) - A, B) + D)[0, 0] for sk in s])
        np.testing.assert_allclose(h, mic.response(f), rtol=1e-10)
        assert abs(h[1]) == pytest.approx(0.02 / np.sqrt(2), rel=1e-10)
        assert abs(h[2]) == pytest.approx(0.02, rel=1e-5)
        assert np.angle(h[0], deg=True) == pytest.approx(90.0 * order, abs=1.0 * order)


def test_transducer_design_is_stable_on_the_truth_with_transducers():
    """The paper case with the default woofer and microphone in both the nominal plant (7 FEM
    modes) and the truth (51 analytic modes): the volts-to-volts H-infinity design damps mode 1
    (> 5 dB) on the truth, stays stable and leaves the residual modes above mode 8 (< 1 dB)."""
    from acoustics_casadi.analysis import spectra as sp
    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.synthesis import hinf, weights
    from acoustics_casadi.synthesis.generalized import generalized_plant

    W_a = weights.chebyshev1_highpass(3, 380.0, 0.5)
    W_s = weights.butterworth_lowpass(2, 500.0)
    pn = td.transducer_plant(paper_nominal(), "primary", "control", "mic", CONTROL_AREA)
    pt = td.transducer_plant(paper_truth(), "primary", "control", "mic", CONTROL_AREA)
    design = hinf.hinf_synthesis(generalized_plant(pn, (W_a, W_s), alpha=5.0))
    cl, ol = close_loop(pt, design.controller), open_loop(pt)
    assert cl.summary().stable
    f = sp.frequency_grid(1000.0, 2000, [ol.poles(), cl.poles()])
    m = sp.spectrum_metrics(f, sp.to_db(sp.energy_spectrum(ol, f)), sp.to_db(sp.energy_spectrum(cl, f)),
                            paper_truth().frequencies_hz, ol, cl)
    assert m.reduction_db_at_mode1 > 5.0
    assert m.max_increase_db_residual < 1.0


@pytest.mark.parametrize("kwargs", [dict(Re=-1.0), dict(Mms=0.0), dict(Sd=float("nan")),
                                    dict(Cms="soft")])
def test_bad_thiele_small_parameters_are_input_errors(kwargs):
    base = dict(Re=5.6, Le=0.5e-3, Bl=6.5, Mms=0.015, Cms=1e-3, Rms=1.0, Sd=0.0132)
    with pytest.raises(InputError, match=next(iter(kwargs))):
        td.Loudspeaker(**(base | kwargs))


def test_loudspeaker_cannot_be_the_primary_source():
    with pytest.raises(InputError, match="both primary"):
        td.transducer_plant(paper_nominal(), ["primary", "control"], "control", "mic", CONTROL_AREA)


def test_robustness_evaluator_with_transducers_sees_the_coupled_truth():
    """The robustness evaluator couples every perturbed truth with the transducers: the
    volts-to-volts design stays stable and damps mode 1 by more than 5 dB at -10, 20 and +40 degC
    (mode 1 moves by -4 % and +2.5 % with c)."""
    from acoustics_casadi.analysis import robustness as rb
    from acoustics_casadi.synthesis import hinf, weights
    from acoustics_casadi.synthesis.generalized import generalized_plant
    from paper_case import C, LX, LY, RHO, SENSORS

    pn = td.transducer_plant(paper_nominal(), "primary", "control", "mic", CONTROL_AREA)
    gp = generalized_plant(pn, (weights.chebyshev1_highpass(3, 380.0, 0.5),
                                weights.butterworth_lowpass(2, 500.0)), alpha=5.0)
    K = hinf.hinf_synthesis(gp).controller
    truth = rb.CuboidTruth((LX, LY), C, RHO, 51, 0.01,
                           {k: {"box": v} for k, v in SOURCES.items()}, SENSORS)
    ev = rb.LoopEvaluator.for_design(K, truth, n_points=500,
                                     transducers={"source_volume": CONTROL_AREA})
    for T in (-10.0, 20.0, 40.0):
        r = ev({"temperature_degC": T})
        assert r["stable"] and r["reduction_db_at_mode1"] > 5.0
