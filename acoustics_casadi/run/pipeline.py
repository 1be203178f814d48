"""The paper's method end to end on a model file (the ``run`` command and its Python API).

Stages (each timed, see ``results.json["timings_s"]``):

``assembly``
    The FEM of the room (:meth:`AcousticFEM.from_config`).
``modes``
    The nominal modal model (``[nominal] n_modes`` FEM modes) and the truth model
    (:func:`acoustics_casadi.modal.truth.truth_from_config`).
``synthesis``
    One H-infinity controller per ``[hinf] alphas`` (generalized plant of Eq. 20 on the nominal
    model, :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`) and the LQG controller
    (:func:`acoustics_casadi.synthesis.lqg.lqg_design`).
``simulation``
    Each controller closed with the truth model (:func:`acoustics_casadi.analysis.loops.close_loop`),
    stability from the closed-loop poles, and ``E(t)`` after a unit impulse of the primary source by
    the CasADi CVODES integrator (:mod:`acoustics_casadi.timeresponse`), open and closed.
``spectra``
    Energy spectra open and closed for every primary source, pressure spectra at every
    microphone (first primary source), and their metrics (:mod:`acoustics_casadi.spectra`).
``comparison``
    Only with several control sources: the MIMO H-infinity design at the largest alpha against
    one design per single loudspeaker (:func:`compare_single_loudspeakers`).
``figures``
    PNG figures after the paper's Figs. 10-14.

Python API::

    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.run.pipeline import run_model, compute_run
    results = run_model(load_model("models/paper2d.toml"), "out/paper2d")   # writes the folder
    run = compute_run(load_model("models/paper2d.toml"))                    # in memory only

MIMO: every source with role "control" is a controller output and every microphone an input
(``K`` is ``n_u x n_y``, ``u = K y``); ``results["controllers"]`` holds the energy metrics for the
first primary source, ``[k]["microphones"]`` the pressure metrics at each microphone and, with
several primary sources, ``[k]["per_primary"]`` the energy metrics of each.

A controller whose loop with the truth model is unstable is reported with
``stable_with_truth: false`` and ``null`` metrics (its energy grows without bound).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from acoustics_casadi.core.version import __version__
from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.run.files import atomic_output, check_output, save_system, write_csv, write_json
from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid, pressure_metrics, pressure_spectrum,
                      spectrum_metrics, to_db)
from acoustics_casadi.analysis.timeresponse import impulse_energy
from acoustics_casadi.core.errors import InputError
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.run.build import build_fem, build_truth, build_weights

__all__ = ["Design", "RunData", "PipelineError", "compute_run", "run_model", "write_outputs",
           "design_controllers", "design_hinf", "evaluate_controller", "compare_single_loudspeakers",
           "controller_name", "blas_threads"]


class PipelineError(InputError):
    """A model file that the run cannot carry out (missing sources, weights, ...)."""


def controller_name(kind: str, alpha=None) -> str:
    """The name of a controller in ``results.json`` and its ``systems/<name>.npz`` file."""
    return f"hinf_alpha{alpha:g}" if kind == "hinf" else kind


@dataclass
class Design:
    """One designed controller (``u = K y``, physical time, SI units)."""

    name: str
    kind: str
    alpha: float | None
    gamma: float | None
    order: int
    controller: object
    generalized_plant: object = None
    seconds: float = 0.0
    raw: object = None


@dataclass
class RunData:
    """Everything a run computed, in memory (see :func:`compute_run`)."""

    cfg: object
    nominal: object
    truth: object
    designs: list
    open_loop: object
    loops: dict
    impulse: dict
    f_hz: np.ndarray
    spectra_db: dict
    results: dict
    timings: dict = field(default_factory=dict)
    names: dict = field(default_factory=dict)
    impulse_by_primary: dict = field(default_factory=dict)
    spectra_by_primary: dict = field(default_factory=dict)
    pressure_db: dict = field(default_factory=dict)
    comparison: dict | None = None


# ----------------------------------------------------------------------------- transducers
def _transducers(cfg):
    """``(primaries, controls, sensors)``: every source by role and every microphone, in file order."""
    prim, ctrl, sens = cfg.primary_sources, cfg.control_sources, cfg.sensor_names
    if len(prim) < 1:
        raise PipelineError("the model file needs a source with role = \"primary\" (the noise)")
    if len(ctrl) < 1:
        raise PipelineError("the model file needs at least one source with role = \"control\" "
                            "(a loudspeaker)")
    if len(sens) < 1:
        raise PipelineError("the model file needs at least one [[sensors]] microphone")
    return list(prim), list(ctrl), list(sens)


def _one_or_list(names):
    return names[0] if len(names) == 1 else list(names)


def _zeta(cfg):
    return cfg.damping.modal_ratio


# ----------------------------------------------------------------------------- synthesis
def _default_hinf(gp, cfg):
    from acoustics_casadi.synthesis import hinf

    return hinf.hinf_synthesis(gp, rtol=cfg.hinf.gamma_rtol, suboptimal=cfg.hinf.suboptimal)


def _default_lqg(nominal, control, sensor, cfg):
    from acoustics_casadi.synthesis import lqg

    return lqg.lqg_design(nominal, control, sensor, cfg.lqg.control_weight, cfg.lqg.process_noise,
                          cfg.lqg.sensor_noise)


def _hinf_weights(cfg):
    if cfg.weights.actuator is None or cfg.weights.performance is None:
        raise PipelineError("H-infinity designs need [weights.actuator] and [weights.performance]")
    return build_weights(cfg)


def design_hinf(cfg, nominal, alpha, controls, sensors, hinf_design=None) -> Design:
    """One H-infinity design (generalized plant of Eq. 20 with ``W_a`` on every control channel and
    ``W_s`` on every channel of ``y_e``; controller ``len(controls) x len(sensors)``, ``u = K y``)."""
    from acoustics_casadi.synthesis import generalized as plant

    W_a, W_s = _hinf_weights(cfg)
    t = time.perf_counter()
    gp = plant.generalized_plant(nominal, controls, sensors, W_a, W_s, alpha)
    d = (hinf_design or _default_hinf)(gp, cfg)
    dt = time.perf_counter() - t
    return Design(name=controller_name("hinf", alpha), kind="hinf", alpha=float(alpha),
                  gamma=float(getattr(d, "gamma", np.nan)), order=int(d.controller.nstates),
                  controller=d.controller, generalized_plant=gp, seconds=dt, raw=d)


def design_controllers(cfg, nominal, progress: Progress | None = None, hinf_design=None,
                       lqg_design=None) -> list:
    """The H-infinity controllers (one per alpha) and the LQG controller on the nominal model.

    Every control source of the model file is a controller output and every microphone a
    controller input (MIMO when there are several): ``K`` is ``n_u x n_y``.

    Parameters
    ----------
    cfg : ModelConfig
    nominal : ModalModel
        The nominal (FEM, reduced) model.
    hinf_design : callable ``(GeneralizedPlant, cfg) -> design``, optional
        Replaces :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis` (tests).
    lqg_design : callable ``(nominal, controls, sensors, cfg) -> design``, optional
        Replaces :func:`acoustics_casadi.synthesis.lqg.lqg_design`; ``False`` skips the LQG design.
    """
    progress = progress or Progress(quiet=True)
    _, controls, sensors = _transducers(cfg)
    control, sensor = _one_or_list(controls), _one_or_list(sensors)
    designs = []
    if cfg.hinf.alphas:
        _hinf_weights(cfg)
        for alpha in cfg.hinf.alphas:
            d = design_hinf(cfg, nominal, alpha, control, sensor, hinf_design)
            designs.append(d)
            progress.note(f"{d.name}: gamma = {d.gamma:.4g}, order {d.order}, "
                          f"{len(controls)}x{len(sensors)}, {d.seconds:.2f} s")
    if lqg_design is not False:
        t = time.perf_counter()
        d = (lqg_design or _default_lqg)(nominal, control, sensor, cfg)
        dt = time.perf_counter() - t
        designs.append(Design(name="lqg", kind="lqg", alpha=None, gamma=None,
                              order=int(d.controller.nstates), controller=d.controller, seconds=dt, raw=d))
        progress.note(f"lqg: order {designs[-1].order}, {dt:.2f} s")
    return designs


# ----------------------------------------------------------------------------- evaluation
def _truth_zeta(cfg):
    return cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else (_zeta(cfg) or 0.01)


def evaluate_controller(cfg, truth, K, primaries, controls, sensors, f_hz, open_loop_,
                        open_db=None, label="closed loop"):
    """Close ``K`` with the truth model and give stability and the energy metrics per primary.

    Returns
    -------
    (ClosedLoop, PoleSummary, dict)
        The loop (inputs: every primary source), its pole summary and, when stable,
        ``{primary: SpectrumMetrics}`` of the energy spectra (``{}`` when unstable).
    """
    cl = close_loop(truth, K, primaries, controls, sensors, label=label)
    summ = cl.summary()
    metrics = {}
    if summ.stable:
        zeta = _truth_zeta(cfg)
        for i, p in enumerate(primaries):
            od = open_db[p] if open_db is not None else to_db(energy_spectrum(open_loop_, f_hz, i))
            cd = to_db(energy_spectrum(cl, f_hz, i))
            metrics[p] = spectrum_metrics(f_hz, od, cd, truth.frequencies_hz, open_loop_, cl,
                                          zeta=zeta, f_max_hz=cfg.spectra.f_max_hz, input_index=i)
    return cl, summ, metrics


def compare_single_loudspeakers(cfg, nominal, truth, alpha=None, mimo=None, f_hz=None,
                                progress: Progress | None = None, hinf_design=None) -> dict:
    """The MIMO H-infinity design against one design per single loudspeaker (same alpha, weights,
    microphones and nominal model), each closed with the truth model.

    Every single-loudspeaker design uses one control source and *all* microphones, so the only
    difference from the MIMO design is the number of loudspeakers. Energy metrics are for the
    first primary source.

    Parameters
    ----------
    alpha : float, optional
        Default: the largest of ``[hinf] alphas``.
    mimo : Design, optional
        The MIMO design at this alpha if already computed.
    f_hz : array_like, optional
        Frequency grid (default: ``[spectra]`` uniform grid plus the open-loop pole frequencies).

    Returns
    -------
    dict
        ``{"alpha", "primary", "designs": [{"controls", "sensors", "gamma", "stable_with_truth",
        "reduction_db_at_mode1", "max_increase_db_above_mode8", "max_reduction_db_below_mode7"}],
        "best_single": controls of the best single design, "mimo_minus_best_single_db"}``
        (the last: MIMO minus best single mode-1 reduction, dB; > 0 means MIMO is better).
    """
    progress = progress or Progress(quiet=True)
    primaries, controls, sensors = _transducers(cfg)
    if alpha is None:
        if not cfg.hinf.alphas:
            raise PipelineError("the comparison needs an alpha ([hinf] alphas is empty)")
        alpha = max(cfg.hinf.alphas)
    ol = open_loop(truth, primaries, sensors)
    if f_hz is None:
        f_hz = frequency_grid(cfg.spectra.f_max_hz, cfg.spectra.n_points, [ol.poles()])
    open_db = {p: to_db(energy_spectrum(ol, f_hz, i)) for i, p in enumerate(primaries)}
    sensor = _one_or_list(sensors)
    rows = []
    configs = [list(controls)] + [[c] for c in controls]
    for ctrl in configs:
        if mimo is not None and ctrl == list(controls):
            d = mimo
        else:
            d = design_hinf(cfg, nominal, alpha, _one_or_list(ctrl), sensor, hinf_design)
        _, summ, met = evaluate_controller(cfg, truth, d.controller, primaries, ctrl, sensors, f_hz,
                                           ol, open_db, label=f"H-inf {'+'.join(ctrl)}")
        m = met.get(primaries[0])
        rows.append({"controls": ctrl, "sensors": list(sensors), "gamma": d.gamma,
                     "stable_with_truth": summ.stable,
                     "reduction_db_at_mode1": m.reduction_db_at_mode1 if m else None,
                     "max_increase_db_above_mode8": m.max_increase_db_above_mode8 if m else None,
                     "max_reduction_db_below_mode7": m.max_reduction_db_below_mode7 if m else None,
                     "synthesis_s": d.seconds})
        progress.note(f"comparison {'+'.join(ctrl)}: stable {summ.stable}, mode 1 "
                      f"{rows[-1]['reduction_db_at_mode1']} dB")
    singles = [r for r in rows[1:] if r["reduction_db_at_mode1"] is not None]
    best = max(singles, key=lambda r: r["reduction_db_at_mode1"]) if singles else None
    diff = (rows[0]["reduction_db_at_mode1"] - best["reduction_db_at_mode1"]
            if best is not None and rows[0]["reduction_db_at_mode1"] is not None else None)
    return {"alpha": float(alpha), "primary": primaries[0], "designs": rows,
            "best_single": best["controls"] if best else None, "mimo_minus_best_single_db": diff}


# ----------------------------------------------------------------------------- the run
def compute_run(cfg, progress: Progress | None = None, hinf_design=None, lqg_design=None,
                nominal=None, compare: bool | None = None) -> RunData:
    """Carry out every stage except writing files (figures are made by :func:`write_outputs`).

    Parameters
    ----------
    cfg : ModelConfig
        From :func:`acoustics_casadi.config.schema.load_model`.
    progress : Progress, optional
        Progress display and stage timer (default: silent).
    hinf_design, lqg_design : callable, optional
        Replace the synthesis functions (see :func:`design_controllers`).
    nominal : ModalModel, optional
        Use this nominal model instead of the FEM one (skips ``assembly``).
    compare : bool, optional
        Also run :func:`compare_single_loudspeakers` at the largest alpha (default: when there
        are several control sources and H-infinity designs).

    Notes
    -----
    Several primary sources: the energy spectra and impulse responses are computed for each
    (one curve per primary source); ``results["controllers"]`` holds the metrics of the first
    primary source (``results["signals"]["primary"]``), ``results["controllers"][k]["per_primary"]``
    those of every primary source. Several microphones: the pressure spectrum at each microphone
    (first primary source) and its metrics in ``results["controllers"][k]["microphones"]``.
    """
    progress = progress or Progress(quiet=True)
    primaries, controls, sensors = _transducers(cfg)
    primary = primaries[0]

    if nominal is None:
        with progress.stage("assembly", "FEM matrices"):
            fem = build_fem(cfg)
        with progress.stage("modes", f"{cfg.nominal.n_modes} nominal FEM modes, truth model"):
            nominal = modal_model(fem, cfg.nominal.n_modes, _zeta(cfg))
            truth = _truth(cfg)
    else:
        progress.timings.setdefault("assembly", 0.0)
        with progress.stage("modes", "truth model"):
            truth = _truth(cfg)
    progress.note(f"nominal: {nominal.label}; truth: {truth.label}; {len(controls)} loudspeaker(s), "
                  f"{len(sensors)} microphone(s), {len(primaries)} primary source(s)")

    with progress.stage("synthesis", f"{len(cfg.hinf.alphas or [])} H-infinity designs and LQG"):
        designs = design_controllers(cfg, nominal, progress, hinf_design, lqg_design)

    sim = cfg.simulation
    with progress.stage("simulation", "closed loops with the truth model, E(t) by CasADi CVODES"):
        ol = open_loop(truth, primaries, sensors)
        loops, summaries = {}, {}
        impulse_pp = {p: {"open": impulse_energy(ol, sim.duration_s, sim.n_samples, input_index=i)}
                      for i, p in enumerate(primaries)}
        open_summary = ol.summary()
        for d in designs:
            cl = close_loop(truth, d.controller, primaries, controls, sensors, label=d.name)
            loops[d.name] = cl
            summaries[d.name] = cl.summary()
            if summaries[d.name].stable:
                for i, p in enumerate(primaries):
                    impulse_pp[p][d.name] = impulse_energy(cl, sim.duration_s, sim.n_samples,
                                                           input_index=i)
            else:
                progress.note(f"{d.name}: UNSTABLE with the truth model (max Re p = "
                              f"{summaries[d.name].max_real:.3g} 1/s)")
        impulse = impulse_pp[primary]

    sp = cfg.spectra
    with progress.stage("spectra", f"energy and pressure spectra 0-{sp.f_max_hz:g} Hz"):
        f = frequency_grid(sp.f_max_hz, sp.n_points,
                           [ol.poles()] + [loops[n].poles() for n in loops if summaries[n].stable])
        zeta = _truth_zeta(cfg)
        spectra_pp = {p: {"open": to_db(energy_spectrum(ol, f, i))} for i, p in enumerate(primaries)}
        pressure_db = {"open": to_db(pressure_spectrum(ol, f, sensors, 0))}
        metrics_pp = {p: {} for p in primaries}
        mic_metrics = {}
        for name, cl in loops.items():
            if not summaries[name].stable:
                continue
            for i, p in enumerate(primaries):
                spectra_pp[p][name] = to_db(energy_spectrum(cl, f, i))
                metrics_pp[p][name] = spectrum_metrics(f, spectra_pp[p]["open"], spectra_pp[p][name],
                                                       truth.frequencies_hz, ol, cl, zeta=zeta,
                                                       f_max_hz=sp.f_max_hz, input_index=i)
            pressure_db[name] = to_db(pressure_spectrum(cl, f, sensors, 0))
            mic_metrics[name] = pressure_metrics(
                f, pressure_db["open"], pressure_db[name], truth.frequencies_hz, ol, cl, sensors,
                metrics_pp[primary][name].mode1_peak_hz, 0, zeta=zeta, f_max_hz=sp.f_max_hz)
        spectra_db, metrics = spectra_pp[primary], metrics_pp[primary]

    comparison = None
    if compare is None:
        compare = len(controls) > 1 and bool(cfg.hinf.alphas)
    if compare:
        with progress.stage("comparison", "MIMO against every single loudspeaker (largest alpha)"):
            alpha = max(cfg.hinf.alphas)
            mimo = next((d for d in designs if d.kind == "hinf" and d.alpha == alpha), None)
            comparison = compare_single_loudspeakers(cfg, nominal, truth, alpha, mimo, f, progress,
                                                     hinf_design)

    hinf_times = [d.seconds for d in designs if d.kind == "hinf"]
    m1 = next(iter(metrics.values())).mode1_peak_hz if metrics else None
    results = {
        "model": cfg.name,
        "description": cfg.description,
        "acoustics_casadi_version": __version__,
        "model_file": str(cfg.path) if cfg.path else None,
        "signals": {"primary": primary, "control": _one_or_list(controls),
                    "sensor": _one_or_list(sensors), "primaries": primaries, "controls": controls,
                    "sensors": sensors,
                    "metrics_primary": primary,
                    "note": "controller metrics are for the first primary source; per_primary "
                            "holds every primary source, microphones the pressure at each "
                            "microphone (first primary source)"},
        "open": {"decay_time_60db_s": impulse["open"].decay_time_60db_s,
                 "peak_energy": impulse["open"].peak,
                 "least_damped_hz": open_summary.least_damped_hz,
                 "least_damped_zeta": open_summary.least_damped_zeta,
                 "mode1_peak_hz": m1},
        "controllers": [],
        "nominal_frequencies_hz": nominal.frequencies_hz,
        "truth_frequencies_hz": truth.frequencies_hz,
        "nominal": {"label": nominal.label, "n_modes": nominal.n_modes},
        "truth": {"label": truth.label, "n_modes": truth.n_modes, "kind": cfg.truth.kind}
        | {k: truth.extra[k] for k in ("truth_mesh", "n_nodes", "n_cells", "refine", "f_top_hz", "timings_s")
           if k in truth.extra},
        "units": {"frequency": "Hz", "time": "s", "levels": "dB (10 log10 of an energy quantity)",
                  "energy": "J/m (2-D, per metre of depth)" if truth.extra.get("lengths") is not None
                  and len(truth.extra["lengths"]) == 2 else "J",
                  "spectrum": "sum over y_e channels of |G(j 2 pi f)|^2, dB re 1 SI unit",
                  "pressure_spectrum": "|G_{p_mic, primary}(j 2 pi f)|^2, dB re 1 (Pa s)^2"},
    }
    if len(primaries) > 1:
        results["open"]["per_primary"] = {p: {"decay_time_60db_s": impulse_pp[p]["open"].decay_time_60db_s,
                                              "peak_energy": impulse_pp[p]["open"].peak}
                                          for p in primaries}
    for d in designs:
        s = summaries[d.name]
        m = metrics.get(d.name)
        entry = {
            "name": d.name, "kind": d.kind, "alpha": d.alpha, "gamma": d.gamma, "order": d.order,
            "n_controls": len(controls), "n_sensors": len(sensors),
            "stable_with_truth": s.stable,
            "reduction_db_at_mode1": m.reduction_db_at_mode1 if m else None,
            "max_increase_db_above_mode8": m.max_increase_db_above_mode8 if m else None,
            "max_reduction_db_below_mode7": m.max_reduction_db_below_mode7 if m else None,
            "decay_time_60db_s": impulse[d.name].decay_time_60db_s if d.name in impulse else None,
            "least_damped_hz": s.least_damped_hz, "least_damped_zeta": s.least_damped_zeta,
            "max_real_pole": s.max_real,
            "nominal_closed_loop_stable": _nominal_stable(d, nominal, primaries, controls, sensors),
            "synthesis_s": d.seconds,
            "microphones": {mic: _metric_dict(mm) for mic, mm in mic_metrics.get(d.name, {}).items()},
        }
        if len(primaries) > 1:
            entry["per_primary"] = {
                p: _metric_dict(metrics_pp[p].get(d.name)) | {
                    "decay_time_60db_s": impulse_pp[p][d.name].decay_time_60db_s
                    if d.name in impulse_pp[p] else None}
                for p in primaries}
        results["controllers"].append(entry)
    if comparison is not None:
        results["single_loudspeaker_comparison"] = comparison
    results["timings_s"] = dict(progress.timings)
    results["timings_s"]["synthesis_per_controller"] = float(np.mean(hinf_times)) if hinf_times else None
    return RunData(cfg=cfg, nominal=nominal, truth=truth, designs=designs, open_loop=ol, loops=loops,
                   impulse=impulse, f_hz=f, spectra_db=spectra_db, results=results,
                   timings=progress.timings,
                   names={"primary": primary, "control": _one_or_list(controls),
                          "sensor": _one_or_list(sensors), "primaries": primaries,
                          "controls": controls, "sensors": sensors},
                   impulse_by_primary=impulse_pp, spectra_by_primary=spectra_pp,
                   pressure_db=pressure_db, comparison=comparison)


def _metric_dict(m):
    if m is None:
        return {"reduction_db_at_mode1": None, "max_increase_db_above_mode8": None,
                "max_reduction_db_below_mode7": None}
    return {"reduction_db_at_mode1": m.reduction_db_at_mode1,
            "max_increase_db_above_mode8": m.max_increase_db_above_mode8,
            "max_reduction_db_below_mode7": m.max_reduction_db_below_mode7}


def _truth(cfg):
    return build_truth(cfg)


def _nominal_stable(d, nominal, primary, control, sensor):
    try:
        return bool(close_loop(nominal, d.controller, primary, control, sensor).summary().stable)
    except Exception:  # noqa: BLE001 - informative only
        return None


# ----------------------------------------------------------------------------- writing
def _plant_system(model, primaries, controls, sensors):
    """Inputs ``[primaries..., controls...]``, outputs ``[microphones..., e0, e1, ...]``."""
    A, B, Cp, Ce = model.state_matrices()
    ins = list(primaries) + list(controls)
    ib = [model.source_index(n) for n in ins]
    iy = [model.sensor_index(n) for n in sensors]
    C = np.vstack([Cp[iy], Ce])
    outs = list(sensors) + [f"e{k}" for k in range(Ce.shape[0])]
    return (A, B[:, ib], C, np.zeros((C.shape[0], len(ins))), ins, outs)


def _labels(sys, attr, n, prefix):
    names = getattr(sys, attr, None)
    if names is None or len(names) != n:
        return [f"{prefix}[{k}]" for k in range(n)]
    return [str(s) for s in names]


def _save_statespace(path, sys, description):
    save_system(path, sys.A, sys.B, sys.C, sys.D,
                _labels(sys, "input_labels", sys.ninputs, "u"),
                _labels(sys, "output_labels", sys.noutputs, "y"), description=description)


def write_outputs(run: RunData, out_dir, force: bool = False, progress: Progress | None = None,
                  figures: bool = True) -> dict:
    """Write ``results.json``, the CSVs, ``systems/*.npz``, the figures and ``report.md``.

    Everything goes into a temporary folder that is renamed to ``out_dir`` only when complete.
    Returns the results dictionary (with the final timings).
    """
    from acoustics_casadi.run.figures import impulse_figure, pressure_figure, spectrum_figure
    from acoustics_casadi.run.report import write_report

    progress = progress or Progress(quiet=True)
    res = run.results
    names = run.names
    primaries = names.get("primaries") or [names["primary"]]
    sensors = names.get("sensors") or [names["sensor"]]
    controls = names.get("controls") or [names["control"]]
    by_primary = run.impulse_by_primary or {primaries[0]: run.impulse}
    spectra_pp = run.spectra_by_primary or {primaries[0]: run.spectra_db}

    def suffix(p):                      # columns and files of primaries after the first
        return "" if p == primaries[0] else f"@{p}"

    with atomic_output(out_dir, force) as tmp:
        figs = []
        if figures:
            with progress.stage("figures", "PNG figures"):
                unit = res["units"]["energy"].split(" ")[0]
                hinf = [d for d in run.designs if d.kind == "hinf"]
                fr = run.truth.frequencies_hz
                f7, f8 = (fr[6] if fr.size > 6 else None), (fr[7] if fr.size > 7 else None)
                for p in primaries:
                    imp, sx = by_primary[p], suffix(p)
                    src = f" of {p}" if len(primaries) > 1 else ""
                    series = {"open": imp["open"].energy}
                    for d in hinf:
                        if d.name in imp:
                            series[f"H-inf, alpha = {d.alpha:g}"] = imp[d.name].energy
                    impulse_figure(tmp / f"impulse_hinf{sx}.png", imp["open"].t, series,
                                   title=f"Energy after a unit impulse{src}, H-infinity control "
                                         "(paper Fig. 10)", unit=unit)
                    figs.append({"file": f"impulse_hinf{sx}.png", "paper": "Fig. 10",
                                 "caption": f"E(t) after a unit impulse{src}, open room and every alpha"})
                    if "lqg" in imp:
                        series = dict(series)
                        series["LQG"] = imp["lqg"].energy
                        impulse_figure(tmp / f"impulse_all{sx}.png", imp["open"].t, series,
                                       title=f"Energy after a unit impulse{src}, H-infinity and LQG",
                                       unit=unit)
                        figs.append({"file": f"impulse_all{sx}.png", "paper": "",
                                     "caption": f"E(t) after a unit impulse{src}, H-infinity and LQG"})
                for c in res["controllers"]:
                    if c["name"] not in run.spectra_db:
                        continue
                    if c["kind"] == "hinf":
                        label, paper = f"H-inf control, alpha = {c['alpha']:g}", "Figs. 11-13"
                    else:
                        label, paper = "LQG control", "Fig. 14"
                    for p in primaries:
                        sx = suffix(p)
                        src = f" (primary source {p})" if len(primaries) > 1 else ""
                        mets = c if p == primaries[0] else c.get("per_primary", {}).get(p)
                        fname = f"spectrum_{c['name']}{sx}.png"
                        spectrum_figure(tmp / fname, run.f_hz, spectra_pp[p]["open"],
                                        spectra_pp[p][c["name"]], label,
                                        title=f"Energy spectrum with and without {label}{src}",
                                        f_mode7=f7, f_mode8=f8, metrics=mets)
                        figs.append({"file": fname, "paper": paper,
                                     "caption": f"energy spectrum with and without {label}{src}"})
                    if c["name"] in run.pressure_db:
                        fname = f"pressure_{c['name']}.png"
                        pressure_figure(tmp / fname, run.f_hz, run.pressure_db["open"],
                                        run.pressure_db[c["name"]], sensors, label,
                                        title=f"Pressure spectra at the microphones, {label}"
                                              + (f" (primary source {primaries[0]})"
                                                 if len(primaries) > 1 else ""),
                                        f_mode7=f7, f_mode8=f8, metrics=c.get("microphones"))
                        figs.append({"file": fname, "paper": "",
                                     "caption": f"pressure spectrum at each microphone with and "
                                                f"without {label}"})
        with progress.stage("writing", "results.json, CSV, systems, report"):
            sysdir = tmp / "systems"
            sysdir.mkdir()
            for key, model in (("nominal_plant", run.nominal), ("truth_plant", run.truth)):
                A, B, C, D, ins, outs = _plant_system(model, primaries, controls, sensors)
                save_system(sysdir / f"{key}.npz", A, B, C, D, ins, outs,
                            description=f"{key}: {model.label}; state [Omega xi; xi'], inputs "
                                        f"source strengths (1/s), outputs pressure (Pa) and y_e "
                                        f"(|y_e|^2 = E)")
            for d in run.designs:
                _save_statespace(sysdir / f"{d.name}.npz", d.controller,
                                 f"controller {d.name} ({d.kind}): inputs microphone pressures (Pa) "
                                 f"{sensors}, outputs control source strengths (1/s) {controls}, "
                                 f"u = K y")
                if d.generalized_plant is not None:
                    _save_statespace(sysdir / f"generalized_plant_{d.name}.npz", d.generalized_plant.sys,
                                     f"generalized plant (Eq. 20) of {d.name}, alpha = {d.alpha:g}: "
                                     f"inputs [w, u], outputs [z, y]")
            head, cols = ["frequency_hz"], [run.f_hz]
            for p in primaries:
                for n in spectra_pp[p]:
                    head.append(f"{n}{suffix(p)}_db")
                    cols.append(spectra_pp[p][n])
            for n, P in run.pressure_db.items():
                for k, mic in enumerate(sensors):
                    head.append(f"{n}_p_{mic}_db")
                    cols.append(P[k])
            write_csv(tmp / "spectra.csv", head, cols)
            head, cols = ["time_s"], [run.impulse["open"].t]
            for p in primaries:
                for n, r in by_primary[p].items():
                    head.append(f"E_{n}{suffix(p)}")
                    cols.append(r.energy)
            write_csv(tmp / "impulse.csv", head, cols)
            res["files"] = {"figures": [f["file"] for f in figs], "spectra": "spectra.csv",
                            "impulse": "impulse.csv", "report": "report.md",
                            "systems": sorted(q.name for q in sysdir.iterdir()),
                            "columns": {"spectra": "<loop>[@<primary>]_db: energy spectrum (first "
                                                   "primary without @); <loop>_p_<mic>_db: pressure "
                                                   "spectrum at a microphone (first primary)",
                                        "impulse": "E_<loop>[@<primary>]"}}
            res["timings_s"] = dict(progress.timings) | {
                "synthesis_per_controller": res["timings_s"].get("synthesis_per_controller")}
            res["timings_s"]["total"] = sum(v for k, v in progress.timings.items())
            write_report(tmp / "report.md", res, figs)
            write_json(tmp / "results.json", res)
    return res


def run_model(cfg, out_dir, force: bool = False, quiet: bool = True, progress: Progress | None = None,
              figures: bool = True, hinf_design=None, lqg_design=None, nominal=None,
              blas_thread_limit: int | None = 1) -> dict:
    """Run the whole method on a model and write the results folder (completely or not at all).

    Parameters
    ----------
    cfg : ModelConfig or str or Path
        A parsed model file or its path.
    out_dir : str or Path
        The results folder; it must not exist unless ``force``.
    force : bool
        Replace an existing folder (only once the new one is complete).
    quiet : bool
        No progress lines (ignored when ``progress`` is given).
    figures : bool
        Make the PNG figures.
    hinf_design, lqg_design, nominal
        See :func:`compute_run` (replacements for tests and experiments).
    blas_thread_limit : int or None
        BLAS threads during the run (see :func:`blas_threads`); ``None`` leaves them alone.

    Returns
    -------
    dict
        The content of ``results.json``.
    """
    if isinstance(cfg, (str, Path)):
        from acoustics_casadi.config.schema import load_model

        cfg = load_model(cfg)
    check_output(out_dir, force)            # refuse early, before minutes of work
    progress = progress or Progress(quiet=quiet)
    with blas_threads(blas_thread_limit):
        run = compute_run(cfg, progress, hinf_design=hinf_design, lqg_design=lqg_design,
                          nominal=nominal)
        return write_outputs(run, out_dir, force=force, progress=progress, figures=figures)
