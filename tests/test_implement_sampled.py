"""The sampled loop: exact sampling of the room, the latency's wiring, the cross-check against a
continuous simulation with the discrete controller, and the paper target at fs = 4 kHz."""

import re

import numpy as np
import pytest

from paper_case import paper_truth
from test_implement_case import (FS, paper_continuous, paper_gp, paper_implementation,
                                 paper_route_a, paper_truth_plant)

from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid, spectrum_metrics,
                                               to_db)
from acoustics_casadi.analysis.timeresponse import impulse_energy
from acoustics_casadi.implement import discretise as dis, sampled as S
from acoustics_casadi.implement.design import implement_controller
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.implement.reduce import balanced_truncation
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.plant.signals import Signal


def test_open_room_samples_are_the_continuous_energy():
    tr = paper_truth_plant()
    ol = S.sampled_open_loop(tr, FS)
    t, E = S.sampled_energy(ol, 801)
    ref = impulse_energy(open_loop(tr), duration_s=t[-1], n_samples=801, reltol=1e-12)
    np.testing.assert_allclose(ref.t, t, rtol=1e-12)
    np.testing.assert_allclose(E, ref.energy, rtol=1e-7, atol=1e-9 * E.max())


def test_open_room_spectrum_approaches_the_continuous_one():
    """The impulse-invariant spectrum T X(e^{jwT}) equals G(jw) up to aliasing: at fs = 16 kHz
    the aliases of the modes below 1 kHz are far away."""
    tr = paper_truth_plant()
    f = np.linspace(20, 900, 500)
    cont = to_db(energy_spectrum(open_loop(tr), f))
    samp = to_db(S.sampled_spectrum(S.sampled_open_loop(tr, 16000.0), f))
    assert np.max(np.abs(samp - cont)) < 0.1


def test_latency_wiring_gain_controller():
    """A one-mode room with a pure gain g and d samples of delay: the loop's poles are the roots
    of z^d det(zI - Phi) - g C_y adj(zI - Phi) Gamma."""
    w, zeta = 2 * np.pi * 120, 0.01
    A = np.array([[0.0, w], [-w, -2 * zeta * w]])
    B = np.array([[0.0, 0.0], [1.0, 0.8]])
    room = Plant(A=A, B=B, C=np.vstack([[0.0, 1.2], np.eye(2)]), D=np.zeros((3, 2)),
                 inputs=(Signal("primary", "disturbance", "1/s"), Signal("control", "control", "1/s")),
                 outputs=(Signal("mic", ("sensor", "pressure"), "Pa"),
                          Signal("e0", "energy", "sqrt(J)"), Signal("e1", "energy", "sqrt(J)")),
                 modal_frequencies_hz=np.array([120.0] * 8), noise_states=slice(0, 2))
    g = -150.0
    for d in (0, 1, 3):
        K = DiscreteSystem(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                               np.array([[g]]), 1 / FS)
        lp = S.sampled_loop(room, K, d)
        Phi, Gam = dis.zoh(A, B[:, [1]], 1 / FS)
        Cy = np.array([0.0, 1.2])
        det = np.poly(Phi)
        adj = [[np.array([1, -Phi[1, 1]]), np.array([Phi[0, 1]])],
               [np.array([Phi[1, 0]]), np.array([1, -Phi[0, 0]])]]
        num = np.zeros(2)
        for i in range(2):
            for j in range(2):
                num = np.polyadd(num, Cy[i] * adj[i][j] * Gam[j, 0])
        char = np.polysub(np.concatenate([det, np.zeros(d)]), g * num)
        np.testing.assert_allclose(np.sort_complex(lp.poles()), np.sort_complex(np.roots(char)),
                                   atol=1e-10)


def _order16_discrete():
    _, design = paper_route_a(1)
    return dis.c2d_tustin(balanced_truncation(design.controller, 16), 1 / FS,
                          float(paper_truth().frequencies_hz[0]))


