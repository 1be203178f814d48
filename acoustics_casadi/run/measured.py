"""A run whose truth is measured data (``[truth] kind = "measured"``).

The measured room has no states: the designs are made as usual on the nominal plant; then,
instead of the truth simulation, spectra and leak stages, the ``verification`` stage judges each
design on the measured responses (:func:`acoustics_casadi.measure.verify.verify_on_data`:
the Nyquist test, gain, phase and disk margins, the predicted mode-1 reduction at each
microphone, the sampled loop with the measured FIR), and the results folder holds
``results.json`` (:class:`~acoustics_casadi.persistence.measured.MeasuredRunResult`, its
``measured`` section), ``report.md`` (the table of the designs on the data), ``nyquist.png``
(every design's ``det(I - G K)``), the systems (nominal plant, controllers), the model files and,
with ``[implementation]``, the DSP export checked on the data
(:mod:`acoustics_casadi.run.measured_export`).

Units: the loop on the data makes sense only when the nominal plant is in the measured units
(drive to microphone, FS/FS: the measurement chain in the nominal model); until that is in the
model, the data must be in the model's own units (pressure per source strength).

:func:`load_measurement_set` is the one place that reads the ``[measurements]`` table (the
readers' ``acoustics_casadi.run.measurements.load_measurements`` when present, else a small WAV
reader).
"""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.core.progress import Progress
from acoustics_casadi.core.version import __version__
from acoustics_casadi.measure.data import MeasurementSet
from acoustics_casadi.measure.plant import MeasuredPlant
from acoustics_casadi.measure.verify import LoopData, verify_on_data
from acoustics_casadi.persistence.files import atomic_output, write_json
from acoustics_casadi.persistence.measured import (MeasuredDesign, MeasuredRunResult,
                                                   MeasuredSection)
from acoustics_casadi.persistence.results import RunWarning
from acoustics_casadi.persistence.summaries import NominalSummary, Signals, TruthSummary
from acoustics_casadi.presentation.measured import (nyquist_figure, tradeoff_figure,
                                                    tradeoff_points, write_measured_report)
from acoustics_casadi.run.errors import RunError
from acoustics_casadi.run.measured_export import export_on_data
from acoustics_casadi.run.measurements import load_measurements

__all__ = ["load_measurement_set", "measured_plant", "verification_stage", "MeasuredRunData",
           "evaluate_measured", "write_measured_outputs"]


def load_measurement_set(cfg) -> MeasurementSet:
    """The measured responses of the model file's ``[measurements]`` table
    (:func:`acoustics_casadi.run.measurements.load_measurements`)."""
    if cfg.measurements is None:
        raise RunError("[truth] kind = \"measured\" needs the measured responses: add a "
                       "[measurements] table (its paths from every source to every microphone), "
                       "or give a MeasurementSet to compute_run(..., measurements=...)")
    return load_measurements(cfg)


def measured_plant(cfg, data: MeasurementSet) -> MeasuredPlant:
    """The measured room with the model file's roles: primary sources as disturbances, control
    sources as loudspeakers, every microphone a sensor (the controller's inputs, in order)."""
    return MeasuredPlant(data, disturbances=cfg.primary_sources, controls=cfg.control_sources,
                         sensors=cfg.sensor_names)


def _latency(settings, fs_hz) -> int:
    """``[implementation] latency_samples`` when its rate is the measurement's, else 0."""
    plan = settings.implementation
    if plan is not None and fs_hz is not None and abs(plan.fs_hz - fs_hz) <= 1e-9 * fs_hz:
        return int(plan.latency_samples)
    return 0


def verification_stage(truth: MeasuredPlant, designs, mode_hz, latency: int = 0,
                       progress: Progress | None = None) -> tuple:
    """``(verifications, loops, loop_data)``: every design judged on the data.

    Parameters
    ----------
    truth : MeasuredPlant
    designs : list of Design
    mode_hz : (f1, f2)
        The nominal model's first two room modes, Hz (the mode-1 window).
    latency : int
        Loop latency, samples of the measurement's rate.
    progress : Progress, optional

    Returns
    -------
    (dict, dict, LoopData)
        name -> MeasuredVerification; name -> ``(f_hz, det(I - G K))`` for the Nyquist figure.
    """
    progress = progress or Progress(quiet=True)
    data = LoopData.of(truth)
    out, loops = {}, {}
    for d in designs:
        v = verify_on_data(d.controller, data, mode_hz[0], mode_hz[1], latency=latency,
                           name=d.name)
        out[d.name] = v
        loops[d.name] = (v.nyquist.f_hz, v.nyquist.F)       # the refined grid of the test
        gm = v.margins.gain_margin_db
        progress.note(f"{d.name}: {'stable' if v.stable else 'UNSTABLE'} on the data (winding "
                      f"{v.winding_number}), GM {'-' if gm is None else f'{gm:.1f} dB'}, disk "
                      f"margin {v.margins.disk_margin:.3f}")
    return out, loops, data


@dataclass
class MeasuredRunData:
    """Everything a run with a measured truth computed (the counterpart of ``RunData``).

    Attributes
    ----------
    settings : RunSettings
    nominal : ModalModel
    truth : MeasuredPlant
    plants : (Plant, MeasuredPlant)
    transducers : Transducers
    designs : list of Design
    verifications : dict
        name -> MeasuredVerification.
    loops : dict
        name -> ``(f_hz, det(I - G K))``.
    results : MeasuredRunResult
    fem, modes, weights
        As in ``RunData``.
    """

    settings: object
    nominal: object
    truth: MeasuredPlant
    plants: tuple
    transducers: object
    designs: list
    verifications: dict
    loops: dict
    results: MeasuredRunResult
    fem: object = None
    modes: object = None
    weights: object = None


