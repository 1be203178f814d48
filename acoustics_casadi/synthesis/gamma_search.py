"""The gamma search of the H-infinity synthesis: a bracket of gamma_opt from cheap bounds, shrunk
by Riccati tests alone (no controller is formed, no SLICOT call).

Below: Parrott's frequency-wise bound (:func:`acoustics_casadi.synthesis.norms.parrott_lower_bound`)
and an optional hint; above: the hint, the ``K = 0`` norm of a stable plant, or steps up from the
lower bound (after a failure of ``rho(X Y) < gamma^2`` alone, ``gamma sqrt(rho)``). The bracket
is then shrunk to the requested tolerance by interpolating the margin of the failing Riccati
condition (:class:`acoustics_casadi.synthesis.riccati.RiccatiResult`) over every test so far,
inside the window that the monotonicity of ``rho(X Y)`` in gamma gives, with bisection as the
safeguard; every end of the final bracket is a tested gamma (or Parrott's proven bound), the
interpolation only chooses where to test. Works on the scaled plant of
:func:`acoustics_casadi.synthesis.hinf.hinf_synthesis` through its counting
:class:`acoustics_casadi.synthesis.central.Solver`.
"""

from __future__ import annotations

import time

import numpy as np

from acoustics_casadi.synthesis.errors import HinfInfeasibleError, SynthesisError
from acoustics_casadi.synthesis.norms import hinf_norm, parrott_lower_bound

__all__ = ["search"]

#: Steps up from the lower bound (factors on it) after failures of X or Y.
STEP_FACTORS = (1.25, 2.0, 4.0, 10.0)
#: Bracket width in log gamma above which an end of the rho window is tested before the secant.
WIDE = 0.2


def search(solver, sc, rtol, gamma_range=None, gamma_hint=None, max_iter=60):
    """``(lo, hi)``: gamma_opt in ``(lo, hi]``, ``hi / lo <= 1 + rtol`` (``lo`` may be 0).

    Parameters
    ----------
    solver : acoustics_casadi.synthesis.central.Solver
        The counted Riccati tests of the scaled plant.
    sc : scaled plant
        Its ``eig()`` and ``blocks()`` (:func:`acoustics_casadi.synthesis.scaling._scale`).
    rtol : float
        Relative width of the final bracket.
    gamma_range : (float, float), optional
        A given bracket (its upper end must be feasible).
    gamma_hint : float, optional
        A gamma near the optimum, tested first.
    max_iter : int
        Tests of the shrinking phase at most.
    """
    test = solver.feasible
    m_lo = m_hi = None
    if gamma_range is not None:
        lo, hi = (float(v) for v in gamma_range)
        if not (0 <= lo < hi and np.isfinite(hi)):
            raise SynthesisError(f"gamma_range must be (lo, hi) with 0 <= lo < hi, "
                                 f"got {gamma_range}")
        if not test(hi):
            top, n_up = hi, 0
            while n_up < 30:
                lo, hi, n_up = hi, 4.0 * hi, n_up + 1
                if test(hi):
                    break
            raise HinfInfeasibleError(
                f"no controller reaches gamma <= {top:.6g} (the top of gamma_range); the lowest "
                f"feasible gamma found searching upward is <= {hi:.6g}. Widen gamma_range, or "
                "lower alpha / relax the weights.", best_gamma=hi if n_up < 30 else None)
        m_hi = solver.margin
    else:
        t0 = time.perf_counter()
        lo, hi = parrott_lower_bound(solver.blocks, eig=sc.eig()), None
        solver.t_search += time.perf_counter() - t0
        if gamma_hint is not None and gamma_hint > lo:
            if test(gamma_hint):
                hi, m_hi = float(gamma_hint), solver.margin
            else:
                lo, m_lo = float(gamma_hint), solver.margin
        if hi is None and lo > 0:
            hi, m_hi, lo, m_lo = _step_up(solver, lo, rtol)
        if hi is None:
            hi = _upper_bound(solver, sc, lo)
            m_hi = solver.margin
        if lo == 0.0:
            lo = _lower_end(solver, hi)
            m_lo = solver.margin
    return _refine(solver, lo, hi, m_lo, m_hi, rtol, max_iter)


