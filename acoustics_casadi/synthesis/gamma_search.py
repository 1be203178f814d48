"""The gamma search of the H-infinity synthesis: a bracket of gamma_opt from cheap bounds, shrunk
by Riccati tests alone (no controller is formed, no SLICOT call).

Below: Parrott's frequency-wise bound (:func:`acoustics_casadi.synthesis.norms.parrott_lower_bound`)
and an optional hint; above: the hint, the ``K = 0`` norm of a stable plant, or steps up from the
lower bound. The bracket is then shrunk to the requested tolerance by regula falsi on the
margin of the failing Riccati condition (:class:`acoustics_casadi.synthesis.riccati.RiccatiResult`),
with bisection as the safeguard. Works on the scaled plant of
:func:`acoustics_casadi.synthesis.hinf.hinf_synthesis` through its counting
:class:`acoustics_casadi.synthesis.central.Solver`.
"""

from __future__ import annotations

import time

import numpy as np

from acoustics_casadi.core.errors import InputError
from acoustics_casadi.synthesis.central import HinfInfeasibleError
from acoustics_casadi.synthesis.norms import hinf_norm, parrott_lower_bound

__all__ = ["search"]


def search(solver, sc, rtol, gamma_range=None, gamma_hint=None, max_iter=60):
    """``(lo, hi)``: gamma_opt in ``(lo, hi]``, ``hi / lo <= 1 + rtol`` (``lo`` may be 0).

    Parameters
    ----------
    solver : acoustics_casadi.synthesis.central.Solver
        The counted Riccati tests of the scaled plant.
    sc : scaled plant
        Its ``eig()`` and ``blocks()`` (:func:`acoustics_casadi.synthesis.hinf._scale`).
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
            raise InputError(f"gamma_range must be (lo, hi) with 0 <= lo < hi, got {gamma_range}")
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
    (X and Y do not increase with gamma); otherwise geometric steps.
    """
    test, lo0, m_lo = solver.feasible, lo, None
    g = lo * (1.0 + rtol)
    for k, f in enumerate((1.0 + 10 * rtol, 1.1, 1.5, 3.0, 10.0, None)):
        if test(g):
            if k == 0 and test(lo / (1.0 + rtol)):
                return lo / (1.0 + rtol), solver.margin, 0.0, None   # the bound was wrong
            return g, (solver.margin if k else None), lo, m_lo
        lo, m_lo = g, solver.margin
        if f is None:
            break
        if m_lo and m_lo.get("failed") == "rho" and m_lo["rho"] < 0:
            g = lo * np.exp(-0.5 * m_lo["rho"]) * (1.0 + 0.5 * rtol)   # lo sqrt(rho(XY))
        else:
            g = max(lo * (1.0 + rtol), lo0 * f)
    return None, None, lo, m_lo


def _refine(solver, lo, hi, m_lo, m_hi, rtol, max_iter):
    """Shrink ``(lo, hi]`` to ``hi / lo <= 1 + rtol``: regula falsi (Illinois) in log gamma on
    the Riccati margin of the condition that fails at ``lo`` (:class:`RiccatiResult`), while
    both ends have it; bisection otherwise."""
    step = np.log1p(rtol)
    side, w_lo, w_hi = 0, 1.0, 1.0            # Illinois weights of the two ends
    widths = []
    for _ in range(max_iter):
        if not (lo > 0 and hi / lo > 1.0 + rtol):
            break
        a, b = np.log(lo), np.log(hi)
        widths.append(b - a)
        key = m_lo.get("failed") if m_lo else None
        f_lo = m_lo.get(key) if key else None
        f_hi = m_hi.get(key) if (key and m_hi) else None
        # safeguard: bisect when two steps did not halve the bracket
        slow = len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        if (not slow and f_lo is not None and f_hi is not None and f_hi > 0 >= f_lo
                and np.isfinite(f_hi) and np.isfinite(f_lo)):
            f_lo, f_hi = w_lo * f_lo, w_hi * f_hi
            x = a + (b - a) * f_lo / (f_lo - f_hi)
            x = min(max(x, a + 0.4 * step), b - 0.4 * step)
        else:
            x = 0.5 * (a + b)
        g = float(np.exp(x))
        if solver.feasible(g):
            hi, m_hi = g, solver.margin
            w_hi, w_lo = 1.0, (0.5 * w_lo if side == 1 else 1.0)
            side = 1
        else:
            lo, m_lo = g, solver.margin
            w_lo, w_hi = 1.0, (0.5 * w_hi if side == -1 else 1.0)
            side = -1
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
