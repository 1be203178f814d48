"""The export folder's pictures and words: ``bode.png`` and ``report.md``
(:mod:`acoustics_casadi.implement.export` writes them)."""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis.spectra import transfer_response
from acoustics_casadi.implement.design import Implementation

__all__ = ["bode_figure", "report_text"]


def bode_figure(path, impl: Implementation, f_hz, gain_unit="(1/s)/Pa"):
    """``bode.png``: the full, the reduced and the implemented discrete controller, magnitude
    (dB re 1 ``gain_unit``) and unwrapped phase over ``f_hz``."""
    import matplotlib  # optional: matplotlib, imported only where used

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # optional: matplotlib, imported only where used

    curves = []
    if impl.full_continuous is not None:
        K = impl.full_continuous
        curves.append((f"full continuous (order {K.nstates})",
                       transfer_response(K.A, K.B, K.C, K.D, f_hz)[0, 0]))
        if impl.reduced is not None:
            r = impl.reduced
            curves.append((f"reduced continuous (order {r.order})",
                           transfer_response(r.A, r.B, r.C, r.D, f_hz)[0, 0]))
    else:
        curves.append((f"full discrete (order {impl.full_discrete.order})",
                       impl.full_discrete.response(f_hz)[0, 0]))
    curves.append((f"discrete, implemented (order {impl.controller.order}, "
                   f"{impl.fs_hz:g} Hz)", impl.controller.response(f_hz)[0, 0]))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for (label, H), ls in zip(curves, ["-", "--", ":"]):
        a1.semilogx(f_hz, 20 * np.log10(np.maximum(np.abs(H), 1e-300)), ls, label=label)
        a2.semilogx(f_hz, np.degrees(np.unwrap(np.angle(H))), ls, label=label)   # no 360° jumps
    a1.set_ylabel(f"|K| (dB re 1 {gain_unit})")
    a2.set_ylabel("phase, unwrapped (deg)")
    a2.set_xlabel("frequency (Hz)")
    a1.set_title(f"Controller u = K y, route {impl.route}, latency {impl.latency} sample(s)")
    a1.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v, spec=".2f"):
    return "-" if v is None else (format(v, spec) if isinstance(v, float) else str(v))


def report_text(result) -> str:
    """``report.md`` of an :class:`~acoustics_casadi.implement.export.ExportResult`: the route,
    the sample rate and latency, the table of metrics (from its JSON form, as export.json has
    them) and the check of the sections."""
    info = result.to_json()
    rows = [("continuous design (results.json)", info.get("continuous_reference") or {}),
            (f"sampled, full order {info['full_order']}", info["metrics_full_order"]),
            (f"sampled, order {info['order']} (exported)", info["metrics"])]
    lines = [f"# DSP controller: {info['controller']}", "",
             f"Route `{info['route']}`, fs = {info['fs_hz']:g} Hz, latency "
             f"{info['latency_samples']} sample(s) ({1e3 * info['latency_s']:.3f} ms), order "
             f"{info['order']} ({info['sos_sections']} second-order sections). Metrics with the "
             f"truth model (energy spectra of the sampled impulse response; dB).", "",
             "| loop | stable | mode-1 reduction (dB) | max increase, residual band (dB) | "
             "max increase 0-fs/2 (dB) | decay time 60 dB (s) |",
             "|---|---|---|---|---|---|"]
    for name, m in rows:
        lines.append(f"| {name} | {m.get('stable_with_truth', '-')} | "
                     f"{_fmt(m.get('reduction_db_at_mode1'))} | "
                     f"{_fmt(m.get('max_increase_db_residual'))} | "
                     f"{_fmt(m.get('max_increase_db_any'))} | "
                     f"{_fmt(m.get('decay_time_60db_s'), '.3f')} |")
    s = info["sos_check"]
    lines += ["", f"SOS cascade against the state space: {_fmt(s['max_dev_ss_db'], '.2e')} dB "
              f"(where the gain is within 60 dB of its peak); float32 against float64: "
              f"{_dev32(s)}; largest pole radius after rounding to float32: "
              f"{_fmt(s['max_pole_radius_float32'], '.9f')}.", "", "![Bode](bode.png)", ""]
    return "\n".join(lines)


def _dev32(s) -> str:
    """The float32 deviation, or why there is none (JSON null: not finite)."""
    if s.get("max_dev_float32_db") is not None:
        return f"{s['max_dev_float32_db']:.2e} dB"
    return ("not finite: float32 rounding puts a pole on or outside the unit circle (a controller "
            "pole very close to z = 1); keep the coefficients in float64")
