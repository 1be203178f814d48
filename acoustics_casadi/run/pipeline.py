"""The paper's method end to end on a model file (the ``run`` command and its Python API).

Stages (each timed, see ``results.json["timings_s"]``):

``assembly``
    The FEM of the room.
``modes``
    The nominal modal model (``[nominal] n_modes`` FEM modes) and the truth model.
``synthesis``
    One design per design point of every registered design kind whose table the model file has
    (``[hinf] alphas``: the generalized plant of Eq. 20; ``[lqg]``; ``[rate_feedback] gains``;
    :mod:`acoustics_casadi.run.designs`), on the nominal plant. With ``[transducers]`` the
    nominal and the truth plant are both coupled with the loudspeaker and the microphone
    (:func:`acoustics_casadi.run.plants.build_plants`) and the controllers map volts to volts.
``simulation``
    Each controller closed with the truth model, stability from the closed-loop poles, and
    ``E(t)`` after a unit impulse of every primary source by the CasADi CVODES integrator, open
    and closed (:func:`acoustics_casadi.run.evaluate.simulate`).
``spectra``
    Energy spectra open and closed for every primary source, pressure spectra at every
    microphone (first primary source), and their metrics (:func:`~acoustics_casadi.run.evaluate.spectra`).
``leaks``
    With the room's 0 Hz mode: every design closed with the truth across the leak's time
    constant (:func:`acoustics_casadi.run.leaks.leak_stage`), computed by a second process
    beside the spectra (the stage's time is the wait for it).
``comparison``
    Only with several control sources: the MIMO H-infinity design at the largest alpha against
    one design per single loudspeaker.
``verification`` (instead of ``simulation``, ``spectra``, ``leaks``, ``comparison``)
    ``[truth] kind = "measured"``: every design judged on the measured responses (the Nyquist
    test, gain, phase and disk margins, the predicted mode-1 reduction at each microphone, the
    sampled loop with the measured FIR; :mod:`acoustics_casadi.run.measured`). Which stages
    follow the synthesis is the truth kind's (:mod:`acoustics_casadi.run.truths`).
``figures``, ``writing``
    The results folder (:mod:`acoustics_casadi.run.outputs`; a measured truth:
    :func:`acoustics_casadi.run.measured.write_measured_outputs`). :func:`run_model` starts the
    set-up figures early, in second processes: the room's once the models are built (beside
    python-control's import and the synthesis), the controllers figure right after the
    synthesis (beside the simulation; :mod:`acoustics_casadi.run.early_figures`).

Python API::

    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.run.pipeline import run_model, compute_run
    result = run_model(load_model("models/paper2d.toml"), "out/paper2d")   # writes the folder
    run = compute_run(load_model("models/paper2d.toml"))                   # in memory only
    run.results.controller("hinf_alpha0.5").reduction_db_at_mode1

MIMO: every source with role "control" is a controller output and every microphone an input
(``K`` is ``n_u x n_y``, ``u = K y``). A controller whose loop with the truth model is unstable
is reported with ``stable_with_truth: false`` and ``null`` metrics (its energy grows without
bound). The results are typed (:mod:`acoustics_casadi.persistence.results`).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from acoustics_casadi.config.cost import check_cost
from acoustics_casadi.config.loading import load_model
from acoustics_casadi.core.parallel import fork_start
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.core.signals import interrupts_deferred
from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.modal.modes import compute_modes
from acoustics_casadi.persistence.files import check_output
from acoustics_casadi.persistence.results import RunResult
from acoustics_casadi.run.build import (build_fem, build_nominal, build_weight, build_weights,
                                        measured_actuator_weight)
from acoustics_casadi.run.designs import (Design, Transducers, design_controllers, design_requests,
                                          needs_weights)
from acoustics_casadi.run.early_figures import EarlyFigures
from acoustics_casadi.run.errors import RunError
from acoustics_casadi.run.leaks import leak_stage
from acoustics_casadi.run.evaluate import (compare_single_loudspeakers, evaluate_controller,
                                           simulate, spectra, truth_zeta)
from acoustics_casadi.run.implementation import check_implementation
from acoustics_casadi.run.outputs import write_outputs
from acoustics_casadi.run.rundata import RunData
from acoustics_casadi.run.settings import room_dimension, run_settings
from acoustics_casadi.run.summary import summarize
from acoustics_casadi.run.truths import Designed, truth_kind
from acoustics_casadi.synthesis.generalized import Weights

__all__ = ["Design", "RunData", "compute_run", "run_model", "write_outputs",
           "design_controllers", "evaluate_controller", "compare_single_loudspeakers"]


# ----------------------------------------------------------------------------- model building
# Where a model file becomes physics objects: acoustics_casadi.run.build (``_truth`` is a seam the
# tests use to share one truth model between runs).
def _fem(cfg):
    return build_fem(cfg)


def _truth(cfg, measurements=None):
    return truth_kind(cfg).build(cfg, measurements)


def _the_truth(cfg, measurements):
    """The truth of the run (``_truth`` is a seam the tests replace with a one-argument one)."""
    return _truth(cfg) if measurements is None else truth_kind(cfg).build(cfg, measurements)


def _weights(cfg, requests, plants):
    """``(Weights, info)``: the weights (``None`` when no requested design needs them) and, for a
    measured ``W_a``, what its fit did (else ``None``; fitted over ``Delta`` of the plants as the
    designs see them: in V/V with ``[transducers]``)."""
    if not needs_weights(requests):
        return None, None
    if cfg.weights.actuator is None or cfg.weights.performance is None:
        raise RunError("H-infinity designs need [weights.actuator] and [weights.performance]")
    if cfg.weights.actuator.kind == "measured":
        W_a, info = measured_actuator_weight(cfg, *plants)
        return Weights(W_a, build_weight(cfg.weights.performance)), info
    return Weights(*build_weights(cfg)), None


def _comparison_request(requests):
    """The design a MIMO run compares with single loudspeakers: the weighted design (H-infinity)
    at its largest design point, or None."""
    weighted = [r for r in requests if r.kind.needs_weights and r.value is not None]
    return max(weighted, key=lambda r: r.value) if weighted else None


def _note_weight_fit(progress, fit):
    if fit is not None:
        progress.note(f"W_a measured: order {fit['order']}, covers margin {fit['margin']:g} x "
                      f"|Delta| on {fit['n_points']} points ({fit['f_min_hz']:g}-"
                      f"{fit['f_max_hz']:g} Hz), over-bound median "
                      f"{fit['overbound_db_median']:.1f} dB")


# ----------------------------------------------------------------------------- the run
def _models(cfg, progress, nominal, measurements=None):
    """``(nominal, truth, dim, fem, modes)``: the assembly and modes stages."""
    fem = modes = None
    if nominal is None:
        with progress.stage("assembly", "FEM matrices"):
            fem = _fem(cfg)
        with progress.stage("modes", f"{cfg.nominal.n_modes} nominal FEM modes, truth model"):
            modes = compute_modes(fem, cfg.nominal.n_modes)
            nominal = build_nominal(cfg, fem, modes)
            truth = _the_truth(cfg, measurements)
    else:
        progress.timings.setdefault("assembly", 0.0)
        with progress.stage("modes", "truth model"):
            truth = _the_truth(cfg, measurements)
    return nominal, truth, room_dimension(cfg, fem), fem, modes


def compute_run(cfg, progress: Progress | None = None, design_kinds=None, nominal=None,
                compare: bool | None = None, measurements=None):
    """Carry out every stage except writing files (figures are made by :func:`write_outputs`).

    Parameters
    ----------
    cfg : ModelConfig
        From :func:`acoustics_casadi.config.load_model`.
    progress : Progress, optional
        Progress display and stage timer (default: silent).
    design_kinds : list of DesignKind, optional
        The design kinds to run (default: every registered kind whose table the file has;
        tests replace or drop some).
    nominal : ModalModel, optional
        Use this nominal model instead of the FEM one (skips ``assembly``).
    compare : bool, optional
        Also run :func:`compare_single_loudspeakers` at the largest alpha (default: when there
        are several control sources and H-infinity designs).
    measurements : MeasurementSet, optional
        ``[truth] kind = "measured"``: these measured responses instead of the ``[measurements]``
        files.

    Returns
    -------
    RunData, or MeasuredRunData for a measured truth (the truth kind's evaluation,
    :mod:`acoustics_casadi.run.truths`).

    Examples
    --------
    Every stage but the files, on a tiny model (3 nominal modes, an analytic truth with 5):

    >>> from acoustics_casadi.config import parse_model
    >>> run = compute_run(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}'''))
    >>> run.nominal.n_modes, run.truth.n_modes, [d.name for d in run.designs]
    (3, 5, ['lqg'])
    >>> run.results.controller("lqg").stable_with_truth
    True
    """
    return _compute(cfg, progress, design_kinds, nominal, compare, measurements)


def _compute(cfg, progress, design_kinds=None, nominal=None, compare=None, measurements=None,
             on_models=None, on_designed=None):
    """:func:`compute_run`; ``on_models(cfg, fem, modes, plants)`` is called once the models are
    built, before python-control is imported for the designs, and ``on_designed(ctx)`` with the
    :class:`Designed` run right after the synthesis (``run_model`` starts the set-up figures
    there)."""
    progress = progress or Progress(quiet=True)
    tr = Transducers.of(cfg)
    kind = truth_kind(cfg)
    nominal, truth, dim, fem, modes = _models(cfg, progress, nominal, measurements)
    check_implementation(cfg, nominal)
    plants = kind.plants(cfg, nominal, truth, fem)
    t = getattr(plants[0], "transducers", None)
    progress.note(f"nominal: {nominal.label}; truth: {getattr(truth, 'label', kind.name)}; "
                  f"{len(tr.controls)} "
                  f"loudspeaker(s), {len(tr.sensors)} microphone(s), {len(tr.primaries)} primary "
                  f"source(s)" + (f"; transducers in the plant: {t.speaker.name}, "
                                  f"{t.microphone.name} (controller volts to volts)" if t else ""))
    if on_models is not None:
        on_models(cfg, fem, modes, plants)
    with progress.stage("imports", "python-control for the designs"), interrupts_deferred():
        requests = design_requests(cfg, design_kinds)   # Ctrl-C inside an extension's import
    with progress.stage("synthesis", f"{len(requests)} designs"):
        weights, weight_fit = _weights(cfg, requests, plants)
        _note_weight_fit(progress, weight_fit)
        designs = design_controllers(requests, plants[0], weights, progress)
    ctx = Designed(cfg=cfg, progress=progress, transducers=tr, nominal=nominal, truth=truth,
                   plants=plants, requests=requests, designs=designs, weights=weights,
                   weight_fit=weight_fit, fem=fem, modes=modes, dim=dim, compare=compare)
    if on_designed is not None:
        on_designed(ctx)
    return kind.evaluate(ctx)


def evaluate_with_model(ctx: Designed) -> RunData:
    """The stages after the synthesis with a truth model: ``simulation``, ``spectra``,
    ``leaks``, ``comparison`` and the summary (``ctx``: the designed run)."""
    cfg, progress, tr, plants, designs = (ctx.cfg, ctx.progress, ctx.transducers, ctx.plants,
                                          ctx.designs)
    weights, compare, nominal = ctx.weights, ctx.compare, ctx.nominal
    zeta = truth_zeta(cfg)
    with progress.stage("simulation", "closed loops with the truth model, E(t) by CasADi CVODES"):
        sim = simulate(plants[1], designs, cfg.simulation.duration_s, cfg.simulation.n_samples,
                       progress)
    # the leak sweep needs only the designs: a second process computes it beside the spectra
    job = (fork_start(lambda: leak_stage(plants[1], designs, nominal.compliance is not None))
           if plants[1].leak_time_s is not None else None)
    with job or contextlib.nullcontext():
        with progress.stage("spectra", f"energy and pressure spectra 0-{cfg.spectra.f_max_hz:g} Hz"):
            spec = spectra(plants[1], sim, cfg.spectra.f_max_hz, cfg.spectra.n_points, zeta,
                           plants[0].n_modes)
        leak, leak_warnings = None, []
        if job is not None:
            with progress.stage("leaks", "every design with the truth across the 0 Hz mode's "
                                         "leak (computed beside the spectra)"):
                leak, leak_warnings = job.result()
    comparison, req = None, _comparison_request(ctx.requests)
    if req is not None and (compare if compare is not None else len(tr.controls) > 1):
        with progress.stage("comparison", "MIMO against every single loudspeaker (largest alpha)"):
            mimo = next((d for d in designs if d.kind is req.kind and d.value == req.value), None)
            comparison = compare_single_loudspeakers(req, plants[0], plants[1], weights, mimo,
                                                     spec.f_hz, zeta, cfg.spectra.f_max_hz,
                                                     progress)
    settings = run_settings(cfg)
    results = summarize(settings, tr, plants[0], plants[1], designs, sim, spec, comparison,
                        progress.timings, ctx.dim)
    results.actuator_weight = ctx.weight_fit
    results.leak = leak
    results.warnings.extend(leak_warnings)
    for w in results.warnings:
        progress.warning(w.category, w.message)
    return RunData(settings=settings, nominal=nominal, truth=ctx.truth, transducers=tr,
                   designs=designs, simulation=sim, spectra=spec, results=results, fem=ctx.fem,
                   modes=ctx.modes, weights=weights, plants=plants)


def run_model(cfg, out_dir, force: bool = False, quiet: bool = True, progress: Progress | None = None,
              figures: bool = True, design_kinds=None, nominal=None,
              blas_thread_limit: int | None = 1, measurements=None) -> RunResult:
    """Run the whole method on a model and write the results folder (completely or not at all).

    Parameters
    ----------
    cfg : ModelConfig or str or Path
        A parsed model file or its path.
    out_dir : str or Path
        The results folder: new, empty, or (with ``force``) a results folder of an earlier run
        that does not hold the model file (see :func:`acoustics_casadi.persistence.files.check_output`).
    force : bool
        Replace an existing results folder (only once the new one is complete).
    quiet : bool
        No progress lines (ignored when ``progress`` is given).
    progress : Progress, optional
    figures : bool
        Make the PNG figures.
    design_kinds, nominal, measurements
        See :func:`compute_run` (replacements for tests and experiments).
    blas_thread_limit : int or None
        BLAS threads during the run (see :func:`blas_threads`); ``None`` leaves them alone.

    Returns
    -------
    RunResult or MeasuredRunResult
        The content of ``results.json`` (``result.to_json()``).

    Examples
    --------
    The results folder of a tiny model (without figures):

    >>> import pathlib, tempfile
    >>> from acoustics_casadi.config import parse_model
    >>> cfg = parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}''')
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "tiny"
    >>> result = run_model(cfg, out, figures=False)
    >>> sorted(p.name for p in out.glob("*.json")), [c.name for c in result.controllers]
    (['resolved.json', 'results.json'], ['lqg'])
    """
    if isinstance(cfg, (str, Path)):
        cfg = load_model(cfg)
    check_cost(cfg)                  # refuse a model that would not fit this machine, before any work
    check_output(out_dir, force, protect=[cfg.path])    # refuse early, before minutes of work
    progress = progress or Progress(quiet=quiet)
    with blas_threads(blas_thread_limit), EarlyFigures(figures) as early:
        run = _compute(cfg, progress, design_kinds, nominal, measurements=measurements,
                       on_models=early.start_room, on_designed=early.start)  # drawn meanwhile
        return truth_kind(cfg).write(run, out_dir, force=force, progress=progress,
                                     figures=figures, setup=early.job)