def _result(ctx, settings, truth, verifications, latency, data) -> MeasuredRunResult:
    tr, nominal = ctx.transducers, ctx.nominal
    designs = [MeasuredDesign.of(d, verifications[d.name]) for d in ctx.designs]
    warnings = list(settings.file_warnings)
    warnings += [RunWarning("measured", d.name, w) for d in designs for w in d.warnings]
    section = MeasuredSection(fs_hz=truth.fs_hz, band_hz=[float(data.f_hz[0]),
                                                            float(data.f_hz[-1])],
                              paths=truth.data.summary(), latency_samples=latency,
                              designs=designs)
    return MeasuredRunResult(
        model=settings.model, description=settings.description,
        acoustics_casadi_version=__version__,
        model_file=str(settings.model_file) if settings.model_file else None,
        signals=Signals(primary=tr.primary, control=tr.control, sensor=tr.sensor,
                        primaries=list(tr.primaries), controls=list(tr.controls),
                        sensors=list(tr.sensors), metrics_primary=tr.primary,
                        note="measured truth: the reductions are per disturbance source and "
                             "microphone, predicted from the measured responses"),
        nominal_frequencies_hz=nominal.frequencies_hz.tolist(),
        nominal=NominalSummary(label=nominal.label, n_modes=nominal.n_modes),
        truth=TruthSummary(label=f"measured ({len(truth.data.paths)} paths)", n_modes=0,
                           kind="measured"),
        units={"controller": ctx.plants[0].controller_units, "frequency": "Hz",
               "levels": "dB", "data": sorted({p.unit for p in truth.data.paths})},
        measured=section, warnings=warnings, actuator_weight=ctx.weight_fit,
        timings_s={k: float(v) for k, v in ctx.progress.timings.items()})


def evaluate_measured(ctx, settings) -> MeasuredRunData:
    """The ``verification`` stage of a run with a measured truth (``ctx``: the designed run,
    :class:`acoustics_casadi.run.truths.Designed`)."""
    truth, progress = ctx.plants[1], ctx.progress
    f = ctx.plants[0].modal_frequencies_hz
    f = f[f > 0]
    mode_hz = (float(f[0]), float(f[1]) if f.size > 1 else None)
    latency = _latency(settings, truth.fs_hz)
    with progress.stage("verification", "every design on the measured data: Nyquist, margins, "
                                        "sampled loop with the measured FIR"):
        ver, loops, data = verification_stage(truth, ctx.designs, mode_hz, latency, progress)
    results = _result(ctx, settings, truth, ver, latency, data)
    for w in results.warnings:
        progress.warning(w.category, w.message)
    return MeasuredRunData(settings=settings, nominal=ctx.nominal, truth=truth, plants=ctx.plants,
                           transducers=ctx.transducers, designs=ctx.designs, verifications=ver,
                           loops=loops, results=results, fem=ctx.fem, modes=ctx.modes,
                           weights=ctx.weights)


def _systems(run, folder) -> list:
    from acoustics_casadi.run.outputs import _save_statespace

    sysdir = folder / "systems"
    sysdir.mkdir()
    _save_statespace(sysdir / "nominal_plant.npz", run.plants[0].to_statespace(),
                     f"nominal_plant: {run.plants[0].description}")
    for d in run.designs:
        _save_statespace(sysdir / f"{d.name}.npz", d.controller,
                         f"controller {d.name} ({d.kind.name}), u = K y")
    return sorted(q.name for q in sysdir.iterdir())


def write_measured_outputs(run: MeasuredRunData, out_dir, force: bool = False,
                           progress: Progress | None = None, figures: bool = True):
    """The results folder of a run with a measured truth; returns its MeasuredRunResult."""
    from acoustics_casadi.run.outputs import write_model_files

    progress = progress or Progress(quiet=True)
    res, settings = run.results, run.settings
    with atomic_output(out_dir, force, protect=[settings.model_file]) as tmp:
        if settings.implementation is not None:
            with progress.stage("implementation", "DSP export, checked on the measured data"):
                res.implementation, notes = export_on_data(run, settings.implementation, tmp,
                                                           progress)
            res.warnings += [RunWarning("measured", settings.implementation.controller, n)
                             for n in notes]
        figs = []
        if figures:
            with progress.stage("figures", "the Nyquist loci of the designs on the data"):
                files = nyquist_figure(tmp / "nyquist", run.loops, settings.figures.formats)
                figs = [{"file": files[0].name, "caption": "det(I − G K) of every design on the "
                                                           "measured data (Nyquist)",
                         "paper": ""}]
                if len(res.measured.designs) > 1:
                    pts = tradeoff_points([d.to_json() for d in res.measured.designs])
                    files = tradeoff_figure(tmp / "tradeoff", {settings.model: pts},
                                            settings.figures.formats)
                    figs.append({"file": files[0].name, "caption": "mode-1 reduction against "
                                 "gain margin of the designs on the measured data", "paper": ""})
        with progress.stage("writing", "results.json, report, systems, model files"):
            systems = _systems(run, tmp)
            write_model_files(settings.files, tmp)
            res.files = {"figures": [f["file"] for f in figs], "systems": systems,
                         "report": "report.md"}
            res.timings_s = {k: float(v) for k, v in progress.timings.items() if k != "writing"}
            res.timings_s["wall"] = float(progress.total)      # the run so far, as a model's
            data = res.to_json()
            write_measured_report(tmp / "report.md", data, figs)
            write_json(tmp / "results.json", data)
    return res
