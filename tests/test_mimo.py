"""MIMO (issue 5): several loudspeakers and microphones through the plant, H-inf, LQG, the run.

One run of models/mimo2d.toml (2 loudspeakers, 2 collocated microphones, analytic truth) is shared
by the session (conftest's ``mimo_run_folder``, about 7 s); its results are read from results.json.
"""

import csv
import functools

import control
import numpy as np
import pytest

from acoustics_casadi.synthesis import hinf, norms, scaling

from acoustics_casadi.synthesis import lqg

from acoustics_casadi.synthesis import generalized as plant

from acoustics_casadi.synthesis import weights
from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.spectra import pressure_spectrum
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis.errors import HinfInfeasibleError
from helpers import model_fem, model_truth

MODEL = "mimo2d"
WA = weights.chebyshev1_highpass(3, 380.0, 0.5)
WS = weights.butterworth_lowpass(2, 500.0)


@functools.lru_cache(maxsize=None)
def _nominal():
    return modal_model(model_fem(MODEL), 7, 0.01)


def _gp(model, controls, sensors, alpha=0.5):
    """The generalized plant of Eq. 20 for ``controls`` and ``sensors`` of ``model``."""
    return plant.generalized_plant(modal_plant(model, controls=controls, sensors=sensors),
                                   (WA, WS), alpha)


@pytest.fixture(scope="module")
def mimo_run(mimo_run_folder):
    return mimo_run_folder.out, mimo_run_folder.results


def test_mimo_beats_best_single_loudspeaker(mimo_run):
    """Issue 5: the MIMO H-inf design (alpha = 0.5, same weights) is stable with the truth model,
    reduces the energy at mode 1 more than the best single-loudspeaker design, and raises the
    spectrum above mode 8 by at most 1 dB."""
    _, res = mimo_run
    cmp_ = res["single_loudspeaker_comparison"]
    mimo, singles = cmp_["designs"][0], cmp_["designs"][1:]
    assert mimo["controls"] == ["control1", "control2"] and len(singles) == 2
    assert all(d["stable_with_truth"] for d in cmp_["designs"])
    best = max(d["reduction_db_at_mode1"] for d in singles)
    assert mimo["reduction_db_at_mode1"] > best + 0.5
    assert mimo["max_increase_db_residual"] <= 1.0
    assert cmp_["mimo_minus_best_single_db"] == pytest.approx(mimo["reduction_db_at_mode1"] - best)
    # the run's own MIMO controller at that alpha is the comparison's first row
    c = [c for c in res["controllers"] if c["name"] == "hinf_alpha0.5"][0]
    assert c["reduction_db_at_mode1"] == pytest.approx(mimo["reduction_db_at_mode1"])
    # two W_a copies, W_s on 15 channels, 7 modes and the 0 Hz mode
    assert c["order"] == 3 * 2 + 2 * 15 + 15
    # every row has the increase metrics too, the same for the MIMO row as for the run's design
    # (the largest increase anywhere bounds the residual band's, which lies inside it)
    assert mimo["max_increase_db_any"] == pytest.approx(c["max_increase_db_any"])
    for d in cmp_["designs"]:
        assert d["max_increase_db_any"] >= d["max_increase_db_residual"] - 1e-12
        assert d["max_increase_db_below_mode1"] <= d["max_increase_db_any"] + 1e-12


def test_results_per_microphone_and_files(mimo_run):
    out, res = mimo_run
    assert res["signals"]["controls"] == ["control1", "control2"]
    assert res["signals"]["sensors"] == ["mic1", "mic2"]
    for c in res["controllers"]:
        assert set(c["microphones"]) == {"mic1", "mic2"}
        assert c["n_controls"] == 2 and c["n_sensors"] == 2
    hinf_c = [c for c in res["controllers"] if c["kind"] == "hinf"]
    assert all(m["reduction_db_at_mode1"] > 3.0 for c in hinf_c for m in c["microphones"].values())
    with open(out / "spectra.csv", newline="") as f:
        header = next(csv.reader(f))
    for n in ["open"] + [c["name"] for c in res["controllers"]]:
        assert f"{n}_db" in header and f"{n}_p_mic1_db" in header and f"{n}_p_mic2_db" in header
    assert all(f"pressure_{c['name']}.png" in res["files"]["figures"] for c in res["controllers"])
    K = np.load(out / "systems" / "hinf_alpha0.5.npz")
    assert list(K["input_names"]) == ["mic1", "mic2"]
    assert list(K["output_names"]) == ["control1", "control2"]
    d = np.load(out / "systems" / "truth_plant.npz")
    assert list(d["input_names"]) == ["primary", "control1", "control2"]
    assert "comparison" in res["timings_s"]
    assert "each single loudspeaker" in (out / "report.md").read_text()


