"""The cheaper numerical pieces of the H-infinity synthesis against independent recomputations.

Each piece replaced a slower one (SVD-based projections, numpy wrappers, SB10AD, bisection); the
tests compare it with the textbook definition computed here with plain numpy / SLICOT:

- Parrott's bound (Parrott 1978; Zhou, Doyle & Glover, *Robust and Optimal Control*, Thm 2.22):
  ``||(I - P12 P12^+) P11||`` and ``||P11 (I - P21^+ P21)||`` by pseudo-inverses;
- ``sigma_max`` from the Gram matrix against the SVD;
- the lower LFT ``P11 + P12 K (I - P22 K)^-1 P21`` pointwise, with ``D22 != 0``;
- SB10FD's central controller against SB10AD's (``job=4``) on the original plant;
- the gamma search's bracket against a plain bisection of the Riccati conditions
  (Zhou, Doyle & Glover, Sec. 17.1);
- the ``rho`` window: X and Y do not increase with gamma (ZDG Sec. 16.9, Lemma 16.21 for
  ``D11 = 0``), so ``rho(X Y)`` does not either, and ``gamma sqrt(rho(X(gamma) Y(gamma)))`` is a
  lower bound of gamma_opt at every feasible gamma.
"""

import warnings

import control
import numpy as np
import pytest
import slycot
from slycot.exceptions import SlycotArithmeticError

from acoustics_casadi.reference import textbook
from acoustics_casadi.synthesis import central, certified, gamma_search, hinf, norms, scaling
from acoustics_casadi.synthesis.central import Solver, lower_lft
from acoustics_casadi.synthesis.riccati import RiccatiTest

RNG = np.random.default_rng(20261216)
D11_ZERO = ["AC-like", "DIS-like", "HE-like", "NN-like", "EB-like", "JE-like"]


def _cplx(*shape):
    return RNG.standard_normal(shape) + 1j * RNG.standard_normal(shape)


def _parrott_by_pinv(G, nz, nw):
    """The two Parrott projections at every sample by numpy's pseudo-inverse and SVD."""
    out = 0.0
    for Gk in G:
        P11, P12, P21 = Gk[:nz, :nw], Gk[:nz, nw:], Gk[nz:, :nw]
        M1 = P11 - P12 @ np.linalg.pinv(P12) @ P11
        M2 = P11 - P11 @ np.linalg.pinv(P21) @ P21
        out = max(out, np.linalg.svd(M1, compute_uv=False)[0],
                  np.linalg.svd(M2, compute_uv=False)[0])
    return out


@pytest.mark.parametrize("nz, nw, nu, ny", [(3, 2, 1, 1), (4, 3, 2, 2), (5, 4, 2, 3), (2, 2, 1, 1)])
def test_parrott_projections_equal_the_pseudo_inverse_formula(nz, nw, nu, ny):
    G = _cplx(7, nz + ny, nw + nu)
    assert norms._parrott(G, nz, nw) == pytest.approx(_parrott_by_pinv(G, nz, nw), rel=1e-12)


def test_parrott_projection_with_rank_deficient_p12_stays_a_lower_bound():
    """P12 of rank 1 with 2 columns: the QR basis spans a larger space than the range, the value
    is at most the pseudo-inverse one (still a valid bound) and at least 0."""
    G = _cplx(5, 5, 5)                      # nz = 4, ny = 1, nw = 3, nu = 2
    G[:, :4, 4] = 2.0 * G[:, :4, 3]         # the two control columns of P12 parallel
    ours, ref = norms._parrott(G, 4, 3), _parrott_by_pinv(G, 4, 3)
    assert 0.0 <= ours <= ref * (1 + 1e-12)


@pytest.mark.parametrize("p, m", [(1, 4), (4, 1), (2, 2), (5, 2), (3, 3), (4, 6)])
def test_sigma_max_from_gram_equals_svd(p, m):
    M = _cplx(9, p, m)
    M[0] *= 1e-8                            # a small sample: relative accuracy is kept
    ref = np.linalg.svd(M, compute_uv=False)[:, 0]
    np.testing.assert_allclose(norms._sigma_max(M), ref, rtol=1e-12)


