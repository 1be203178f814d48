"""H-infinity synthesis on textbook problems and COMPleib-like plants (issue 13).

References (the expected values come from these sources or from independent computations in
this file, never from the synthesis under test):

- Skogestad & Postlethwaite, *Multivariable Feedback Control* (Wiley), Example 2.11 (S/KS,
  gamma_opt = 1.37), Example 3.8 (MIMO S/KS with a RHP zero: 2.80, 2.92, 6.73 for the three
  weightings), Example 9.3 (Glover-McFarlane loop shaping, gamma_min = 2.34, epsilon_max = 0.43);
- McFarlane & Glover (1990): the optimal robust-stabilisation level of normalised coprime factors
  is ``sqrt(1 + rho(X Z))`` with X, Z the control and filter Riccati solutions (a closed form);
- the SLICOT SB10FD documentation example (its controller at gamma = 15, as in slycot's own
  tests);
- COMPleib (Leibfritz 2004) families AC, DIS, HE, NN, EB, JE: the data files are not available
  here, so :func:`acoustics_casadi.reference.textbook.compleib_like` builds regular plants of the
  same kinds (poles at s = 0, lightly damped modes, unstable modes), and gamma_opt is computed by
  the independent bisection :func:`_gamma_opt_by_definition` below.
"""

import warnings

import control
import numpy as np
import pytest
import slycot

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.reference import textbook
from acoustics_casadi.synthesis import hinf, norms, scaling
from acoustics_casadi.synthesis.assumptions import check_assumptions
from acoustics_casadi.synthesis.errors import AssumptionError
from acoustics_casadi.synthesis.generalized import GeneralizedPlant


def _ab13dd(A, B, C, D):
    n = A.shape[0]
    return slycot.ab13dd("C", "I", "S", "D", n, B.shape[1], C.shape[0], A, np.eye(n), B, C, D,
                         tol=1e-12)[0]


def _achieved(d):
    """AB13DD on the design's closed loop in physical units (independent of the synthesis'
    scaled, certified value)."""
    cl = d.closed_loop
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    return _ab13dd(*(np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D)))


def _gamma_opt_by_definition(gp, lo=1e-3, hi=1e4, rtol=1e-5):
    """gamma_opt by definition, independent of the package: gamma is feasible when SLICOT's
    SB10AD returns a controller at gamma whose closed loop is stable with an H-infinity norm
    (AB13DD) below gamma; geometric bisection."""
    n, m, p = gp.nx, gp.nw + gp.nu, gp.nz + gp.ny
    A, B, C, D = gp.A, gp.B, gp.C, gp.D

    def feasible(g):
        try:
            out = slycot.sb10ad(n, m, p, gp.nu, gp.ny, g, A, B, C, D, job=4)
        except slycot.exceptions.SlycotError:
            return False
        Ac, Bc, Cc, Dc = out[5:9]
        if np.max(np.linalg.eigvals(Ac).real) >= 0:
            return False
        return _ab13dd(Ac, Bc, Cc, Dc) < g

    assert feasible(hi) and not feasible(lo)
    while hi / lo > 1 + rtol:
        g = np.sqrt(lo * hi)
        lo, hi = (lo, g) if feasible(g) else (g, hi)
    return hi


def _check_default_design(gp, gamma_opt):
    """The default design: at most 1 % above gamma_opt (and not below it), its reported gamma
    equal to AB13DD's norm of the closed loop to 1e-6, one SB10FD call."""
    d = hinf.hinf_synthesis(gp)
    ach = _achieved(d)
    assert d.gamma == pytest.approx(ach, rel=1e-6)
    assert gamma_opt * (1 - 2e-3) <= ach <= 1.01 * gamma_opt
    assert d.gamma_certified and d.backoff is None
    assert d.n_solver_calls == 1 and d.n_slicot_calls <= 3
    return d


@pytest.mark.parametrize("name", ["SP2.11", "SP3.8-1", "SP3.8-2", "SP3.8-3", "SP9.3"])
def test_skogestad_postlethwaite_published_gamma(name):
    published, _source = textbook.PUBLISHED[name]
    builders = {"SP2.11": textbook.sp_2_11, "SP3.8-1": lambda: textbook.sp_3_8(0.25, 0.25),
                "SP3.8-2": lambda: textbook.sp_3_8(0.25, 25.0),
                "SP3.8-3": lambda: textbook.sp_3_8(25.0, 0.25), "SP9.3": textbook.sp_9_3}
    gp = builders[name]()
    ref = _gamma_opt_by_definition(gp, lo=0.5 * published, hi=2 * published)
    # the independent bisection agrees with the book to its last digit (S&P's 6.73 for design 3
    # is 0.1 % above the optimum 6.723 computed here and by control.hinfsyn)
    assert abs(ref - published) <= 0.01
    d = _check_default_design(gp, ref)
    assert abs(d.gamma_opt - published) <= 0.01
    assert d.gamma_lower < ref <= d.gamma_opt * (1 + 1e-5)


