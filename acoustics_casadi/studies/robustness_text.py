"""The text of a robustness study for people: margins as sentences, the Monte Carlo line and
``report.md`` (numbers rounded to what they mean: 0.01 dB, 4 significant digits for margins)."""

from __future__ import annotations

__all__ = ["SWEEP_UNITS", "margin_text", "monte_carlo_text", "small_gain_text", "report_markdown"]

SWEEP_UNITS = {"temperature": ("temperature_degC", "degC"), "damping": ("damping_factor", "factor"),
               "dimensions": ("dimension_factor", "factor"), "position": ("radius_m", "m"),
               "walls": ("wall_factor", "factor"), "humidity": ("relative_humidity_pct", "percent"),
               "leak": ("leak_time_s", "s")}


_UNIT_TEXT = {"degC": " °C", "factor": "×", "m": " m", "percent": " %", "s": " s"}


def margin_text(name: str, side: str, margins: dict) -> str:
    """A margin as a reader says it: ``"stable down to −148.8 °C (168.8 °C below the design)"``,
    ``"stable down to 0.05× (the end of the search range: no limit found)"``.

    Parameters
    ----------
    name : str
        The sweep (a key of :data:`SWEEP_UNITS`).
    side : str
        ``"below"`` or ``"above"`` the design point.
    margins : dict
        ``robustness.json["margins"][name]``.

    Returns
    -------
    str
        ``"n/a"`` when that side was not searched.
    """
    unit = SWEEP_UNITS[name][1]
    dist, last = margins.get(f"margin_{side}_{unit}"), margins.get(f"inside_{side}")
    if dist is None or last is None:
        return "n/a"
    u = _UNIT_TEXT.get(unit, f" {unit}")
    where = "down to" if side == "below" else "up to"
    if name == "leak":                              # a grid, not a bisection; inf is the sealed room
        value = "the sealed room" if last == float("inf") else f"{last:.4g} s"
        out = margins.get(f"outside_{side}")
        end = ("the end of the sweep" if out is None else
               f"unstable at {'the sealed room' if out == float('inf') else f'{out:.4g} s'}")
        return f"stable {where} {value} ({end})"
    if unit == "factor":
        value = f"{last:.3g}× the design value"
        tail = ""
    else:
        value = f"{last:.4g}{u}"
        design = last + dist if side == "below" else last - dist
        tail = "" if abs(design) < 1e-12 else f"{dist:.4g}{u} {side} the design"   # 0: said by value
    if margins.get(f"bounded_by_range_{side}"):
        tail = "; ".join(x for x in (tail, "the end of the search range: no limit found") if x)
    return f"stable {where} {value}" + (f" ({tail})" if tail else "")


def _db(v, spec=".2f") -> str:
    return "n/a" if v is None else format(v, spec) + " dB"


def monte_carlo_text(mc: dict) -> str:
    """``"unstable 0/20; mode-1 reduction median 13.25 dB, 5th percentile 11.90 dB"`` (0.01 dB)."""
    r1 = mc["reduction_db_at_mode1"]
    return (f"unstable {mc['n_unstable']}/{mc['n']}; mode-1 reduction median {_db(r1['median'])}, "
            f"5th percentile {_db(r1['p5'])}")


def small_gain_text(sg: dict) -> str:
    """The small-gain check (Eqs. 5-6) in one line: whether ``|Delta T| < 1`` holds, and whether
    ``W_a`` covers ``Delta``; or why it was not computed.

    Examples
    --------
    >>> small_gain_text({"small_gain_peak": 0.3883, "small_gain_peak_hz": 70.47,
    ...                  "small_gain_holds": True, "covered": False,
    ...                  "worst_cover_ratio": 1.07e6, "worst_cover_hz": 1.0})
    'max |Delta T| = 0.388 at 70.5 Hz: the small-gain condition holds; W_a does not cover Delta (|Delta|/|W_a| up to 1.07e+06, at 1.0 Hz)'
    """
    if "skipped" in sg:
        return f"not computed: {sg['skipped']}"
    holds = "holds" if sg["small_gain_holds"] else "does not hold"
    cover = "covers" if sg["covered"] else "does not cover"
    return (f"max |Delta T| = {sg['small_gain_peak']:.3g} at {sg['small_gain_peak_hz']:.1f} Hz: "
            f"the small-gain condition {holds}; W_a {cover} Delta (|Delta|/|W_a| up to "
            f"{sg['worst_cover_ratio']:.3g}, at {sg['worst_cover_hz']:.1f} Hz)")


def report_markdown(res) -> str:
    """``report.md`` of a robustness study (``res``: :func:`compute_robustness`'s result)."""
    lines = [f"# Robustness of {res['model']} (H-infinity, alpha = {res['alpha']:g})", "",
             f"Design fixed (gamma = {res['gamma']:.4g}, order {res['controller_order']}); the "
             f"{res['truth'].get('kind', 'analytic')} truth perturbed, design temperature "
             f"{res['design_temperature_degC']:g} degC.",
             "", "## Robust-stability margins (bisection)", "",
             "| sweep | below the design point | above the design point | search range |",
             "|---|---|---|---|"]
    for name, m in res["margins"].items():
        lo, hi = m["search_range"]
        lines.append(f"| {name} | {margin_text(name, 'below', m)} | {margin_text(name, 'above', m)} "
                     f"| {lo:g} … {hi:g} |")
    if res.get("obstacles"):
        lines += ["", "## Furniture (FEM truth, one box at a time)", "",
                  "| box (m) | stable | mode-1 reduction | largest increase |", "|---|---|---|---|"]
        for o in res["obstacles"]:
            red, inc = o.get("reduction_db_at_mode1"), o.get("max_increase_db")
            lines.append(f"| {o['box']} | {'yes' if o['stable'] else '**no**'} | "
                         f"{'n/a' if red is None else format(red, '.2f') + ' dB'} | "
                         f"{'n/a' if inc is None else format(inc, '+.2f') + ' dB'} |")
    mc = res["monte_carlo"]
    r1, inc = mc["reduction_db_at_mode1"], mc["max_increase_db"]
    f = lambda v: "n/a" if v is None else f"{v:.2f}"
    lines += ["", f"## Monte Carlo ({mc['n']} samples, seed {mc['seed']})", "",
              f"T in {mc['temperature_degC']} degC, positions within {mc['position_radius_m']} m, "
              f"damping x {mc['damping_factor']}.", "",
              f"- unstable loops: {mc['n_unstable']} of {mc['n']} ({100 * mc['share_unstable']:.1f} %)",
              f"- mode-1 reduction: median {f(r1['median'])} dB, 5th percentile {f(r1['p5'])} dB",
              f"- largest increase (any frequency): median {f(inc['median'])} dB, 95th percentile "
              f"{f(inc['p95'])} dB", "", "## Small-gain check (Eqs. 5-6)", ""]
    sg = res["small_gain"]
    if "skipped" in sg:
        return "\n".join(lines + [f"- not computed: {sg['skipped']}", ""])
    lines += [f"- W_a covers Delta = truth - nominal: {'yes' if sg['covered'] else 'no'} (worst "
              f"|Delta|/|W_a| = {sg['worst_cover_ratio']:.3g} at {sg['worst_cover_hz']:.1f} Hz)",
              f"- max |Delta T| = {sg['small_gain_peak']:.3g} at {sg['small_gain_peak_hz']:.1f} Hz: "
              f"small-gain condition {'holds' if sg['small_gain_holds'] else 'does not hold'}", ""]
    return "\n".join(lines)