def test_lower_lft_with_d22_equals_the_pointwise_formula():
    """Closed loop of a plant with D22 != 0 and a dynamic controller: F_l(P, K)(s) =
    P11 + P12 K (I - P22 K)^-1 P21 at several frequencies."""
    n, nw, nu, nz, ny, nk = 4, 2, 2, 3, 2, 3
    A = RNG.standard_normal((n, n)) - 3 * np.eye(n)
    B = RNG.standard_normal((n, nw + nu))
    C = RNG.standard_normal((nz + ny, n))
    D = 0.3 * RNG.standard_normal((nz + ny, nw + nu))
    gp = hinf.GeneralizedPlant.from_statespace(control.ss(A, B, C, D), ny, nu)
    Ak = RNG.standard_normal((nk, nk)) - 2 * np.eye(nk)
    Bk, Ck, Dk = (RNG.standard_normal(s) for s in ((nk, ny), (nu, nk), (nu, ny)))
    Acl, Bcl, Ccl, Dcl = lower_lft(gp, Ak, Bk, Ck, Dk)
    for s in 1j * np.array([0.0, 0.3, 2.0, 10.0]):
        P = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
        K = Ck @ np.linalg.solve(s * np.eye(nk) - Ak, Bk) + Dk
        P11, P12, P21, P22 = P[:nz, :nw], P[:nz, nw:], P[nz:, :nw], P[nz:, nw:]
        ref = P11 + P12 @ K @ np.linalg.solve(np.eye(ny) - P22 @ K, P21)
        got = Ccl @ np.linalg.solve(s * np.eye(n + nk) - Acl, Bcl) + Dcl
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["SP2.11", "SP3.8-1", "SP9.3", "AC-like", "JE-like"])
def test_sb10fd_design_equals_sb10ad_on_the_original_plant(name):
    """The default design (SB10FD on the scaled plant, unscaled) is SB10AD's central controller
    (job=4) computed on the original plant at the same gamma: the same transfer function."""
    gp = textbook.all_problems()[name]
    d = hinf.hinf_synthesis(gp)
    n, m, p = gp.nx, gp.nw + gp.nu, gp.nz + gp.ny
    Ak, Bk, Ck, Dk = slycot.sb10ad(n, m, p, gp.nu, gp.ny, d.gamma_design, gp.A, gp.B, gp.C, gp.D,
                                   job=4)[1:5]
    w = np.max(np.abs(np.linalg.eigvals(gp.A))) * np.array([0.0, 1e-3, 0.01, 0.1, 1.0, 10.0])
    ref = control.ss(Ak, Bk, Ck, Dk)(1j * w)
    np.testing.assert_allclose(d.controller(1j * w), ref, rtol=1e-6,
                               atol=1e-6 * np.max(np.abs(ref)))


def test_sb10ad_decides_when_sb10fd_refuses(monkeypatch):
    """SB10FD reporting 'gamma too small' at a gamma the Riccati test accepted: SB10AD is asked
    (one more SLICOT call) and the design is the same."""
    gp = textbook.sp_3_8(0.25, 0.25)
    d0 = hinf.hinf_synthesis(gp)

    def refuse(*args, **kwargs):
        raise SlycotArithmeticError("gamma too small", 6)

    monkeypatch.setattr(central.slycot, "sb10fd", refuse)
    d1 = hinf.hinf_synthesis(gp)
    assert d1.n_solver_calls == 2 and d1.n_slicot_calls == d0.n_slicot_calls + 1
    assert d1.gamma == pytest.approx(d0.gamma, rel=1e-9)


def _riccati_bisection(test, lo, hi, rtol=1e-8):
    while hi / lo > 1 + rtol:
        g = np.sqrt(lo * hi)
        lo, hi = (lo, g) if test(g).feasible else (g, hi)
    return hi


def _scaled(name):
    gp = textbook.all_problems()[name]
    return gp, scaling._scale(gp, scaling.default_omega0(gp))


