"""``report.md``: the results table, a table of the figures, and the figures embedded."""

from __future__ import annotations

__all__ = ["render_report", "write_report"]


def _fmt(v, spec=".2f"):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def render_report(results: dict, figures: list) -> str:
    """Markdown text of the report.

    Parameters
    ----------
    results : dict
        The content of ``results.json``.
    figures : list of dict
        Each with ``file`` (relative path), ``caption`` and ``paper`` (the paper's figure, or "").
    """
    r = results
    lines = [f"# {r['model']}: active modal control of the sound field", ""]
    if r.get("description"):
        lines += [r["description"], ""]
    lines += [
        f"Nominal model: {len(r['nominal_frequencies_hz'])} FEM modes "
        f"({r['nominal_frequencies_hz'][0]:.1f} – {r['nominal_frequencies_hz'][-1]:.1f} Hz); "
        f"truth model: {r['truth']['label']} ("
        f"{r['truth_frequencies_hz'][0]:.1f} – {r['truth_frequencies_hz'][-1]:.1f} Hz).",
        "",
        f"Open room: decay time (60 dB) {_fmt(r['open']['decay_time_60db_s'], '.3f')} s, "
        f"least-damped pole {_fmt(r['open']['least_damped_hz'], '.1f')} Hz "
        f"(ζ = {_fmt(r['open']['least_damped_zeta'], '.4f')}).",
        "",
        "## Controllers closed with the truth model",
        "",
        "| name | kind | α | γ | order | stable | mode-1 reduction (dB) | max increase above mode 8 (dB) "
        "| max reduction below mode 7 (dB) | decay time 60 dB (s) | least-damped pole (Hz, ζ) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in r["controllers"]:
        lines.append(
            f"| {c['name']} | {c['kind']} | {_fmt(c['alpha'], 'g')} | {_fmt(c['gamma'], '.4g')} | "
            f"{c['order']} | {_fmt(c['stable_with_truth'])} | {_fmt(c['reduction_db_at_mode1'])} | "
            f"{_fmt(c['max_increase_db_above_mode8'])} | {_fmt(c['max_reduction_db_below_mode7'])} | "
            f"{_fmt(c['decay_time_60db_s'], '.3f')} | {_fmt(c['least_damped_hz'], '.1f')}, "
            f"{_fmt(c['least_damped_zeta'], '.4f')} |")
    t = r.get("timings_s", {})
    if t:
        lines += ["", "Timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()
                                                  if isinstance(v, (int, float))), ""]
    lines += ["## Figures", "", "| figure | file | paper |", "|---|---|---|"]
    for k, fig in enumerate(figures, start=1):
        lines.append(f"| {k}. {fig['caption']} | [{fig['file']}]({fig['file']}) | {fig.get('paper', '')} |")
    lines.append("")
    for k, fig in enumerate(figures, start=1):
        lines += [f"### {k}. {fig['caption']}", "", f"![{fig['caption']}]({fig['file']})", ""]
    lines += ["## Definitions", "",
              "* Energy spectrum: Σ over the energy channels of |G_{y_e,primary}(j2πf)|², dB.",
              "* mode-1 reduction: open minus closed level at the open-loop peak of mode 1.",
              "* max increase above mode 8: largest closed minus open level from the 8th truth "
              "mode's frequency to f_max.",
              "* max reduction below mode 7: largest open minus closed level from 0 Hz to the 7th "
              "truth mode's frequency (1 + 3ζ).",
              "* decay time 60 dB: last time E(t) is at or above its peak − 60 dB (E from a CasADi "
              "CVODES integrator after a unit impulse of the primary source).",
              "* Systems: `systems/<name>.npz` with A, B, C, D, input_names, output_names (SI, "
              "physical time, unscaled).", ""]
    return "\n".join(lines)


def write_report(path, results: dict, figures: list):
    """Write :func:`render_report` to ``path``."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(render_report(results, figures))