def test_pressure_spectrum_is_the_modal_sum():
    """Open room, pressure p = rho dphi/dt at microphone r_k (modal_model.py conventions):
    p(jw)/q(jw) = rho jw sum_n psi_n(r_k) g_n / (w_n^2 - w^2 + 2 j zeta_n w_n w)
    + rho psi_0 g_0 / (jw + 1/tau), the last term the 0 Hz mode with its leak
    (Kinsler et al., Fundamentals of Acoustics, modal expansion of the Green's function)."""
    truth = model_truth(MODEL)
    ol = open_loop(modal_plant(truth, "primary", sensors=["mic1", "mic2"]))
    f = np.array([50.0, 121.0, 200.0, 333.3, 800.0])
    w = 2 * np.pi * f
    g = truth.source_coupling[:, truth.source_names.index("primary")]
    zeta = np.diag(truth.damping) / (2 * truth.omega)
    den = truth.omega[:, None] ** 2 - w[None, :] ** 2 + 2j * zeta[:, None] * truth.omega[:, None] * w
    ref = []
    for mic in ("mic1", "mic2"):
        psi = truth.sensor_shapes[truth.sensor_names.index(mic)]
        zero = truth.compliance
        p0 = (truth.rho * zero.shapes[truth.sensor_names.index(mic)]
              * zero.coupling[truth.source_names.index("primary")] / (1j * w + zero.rate))
        ref.append(np.abs(truth.rho * 1j * w * np.sum((psi * g)[:, None] / den, axis=0) + p0) ** 2)
    np.testing.assert_allclose(pressure_spectrum(ol, f, ["mic1", "mic2"]), np.array(ref), rtol=1e-9)
    with pytest.raises(ValueError, match="not outputs"):
        pressure_spectrum(ol, f, ["ear"])


def test_weights_are_diagonal_per_channel():
    """W_a on every control channel: z1_k depends only on u_k, through W_a itself (Eq. 18)."""
    gp = _gp(_nominal(), ["control1", "control2"], ["mic1", "mic2"])
    assert (gp.nu, gp.ny, gp.nw) == (2, 2, 2 + 14)
    P = control.ss(gp.A, gp.B2, gp.C1[:2], gp.D12[:2])
    s = 2j * np.pi * np.array([100.0, 400.0, 2000.0])
    G = np.stack([P(x) for x in s])                                  # (3, 2, 2)
    wa = np.array([control.ss(WA)(x) for x in s]).reshape(-1)
    np.testing.assert_allclose(G[:, 0, 0], wa, rtol=1e-10)
    np.testing.assert_allclose(G[:, 1, 1], wa, rtol=1e-10)
    assert np.max(np.abs(G[:, 0, 1])) < 1e-12 * np.max(np.abs(wa))


def test_siso_as_one_element_lists_is_unchanged():
    """A one-element list of names gives the same plant, design and loop as the plain name."""
    nom = _nominal()
    a = _gp(nom, "control1", "mic1")
    b = _gp(nom, ["control1"], ["mic1"])
    for k in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    K = lqg.lqg_design(modal_plant(nom, controls=["control1"], sensors=["mic1"]), 2e-3).controller
    l1 = close_loop(modal_plant(nom, "primary", "control1", "mic1"), K)
    l2 = close_loop(modal_plant(nom, ["primary"], ["control1"], ["mic1"]), K)
    np.testing.assert_array_equal(l1.A, l2.A)


def test_mimo_hinf_norm_and_lqg_shapes():
    """MIMO H-inf: u = K y with K 2x2, stable nominal loop, the reported gamma equal (1e-4) to the
    certified Hamiltonian norm; the single loudspeaker with two microphones (SB10FD path) has a
    gamma_opt within 0.2 % above the frequency-wise Parrott lower bound (valid for every
    controller) and 0.9 gamma_opt is rejected as infeasible."""
    nom = _nominal()
    gp = _gp(nom, ["control1", "control2"], ["mic1", "mic2"])
    d = hinf.hinf_synthesis(gp)
    assert (d.controller.noutputs, d.controller.ninputs) == (2, 2)
    cl = d.closed_loop
    ham = hinf.hinf_norm(cl.A / hinf.OMEGA0, cl.B / hinf.OMEGA0, cl.C, cl.D, rtol=1e-7,
                         method="hamiltonian")
    assert d.gamma == pytest.approx(ham, rel=1e-4) and d.gamma <= d.gamma_design
    mimo = modal_plant(nom, "primary", ["control1", "control2"], ["mic1", "mic2"])
    loop = close_loop(mimo, d.controller)
    assert loop.summary().stable
    K = lqg.lqg_design(mimo, 2e-3).controller
    assert (K.noutputs, K.ninputs) == (2, 2)
    assert close_loop(mimo, K).summary().stable
    gp1 = _gp(nom, ["control1"], ["mic1", "mic2"])
    d1 = hinf.hinf_synthesis(gp1)
    sc = scaling._scale(gp1, hinf.OMEGA0)
    lower = norms.parrott_lower_bound(sc.blocks(), eig=sc.eig())
    assert lower <= d1.gamma_opt <= lower * (1 + 2e-3) and d1.gamma <= d1.gamma_design
    with pytest.raises(HinfInfeasibleError):        # 10 % below the optimum: rejected
        hinf.hinf_synthesis(gp1, gamma=0.9 * d1.gamma_opt)
    # more microphones cannot make the optimum worse than the collocated SISO design
    d_siso = hinf.hinf_synthesis(_gp(nom, "control1", "mic1"))
    assert d1.gamma_opt <= d_siso.gamma_opt * (1 + 2e-3)
