"""H-infinity synthesis: published example, Riccati residuals, achieved norm, errors."""

import functools
import warnings

import control
import numpy as np
import pytest
import slycot

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis import generalized as plant, hinf, scaling, weights
from acoustics_casadi.synthesis.errors import AssumptionError, HinfInfeasibleError
from acoustics_casadi.synthesis.generalized import GeneralizedPlant

RHO, C = 1.21, 340.0
SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}
WA = weights.chebyshev1_highpass(3, 380.0, 0.5)
WS = weights.butterworth_lowpass(2, 500.0)
BLOCKS = ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21")


@functools.lru_cache(maxsize=None)
def _paper_nominal():
    fem = AcousticFEM(Mesh.rectangle(1.40, 1.17, 24, 20), c=C, rho=RHO, sources=SOURCES,
                      sensors=SENSORS)
    return modal_model(fem, 7, zeta=0.01)


@functools.lru_cache(maxsize=None)
def _paper_design(alpha):
    nominal = modal_plant(_paper_nominal(), controls="control", sensors="mic")
    gp = plant.generalized_plant(nominal, (WA, WS), alpha)
    return gp, hinf.hinf_synthesis(gp)


def _skogestad_plant():
    """Skogestad & Postlethwaite, Multivariable Feedback Control (2nd ed. 2005), Example 2.11:
    G = 200/((10s+1)(0.05s+1)^2), W_P = (s/M + w_B)/(s + w_B A), M = 1.5, w_B = 10, A = 1e-4,
    W_u = 1; S/KS mixed sensitivity, published optimal gamma = 1.37."""
    s = control.tf([1, 0], 1)
    g = 200 / (10 * s + 1) / (0.05 * s + 1) ** 2
    wp = (s / 1.5 + 10) / (s + 10 * 1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        P = control.augw(g, wp, control.tf(1, 1))
    return GeneralizedPlant.from_statespace(P, nmeas=1, ncon=1)


def _sweep_norm(cl, f_hz):
    """Dense frequency sweep of sigma_max of the closed loop, by its eigendecomposition
    G(jw) = C V diag(1/(jw - lam)) V^-1 B + D (independent of the Hamiltonian norm)."""
    lam, V = np.linalg.eig(cl.A)
    CV, VB = cl.C @ V, np.linalg.solve(V, cl.B)
    w = 2 * np.pi * np.asarray(f_hz)
    G = (CV[None, :, :] * (1.0 / (1j * w[:, None] - lam[None, :]))[:, None, :]) @ VB + cl.D
    return np.linalg.svd(G, compute_uv=False)[:, 0].max()


def test_skogestad_example_2_11_gamma():
    """gamma_opt = 1.37 to the published digits (S&P Example 2.11)."""
    gp = _skogestad_plant()
    d = hinf.hinf_synthesis(gp, omega0=1.0, rtol=1e-4, suboptimal=1.0)
    assert round(d.gamma_opt, 2) == 1.37
    assert d.gamma == pytest.approx(d.gamma_opt, rel=1e-3)
    assert np.all(d.closed_loop_poles.real < 0)


def test_bisection_brackets_the_riccati_optimum():
    """Independent of SLICOT: the Riccati conditions (Zhou-Doyle-Glover Thm 17.1) hold 1 %
    above the bisection's gamma_opt and fail 1 % below it."""
    gp = _skogestad_plant()
    d = hinf.hinf_synthesis(gp, omega0=1.0, rtol=1e-4, suboptimal=1.0)
    blocks = [getattr(gp, k) for k in BLOCKS]
    assert hinf.riccati_solutions(*blocks, 1.01 * d.gamma_opt).feasible
    assert not hinf.riccati_solutions(*blocks, 0.99 * d.gamma_opt).feasible


def test_riccati_residuals_small_paper_plant():
    gp, d = _paper_design(0.5)
    sc = scaling._scale(gp, hinf.OMEGA0)
    r = hinf.riccati_solutions(*sc.blocks(), d.gamma_design)
    assert r.feasible
    assert r.res_X < 1e-12 and r.res_Y < 1e-12
    assert np.linalg.eigvalsh(r.X)[0] > -1e-9 * np.linalg.norm(r.X)
    assert r.rho < 1.0


def test_riccati_residual_small_skogestad():
    gp = _skogestad_plant()
    r = hinf.riccati_solutions(*[getattr(gp, k) for k in BLOCKS], 1.5)
    assert r.feasible and r.res_X < 1e-12


def test_hinf_norm_of_oscillator_is_analytic():
    """||1/(s^2 + 2 zeta w s + w^2)||_inf = 1/(2 zeta sqrt(1 - zeta^2) w^2) (resonance peak)."""
    for w, z in ((900.0, 0.01), (3.0, 0.3)):
        sys = control.ss(control.tf(1, [1, 2 * z * w, w * w]))
        got = hinf.hinf_norm(sys, rtol=1e-9)
        assert got == pytest.approx(1 / (2 * z * np.sqrt(1 - z * z) * w * w), rel=1e-8)
    assert hinf.hinf_norm(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]])) == np.inf


