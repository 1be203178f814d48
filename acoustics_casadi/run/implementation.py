"""The ``implementation`` stage: the DSP export of one controller (``[implementation]`` table).

With an ``[implementation]`` table, ``run`` also designs the controller for a DSP (sample rate,
loop latency, order, route) with :func:`acoustics_casadi.implement.export.export_design` and
writes its folder as ``<out>/implementation/`` (``export.json``, ``controller_discrete.npz``,
``sos.csv``, ``controller.c``/``.h``, ``bode.png``, ``report.md``). ``results.json`` gains an
``"implementation"`` entry: ``export.json`` without its file-level details (fs, latency, order,
route, the metrics of the sampled loop with the truth model under the controller keys).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.run.errors import RunError
from acoustics_casadi.synthesis.designs import kind

__all__ = ["check_implementation", "implementation_controller", "ExportPlan", "export_plan",
           "export_implementation"]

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


@dataclass(frozen=True)
class ExportPlan:
    """The ``[implementation]`` export of a run, read off the model file (:func:`export_plan`).

    Attributes
    ----------
    controller : str
        The design to export (default: the default α's H∞ design).
    fs_hz : float
        Sample rate, Hz.
    latency_samples : int
        Loop delay, samples.
    order : int or None
        Controller order after balanced truncation (None: the full order).
    auto_order : bool
        The lowest order within the tolerances of the full order.
    route : str
        ``"discretise"`` or ``"design-discrete"``.
    hinf_kwargs : dict
        The H∞ synthesis options of the design for the sample rate (``rtol``; ``suboptimal``
        for route ``discretise``).
    ws_cutoff_hz : float or None
        ``W_s``'s cut-off, Hz (None without a performance weight).
    f_max_hz : float
        Top of the sampled loop's metrics, Hz.
    zeta : float
        The truth model's modal damping ratio (0.01 when it has none).
    duration_s : float
        Length of the sampled impulse response, s.

    Examples
    --------
    >>> from acoustics_casadi.config import parse_model
    >>> plan = export_plan(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... hinf.alphas = [0.5]
    ... implementation = {fs_hz = 8000, route = "design-discrete"}
    ... [weights]
    ... actuator = {kind = "chebyshev1_highpass", order = 3, cutoff_hz = 380, ripple_db = 0.5}
    ... performance = {kind = "butterworth_lowpass", order = 2, cutoff_hz = 500}'''))
    >>> plan.controller, plan.fs_hz, plan.latency_samples, plan.ws_cutoff_hz, plan.hinf_kwargs
    ('hinf_alpha0.5', 8000.0, 1, 500.0, {'rtol': 0.001})
    """

    controller: str
    fs_hz: float
    latency_samples: int
    order: int | None
    auto_order: bool
    route: str
    hinf_kwargs: dict
    ws_cutoff_hz: float | None
    f_max_hz: float
    zeta: float
    duration_s: float


def export_plan(cfg) -> ExportPlan | None:
    """The :class:`ExportPlan` of a model file, None without an ``[implementation]`` table.

    Parameters
    ----------
    cfg : ModelConfig
    """
    imp = cfg.implementation
    if imp is None:
        return None
    hk = {"rtol": cfg.hinf.gamma_rtol}
    if imp.route == "discretise":
        hk["suboptimal"] = cfg.hinf.suboptimal
    perf = cfg.weights.performance
    return ExportPlan(
        controller=implementation_controller(cfg), fs_hz=imp.fs_hz,
        latency_samples=imp.latency_samples, order=imp.order, auto_order=imp.auto_order,
        route=imp.route, hinf_kwargs=hk,
        ws_cutoff_hz=perf.cutoff_hz if perf is not None else None,
        f_max_hz=cfg.spectra.f_max_hz,
        zeta=cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else 0.01,
        duration_s=cfg.simulation.duration_s)


def export_implementation(run, plan: ExportPlan, folder, progress=None) -> dict:
    """Write ``folder/implementation/`` and return the ``"implementation"`` entry of results.json.

    Parameters
    ----------
    run : RunData
        The run with the design to export.
    plan : ExportPlan
        What to export and how (``run.settings.implementation``).
    folder : Path
        The (temporary) results folder.
    progress : Progress, optional
    """
    name, tr = plan.controller, run.transducers
    design = next((d for d in run.designs if d.name == name), None)
    if design is None or not design.kind.exportable:
        raise RunError(f"[implementation] controller {name!r} is not an exportable design "
                       f"of the run ({[d.name for d in run.designs if d.kind.exportable]})")
    entry = run.results.controller(name)
    ref = {k: getattr(entry, k) for k in _REFERENCE_KEYS}
    ref["stable_with_truth"] = bool(entry.stable_with_truth)
    # deferred: heavy (python-control, scipy.signal: the implement layer), only with [implementation]
    from acoustics_casadi.implement.export import export_design

    result = export_design(
        design.generalized_plant, run.plants[1], folder / "implementation", plan.fs_hz,
        plan.latency_samples, controller_name=name, continuous_reference=ref,
        **({} if design.generalized_plant is not None else
           {"controller": design.controller, "nominal": design.plant}),
        order=plan.order, auto_order=plan.auto_order, route=plan.route, primary=tr.primary,
        nominal_freqs_hz=run.nominal.frequencies_hz, n_controlled=run.nominal.n_modes,
        ws_cutoff=plan.ws_cutoff_hz, f_max_hz=plan.f_max_hz, zeta=plan.zeta,
        duration_s=plan.duration_s, hinf_kwargs=dict(plan.hinf_kwargs))
    keep = ("controller", "route", "method", "fs_hz", "latency_samples", "latency_s", "order",
            "full_order", "sos_sections", "gamma_design", "metrics", "metrics_full_order",
            "metrics_note", "continuous_reference", "sos_check", "timings_s")
    data = result.to_json()                          # results.json's entry: export.json's keys
    out = {k: data.get(k) for k in keep}
    out["folder"] = "implementation"
    out["files"] = [f"implementation/{f}" for f in result.files]
    if progress is not None:
        m = data["metrics"]
        progress.note(f"{name} for a DSP: fs {plan.fs_hz:g} Hz, latency {plan.latency_samples}, "
                      f"order {result.order}; sampled loop stable {m.get('stable_with_truth')}, "
                      f"mode 1 {m.get('reduction_db_at_mode1')} dB")
    return out