@pytest.mark.parametrize("d", [0, 2])
def test_sampled_loop_against_continuous_room(d):
    """The matrix-exponential loop against CVODES integrating the room between samples with the
    discrete controller's held output: 80 samples (20 ms) of the impulse response."""
    lp = S.sampled_loop(paper_truth_plant(), _order16_discrete(), d)
    xs = S.simulate_continuous(lp, 80)
    X = np.empty_like(xs)
    x = lp.x0.copy()
    for k in range(80):
        X[:, k] = x[:lp.n_plant]
        x = lp.A @ x
    assert np.abs(xs - X).max() <= 1e-7 * np.abs(X).max()


def _continuous_metrics():
    tr = paper_truth_plant()
    ol, cl = open_loop(tr), close_loop(tr, paper_continuous().controller)
    f = frequency_grid(1000.0, 4000, [ol.poles(), cl.poles()])
    return spectrum_metrics(f, to_db(energy_spectrum(ol, f)), to_db(energy_spectrum(cl, f)),
                            tr.modal_frequencies_hz, ol, cl)


def test_paper_target_4khz_latency1_order16():
    """Issue 9's target: paper2d at fs = 4 kHz, latency 1 sample, order <= 16: the sampled loop
    with the 51-mode truth model is stable, within 1 dB of the continuous alpha = 0.5 design at
    mode 1 (and >= 13 dB; the paper's ~13 dB) and within +1 dB of it above mode 8."""
    cont = _continuous_metrics()
    assert 13.5 < cont.reduction_db_at_mode1 < 14.5          # 14.1 dB (models/paper2d.toml)
    impl = paper_implementation(16, 1)
    m = impl.metrics
    assert impl.controller.order <= 16
    assert m.stable_with_truth and m.spectral_radius < 1
    assert np.max(np.abs(np.linalg.eigvals(impl.controller.A))) < 1
    assert m.reduction_db_at_mode1 >= 13.0
    assert m.reduction_db_at_mode1 >= cont.reduction_db_at_mode1 - 1.0
    assert m.max_increase_db_residual <= cont.max_increase_db_residual + 1.0
    assert impl.sos_check.max_dev_float32_db < 0.1 and impl.sos_check.max_dev_ss_db < 0.1


def test_unstable_order_names_the_lowest_stable_order():
    with pytest.raises(ImplementError, match="lowest stable order found is") as exc:
        implement_controller(paper_gp(), paper_truth_plant(), FS, 1, order=2)
    low = int(re.search(r"lowest stable order found is (\d+)", str(exc.value)).group(1))
    _, design = paper_route_a(1)
    f1 = float(paper_truth().frequencies_hz[0])

    def stable(r):
        Kd = dis.c2d_tustin(balanced_truncation(design.controller, r), 1 / FS, f1)
        return S.sampled_loop(paper_truth_plant(), Kd, 1).stable
    assert stable(low) and not stable(2) and all(not stable(r) for r in range(1, low))


@pytest.mark.parametrize("n", [7, 12])
def test_sampled_band_metrics_follow_the_nominal_mode_count(n):
    """The sampled loop's residual band starts at truth mode n + 1 and ends at f_max, its
    controlled band ends at truth mode n times 1 + 3 zeta: recomputed from its own spectra."""
    tr = paper_truth_plant()
    lp = S.sampled_loop(tr, paper_implementation(16, 1).controller, 1)
    m, (f, od, cd, _, _) = S.sampled_metrics(tr, lp, f_max_hz=1000.0, n_points=2000, zeta=0.01,
                                             with_spectra=True, n_controlled=n)
    fr = tr.modal_frequencies_hz
    hi = (f >= fr[n]) & (f <= 1000.0)
    lo = f <= fr[n - 1] * 1.03
    assert m.max_increase_db_residual == pytest.approx(np.max(cd[hi] - od[hi]), abs=1e-12)
    assert m.max_increase_hz_residual == f[hi][np.argmax(cd[hi] - od[hi])]
    assert m.max_reduction_db_controlled == pytest.approx(np.max(od[lo] - cd[lo]), abs=1e-12)
