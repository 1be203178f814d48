"""Robustness of a model file's design: sweeps, margins, Monte Carlo, small-gain check, files.

:func:`compute_robustness` designs the H-infinity controller of a model file at one alpha (the
same steps as a run: FEM, nominal modes, generalized plant, synthesis), keeps it fixed and
closes it with perturbed analytic truth models (:mod:`acoustics_casadi.analysis.robustness`):

* one-parameter sweeps: temperature (degC), modal damping (factor), room dimensions (factor),
  loudspeaker and microphone positions (radius, m; every value judged over ``n_directions``
  random directions, the worst one counts), and, when ``humidity_pct`` is set, relative humidity
  (%, at the design temperature; searched over the physical 0 ... 100 %);
* for each, the robust-stability margin either side of the design by bisection, searched over
  the sweep's ``*_search`` range, flagged ``bounded_by_range`` when no unstable loop lies inside;
* the leak of the room's 0 Hz mode (a truth with the mode): the loop closed at every leak time
  constant from 0.05 s to the sealed room, the *leak margin* the stretch around the design's
  leak where it stays stable;
* a Monte Carlo over the combination (temperature, positions, damping);
* the small-gain check of the paper's Eqs. 5-6 (``Delta`` against ``W_a``).

:func:`write_robustness` writes ``robustness.json``, ``samples.csv``, figures and ``report.md``
into a folder, completely or not at all (:func:`acoustics_casadi.persistence.files.atomic_output`).

Options (:data:`RobustnessOptions`, the ``[robustness]`` table of a model file) have defaults;
``RobustnessOptions.from_mapping`` reads a mapping, ``options.replace(...)`` changes keys.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from acoustics_casadi.analysis import robustness as rb
from acoustics_casadi.analysis.leaks import LEAK_SWEEP_S, stable_stretch
from acoustics_casadi.analysis.sweep_engine import SampleRunner
from acoustics_casadi.config.robustness import RobustnessConfig
from acoustics_casadi.core.atomic import probe_writable
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.persistence.files import (atomic_output, check_output, json_clean, write_csv,
                                                write_json)
from acoustics_casadi.presentation import robustness_figures as rf
from acoustics_casadi.studies.errors import StudyError
from acoustics_casadi.studies.robustness_setup import (design, design_id, one_or_list, signals_of,
                                                       transducers_of, truth_factory)
from acoustics_casadi.studies.robustness_text import (SWEEP_UNITS, margin_text, monte_carlo_text,
                                                    report_markdown)

__all__ = ["RobustnessOptions", "RobustnessStudy", "StudyError", "compute_robustness", "write_robustness",
           "run_robustness", "obstacle_study", "SWEEP_UNITS", "margin_text", "monte_carlo_text"]




RobustnessOptions = RobustnessConfig
"""The options of the study: the ``[robustness]`` table's class
(:class:`acoustics_casadi.config.robustness.RobustnessConfig`; ``from_mapping``, ``replace``)."""


@dataclass(repr=False)
class RobustnessStudy:
    """What :func:`compute_robustness` found.

    Attributes
    ----------
    data : dict
        What ``robustness.json`` holds (the design, the sweeps, the margins, the Monte Carlo
        summary, the small-gain summary, the engine), JSON-ready.
    samples, results : list of dict
        The Monte Carlo perturbations and each one's loop metrics (``samples.csv``).
    small_gain_curves : dict or None
        ``f_hz`` and ``|Delta T|`` of the small-gain check for its figure (None: not computed).
    """

    data: dict
    samples: list
    results: list
    small_gain_curves: dict | None = None

    def __repr__(self):
        return (f"RobustnessStudy({self.data.get('model')}: alpha = {self.data.get('alpha'):g}, "
                f"margins {sorted(self.data.get('margins', {}))}, {len(self.samples)} Monte Carlo "
                f"samples)")


def _sweep_block(runner, name, make, values, nominal, search, tol, progress):
    key, unit = SWEEP_UNITS[name]
    with progress.stage(f"sweep {name}", f"{len(values)} values, margin by bisection"):
        rows = rb.sweep(runner, make, values)
        m = rb.stability_margin(runner, make, nominal, search[0], search[1], tol)
    sides = {s: m[s] for s in ("below", "above") if m[s] is not None}
    margins = {f"margin_{s}_{unit}": v["margin"] for s, v in sides.items()}
    margins |= {f"inside_{s}": v["inside"] for s, v in sides.items()}
    margins |= {f"outside_{s}": v["outside"] for s, v in sides.items()}
    margins |= {f"bounded_by_range_{s}": v["bounded_by_range"] for s, v in sides.items()}
    margins["bounded_by_range"] = any(v["bounded_by_range"] for v in sides.values())
    margins["search_range"] = list(search)
    margins["tolerance"] = tol
    for s in sides:
        progress.note(f"{name}: {margin_text(name, s, margins)}")
    return {"parameter": key, "unit": unit, "values": [r["value"] for r in rows],
            "stable": [r["stable"] for r in rows], "metrics": rows, "nominal": nominal} , margins


def compute_robustness(cfg, options: RobustnessOptions | None = None, scheduler=None,
                       n_workers: int = 0, cache_dir=None, progress: Progress | None = None,
                       quiet: bool = True) -> "RobustnessStudy":
    """Carry out the study (no files); see the module docstring.

    Parameters
    ----------
    cfg : ModelConfig
        A parsed model file (analytic truth of a rectangle or a box).
    options : RobustnessOptions, optional
        Default: the model file's ``[robustness]`` table (its defaults without one).
    scheduler : str, optional
        Dask scheduler address; ``n_workers``: local worker processes (0: serial).
    cache_dir : path, optional
        Per-sample result cache (an interrupted study resumes from it).
    progress : Progress, optional
    quiet : bool
        No progress bar for the samples.

    Returns
    -------
    RobustnessStudy
        ``data`` (what ``robustness.json`` holds), the Monte Carlo ``samples`` and ``results``,
        and the small-gain curves for their figure.

    Examples
    --------
    A tiny room (3 nominal, 5 truth modes), its H∞ design at α = 0.05, 4 Monte Carlo samples:
    the design is stable with the unperturbed truth and has a margin for each parameter:

    >>> from acoustics_casadi.config import parse_model
    >>> cfg = parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... weights.actuator = {kind = "chebyshev1_highpass", order = 3, cutoff_hz = 380.0, ripple_db = 0.5}
    ... weights.performance = {kind = "butterworth_lowpass", order = 2, cutoff_hz = 500.0}
    ... hinf.alphas = [0.05]
    ... robustness = {samples = 4, n_values = 3, n_points = 200}''')
    >>> study = compute_robustness(cfg)
    >>> d = study.data
    >>> d["nominal_sample"]["stable"], sorted(d["margins"]), d["monte_carlo"]["n"], len(study.samples)
    (True, ['damping', 'dimensions', 'leak', 'position', 'temperature'], 4, 4)
    """
    opt = options or cfg.robustness or RobustnessOptions()     # default: the model file's table
    progress = progress or Progress(quiet=True)
    prim, ctrl, sens = signals_of(cfg)
    alpha = opt.alpha if opt.alpha is not None else cfg.hinf.default_alpha
    if alpha is None:
        raise StudyError("no alpha: set [robustness] alpha or [hinf] alphas")
    truth = truth_factory(cfg)
    if opt.obstacles and cfg.truth.kind != "fem":
        raise StudyError("[robustness] obstacles need a FEM truth (an analytic truth is an "
                                 "empty rectangle or box): set [truth] kind = \"fem\" or remove "
                                 "obstacles")
    with progress.stage("design", f"H-infinity at alpha = {alpha:g}"):
        truth0 = truth({})                   # the unperturbed truth: W_a fit, small-gain check
        nominal, d, truth_plant = design(cfg, alpha, truth0)
    coupling = transducers_of(nominal)
    ev = rb.LoopEvaluator.for_design(d.controller, truth, primary=one_or_list(prim), control=one_or_list(ctrl),
                                     sensor=one_or_list(sens), f_max_hz=float(cfg.spectra.f_max_hz),
                                     n_points=int(opt.n_points), design_id=design_id(cfg, alpha),
                                     transducers=coupling, n_controlled=int(nominal.n_modes))
    moved = list(opt.moved) if opt.moved is not None else ctrl + sens
    dim = len(truth.lengths) if hasattr(truth, "lengths") else truth.mesh.dim
    out = {"model": cfg.name, "alpha": float(alpha), "gamma": d.gamma, "controller_order": d.order,
           "truth": truth.describe(), "options": opt.model_dump(),
           "design_temperature_degC": rb.T_DESIGN_DEGC, "moved": moved, "sweeps": {},
           "margins": {}}
    t0 = time.perf_counter()
    with SampleRunner(ev, scheduler=scheduler, n_workers=n_workers, cache_dir=cache_dir,
                      quiet=quiet) as runner:
        with progress.stage("nominal", "the unperturbed truth" + _engine_text(scheduler, n_workers)):
            nominal_result = runner([{}])[0]      # the first sample starts the Dask workers
        if not nominal_result["stable"]:
            raise StudyError(f"the alpha = {alpha:g} design is unstable with the "
                                     "unperturbed truth: no robustness to measure")
        out["nominal_sample"] = nominal_result
        for name, (make, values, nom, search, tol) in _sweep_specs(opt, truth, moved, dim).items():
            out["sweeps"][name], out["margins"][name] = _sweep_block(runner, name, make, values, nom,
                                                                     search, tol, progress)
        if truth.leak_time_s is not None:
            out["sweeps"]["leak"], out["margins"]["leak"] = _leak_block(runner, truth.leak_time_s,
                                                                        progress)
        if opt.obstacles:
            with progress.stage("obstacles", f"{len(opt.obstacles)} boxes of furniture"):
                out["obstacles"] = obstacle_study(runner, opt.obstacles)
        samples, results, out["monte_carlo"] = _monte_carlo(runner, opt, moved, dim, progress)
        out["engine"] = {"scheduler": scheduler, "n_workers": n_workers,
                         "computed": runner.n_computed, "cached": runner.n_cached,
                         "workers_lost": runner.workers_lost,
                         "seconds": time.perf_counter() - t0}
    out["small_gain"], curves = _small_gain(cfg, nominal, truth_plant, d, ctrl, sens)
    return RobustnessStudy(data=out, samples=samples, results=results, small_gain_curves=curves)


def _engine_text(scheduler, n_workers) -> str:
    """What the first sample also waits for (the workers start: a few seconds, silent before)."""
    if scheduler:
        return f", connecting to the Dask scheduler at {scheduler}"
    if n_workers:
        return f", starting {n_workers} local Dask worker process(es)"
    return ""


def _leak_block(runner, tau0, progress):
    """The leak sweep (:data:`~acoustics_casadi.analysis.leaks.LEAK_SWEEP_S` and the design's
    ``tau``, to the sealed room) and its margin: the stretch of the grid around the design's leak
    where the loop stays stable (``inside``), and the first unstable grid value beyond it
    (``outside``; None when the end of the grid is reached, ``bounded_by_range``)."""
    values = sorted(set(LEAK_SWEEP_S) | {float(tau0)})
    with progress.stage("sweep leak", f"{len(values)} leak time constants, "
                                      f"{values[0]:g} s to the sealed room"):
        rows = rb.sweep(runner, lambda v: [{"leak_time_s": float(v)}], values)
    ok = [r["stable"] for r in rows]
    lo, hi = stable_stretch(ok, values.index(float(tau0)))
    margins = {"margin_below_s": tau0 - values[lo], "inside_below": values[lo],
               "outside_below": values[lo - 1] if lo > 0 else None,
               "bounded_by_range_below": lo == 0,
               "margin_above_s": values[hi] - tau0, "inside_above": values[hi],
               "outside_above": values[hi + 1] if hi < len(ok) - 1 else None,
               "bounded_by_range_above": hi == len(ok) - 1}
    margins |= {"bounded_by_range": margins["bounded_by_range_below"] and
                margins["bounded_by_range_above"], "always_stable": all(ok),
                "search_range": [values[0], values[-1]], "tolerance": None}
    for side in ("below", "above"):
        progress.note(f"leak: {margin_text('leak', side, margins)}")
    return {"parameter": "leak_time_s", "unit": "s", "values": values, "stable": ok,
            "metrics": rows, "nominal": float(tau0)}, margins


def _sweep_specs(opt, truth, moved, dim) -> dict:
    """The one-at-a-time sweeps of the study: ``name -> (make, values, nominal, search, tol)``,
    ``make(value)`` the perturbations of one value (humidity when given, walls when the truth
    has them)."""
    n = opt.n_values
    specs = {
        "temperature": (lambda v: [{"temperature_degC": v}], np.linspace(*opt.temperature_degC, n),
                        rb.T_DESIGN_DEGC, opt.temperature_search_degC, opt.temperature_tol_degC),
        "damping": (lambda v: [{"damping_factor": v}], np.geomspace(*opt.damping_factor, n), 1.0,
                    opt.damping_search, opt.damping_tol),
        "dimensions": (lambda v: [{"dimension_factor": v}], np.linspace(*opt.dimension_factor, n),
                       1.0, opt.dimension_search, opt.dimension_tol),
        "position": (lambda r: [{"offsets": o} for o in rb.direction_offsets(
            moved, r, dim, opt.n_directions, opt.seed)],
            np.linspace(0.0, opt.position_radius_m, n), 0.0, (0.0, opt.position_search_m),
            opt.position_tol_m),
    }
    if opt.humidity_pct is not None:
        specs["humidity"] = (lambda v: [{"relative_humidity_pct": v}],
                             np.linspace(*opt.humidity_pct, n), rb.RH_DESIGN_PCT, (0.0, 100.0),
                             opt.humidity_tol_pct)
    if getattr(truth, "walls", None):
        specs["walls"] = (lambda v: [{"wall_factor": v}], np.geomspace(*opt.wall_factor, n), 1.0,
                          opt.wall_search, opt.wall_tol)
    return specs


def _monte_carlo(runner, opt, moved, dim, progress):
    """``(samples, results, the "monte_carlo" entry)`` of the joint random perturbations."""
    with progress.stage("monte carlo", f"{opt.samples} samples"):
        samples = rb.monte_carlo_perturbations(
            opt.samples, opt.seed, temperature_degC=opt.mc_temperature_degC,
            damping_factor=opt.mc_damping_factor, position_radius_m=opt.mc_position_radius_m,
            moved=moved, dim=dim)
        results = runner(samples)
        stats = rb.monte_carlo_statistics(results)
        progress.note(monte_carlo_text(stats))
    return samples, results, stats | {
        "seed": opt.seed, "temperature_degC": list(opt.mc_temperature_degC),
        "position_radius_m": opt.mc_position_radius_m,
        "damping_factor": list(opt.mc_damping_factor)}


def _small_gain(cfg, nominal, truth_plant, d, ctrl, sens):
    """``(the "small_gain" entry, the arrays for the figure or None)``: Eq. 5's check with the
    design's actuator weight, for one loudspeaker and one microphone."""
    W_a = _actuator_weight(d.generalized_plant)                # the design's actuator weight
    f = np.linspace(1.0, float(cfg.spectra.f_max_hz), 2000)
    if len(ctrl) == 1 and len(sens) == 1:    # the plants' control and sensor (V/V when coupled)
        sg = rb.small_gain_check(nominal, truth_plant, d.controller, W_a, f)
        return ({k: v for k, v in sg.items() if not isinstance(v, np.ndarray)},
                sg | {"unit": nominal.loop_unit})
    # Eq. 5's scalar check; a MIMO Delta needs structured singular values
    return ({"skipped": f"the scalar check of Eqs. 5-6 is for one loudspeaker and "
                        f"one microphone; this design is {len(ctrl)}x{len(sens)}"}, None)


def _actuator_weight(gp):
    """The SISO ``W_a`` of a design's generalized plant (bare or with transducers)."""
    return control.ss(gp.weights.W_a)


def obstacle_study(runner, obstacles) -> list:
    """Each box of furniture in the room alone: ``[{"box": ..., **sample metrics}]``.

    Parameters
    ----------
    runner : callable
        ``runner(list_of_perturbations) -> list_of_dicts`` (the study's sample runner).
    obstacles : sequence of boxes
        ``[[xmin, xmax], [ymin, ymax](, [zmin, zmax])]`` each, m.
    """
    boxes = [[list(map(float, iv)) for iv in box] for box in obstacles]
    results = runner([{"obstacle": b} for b in boxes])
    return [{"box": b} | r for b, r in zip(boxes, results)]


# ----------------------------------------------------------------------------- files
def _samples_csv(path, samples, results, moved):
    cols = {"sample": np.arange(len(samples), dtype=float)}
    for key in ("temperature_degC", "damping_factor"):
        cols[key] = [s.get(key, np.nan) for s in samples]
    for name in moved:
        for ax, a in zip("xyz", range(3)):
            vals = [s.get("offsets", {}).get(name, [np.nan] * 3) for s in samples]
            if all(len(v) > a for v in vals):
                cols[f"d{ax}_{name}_m"] = [v[a] for v in vals]
    cols["stable"] = [1.0 if r["stable"] else 0.0 for r in results]
    for key in ("reduction_db_at_mode1", "max_increase_db", "max_increase_hz", "below_mode1_db",
                "max_increase_db_residual", "max_increase_hz_residual", "max_real_pole"):
        cols[key] = [np.nan if r.get(key) is None else r[key] for r in results]
    write_csv(path, list(cols), list(cols.values()))


def write_robustness(res: dict, out_dir, force: bool = False, figures: bool = True) -> dict:
    """Write ``robustness.json``, ``samples.csv``, figures and ``report.md`` atomically.

    Parameters
    ----------
    res : RobustnessStudy
        From :func:`compute_robustness`.
    out_dir : path
        The folder (must not exist unless ``force``).
    force : bool
    figures : bool
    """
    data = dict(res.data)
    with atomic_output(out_dir, force) as tmp:
        names = []
        if figures:
            names = rf.write_figures(tmp, res.data, res.results, res.small_gain_curves)
        data["files"] = {"figures": names, "samples": "samples.csv", "report": "report.md"}
        write_json(tmp / "robustness.json", json_clean(data))
        _samples_csv(tmp / "samples.csv", res.samples, res.results, res.data["moved"])
        (tmp / "report.md").write_text(report_markdown(res.data), encoding="utf-8")
    return data


def run_robustness(cfg, out_dir, options=None, scheduler=None, n_workers: int = 0,
                   force: bool = False, quiet: bool = True, figures: bool = True,
                   progress: Progress | None = None) -> dict:
    """:func:`compute_robustness` then :func:`write_robustness`; the per-sample cache lives next
    to ``out_dir`` (``.<name>.robustness-cache``) until the folder is written, so an interrupted
    study resumes where it stopped.

    Examples
    --------
    The same tiny study as :func:`compute_robustness`, written as a folder:

    >>> import pathlib, tempfile
    >>> from acoustics_casadi.config import parse_model
    >>> cfg = parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... weights.actuator = {kind = "chebyshev1_highpass", order = 3, cutoff_hz = 380.0, ripple_db = 0.5}
    ... weights.performance = {kind = "butterworth_lowpass", order = 2, cutoff_hz = 500.0}
    ... hinf.alphas = [0.05]
    ... robustness = {samples = 4, n_values = 3, n_points = 200}''')
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "robust"
    >>> data = run_robustness(cfg, out, figures=False)
    >>> (out / "robustness.json").is_file(), data["monte_carlo"]["n"]
    (True, 4)
    """
    out = Path(out_dir).absolute()
    check_output(out, force)
    cache = out.parent / f".{out.name}.robustness-cache"
    probe_writable(cache, "the sample cache folder")      # before the design, not after it
    res = compute_robustness(cfg, options, scheduler=scheduler, n_workers=n_workers,
                             cache_dir=cache, progress=progress, quiet=quiet)
    data = write_robustness(res, out, force=force, figures=figures)
    shutil.rmtree(cache, ignore_errors=True)
    return data
