"""``report.md``: the results table, a table of the figures, and the figures embedded."""

from __future__ import annotations

__all__ = ["render_report", "write_report"]


def _e(text) -> str:
    """Text for a table cell: ``|`` escaped (``|K|`` would split the row)."""
    return str(text).replace("|", "\\|")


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
    ]
    lines += _bands(r) + _plant(r)
    lines += (_warnings(r) + _controllers(r) + _increases(r) + _leak(r) + _implementation(r)
              + _comparison(r) + _timings(r) + _figures(figures) + _DEFINITIONS)
    return "\n".join(lines)


def _bands(r) -> list:
    """The controlled and the residual band of the metrics (``results.json["bands"]``)."""
    b = r.get("bands")
    if not b:
        return []
    c, s = b["controlled"], b["residual"]
    low = "–" if s["f_low_hz"] is None else f"{s['f_low_hz']:.1f}"
    return [f"Bands of the metrics: controlled band {c['f_low_hz']:.0f} – "
            f"{_fmt(c['f_high_hz'], '.1f')} Hz (truth modes 1 – {c['n_modes']}, the "
            f"{c['n_modes']} nominal modes); residual band {low} – {s['f_high_hz']:.0f} Hz "
            f"(truth mode {s['first_mode']} and above).", ""]


def _plant(r) -> list:
    """What the controllers connect (transducers) and how W_a was made (a measured fit)."""
    out = []
    t = r.get("transducers")
    if t:
        ls, mic = t["loudspeaker"], t["microphone"]
        out += [f"Transducers in the plant (nominal and truth): {ls['name']} at "
                f"{t['control_source']} (Re {ls['Re_ohm']:g} Ω, Bl {ls['Bl_Tm']:g} T·m, "
                f"Mms {1e3 * ls['Mms_kg']:g} g, Sd {1e4 * ls['Sd_m2']:g} cm², fs "
                f"{ls['fs_hz']:.1f} Hz, Qts {ls['Qts']:.2f}), {mic['name']} at "
                f"{t['microphone_position']} ({mic['sensitivity_V_per_Pa']:g} V/Pa, high-pass "
                f"{mic['cutoff_hz']:g} Hz, order {mic['order']}); the controllers map "
                f"{r['units']['controller']}.", ""]
    w = r.get("actuator_weight")
    if w:
        out += [f"W_a measured: order {w['order']}, |W_a| ≥ {w['margin']:g} |Δ| on "
                f"{w['n_points']} points {w['f_min_hz']:g}–{w['f_max_hz']:g} Hz (Δ = truth − "
                f"nominal, control source to microphone), over-bound median "
                f"{w['overbound_db_median']:.1f} dB, largest {w['overbound_db_max']:.1f} dB.", ""]
    return out


def _warnings(r) -> list:
    ws = r.get("warnings") or []
    if not ws:
        return ["## Warnings", "", "None: every loop is stable with the truth model, decays at "
                "least as fast as the open room and raises no level by more than the threshold.",
                ""]
    return (["## Warnings", ""] + [f"* **{w['category']}**: {w['message']}" for w in ws] + [""])


def _hz(db, hz):
    return "–" if db is None else f"{db:+.2f} @ {hz:.1f} Hz"


def _increases(r) -> list:
    """The largest increase in every band, energy and each microphone's pressure."""
    lines = ["", "### Largest increase over the open room (dB, at the frequency)", "",
             "| controller | quantity | anywhere | below mode 1 | residual band |",
             "|---|---|---|---|---|"]
    for c in r["controllers"]:
        rows = [("energy", c)] + [(f"pressure at {mic}", v)
                                  for mic, v in (c.get("microphones") or {}).items()]
        for what, m in rows:
            lines.append(f"| {_e(c['name'])} | {_e(what)} | "
                         f"{_hz(m.get('max_increase_db_any'), m.get('max_increase_hz_any'))} | "
                         f"{_hz(m.get('max_increase_db_below_mode1'), m.get('max_increase_hz_below_mode1'))} | "
                         f"{_hz(m.get('max_increase_db_residual'), m.get('max_increase_hz_residual'))} |")
    return lines