@pytest.mark.parametrize("G", ["sp9.3", "1/(s(s+1))"])
def test_glover_mcfarlane_closed_form(G):
    """Robust stabilisation with plants having a pole at s = 0: gamma_opt equals McFarlane &
    Glover's sqrt(1 + rho(XZ)) (1e-3), the design is within 1 % of it; S&P Ex. 9.3 gives
    epsilon_max = 1 / gamma_min = 0.43."""
    s = control.tf("s")
    Gs = textbook.sp_9_3_shaped() if G == "sp9.3" else 1 / (s * (s + 1))
    gp = textbook.glover_mcfarlane(Gs)
    exact = textbook.gm_gamma_opt(Gs)
    d = _check_default_design(gp, exact)
    assert d.gamma_opt == pytest.approx(exact, rel=1e-3)
    if G == "sp9.3":
        assert round(1 / exact, 2) == 0.43


def test_sb10fd_documentation_example():
    """The SLICOT SB10FD example at gamma = 15: our central controller (computed on the scaled,
    balanced plant and unscaled) has the documented transfer function and D matrix."""
    Ak = np.array([[-2.8043, 14.7367, 4.6658, 8.1596, 0.0848, 2.5290],
                   [4.6609, 3.2756, -3.5754, -2.8941, 0.2393, 8.2920],
                   [-15.3127, 23.5592, -7.1229, 2.7599, 5.9775, -2.0285],
                   [-22.0691, 16.4758, 12.5523, -16.3602, 4.4300, -3.3168],
                   [30.6789, -3.9026, -1.3868, 26.2357, -8.8267, 10.4860],
                   [-5.7429, 0.0577, 10.8216, -11.2275, 1.5074, -10.7244]])
    Bk = np.array([[-0.1581, -0.0793], [-0.9237, -0.5718], [0.7984, 0.6627], [0.1145, 0.1496],
                   [-0.6743, -0.2376], [0.0196, -0.7598]])
    Ck = np.array([[-0.2480, -0.1713, -0.0880, 0.1534, 0.5016, -0.0730],
                   [2.8810, -0.3658, 1.3007, 0.3945, 1.2244, 2.5690]])
    Dk = np.array([[0.0554, 0.1334], [-0.3195, 0.0333]])
    gp = textbook.sb10fd_example()
    d = hinf.hinf_synthesis(gp, gamma=15.0)
    w = np.array([0.0, 0.3, 1.0, 3.0, 10.0, 30.0])
    ours = d.controller(1j * w)
    doc = control.ss(Ak, Bk, Ck, Dk)(1j * w)
    np.testing.assert_allclose(ours, doc, rtol=2e-3, atol=2e-3 * np.max(np.abs(doc)))
    np.testing.assert_allclose(d.controller.D, Dk, atol=2e-4)
    assert _achieved(d) < 15.0
    _check_default_design(gp, _gamma_opt_by_definition(gp, lo=1.0, hi=15.0))


@pytest.mark.parametrize("family", ["AC", "DIS", "HE", "NN", "EB", "JE"])
def test_compleib_like_families(family):
    gp = textbook.compleib_like(family)
    _check_default_design(gp, _gamma_opt_by_definition(gp))


@pytest.mark.parametrize("family", ["AC", "JE"])
def test_pole_at_zero_same_gamma_as_shifted(family):
    """A pole exactly at s = 0 gives the gamma of the same plant with that pole at s = -1e-7
    (gamma_opt is continuous there), 1e-3; no LinAlgError from the bounds."""
    at0 = hinf.hinf_synthesis(textbook.compleib_like(family))
    near = hinf.hinf_synthesis(textbook.compleib_like(family, shift_zero_pole=1e-7))
    assert at0.gamma_opt == pytest.approx(near.gamma_opt, rel=1e-3)
    assert at0.gamma == pytest.approx(near.gamma, rel=1e-3)


def test_parrott_bound_with_poles_on_the_axis():
    """G = 1/(s(s+1)) (pole at s = 0, sampled there by the grid): the Parrott bound is finite
    and below the exact optimum (a lower bound)."""
    s = control.tf("s")
    G = 1 / (s * (s + 1))
    gp = textbook.glover_mcfarlane(G)
    sc = scaling._scale(gp, 1.0)
    lb = norms.parrott_lower_bound(sc.blocks())
    assert np.isfinite(lb) and 1.0 <= lb <= textbook.gm_gamma_opt(G)


