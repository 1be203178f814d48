"""The paper's method end to end on a model file (the ``run`` command and its Python API).

Stages (each timed, see ``results.json["timings_s"]``):

``assembly``
    The FEM of the room.
``modes``
    The nominal modal model (``[nominal] n_modes`` FEM modes) and the truth model.
``synthesis``
    One H-infinity controller per ``[hinf] alphas`` (generalized plant of Eq. 20 on the nominal
    model) and the LQG controller (:mod:`acoustics_casadi.run.designs`). With ``[transducers]``
    the nominal and the truth model are both coupled with the loudspeaker and the microphone
    (:mod:`acoustics_casadi.run.rooms`) and the controllers map volts to volts.
``simulation``
    Each controller closed with the truth model, stability from the closed-loop poles, and
    ``E(t)`` after a unit impulse of every primary source by the CasADi CVODES integrator, open
    and closed (:func:`acoustics_casadi.run.evaluate.simulate`).
``spectra``
    Energy spectra open and closed for every primary source, pressure spectra at every
    microphone (first primary source), and their metrics (:func:`~acoustics_casadi.run.evaluate.spectra`).
``comparison``
    Only with several control sources: the MIMO H-infinity design at the largest alpha against
    one design per single loudspeaker.
``figures``, ``writing``
    The results folder (:mod:`acoustics_casadi.run.outputs`).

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

from dataclasses import dataclass
from pathlib import Path

from acoustics_casadi.core.progress import Progress
from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.run.designs import (Design, PipelineError, Transducers, controller_name,
                                          design_controllers, design_hinf)
from acoustics_casadi.run.evaluate import (Simulation, Spectra, compare_single_loudspeakers,
                                           evaluate_controller, simulate, spectra)
from acoustics_casadi.run.build import (build_fem, build_room, build_transducers, build_truth,
                                        build_weight, build_weights, measured_actuator_weight)
from acoustics_casadi.persistence.files import check_output
from acoustics_casadi.run.implementation import check_implementation
from acoustics_casadi.run.outputs import write_outputs
from acoustics_casadi.persistence.results import RunResult
from acoustics_casadi.run.summary import room_dimension, summarize

__all__ = ["Design", "RunData", "PipelineError", "compute_run", "run_model", "write_outputs",
           "design_controllers", "design_hinf", "evaluate_controller", "compare_single_loudspeakers",
           "controller_name", "blas_threads"]


@dataclass
class RunData:
    """Everything a run computed, in memory (see :func:`compute_run`).

    Attributes
    ----------
    cfg : ModelConfig
    nominal, truth : ModalModel
    rooms : (Room, Room)
        The nominal and the truth model as the designs and loops use them: coupled with the
        ``[transducers]`` (volts to volts) or bare (:class:`~acoustics_casadi.run.rooms.Room`).
    fem : AcousticFEM or None
        The FEM of the room (``None`` when a nominal model was given).
    modes : ModeSet or None
        The nominal FEM modes (shapes on the mesh's nodes) the nominal model was reduced with.
    weights : (StateSpace, StateSpace) or None
        ``(W_a, W_s)`` of the H-infinity designs.
    transducers : Transducers
    designs : list of Design
    simulation : Simulation
        The loops with the truth model and ``E(t)``.
    spectra : Spectra
        The spectra and their metrics.
    results : RunResult
        What ``results.json`` holds.
    """

    cfg: object
    nominal: object
    truth: object
    transducers: Transducers
    designs: list
    simulation: Simulation
    spectra: Spectra
    results: RunResult
    fem: object = None
    modes: object = None
    weights: tuple | None = None
    rooms: tuple | None = None

    @property
    def open_loop(self):
        return self.simulation.open_loop

    @property
    def loops(self) -> dict:
        return self.simulation.loops

    @property
    def impulse(self) -> dict:
        """loop name -> EnergyResponse for the first primary source."""
        return self.simulation.responses[self.transducers.primary]

    @property
    def f_hz(self):
        return self.spectra.f_hz

    @property
    def spectra_db(self) -> dict:
        """loop name -> energy spectrum (dB) for the first primary source."""
        return self.spectra.energy_db[self.transducers.primary]


# ----------------------------------------------------------------------------- model building
# Where a model file becomes physics objects: acoustics_casadi.run.build (``_truth`` is a seam the
# tests use to share one truth model between runs).
def _fem(cfg):
    return build_fem(cfg)


def _truth(cfg):
    return build_truth(cfg)


def _hinf_weights(cfg, rooms):
    """``((W_a, W_s), info)``: the weights (``None`` when no H-infinity design is asked for) and,
    for a measured ``W_a``, what its fit did (else ``None``; fitted over ``Delta`` of the rooms as
    the designs see them: in V/V with ``[transducers]``)."""
    if not cfg.hinf.alphas:
        return None, None
    if cfg.weights.actuator is None or cfg.weights.performance is None:
        raise PipelineError("H-infinity designs need [weights.actuator] and [weights.performance]")
    if cfg.weights.actuator.kind == "measured":
        W_a, info = measured_actuator_weight(cfg, *(r.plant if r.coupled else r.model
                                                    for r in rooms))
        return (W_a, build_weight(cfg.weights.performance)), info
    return build_weights(cfg), None


# ----------------------------------------------------------------------------- the run
def _models(cfg, progress, nominal):
    """``(nominal, truth, dim, fem, modes)``: the assembly and modes stages."""
    from acoustics_casadi.modal.modes import compute_modes, modal_model

    fem = modes = None
    if nominal is None:
        with progress.stage("assembly", "FEM matrices"):
            fem = _fem(cfg)
        with progress.stage("modes", f"{cfg.nominal.n_modes} nominal FEM modes, truth model"):
            modes = compute_modes(fem, cfg.nominal.n_modes)
            nominal = modal_model(fem, cfg.nominal.n_modes, cfg.damping.modal_ratio, modes=modes)
            truth = _truth(cfg)
    else:
        progress.timings.setdefault("assembly", 0.0)
        with progress.stage("modes", "truth model"):
            truth = _truth(cfg)
    return nominal, truth, room_dimension(cfg, fem), fem, modes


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
    """
    progress = progress or Progress(quiet=True)
    tr = Transducers.of(cfg)
    nominal, truth, dim, fem, modes = _models(cfg, progress, nominal)
    check_implementation(cfg, nominal)
    coupling = build_transducers(cfg, fem)
    rooms = (build_room(cfg, nominal, coupling), build_room(cfg, truth, coupling))
    progress.note(f"nominal: {nominal.label}; truth: {truth.label}; {len(tr.controls)} "
                  f"loudspeaker(s), {len(tr.sensors)} microphone(s), {len(tr.primaries)} primary "
                  f"source(s)" + (f"; transducers in the plant: {coupling['speaker'].name}, "
                                  f"{coupling['microphone'].name} (controller volts to volts)"
                                  if coupling else ""))
    with progress.stage("synthesis", f"{len(cfg.hinf.alphas or [])} H-infinity designs and LQG"):
        weights, weight_fit = _hinf_weights(cfg, rooms)
        if weight_fit is not None:
            progress.note(f"W_a measured: order {weight_fit['order']}, covers margin "
                          f"{weight_fit['margin']:g} x |Delta| on {weight_fit['n_points']} points "
                          f"({weight_fit['f_min_hz']:g}-{weight_fit['f_max_hz']:g} Hz), over-bound "
                          f"median {weight_fit['overbound_db_median']:.1f} dB")
        designs = design_controllers(cfg, rooms[0], weights, progress, hinf_design, lqg_design)
    with progress.stage("simulation", "closed loops with the truth model, E(t) by CasADi CVODES"):
        sim = simulate(cfg, rooms[1], designs, progress)
    with progress.stage("spectra", f"energy and pressure spectra 0-{cfg.spectra.f_max_hz:g} Hz"):
        spec = spectra(cfg, rooms[1], sim)
    comparison = None
    if compare if compare is not None else (len(tr.controls) > 1 and bool(cfg.hinf.alphas)):
        with progress.stage("comparison", "MIMO against every single loudspeaker (largest alpha)"):
            alpha = max(cfg.hinf.alphas)
            mimo = next((d for d in designs if d.kind == "hinf" and d.alpha == alpha), None)
            comparison = compare_single_loudspeakers(cfg, nominal, truth, weights, alpha, mimo,
                                                     spec.f_hz, progress, hinf_design)
    results = summarize(cfg, rooms[0], rooms[1], designs, sim, spec, comparison, progress.timings,
                        dim)
    results.actuator_weight = weight_fit
    for w in results.warnings:
        progress.note(f"WARNING ({w.category}) {w.message}")
    return RunData(cfg=cfg, nominal=nominal, truth=truth, transducers=tr, designs=designs,
                   simulation=sim, spectra=spec, results=results, fem=fem, modes=modes,
                   weights=weights, rooms=rooms)


def run_model(cfg, out_dir, force: bool = False, quiet: bool = True, progress: Progress | None = None,
              figures: bool = True, hinf_design=None, lqg_design=None, nominal=None,
              blas_thread_limit: int | None = 1) -> RunResult:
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
    hinf_design, lqg_design, nominal
        See :func:`compute_run` (replacements for tests and experiments).
    blas_thread_limit : int or None
        BLAS threads during the run (see :func:`blas_threads`); ``None`` leaves them alone.

    Returns
    -------
    RunResult
        The content of ``results.json`` (``result.to_json()``).
    """
    if isinstance(cfg, (str, Path)):
        from acoustics_casadi.config.schema import load_model

        cfg = load_model(cfg)
    check_output(out_dir, force, protect=[cfg.path])    # refuse early, before minutes of work
    progress = progress or Progress(quiet=quiet)
    with blas_threads(blas_thread_limit):
        run = compute_run(cfg, progress, hinf_design=hinf_design, lqg_design=lqg_design,
                          nominal=nominal)
        return write_outputs(run, out_dir, force=force, progress=progress, figures=figures)