def _step_up(solver, lo, rtol):
    """From a lower bound upward: ``(hi or None, its margin, lo, its margin)``.

    The lower bound is often tight: ``lo (1 + rtol)`` first (confirmed from below when it is
    feasible). After a failure of ``rho(XY) < gamma^2`` alone, ``gamma sqrt(rho)`` is feasible
    when the plant has ``D11 = 0`` (X and Y do not increase with gamma; in general a good
    guess); otherwise geometric steps ``STEP_FACTORS`` from the bound.
    """
    test, lo0, m_lo = solver.feasible, lo, None
    g = lo * (1.0 + rtol)
    factors = iter(STEP_FACTORS)
    for k in range(len(STEP_FACTORS) + 8):
        if test(g):
            if k == 0 and test(lo / (1.0 + rtol)):
                return lo / (1.0 + rtol), solver.margin, 0.0, None   # the bound was wrong
            return g, (solver.margin if k else None), lo, m_lo
        lo, m_lo = g, solver.margin
        if m_lo and m_lo.get("failed") == "rho" and m_lo["rho"] < 0:
            g = lo * np.exp(-0.5 * m_lo["rho"]) * (1.0 + 0.5 * rtol)   # lo sqrt(rho(XY))
        else:
            f = next(factors, None)
            if f is None:
                break
            g = max(lo * (1.0 + rtol), lo0 * f)
    return None, None, lo, m_lo


def _window(a, b, m_lo, m_hi, step):
    """Where gamma_opt lies by the ``rho`` condition's monotonicity, ``(lo', hi')`` in log gamma
    within ``(a, b)``: below ``hi sqrt(rho(X Y))`` of the feasible end every gamma fails (X and Y
    only grow as gamma decreases), above ``lo sqrt(rho(X Y))`` of an end where only ``rho``
    failed the test passes (for ``D11 = 0``; in general a guess, which the tests check)."""
    lo_w, hi_w = a, b
    if m_hi is not None and np.isfinite(m_hi.get("rho", np.inf)):
        lo_w = max(lo_w, b - 0.5 * m_hi["rho"])
    if m_lo is not None and m_lo.get("failed") == "rho" and np.isfinite(m_lo["rho"]):
        hi_w = min(hi_w, a - 0.5 * m_lo["rho"] + 0.5 * step)
    return (lo_w, hi_w) if lo_w < hi_w else (a, b)


def _secant(points, key, a, b):
    """Root in ``(a, b)`` (log gamma) of the ``key`` margin from the tested points with the
    smallest ``|margin|`` (the margins are smooth, close to linear in log gamma near their zero):
    inverse quadratic interpolation through three of them when they straddle the zero and it
    lands in ``(a, b)``, else the secant through two; None when neither does."""
    pts = [(x, m[key]) for x, m in points
           if m is not None and np.isfinite(m.get(key, np.nan))]
    pts.sort(key=lambda p: abs(p[1]))
    if len(pts) >= 3:
        (x0, f0), (x1, f1), (x2, f2) = pts[:3]
        if min(f0, f1, f2) < 0 < max(f0, f1, f2) and len({x0, x1, x2}) == 3 \
                and f0 != f1 and f1 != f2 and f0 != f2:
            x = (x0 * f1 * f2 / ((f0 - f1) * (f0 - f2)) + x1 * f0 * f2 / ((f1 - f0) * (f1 - f2))
                 + x2 * f0 * f1 / ((f2 - f0) * (f2 - f1)))
            if a < x < b:
                return x
    if len(pts) < 2:
        return None
    (x1, f1), (x2, f2) = pts[0], pts[1]
    if f1 == f2 or x1 == x2:
        return None
    x = x1 - f1 * (x1 - x2) / (f1 - f2)
    return x if a < x < b else None