@pytest.mark.parametrize("name", ["SP3.8-1", "AC-like", "HE-like", "EB-like", "SP9.3"])
def test_badly_scaled_copy_same_gamma(name):
    """States scaled by diag(logspace(-6, 6)): the assumption checks pass and the synthesis gives
    the gamma of the well-scaled original (1e-3)."""
    gp = textbook.all_problems()[name]
    bad = textbook.badly_scaled(gp)
    assert check_assumptions(bad)
    d0, d1 = hinf.hinf_synthesis(gp), hinf.hinf_synthesis(bad)
    assert d1.gamma_opt == pytest.approx(d0.gamma_opt, rel=1e-3)
    assert d1.gamma == pytest.approx(d0.gamma, rel=1e-3)
    assert _achieved(d1) == pytest.approx(d1.gamma, rel=1e-6)


def test_gamma_hint_narrows_the_search():
    """A hint just above the optimum: fewer Riccati tests, the same gamma (1e-3)."""
    gp = textbook.sp_3_8(25.0, 0.25)
    d0 = hinf.hinf_synthesis(gp)
    d1 = hinf.hinf_synthesis(gp, gamma_hint=1.0005 * d0.gamma_opt)
    assert d1.n_riccati_tests < d0.n_riccati_tests
    assert d1.gamma == pytest.approx(d0.gamma, rel=1e-3)


def test_conditioning_safeguard_backs_off_and_says_so(monkeypatch):
    """With a stricter pole-ratio limit the design at 1.01 gamma_opt counts as ill-conditioned:
    it backs off to a larger gamma, warns, and records why."""
    gp = textbook.sp_2_11()
    d0 = hinf.hinf_synthesis(gp)
    fast = np.max(np.abs(np.linalg.eigvals(d0.controller.A))) / np.max(np.abs(
        np.linalg.eigvals(gp.A)))
    monkeypatch.setattr(hinf, "POLE_RATIO_MAX", 0.9 * fast)
    with pytest.warns(RuntimeWarning, match="backed off"):
        d1 = hinf.hinf_synthesis(gp)
    assert d1.backoff and "pole" in d1.backoff
    assert d1.gamma_design > d0.gamma_design and d1.suboptimal > 1.01
    assert _achieved(d1) == pytest.approx(d1.gamma, rel=1e-6)


def test_advice_follows_the_plant():
    """A plant from a state space gets generic advice; the room model's acoustic advice
    (microphones, sources) is not given for it."""
    gp = textbook.sp_2_11()
    gp.D21[:] = 0.0
    with pytest.raises(AssumptionError) as e:
        check_assumptions(gp)
    msg = str(e.value)
    assert "(A2) D21" in msg and "microphone" not in msg and "w1" not in msg
    assert gp.plant is None  # a plant from a state space, not from a room


def test_lightly_damped_mode_not_excited_is_not_an_axis_zero():
    """A mode with zeta = 1e-9 that w does not excite is stable: (A4) holds; with zeta = 0 the
    zero is on the axis and (A4) fails."""
    def plant(zeta):
        w = 3.0
        A = np.array([[-1.0, 0, 0], [0, 0, w], [0, -w, -2 * zeta * w]])
        B1 = np.array([[1.0, 0], [0, 0], [0, 0]])            # w excites state 0 only
        B2 = np.array([[1.0], [0.0], [1.0]])
        C1 = np.array([[1.0, 1, 1], [0, 0, 0]])
        C2 = np.array([[1.0, 1, 0]])
        D12 = np.array([[0.0], [1.0]])
        D21 = np.array([[0.0, 1.0]])
        P = control.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]),
                       np.block([[np.zeros((2, 2)), D12], [D21, np.zeros((1, 1))]]))
        return GeneralizedPlant.from_statespace(P, 1, 1)

    assert check_assumptions(plant(1e-9))
    with pytest.raises(AssumptionError, match=r"\(A4\)"):
        check_assumptions(plant(0.0))


def test_mixed_sensitivity_with_an_integrator_is_refused_clearly():
    """S/KS for G = 1/(s(s+1)) (w = r enters y only, so the plant's integrator is not excited
    by w: a zero of P21 at s = 0, assumption A4 fails; SLICOT agrees, INFO = 2). The checks name
    it; without them SLICOT's INFO comes back translated; never a raw LinAlgError. (The
    Glover-McFarlane formulation of the same plant is regular: test_glover_mcfarlane_closed_form.)"""
    s = control.tf("s")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        P = control.augw(1 / (s * (s + 1)), (s / 1.5 + 1) / (s + 1e-4), control.tf(1, 1))
    gp = GeneralizedPlant.from_statespace(P, 1, 1)
    with pytest.raises(AssumptionError, match=r"\(A4\).*s = 0"):
        hinf.hinf_synthesis(gp)
    with pytest.raises(NumericalError, match="INFO = 2"):
        hinf.hinf_synthesis(gp, check_assumptions=False)
