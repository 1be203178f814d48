"""Sweeps over perturbations of a fixed design: one-parameter sweeps, robust-stability margins by
bisection, seeded Monte Carlo perturbations and their statistics.

Every function takes ``evaluate(list_of_perturbations) -> list_of_dicts`` (a
:class:`acoustics_casadi.analysis.robustness.LoopEvaluator` behind a serial or distributed runner,
:mod:`acoustics_casadi.analysis.sweep_engine`); the perturbations are the plain dicts of
:mod:`acoustics_casadi.analysis.robustness`.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis.errors import AnalysisError

__all__ = ["direction_offsets", "sweep", "stability_margin",
           "monte_carlo_perturbations", "monte_carlo_statistics"]


# ----------------------------------------------------------------------------- sweeps
def direction_offsets(names, radius: float, dim: int, n_directions: int, seed: int) -> list:
    """``n_directions`` offset sets, each moving every transducer in ``names`` by ``radius`` (m)
    in its own random direction (uniform on the circle / sphere; seeded, the same directions for
    every radius)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(int(n_directions)):
        dirs = rng.normal(size=(len(names), dim))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        out.append({n: (radius * d).tolist() for n, d in zip(names, dirs)})
    return out


def _aggregate(results: list) -> dict:
    """One sweep value's result from its samples: stable if all are, worst metrics."""
    stable = all(r["stable"] for r in results)
    agg = {"stable": stable, "n_samples": len(results),
           "max_real_pole": max(r["max_real_pole"] for r in results)}
    if stable:
        agg["reduction_db_at_mode1"] = min(r["reduction_db_at_mode1"] for r in results)
        worst = max(results, key=lambda r: r["max_increase_db"])
        agg["max_increase_db"] = worst["max_increase_db"]
        agg["max_increase_hz"] = worst["max_increase_hz"]
        agg["below_mode1_db"] = max(r["below_mode1_db"] for r in results
                                    if r["below_mode1_db"] is not None) if any(
            r["below_mode1_db"] is not None for r in results) else None
    else:
        agg |= {"reduction_db_at_mode1": None, "max_increase_db": None, "max_increase_hz": None,
                "below_mode1_db": None}
    return agg


def sweep(evaluate, make, values) -> list:
    """Evaluate a one-parameter sweep.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(list of perturbations) -> list of metric dicts`` (serial or distributed).
    make : callable
        ``make(value) -> list of perturbations`` for one swept value (one, or several, e.g. one
        per random direction of a position offset; the value is stable if all are).
    values : array_like
        The swept values.

    Returns
    -------
    list of dict
        Per value: ``value``, ``stable``, ``n_samples``, the worst ``reduction_db_at_mode1``,
        ``max_increase_db`` (and ``_hz``), ``below_mode1_db``, ``max_real_pole``.
    """
    values = [float(v) for v in np.asarray(values, dtype=float).ravel()]
    groups = [make(v) for v in values]
    flat = [p for g in groups for p in g]
    res = evaluate(flat)
    out, k = [], 0
    for v, g in zip(values, groups):
        out.append({"value": v} | _aggregate(res[k:k + len(g)]))
        k += len(g)
    return out


