"""The ``implementation`` stage: the DSP export of one controller (``[implementation]`` table).

With an ``[implementation]`` table, ``run`` also designs the controller for a DSP (sample rate,
loop latency, order, route) with :func:`acoustics_casadi.implement.export.export_design` and
writes its folder as ``<out>/implementation/`` (``export.json``, ``controller_discrete.npz``,
``sos.csv``, ``controller.c``/``.h``, ``bode.png``, ``report.md``). ``results.json`` gains an
``"implementation"`` entry: ``export.json`` without its file-level details (fs, latency, order,
route, the metrics of the sampled loop with the truth model under the controller keys).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.run.errors import RunError
from acoustics_casadi.synthesis.designs import kind

__all__ = ["check_implementation", "implementation_controller", "export_implementation"]

_REFERENCE_KEYS = ("stable_with_truth", "reduction_db_at_mode1", "max_increase_db_residual",
                   "max_reduction_db_controlled", "max_increase_db_any", "decay_time_60db_s",
                   "order", "gamma")


def implementation_controller(cfg) -> str:
    """The name of the controller ``[implementation]`` exports (default: the default α's H∞).

    Parameters
    ----------
    cfg : ModelConfig
    """
    imp = cfg.implementation
    if imp.controller is not None:
        return imp.controller
    return kind("hinf").design_name(cfg.hinf.default_alpha)


def check_implementation(cfg, nominal):
    """Refuse, before the synthesis, a sample rate below twice the highest nominal mode.

    Parameters
    ----------
    cfg : ModelConfig
    nominal : ModalModel
        The nominal model (its natural frequencies, Hz).
    """
    imp = cfg.implementation
    if imp is None:
        return
    f_top = float(np.max(nominal.frequencies_hz))
    if imp.fs_hz < 2 * f_top:
        raise RunError(f"[implementation] fs_hz = {imp.fs_hz:g} Hz is below twice the "
                       f"highest nominal mode ({f_top:.1f} Hz): use fs_hz >= "
                       f"{2 * f_top:.0f}")


def export_implementation(run, folder, progress=None) -> dict:
    """Write ``folder/implementation/`` and return the ``"implementation"`` entry of results.json.

    Parameters
    ----------
    run : RunData
        A run whose model file has an ``[implementation]`` table.
    folder : Path
        The (temporary) results folder.
    progress : Progress, optional
    """
    cfg, imp, tr = run.cfg, run.cfg.implementation, run.transducers
    name = implementation_controller(cfg)
    design = next((d for d in run.designs if d.name == name), None)
    if design is None or not design.kind.exportable:
        raise RunError(f"[implementation] controller {name!r} is not an exportable design "
                       f"of the run ({[d.name for d in run.designs if d.kind.exportable]})")
    entry = run.results.controller(name)
    ref = {k: entry.get(k) for k in _REFERENCE_KEYS}
    ref["stable_with_truth"] = bool(entry.stable_with_truth)
    hk = {"rtol": cfg.hinf.gamma_rtol}
    if imp.route == "discretise":
        hk["suboptimal"] = cfg.hinf.suboptimal
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else 0.01
    # deferred: heavy (python-control, scipy.signal: the implement layer), only with [implementation]
    from acoustics_casadi.implement.export import export_design

    _, info = export_design(
        design.generalized_plant, run.plants[1], folder / "implementation", imp.fs_hz,
        imp.latency_samples, controller_name=name, continuous_reference=ref,
        **({} if design.generalized_plant is not None else
           {"controller": design.controller, "nominal": design.plant}),
        order=imp.order, auto_order=imp.auto_order, route=imp.route, primary=tr.primary,
        nominal_freqs_hz=run.nominal.frequencies_hz, n_controlled=run.nominal.n_modes,
        ws_cutoff=(cfg.weights.performance.cutoff_hz if cfg.weights.performance is not None
                   else None), f_max_hz=cfg.spectra.f_max_hz, zeta=zeta,
        duration_s=cfg.simulation.duration_s, hinf_kwargs=hk)
    keep = ("controller", "route", "method", "fs_hz", "latency_samples", "latency_s", "order",
            "full_order", "sos_sections", "gamma_design", "metrics", "metrics_full_order",
            "metrics_note", "continuous_reference", "sos_check", "timings_s")
    out = {k: info.get(k) for k in keep}
    out["folder"] = "implementation"
    out["files"] = [f"implementation/{f}" for f in info.get("files", [])]
    if progress is not None:
        m = info["metrics"]
        progress.note(f"{name} for a DSP: fs {imp.fs_hz:g} Hz, latency {imp.latency_samples}, "
                      f"order {info['order']}; sampled loop stable {m.get('stable_with_truth')}, "
                      f"mode 1 {m.get('reduction_db_at_mode1')} dB")
    return out