@pytest.mark.parametrize("name", sorted(textbook.all_problems()))
def test_search_bracket_holds_the_bisection_optimum(name):
    """The search's bracket: feasible above, below either tested infeasible or Parrott's bound
    (proven; there the test may pass within its tolerance when the bound is tight), at most
    rtol wide, and holding gamma_opt of a plain bisection of the same Riccati conditions."""
    gp, sc = _scaled(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        solver = Solver(sc, gp.ny, gp.nu)
        lo, hi = gamma_search.search(solver, sc, 1e-3)
    test = RiccatiTest(sc.blocks())
    assert test(hi).feasible and hi / lo <= 1 + 1e-3 + 1e-12
    assert not test(lo).feasible or lo == norms.parrott_lower_bound(sc.blocks(), eig=sc.eig())
    ref = _riccati_bisection(test, 1e-3 * lo, 1e3 * hi)
    assert lo <= ref * (1 + 1e-6) and ref <= hi * (1 + 1e-8)


@pytest.mark.parametrize("name", D11_ZERO)
def test_rho_window_bounds_gamma_opt(name):
    """D11 = 0: at feasible gamma, gamma sqrt(rho) <= gamma_opt (X, Y and rho(XY) do not decrease
    as gamma decreases); where only rho(XY) < gamma^2 fails, gamma sqrt(rho) is feasible."""
    gp, sc = _scaled(name)
    test = RiccatiTest(sc.blocks())
    assert not np.any(sc.blocks()[5])
    g_opt = _riccati_bisection(test, 1e-3, 1e4)
    for f in (1.001, 1.01, 1.1, 2.0, 10.0):
        r = test(f * g_opt)
        assert r.feasible and f * g_opt * np.sqrt(r.rho) <= g_opt * (1 + 1e-6)
    for f in np.linspace(0.5, 0.999, 12):
        r = test(f * g_opt)
        if r.failed == "rho":
            assert test(f * g_opt * np.sqrt(r.rho) * (1 + 1e-9)).feasible


def test_secant_root_of_a_linear_margin_is_exact():
    """The secant through the two smallest |margin| of a linear margin hits its zero (two points
    on one side, so no interpolation through three)."""
    pts = [(x, {"X": 3.0 * (x - 0.1)}) for x in (0.5, 0.3, 2.0)]
    assert gamma_search._secant(pts, "X", -1.0, 2.0) == pytest.approx(0.1, abs=1e-14)
    assert gamma_search._secant(pts, "X", 0.2, 2.0) is None          # the root outside (a, b)
    assert gamma_search._secant(pts[:1], "X", -1.0, 2.0) is None
    # three points straddling the zero: inverse quadratic interpolation, exact when x is a
    # quadratic in the margin
    fs = (-0.2, 0.1, 0.3, 2.0)
    pts = [(0.1 + 0.5 * f + 0.3 * f * f, {"rho": f}) for f in fs]
    assert gamma_search._secant(pts, "rho", -1.0, 2.0) == pytest.approx(0.1, abs=1e-14)


def test_certified_norm_sweep_is_a_lower_bound_on_both_paths():
    """An oscillator with a known peak: AB13DD's value certified; the cross-check sweep (one
    coarse evaluation with the Hamiltonian test, a refined sweep without it) is a lower bound."""
    w, z = 3.0, 0.02
    sys = control.ss(control.tf([1.0], [1.0, 2 * z * w, w * w]))
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    exact = 1.0 / (2 * z * np.sqrt(1 - z * z) * w * w)
    for max_states in (60, 0):
        c = certified.certified_norm(A, B, C, D, rtol=1e-8, hamiltonian_max_states=max_states)
        assert c.method == "ab13dd" and c.certified
        assert c.value == pytest.approx(exact, rel=1e-8)
        assert c.sweep <= c.value * (1 + 1e-8) and c.sweep >= c.value * (1 - 1e-8)


class _MisleadingSolver:
    """Feasible exactly from ``g_star`` on, with margins that put the rho window away from it
    (what a plant with D11 != 0 could do): every feasible test claims ``rho`` just below 1."""

    def __init__(self, g_star):
        self.g_star, self.points, self.margin, self.tests = g_star, [], None, 0

    def feasible(self, g):
        self.tests += 1
        ok = g >= self.g_star
        self.margin = {"rho": 0.002, "failed": None} if ok else {"rho": -5.0, "failed": "rho"}
        self.points.append((np.log(g), self.margin))
        return ok


def test_refine_converges_where_the_rho_window_is_wrong():
    """The bracket still shrinks to rtol around the true threshold (bisection safeguard)."""
    s = _MisleadingSolver(3.0)
    assert not s.feasible(1.0) and s.feasible(100.0)
    lo, hi = gamma_search._refine(s, 1.0, 100.0, s.points[0][1], s.points[1][1], 1e-3, 60)
    assert lo < 3.0 <= hi and hi / lo <= 1 + 1e-3