def _implementation(r) -> list:
    imp = r.get("implementation")
    if not imp:
        return []
    m, ref = imp.get("metrics") or {}, imp.get("continuous_reference") or {}
    return ["", f"### DSP controller ({imp['controller']}, `implementation/`)", "",
            f"Route `{imp['route']}`, fs = {imp['fs_hz']:g} Hz, latency {imp['latency_samples']} "
            f"sample(s), order {imp['order']} of {imp['full_order']}; sampled loop with the truth "
            f"model: stable {_fmt(m.get('stable_with_truth'))}, mode-1 reduction "
            f"{_fmt(m.get('reduction_db_at_mode1'))} dB (continuous "
            f"{_fmt(ref.get('reduction_db_at_mode1'))} dB), max increase in the residual band "
            f"{_fmt(m.get('max_increase_db_residual'))} dB. Details: "
            f"[implementation/report.md](implementation/report.md).", ""]


def _controllers(r) -> list:
    """The controller table, the microphone table and the per-primary table."""
    lines = [
        "## Controllers closed with the truth model",
        "",
        "| name | kind | α | γ | order | stable | mode-1 reduction (dB) | max increase, residual band "
        "(dB) | max reduction, controlled band (dB) | decay time 60 dB (s) | least-damped pole (Hz, ζ) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in r["controllers"]:
        lines.append(
            f"| {_e(c['name'])} | {c['kind']} | {_fmt(c['alpha'], 'g')} | {_fmt(c['gamma'], '.4g')} | "
            f"{c['order']} | {_fmt(c['stable_with_truth'])} | {_fmt(c['reduction_db_at_mode1'])} | "
            f"{_fmt(c['max_increase_db_residual'])} | {_fmt(c['max_reduction_db_controlled'])} | "
            f"{_fmt(c['decay_time_60db_s'], '.3f')} | {_fmt(c['least_damped_hz'], '.1f')}, "
            f"{_fmt(c['least_damped_zeta'], '.4f')} |")
    mics = [(c, c.get("microphones") or {}) for c in r["controllers"]]
    if any(m for _, m in mics):
        lines += ["", "### Pressure at each microphone (first primary source)", "",
                  "| controller | microphone | mode-1 reduction (dB) | max increase, residual band (dB) "
                  "| max reduction, controlled band (dB) |", "|---|---|---|---|---|"]
        for c, m in mics:
            for mic, v in m.items():
                lines.append(f"| {_e(c['name'])} | {_e(mic)} | {_fmt(v['reduction_db_at_mode1'])} | "
                             f"{_fmt(v['max_increase_db_residual'])} | "
                             f"{_fmt(v['max_reduction_db_controlled'])} |")
    pp = [(c, c["per_primary"]) for c in r["controllers"] if c.get("per_primary")]
    if pp:
        lines += ["", "### Energy for each primary source", "",
                  "| controller | primary source | mode-1 reduction (dB) | max increase, residual "
                  "band (dB) | decay time 60 dB (s) |", "|---|---|---|---|---|"]
        for c, m in pp:
            for p, v in m.items():
                lines.append(f"| {_e(c['name'])} | {_e(p)} | {_fmt(v['reduction_db_at_mode1'])} | "
                             f"{_fmt(v['max_increase_db_residual'])} | "
                             f"{_fmt(v.get('decay_time_60db_s'), '.3f')} |")
    return lines


def _tau(t) -> str:
    return "sealed" if t is None else f"{t:g} s"


def _leak(r) -> list:
    """The 0 Hz mode's leak: each design's DC loop gain and stability across the sweep."""
    leak = r.get("leak")
    if not leak:
        return []
    head = " | ".join(_tau(t) for t in leak["sweep_s"])
    lines = ["", f"### The 0 Hz mode: stability with the truth across the leak (model: τ = "
                 f"{_tau(leak['leak_time_s'])}; design model "
                 f"{'with' if leak['nominal_has_mode'] else '**without**'} the mode)", "",
             f"| controller | DC loop gain L(0) (u = K y; > 0: positive feedback) | {head} |",
             "|---|---|" + "---|" * len(leak["sweep_s"])]
    for c in leak["controllers"]:
        flags = " | ".join("yes" if ok else "**no**" for ok in c["stable"])
        lines.append(f"| {_e(c['name'])} | {_fmt(c['dc_loop_gain'], '+.3g')} | {flags} |")
    return lines


def _comparison(r) -> list:
    lines = []
    cmp_ = r.get("single_loudspeaker_comparison")
    if cmp_:
        lines += ["", f"### All loudspeakers against each single loudspeaker (H-inf, α = "
                      f"{cmp_['alpha']:g}, same weights, all microphones)", "",
                  "| loudspeakers | γ | stable | mode-1 reduction (dB) | max increase, residual band (dB) |",
                  "|---|---|---|---|---|"]
        for d in cmp_["designs"]:
            lines.append(f"| {_e(' + '.join(d['controls']))} | {_fmt(d['gamma'], '.4g')} | "
                         f"{_fmt(d['stable_with_truth'])} | {_fmt(d['reduction_db_at_mode1'])} | "
                         f"{_fmt(d['max_increase_db_residual'])} |")
        lines += ["", f"All loudspeakers minus the best single one ({_fmt(cmp_['best_single'])}) "
                      f"at mode 1: {_fmt(cmp_['mimo_minus_best_single_db'], '+.2f')} dB."]
    return lines


def _timings(r) -> list:
    lines = []
    t = r.get("timings_s", {})
    if t:
        lines += ["", "Timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items()
                                                  if isinstance(v, (int, float))), ""]
    return lines