@pytest.mark.parametrize("alpha", [0.1, 0.5, 5.0])
def test_paper_designs_gamma_below_one_and_achieved(alpha):
    """Paper case, 7 modes: gamma < 1, closed loop stable, and the reported gamma is the
    achieved closed-loop norm: equal (1 %) to a dense frequency sweep through the resonances and
    at most the design gamma."""
    gp, d = _paper_design(alpha)
    assert d.order == 45 and d.alpha == alpha
    assert np.all(d.closed_loop_poles.real < 0)
    assert d.gamma < 1.0
    assert d.gamma <= d.gamma_design * (1 + 1e-6)
    assert d.gamma_opt <= d.gamma_design
    # sweep: 0..5 kHz plus 2000 points around each closed-loop pole frequency
    fp = np.abs(d.closed_loop_poles.imag) / (2 * np.pi)
    fp = fp[(fp > 1) & (fp < 5000)]
    f = np.concatenate([np.linspace(0, 5000, 5001),
                        (fp[:, None] * (1 + np.linspace(-0.05, 0.05, 201))).ravel()])
    sweep = _sweep_norm(d.closed_loop, f)
    assert sweep <= d.gamma * (1 + 1e-6)
    assert sweep == pytest.approx(d.gamma, rel=1e-2)
    # certified: AB13DD on the physical closed loop (time-scaled) agrees to 1e-6, and so does the
    # synthesis' own frequency sweep (a lower bound) with the certified value
    cl = d.closed_loop
    n = cl.nstates
    ab = slycot.ab13dd("C", "I", "S", "D", n, cl.ninputs, cl.noutputs, cl.A / hinf.OMEGA0,
                       np.eye(n), cl.B / hinf.OMEGA0, cl.C, cl.D, tol=1e-12)[0]
    assert d.gamma == pytest.approx(ab, rel=1e-6)
    assert d.gamma_certified and d.gamma_sweep == pytest.approx(d.gamma, rel=1e-6)
    assert d.n_solver_calls == 1


def test_controller_sign_convention_u_equals_K_y():
    """u = K y: positive feedback of the nominal plant (control -> mic) with K is stable and
    its poles are those of the generalized-plant closed loop minus the weight states."""
    gp, d = _paper_design(0.5)
    P = modal_plant(_paper_nominal(), controls="control", sensors="mic").to_statespace(
        inputs=("control",), outputs=("sensor",))
    assert (P.ninputs, P.noutputs) == (1, 1)
    cl = control.feedback(P, d.controller, sign=+1)
    p = np.sort_complex(np.linalg.eigvals(cl.A))
    assert np.all(p.real < 0)
    # every pole of the loop is a pole of the generalized closed loop (weights add their own)
    allp = d.closed_loop_poles
    dist = np.min(np.abs(p[:, None] - allp[None, :]), axis=1) / np.maximum(1, np.abs(p))
    assert np.max(dist) < 1e-6
    cl_neg = control.feedback(P, d.controller, sign=-1)
    assert not np.allclose(np.sort_complex(np.linalg.eigvals(cl_neg.A)), p)