def stability_margin(evaluate, make, nominal: float, lo: float, hi: float, tol: float,
                     grid=None) -> dict:
    """The largest perturbation with a stable loop on each side of ``nominal``, by bisection.

    From ``nominal`` outward, the first grid value with an unstable loop brackets the margin with
    the last stable one; the bracket is then halved until it is narrower than ``tol``. The margin
    is the stable end of the final bracket (``inside``; ``outside`` is its unstable end, both
    evaluated). A side with no unstable value up to ``lo`` / ``hi`` has the range end as its
    margin and ``bounded_by_range = True``.

    Parameters
    ----------
    evaluate, make : callable
        As for :func:`sweep`.
    nominal : float
        The design's value (must be stable).
    lo, hi : float
        The range searched, ``lo <= nominal <= hi``.
    tol : float
        Width of the final bracket (the unit of the parameter).
    grid : array_like, optional
        Scan points (default 9 per side, equally spaced).

    Returns
    -------
    dict
        ``{"below": side, "above": side}``, side = ``{"margin", "inside", "outside",
        "bounded_by_range", "evaluations"}`` with ``margin = |inside - nominal|``.
    """
    if not lo <= nominal <= hi:
        raise AnalysisError(f"need lo <= nominal <= hi, got {lo}, {nominal}, {hi}")
    if not tol > 0:
        raise AnalysisError(f"tol must be > 0, got {tol}")

    def stable(v):
        return all(r["stable"] for r in evaluate(make(float(v))))

    if not stable(nominal):
        raise AnalysisError(f"the loop is unstable at the design value {nominal}: no margin")
    out = {}
    for side, end in (("below", lo), ("above", hi)):
        if end == nominal:
            out[side] = None                               # a one-sided parameter (a radius)
            continue
        if grid is None:
            pts = np.linspace(nominal, end, 10)[1:]
        else:
            g = np.asarray(grid, dtype=float)
            pts = np.sort(g[g < nominal])[::-1] if side == "below" else np.sort(g[g > nominal])
        inside, outside, n_eval = nominal, None, 0
        for v in pts:
            n_eval += 1
            if stable(v):
                inside = float(v)
            else:
                outside = float(v)
                break
        if outside is None:
            out[side] = {"margin": abs(inside - nominal), "inside": inside, "outside": None,
                         "bounded_by_range": True, "evaluations": n_eval}
            continue
        while abs(outside - inside) > tol:
            mid = 0.5 * (inside + outside)
            n_eval += 1
            if stable(mid):
                inside = mid
            else:
                outside = mid
        out[side] = {"margin": abs(inside - nominal), "inside": inside, "outside": outside,
                     "bounded_by_range": False, "evaluations": n_eval}
    return out


def monte_carlo_perturbations(n: int, seed: int, temperature_degC=None, damping_factor=None,
                              position_radius_m=None, moved=(), dim: int = 2,
                              dimension_factor=None, wall_factor=None) -> list:
    """``n`` random perturbations, sample ``i`` drawn from ``default_rng([seed, i])`` (so a sample
    does not depend on ``n`` or on the order of evaluation).

    Parameters
    ----------
    n : int
        Samples.
    seed : int
        Seed.
    temperature_degC, damping_factor, dimension_factor, wall_factor : (float, float), optional
        Uniform ranges ``(lo, hi)`` (degC, factors).
    position_radius_m : float, optional
        Each transducer in ``moved`` is displaced uniformly within a disc / ball of this radius, m.
    moved : sequence of str
        The transducers that move (loudspeakers and microphones).
    dim : int
        2 or 3 (dimension of the offsets).
    """
    if int(n) != n or n < 1:
        raise AnalysisError(f"the number of samples must be a positive integer, got {n!r}")
    out = []
    for i in range(int(n)):
        rng = np.random.default_rng([int(seed), i])
        p = {}
        for key, rngs in (("temperature_degC", temperature_degC), ("damping_factor", damping_factor),
                          ("dimension_factor", dimension_factor), ("wall_factor", wall_factor)):
            if rngs is not None:
                p[key] = float(rng.uniform(float(rngs[0]), float(rngs[1])))
        if position_radius_m:
            offs = {}
            for name in moved:
                d = rng.normal(size=dim)
                d /= np.linalg.norm(d)
                r = float(position_radius_m) * rng.uniform() ** (1.0 / dim)
                offs[name] = (r * d).tolist()
            p["offsets"] = offs
        out.append(p)
    return out


def monte_carlo_statistics(results: list) -> dict:
    """Share of unstable loops and the distribution of mode-1 reduction and largest increase.

    Parameters
    ----------
    results : list of dict
        Metric dicts of :class:`LoopEvaluator`.

    Returns
    -------
    dict
        ``n``, ``n_unstable``, ``share_unstable``; over the stable samples: ``reduction_db_at_mode1``
        and ``max_increase_db`` each with ``median``, ``p5``, ``p95``, ``min``, ``max``.
    """
    n = len(results)
    if n == 0:
        raise AnalysisError("no samples")
    stable = [r for r in results if r["stable"]]

    def dist(key):
        v = np.array([r[key] for r in stable], dtype=float)
        if v.size == 0:
            return {k: None for k in ("median", "p5", "p95", "min", "max")}
        return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)),
                "p95": float(np.percentile(v, 95)), "min": float(v.min()), "max": float(v.max())}

    return {"n": n, "n_unstable": n - len(stable), "share_unstable": (n - len(stable)) / n,
            "reduction_db_at_mode1": dist("reduction_db_at_mode1"),
            "max_increase_db": dist("max_increase_db")}