def _figures(figures) -> list:
    lines = ["## Figures", "", "| figure | file | paper |", "|---|---|---|"]
    for k, fig in enumerate(figures, start=1):
        lines.append(f"| {k}. {_e(fig['caption'])} | [{fig['file']}]({fig['file']}) | {_e(fig.get('paper', ''))} |")
    lines.append("")
    for k, fig in enumerate(figures, start=1):
        lines += [f"### {k}. {fig['caption']}", "", f"![{fig['caption']}]({fig['file']})", ""]
    return lines


_DEFINITIONS = ["## Definitions", "",
                "* Energy spectrum: Σ over the energy channels of |G_{y_e,primary}(j2πf)|², dB.",
                "* Pressure spectrum: |G_{p_mic,primary}(j2πf)|² at one microphone, dB re 1 (Pa s)²; "
                "its mode-1 reduction is taken at the energy's mode-1 peak frequency.",
                "* mode-1 reduction: open minus closed level at the open-loop peak of mode 1.",
                "* controlled band: 0 Hz to the n-th truth mode's frequency (1 + 3ζ), n the "
                "nominal model's mode count; residual band: the (n+1)-th truth mode's frequency to "
                "f_max (see Bands of the metrics above).",
                "* max increase, residual band: largest closed minus open level in the residual "
                "band (results.json: max_increase_db_residual; max_increase_db_above_mode8 is its "
                "deprecated alias, kept for one release).",
                "* largest increase anywhere / below mode 1: largest closed minus open level from "
                "0 Hz to f_max / below the 1st truth mode's frequency, with its frequency.",
                "* max reduction, controlled band: largest open minus closed level in the "
                "controlled band (max_reduction_db_controlled; alias max_reduction_db_below_mode7).",
                "* decay time 60 dB: last time E(t) is at or above its peak − 60 dB (E from a CasADi "
                "CVODES integrator after a unit impulse of the primary source).",
                "* Systems: `systems/<name>.npz` with A, B, C, D, input_names, output_names (SI, "
                "physical time, unscaled).", ""]


def write_report(path, results: dict, figures: list):
    """Write :func:`render_report` to ``path``.

    Parameters
    ----------
    path : str or Path
    results : dict
        The content of ``results.json``.
    figures : list of dict
        See :func:`render_report`.
    """
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(render_report(results, figures))