def _refine(solver, lo, hi, m_lo, m_hi, rtol, max_iter):
    """Shrink ``(lo, hi]`` to ``hi / lo <= 1 + rtol`` with Riccati tests.

    Each step tests, in log gamma: while the bracket is wider than ``WIDE``, an end of the
    ``rho`` condition's window (:func:`_window`) when it cuts a quarter of the bracket off;
    else the root of the margin of the condition that fails at ``lo`` (:class:`RiccatiResult`)
    interpolated over every test so far (:func:`_secant`), kept in the window, or the window's
    midpoint when there is none; the bracket's midpoint when two steps did not halve it (so the
    bracket shrinks even where the window is wrong). An estimate within
    0.95 of the tolerance of an end is replaced by the point at that distance (which closes the
    bracket if the estimate holds); otherwise it is moved 0.4 of the tolerance beyond, on the
    side of the end farther from it, so that a good estimate moves that end.
    """
    step = np.log1p(rtol)
    points = solver.points
    widths = []
    for _ in range(max_iter):
        if not (lo > 0 and hi / lo > 1.0 + rtol):
            break
        a, b = np.log(lo), np.log(hi)
        widths.append(b - a)
        lo_w, hi_w = _window(a, b, m_lo, m_hi, step)
        wide = b - a > WIDE
        slow = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        if not slow and wide and lo_w > a + 0.25 * (b - a):
            x = lo_w
        elif not slow and wide and hi_w < b - 0.25 * (b - a):
            x = hi_w
        else:
            key = m_lo.get("failed") if m_lo else None
            x = _secant(points, key, a, b) if (key and not slow) else None
            if slow:
                x = 0.5 * (a + b)      # two steps did not halve the bracket: bisect it (the
                #                        window is a guess when D11 != 0)
            elif x is None:
                x = 0.5 * (lo_w + hi_w)
            else:
                x = min(max(x, lo_w), hi_w)
            if b - 0.95 * step < x:
                x = b - 0.95 * step              # closes the bracket if the estimate holds
            elif x < a + 0.95 * step:
                x = a + 0.95 * step
            else:
                x += 0.4 * step if b - x > x - a else -0.4 * step
        x = min(max(x, a + 0.4 * step), b - 0.4 * step)
        g = float(np.exp(x))
        if solver.feasible(g):
            hi, m_hi = g, solver.margin
        else:
            lo, m_lo = g, solver.margin
    return lo, hi


def _upper_bound(solver, sc, lo):
    """A feasible gamma: the ``K = 0`` norm when the plant is stable (no test), else upward."""
    A, B1, _, C1, _, D11, _, _ = solver.blocks
    lam, V = sc.eig()
    if lam.size and np.max(lam.real) < 0:
        t0 = time.perf_counter()
        g0 = hinf_norm(A, B1, C1, D11, rtol=1e-3, eig=(lam, V))
        solver.t_search += time.perf_counter() - t0
        hi = (1.0 + 3e-3) * g0
        if hi > lo * (1.0 + 1e-12) and solver.feasible(hi):
            return hi
    g = max(2.0 * lo, 1.0)
    for _ in range(40):
        if solver.feasible(g):
            return g
        g *= 4.0
    solver.design(g)                           # a structural defect: SLICOT's INFO, translated
    raise HinfInfeasibleError(
        f"no feasible gamma found up to {g:.6g}: check that the controls reach and the "
        "measurements see every unstable mode, or relax the weights")


def _lower_end(solver, hi):
    """An infeasible gamma below ``hi`` (downward search), or 0 when none is found."""
    g = hi / 4.0
    for _ in range(40):
        if not solver.feasible(g):
            return g
        g /= 4.0
    return 0.0