def test_gamma_range_infeasible_reports_best_gamma():
    gp, d = _paper_design(0.5)
    with pytest.raises(HinfInfeasibleError, match="no controller reaches") as e:
        hinf.hinf_synthesis(gp, gamma_range=(1e-6 * d.gamma_opt, 2e-6 * d.gamma_opt))
    assert e.value.best_gamma >= d.gamma_opt


def test_fixed_gamma_infeasible_and_gamma_max():
    gp, d = _paper_design(0.5)
    with pytest.raises(HinfInfeasibleError, match="infeasible"):
        hinf.hinf_synthesis(gp, gamma=0.5 * d.gamma_opt)
    with pytest.raises(HinfInfeasibleError, match="lower alpha|Lower alpha"):
        hinf.hinf_synthesis(gp, gamma_max=0.5 * d.gamma_opt)
    d2 = hinf.hinf_synthesis(gp, gamma=2 * d.gamma_opt)
    assert d2.gamma <= 2 * d.gamma_opt


def test_slicot_info_is_translated():
    """A plant with a noise-free measurement (D21 = 0) sent to SLICOT without the checks: the
    SLICOT INFO code comes back in plain words; with the checks, (A2) names the problem first."""
    gp = _skogestad_plant()
    gp.D21[:] = 0.0
    with pytest.raises(NumericalError, match=r"INFO = 2: P21 has a zero on the imaginary axis"):
        hinf.hinf_synthesis(gp, check_assumptions=False, gamma=2.0, omega0=1.0)
    with pytest.raises(AssumptionError, match=r"\(A2\) D21"):
        hinf.hinf_synthesis(gp, gamma=2.0, omega0=1.0)


def test_bad_options():
    gp, _ = _paper_design(0.5)
    for kw in ({"rtol": 0.0}, {"suboptimal": 0.9}, {"omega0": -1.0}, {"verify": "riccati"},
               {"rtol": "1e-3"}, {"gamma_hint": -1.0}):
        with pytest.raises(ValueError):
            hinf.hinf_synthesis(gp, **kw)


def test_default_design_within_one_percent_of_optimum():
    """Paper plant, default suboptimal: the design gamma is at most 1 % above the proven lower
    end of the bracket (so at most 1 % above gamma_opt), the achieved norm below it."""
    gp, d = _paper_design(0.25)
    assert d.gamma_lower < d.gamma_opt <= d.gamma_lower * (1 + 1e-3)
    assert d.gamma_design <= 1.01 * d.gamma_lower * (1 + 1e-12)
    assert d.gamma <= d.gamma_design and d.backoff is None


def test_closed_loop_lft_matches_feedback_interconnection():
    """The one LFT (closed_loop) equals python-control's interconnection of the plant with
    u = K y: the transfer w -> z at several frequencies."""
    gp = _skogestad_plant()
    K = control.ss([[-2.0]], [[1.0]], [[-3.0]], [[-0.5]])
    cl = hinf.closed_loop(gp, K)
    P = gp.sys
    nw, nz = gp.nw, gp.nz
    Kc = control.ss(K.A, K.B, K.C, K.D, inputs=["y"], outputs=["u"])
    Pn = control.ss(P.A, P.B, P.C, P.D, inputs=[f"w{i}" for i in range(nw)] + ["u"],
                    outputs=[f"z{i}" for i in range(nz)] + ["y"])
    ref = control.interconnect([Pn, Kc], inplist=[f"w{i}" for i in range(nw)],
                               outlist=[f"z{i}" for i in range(nz)])
    s = 1j * np.array([0.0, 0.1, 1.0, 10.0])
    np.testing.assert_allclose(cl(s), ref(s), rtol=1e-10, atol=1e-12)


def test_verify_sweep_is_the_uncertified_lower_bound():
    """verify="sweep": the same design, its norm from the frequency sweep alone (not certified),
    at most the certified value and equal to it to 1e-6 on the lightly damped paper loop."""
    gp, d = _paper_design(0.5)
    d2 = hinf.hinf_synthesis(gp, verify="sweep")
    assert not d2.gamma_certified and d.gamma_certified
    assert d2.gamma_design == pytest.approx(d.gamma_design, rel=1e-12)
    assert d2.gamma <= d.gamma * (1 + 1e-9)
    assert d2.gamma == pytest.approx(d.gamma, rel=1e-6)
