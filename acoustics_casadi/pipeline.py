"""The paper's method end to end on a model file (the ``run`` command and its Python API).

Stages (each timed, see ``results.json["timings_s"]``):

``assembly``
    The FEM of the room (:meth:`AcousticFEM.from_config`).
``modes``
    The nominal modal model (``[nominal] n_modes`` FEM modes) and the truth model
    (:func:`acoustics_casadi.truth.truth_from_config`).
``synthesis``
    One H-infinity controller per ``[hinf] alphas`` (generalized plant of Eq. 20 on the nominal
    model, :func:`acoustics_casadi.hinf.hinf_synthesis`) and the LQG controller
    (:func:`acoustics_casadi.lqg.lqg_design`).
``simulation``
    Each controller closed with the truth model (:func:`acoustics_casadi.closedloop.close_loop`),
    stability from the closed-loop poles, and ``E(t)`` after a unit impulse of the primary source by
    the CasADi CVODES integrator (:mod:`acoustics_casadi.timeresponse`), open and closed.
``spectra``
    Energy spectra open and closed (:mod:`acoustics_casadi.spectra`) and their metrics.
``figures``
    PNG figures after the paper's Figs. 10-14.

Python API::

    from acoustics_casadi.config import load_model
    from acoustics_casadi.pipeline import run_model, compute_run
    results = run_model(load_model("models/paper2d.toml"), "out/paper2d")   # writes the folder
    run = compute_run(load_model("models/paper2d.toml"))                    # in memory only

A controller whose loop with the truth model is unstable is reported with
``stable_with_truth: false`` and ``null`` metrics (its energy grows without bound).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .closedloop import close_loop, open_loop, pole_summary
from .progress import Progress
from .results import atomic_output, check_output, save_system, write_csv, write_json
from .spectra import energy_spectrum, frequency_grid, spectrum_metrics, to_db
from .timeresponse import impulse_energy

__all__ = ["Design", "RunData", "PipelineError", "compute_run", "run_model", "write_outputs",
           "design_controllers", "controller_name", "blas_threads"]


class PipelineError(ValueError):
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


# ----------------------------------------------------------------------------- BLAS threads
@contextmanager
def blas_threads(n: int | None = 1):
    """Limit the BLAS/LAPACK thread pool to ``n`` threads (``None``: leave it alone).

    Every dense matrix of a run is small (hundreds of rows); on a busy 2-core machine OpenBLAS's
    thread pool made a 147 x 147 eigendecomposition take 1.9 s instead of 0.013 s. Uses
    ``threadpoolctl`` when it is installed, and does nothing otherwise.
    """
    if n is None:
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        yield
        return
    # threadpoolctl limits the libraries loaded now: load numpy's, scipy's and slycot's BLAS first
    import importlib

    for mod in ("scipy.linalg", "slycot", "casadi"):
        try:
            importlib.import_module(mod)
        except ImportError:  # pragma: no cover
            pass
    with threadpool_limits(limits=n, user_api="blas"):
        yield


# ----------------------------------------------------------------------------- transducers
def _transducers(cfg):
    prim, ctrl, sens = cfg.primary_sources, cfg.control_sources, cfg.sensor_names
    if len(prim) < 1:
        raise PipelineError("the model file needs a source with role = \"primary\" (the noise)")
    if len(ctrl) != 1:
        raise PipelineError(f"the run needs exactly one source with role = \"control\", got {ctrl}")
    if len(sens) != 1:
        raise PipelineError(f"the run needs exactly one [[sensors]] microphone, got {sens}")
    return prim[0], ctrl[0], sens[0]


def _zeta(cfg):
    return cfg.damping.modal_ratio


# ----------------------------------------------------------------------------- synthesis
def _default_hinf(gp, cfg):
    from . import hinf

    return hinf.hinf_synthesis(gp, rtol=cfg.hinf.gamma_rtol, suboptimal=cfg.hinf.suboptimal)


def _default_lqg(nominal, control, sensor, cfg):
    from . import lqg

    return lqg.lqg_design(nominal, control, sensor, cfg.lqg.control_weight, cfg.lqg.process_noise,
                          cfg.lqg.sensor_noise)


def design_controllers(cfg, nominal, progress: Progress | None = None, hinf_design=None,
                       lqg_design=None) -> list:
    """The H-infinity controllers (one per alpha) and the LQG controller on the nominal model.

    Parameters
    ----------
    cfg : ModelConfig
    nominal : ModalModel
        The nominal (FEM, reduced) model.
    hinf_design : callable ``(GeneralizedPlant, cfg) -> design``, optional
        Replaces :func:`acoustics_casadi.hinf.hinf_synthesis` (tests).
    lqg_design : callable ``(nominal, control, sensor, cfg) -> design``, optional
        Replaces :func:`acoustics_casadi.lqg.lqg_design`; ``False`` skips the LQG design.
    """
    from . import plant, weights

    progress = progress or Progress(quiet=True)
    _, control, sensor = _transducers(cfg)
    hinf_design = hinf_design or _default_hinf
    designs = []
    if cfg.hinf.alphas:
        if cfg.weights.actuator is None or cfg.weights.performance is None:
            raise PipelineError("H-infinity designs need [weights.actuator] and [weights.performance]")
        W_a = weights.from_config(cfg.weights.actuator)
        W_s = weights.from_config(cfg.weights.performance)
        for alpha in cfg.hinf.alphas:
            t = time.perf_counter()
            gp = plant.generalized_plant(nominal, control, sensor, W_a, W_s, alpha)
            d = hinf_design(gp, cfg)
            dt = time.perf_counter() - t
            name = controller_name("hinf", alpha)
            designs.append(Design(name=name, kind="hinf", alpha=float(alpha),
                                  gamma=float(getattr(d, "gamma", np.nan)),
                                  order=int(d.controller.nstates), controller=d.controller,
                                  generalized_plant=gp, seconds=dt, raw=d))
            progress.note(f"{name}: gamma = {designs[-1].gamma:.4g}, order {designs[-1].order}, {dt:.2f} s")
    if lqg_design is not False:
        t = time.perf_counter()
        d = (lqg_design or _default_lqg)(nominal, control, sensor, cfg)
        dt = time.perf_counter() - t
        designs.append(Design(name="lqg", kind="lqg", alpha=None, gamma=None,
                              order=int(d.controller.nstates), controller=d.controller, seconds=dt, raw=d))
        progress.note(f"lqg: order {designs[-1].order}, {dt:.2f} s")
    return designs


# ----------------------------------------------------------------------------- the run
def compute_run(cfg, progress: Progress | None = None, hinf_design=None, lqg_design=None,
                nominal=None) -> RunData:
    """Carry out every stage except writing files (figures are made by :func:`write_outputs`).

    Parameters
    ----------
    cfg : ModelConfig
        From :func:`acoustics_casadi.config.load_model`.
    progress : Progress, optional
        Progress display and stage timer (default: silent).
    hinf_design, lqg_design : callable, optional
        Replace the synthesis functions (see :func:`design_controllers`).
    nominal : ModalModel, optional
        Use this nominal model instead of the FEM one (skips ``assembly``).
    """
    progress = progress or Progress(quiet=True)
    primary, control, sensor = _transducers(cfg)

    if nominal is None:
        from .fem import AcousticFEM

        with progress.stage("assembly", "FEM matrices"):
            fem = AcousticFEM.from_config(cfg)
        with progress.stage("modes", f"{cfg.nominal.n_modes} nominal FEM modes, truth model"):
            nominal = fem.modal_model(cfg.nominal.n_modes, _zeta(cfg))
            truth = _truth(cfg)
    else:
        progress.timings.setdefault("assembly", 0.0)
        with progress.stage("modes", "truth model"):
            truth = _truth(cfg)
    progress.note(f"nominal: {nominal.label}; truth: {truth.label}")

    with progress.stage("synthesis", f"{len(cfg.hinf.alphas)} H-infinity designs and LQG"):
        designs = design_controllers(cfg, nominal, progress, hinf_design, lqg_design)

    sim = cfg.simulation
    with progress.stage("simulation", "closed loops with the truth model, E(t) by CasADi CVODES"):
        ol = open_loop(truth, primary, sensor)
        loops, summaries, impulse = {}, {}, {"open": impulse_energy(ol, sim.duration_s, sim.n_samples)}
        open_summary = ol.summary()
        for d in designs:
            cl = close_loop(truth, d.controller, primary, control, sensor, label=d.name)
            loops[d.name] = cl
            summaries[d.name] = cl.summary()
            if summaries[d.name].stable:
                impulse[d.name] = impulse_energy(cl, sim.duration_s, sim.n_samples)
            else:
                progress.note(f"{d.name}: UNSTABLE with the truth model (max Re p = "
                              f"{summaries[d.name].max_real:.3g} 1/s)")

    sp = cfg.spectra
    with progress.stage("spectra", f"energy spectra 0-{sp.f_max_hz:g} Hz"):
        f = frequency_grid(sp.f_max_hz, sp.n_points,
                           [ol.poles()] + [loops[n].poles() for n in loops if summaries[n].stable])
        spectra_db = {"open": to_db(energy_spectrum(ol, f))}
        metrics = {}
        zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else (_zeta(cfg) or 0.01)
        for name, cl in loops.items():
            if not summaries[name].stable:
                continue
            spectra_db[name] = to_db(energy_spectrum(cl, f))
            metrics[name] = spectrum_metrics(f, spectra_db["open"], spectra_db[name],
                                             truth.frequencies_hz, ol, cl, zeta=zeta,
                                             f_max_hz=sp.f_max_hz)

    hinf_times = [d.seconds for d in designs if d.kind == "hinf"]
    results = {
        "model": cfg.name,
        "description": cfg.description,
        "acoustics_casadi_version": __version__,
        "model_file": str(cfg.path) if cfg.path else None,
        "signals": {"primary": primary, "control": control, "sensor": sensor},
        "open": {"decay_time_60db_s": impulse["open"].decay_time_60db_s,
                 "peak_energy": impulse["open"].peak,
                 "least_damped_hz": open_summary.least_damped_hz,
                 "least_damped_zeta": open_summary.least_damped_zeta,
                 "mode1_peak_hz": next(iter(metrics.values())).mode1_peak_hz if metrics else None},
        "controllers": [],
        "nominal_frequencies_hz": nominal.frequencies_hz,
        "truth_frequencies_hz": truth.frequencies_hz,
        "nominal": {"label": nominal.label, "n_modes": nominal.n_modes},
        "truth": {"label": truth.label, "n_modes": truth.n_modes, "kind": cfg.truth.kind},
        "units": {"frequency": "Hz", "time": "s", "levels": "dB (10 log10 of an energy quantity)",
                  "energy": "J/m (2-D, per metre of depth)" if truth.extra.get("lengths") is not None
                  and len(truth.extra["lengths"]) == 2 else "J",
                  "spectrum": "sum over y_e channels of |G(j 2 pi f)|^2, dB re 1 SI unit"},
    }
    for d in designs:
        s = summaries[d.name]
        m = metrics.get(d.name)
        results["controllers"].append({
            "name": d.name, "kind": d.kind, "alpha": d.alpha, "gamma": d.gamma, "order": d.order,
            "stable_with_truth": s.stable,
            "reduction_db_at_mode1": m.reduction_db_at_mode1 if m else None,
            "max_increase_db_above_mode8": m.max_increase_db_above_mode8 if m else None,
            "max_reduction_db_below_mode7": m.max_reduction_db_below_mode7 if m else None,
            "decay_time_60db_s": impulse[d.name].decay_time_60db_s if d.name in impulse else None,
            "least_damped_hz": s.least_damped_hz, "least_damped_zeta": s.least_damped_zeta,
            "max_real_pole": s.max_real,
            "nominal_closed_loop_stable": _nominal_stable(d, nominal, primary, control, sensor),
            "synthesis_s": d.seconds,
        })
    results["timings_s"] = dict(progress.timings)
    results["timings_s"]["synthesis_per_controller"] = float(np.mean(hinf_times)) if hinf_times else None
    return RunData(cfg=cfg, nominal=nominal, truth=truth, designs=designs, open_loop=ol, loops=loops,
                   impulse=impulse, f_hz=f, spectra_db=spectra_db, results=results,
                   timings=progress.timings, names={"primary": primary, "control": control,
                                                    "sensor": sensor})


def _truth(cfg):
    from .truth import truth_from_config

    return truth_from_config(cfg)


def _nominal_stable(d, nominal, primary, control, sensor):
    try:
        return bool(close_loop(nominal, d.controller, primary, control, sensor).summary().stable)
    except Exception:  # noqa: BLE001 - informative only
        return None


# ----------------------------------------------------------------------------- writing
def _plant_system(model, primary, control, sensor):
    A, B, Cp, Ce = model.state_matrices()
    ip, ic, iy = model.source_index(primary), model.source_index(control), model.sensor_index(sensor)
    C = np.vstack([Cp[[iy]], Ce])
    outs = [sensor] + [f"e{k}" for k in range(Ce.shape[0])]
    return (A, B[:, [ip, ic]], C, np.zeros((C.shape[0], 2)), [primary, control], outs)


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
    from .figures import impulse_figure, spectrum_figure
    from .report import write_report

    progress = progress or Progress(quiet=True)
    res = run.results
    names = run.names
    with atomic_output(out_dir, force) as tmp:
        figs = []
        if figures:
            with progress.stage("figures", "PNG figures"):
                unit = res["units"]["energy"].split(" ")[0]
                hinf = [d for d in run.designs if d.kind == "hinf"]
                series = {"open": run.impulse["open"].energy}
                for d in hinf:
                    if d.name in run.impulse:
                        series[f"H-inf, alpha = {d.alpha:g}"] = run.impulse[d.name].energy
                impulse_figure(tmp / "impulse_hinf.png", run.impulse["open"].t, series,
                               title="Energy after a unit impulse, H-infinity control (paper Fig. 10)",
                               unit=unit)
                figs.append({"file": "impulse_hinf.png", "paper": "Fig. 10",
                             "caption": "E(t) after a unit impulse, open room and every alpha"})
                if "lqg" in run.impulse:
                    series = dict(series)
                    series["LQG"] = run.impulse["lqg"].energy
                    impulse_figure(tmp / "impulse_all.png", run.impulse["open"].t, series,
                                   title="Energy after a unit impulse, H-infinity and LQG", unit=unit)
                    figs.append({"file": "impulse_all.png", "paper": "",
                                 "caption": "E(t) after a unit impulse, H-infinity and LQG"})
                fr = run.truth.frequencies_hz
                for k, c in enumerate(res["controllers"]):
                    if c["name"] not in run.spectra_db:
                        continue
                    if c["kind"] == "hinf":
                        label, paper = f"H-inf control, alpha = {c['alpha']:g}", f"Figs. 11-13"
                    else:
                        label, paper = "LQG control", "Fig. 14"
                    fname = f"spectrum_{c['name']}.png"
                    spectrum_figure(tmp / fname, run.f_hz, run.spectra_db["open"],
                                    run.spectra_db[c["name"]], label,
                                    title=f"Energy spectrum with and without {label}",
                                    f_mode7=fr[6] if fr.size > 6 else None,
                                    f_mode8=fr[7] if fr.size > 7 else None, metrics=c)
                    figs.append({"file": fname, "paper": paper,
                                 "caption": f"energy spectrum with and without {label}"})
        with progress.stage("writing", "results.json, CSV, systems, report"):
            sysdir = tmp / "systems"
            sysdir.mkdir()
            p = (names["primary"], names["control"], names["sensor"])
            for key, model in (("nominal_plant", run.nominal), ("truth_plant", run.truth)):
                A, B, C, D, ins, outs = _plant_system(model, *p)
                save_system(sysdir / f"{key}.npz", A, B, C, D, ins, outs,
                            description=f"{key}: {model.label}; state [Omega xi; xi'], inputs "
                                        f"source strengths (1/s), outputs pressure (Pa) and y_e "
                                        f"(|y_e|^2 = E)")
            for d in run.designs:
                _save_statespace(sysdir / f"{d.name}.npz", d.controller,
                                 f"controller {d.name} ({d.kind}): input microphone pressure (Pa), "
                                 f"output control source strength (1/s), u = K y")
                if d.generalized_plant is not None:
                    _save_statespace(sysdir / f"generalized_plant_{d.name}.npz", d.generalized_plant.sys,
                                     f"generalized plant (Eq. 20) of {d.name}, alpha = {d.alpha:g}: "
                                     f"inputs [w, u], outputs [z, y]")
            cols = [n for n in run.spectra_db]
            write_csv(tmp / "spectra.csv", ["frequency_hz"] + [f"{n}_db" for n in cols],
                      [run.f_hz] + [run.spectra_db[n] for n in cols])
            cols = [n for n in run.impulse]
            write_csv(tmp / "impulse.csv", ["time_s"] + [f"E_{n}" for n in cols],
                      [run.impulse["open"].t] + [run.impulse[n].energy for n in cols])
            res["files"] = {"figures": [f["file"] for f in figs], "spectra": "spectra.csv",
                            "impulse": "impulse.csv", "report": "report.md",
                            "systems": sorted(q.name for q in sysdir.iterdir())}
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
        from .config import load_model

        cfg = load_model(cfg)
    check_output(out_dir, force)            # refuse early, before minutes of work
    progress = progress or Progress(quiet=quiet)
    with blas_threads(blas_thread_limit):
        run = compute_run(cfg, progress, hinf_design=hinf_design, lqg_design=lqg_design,
                          nominal=nominal)
        return write_outputs(run, out_dir, force=force, progress=progress, figures=figures)
