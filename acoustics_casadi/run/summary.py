"""From the stage outputs of a run to its typed :class:`~acoustics_casadi.persistence.results.RunResult`."""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis.loops import close_loop
from acoustics_casadi.core.errors import AcousticsError
from acoustics_casadi.core.version import __version__
from acoustics_casadi.run.warn import run_warnings
from acoustics_casadi.persistence.bands import BandEdges
from acoustics_casadi.persistence.results import (BandMetrics, ControllerResult, NominalSummary,
                                          OpenPrimary, OpenRoomResult, PrimaryResult, RunResult,
                                          Signals, Timings, TruthSummary, Units, energy_unit)

__all__ = ["design_colors", "summarize"]

_TRUTH_FACTS = ("truth_mesh", "n_nodes", "n_cells", "refine", "f_top_hz", "timings_s")


def _nominal_stable(d):
    """The design closed with its own nominal plant is stable (``None`` if it cannot be closed)."""
    try:
        return bool(close_loop(d.plant, d.controller).summary().stable)
    except (AcousticsError, KeyError, np.linalg.LinAlgError):
        return None


def _open(tr, sim, spectra) -> OpenRoomResult:
    first = sim.responses[tr.primary]["open"]
    s = sim.poles["open"]
    m = spectra.metrics[tr.primary]
    per = None
    if len(tr.primaries) > 1:
        per = {p: OpenPrimary(sim.responses[p]["open"].decay_time_60db_s,
                              sim.responses[p]["open"].peak) for p in tr.primaries}
    return OpenRoomResult(decay_time_60db_s=first.decay_time_60db_s, peak_energy=first.peak,
                          least_damped_hz=s.least_damped_hz, least_damped_zeta=s.least_damped_zeta,
                          mode1_peak_hz=next(iter(m.values())).mode1_peak_hz if m else None,
                          per_primary=per)


def _decay(sim, p, name):
    r = sim.responses[p].get(name)
    return r.decay_time_60db_s if r is not None else None


def _controller(d, tr, sim, spectra, color) -> ControllerResult:
    s = sim.poles[d.name]
    m = BandMetrics.of(spectra.metrics[tr.primary].get(d.name),
                       spectra.increases[tr.primary].get(d.name))
    per = None
    if len(tr.primaries) > 1:
        per = {p: PrimaryResult(**vars(BandMetrics.of(spectra.metrics[p].get(d.name),
                                                      spectra.increases[p].get(d.name))),
                                decay_time_60db_s=_decay(sim, p, d.name)) for p in tr.primaries}
    mic_inc = spectra.microphone_increases.get(d.name, {})
    return ControllerResult(
        name=d.name, kind=d.kind.name, alpha=d.parameters.get("alpha"), gamma=d.gamma,
        order=d.order,
        n_controls=len(tr.controls), n_sensors=len(tr.sensors), stable_with_truth=bool(s.stable),
        **vars(m), decay_time_60db_s=_decay(sim, tr.primary, d.name),
        least_damped_hz=s.least_damped_hz, least_damped_zeta=s.least_damped_zeta,
        max_real_pole=s.max_real, nominal_closed_loop_stable=_nominal_stable(d),
        synthesis_s=d.seconds, label=d.label, color=color, parameters=d.parameters,
        settings=dict(d.settings),
        microphones={mic: BandMetrics.of(v, mic_inc.get(mic))
                     for mic, v in spectra.microphones.get(d.name, {}).items()},
        per_primary=per)


def _transducers(plant):
    """The ``transducers`` entry of ``results.json`` (None for a bare room)."""
    t = plant.transducers
    if t is None:
        return None
    spk, mic = t.speaker, t.microphone
    return {"loudspeaker": {"name": spk.name, "Re_ohm": spk.Re, "Le_H": spk.Le, "Bl_Tm": spk.Bl,
                            "Mms_kg": spk.Mms, "Cms_m_per_N": spk.Cms, "Rms_kg_per_s": spk.Rms,
                            "Sd_m2": spk.Sd, "fs_hz": spk.fs_hz, "Qts": spk.Qts},
            "microphone": {"name": mic.name, "sensitivity_V_per_Pa": mic.sensitivity,
                           "cutoff_hz": mic.cutoff_hz, "order": mic.order},
            "control_source": t.control, "microphone_position": t.sensor,
            "source_volume": t.source_volume, "depth_m": t.depth,
            "excursion_weight": t.excursion_weight}


def design_colors(designs) -> dict:
    """name -> colour: each kind's family spread over its colour map in design-point order."""
    out = {}
    for k in dict.fromkeys(d.kind for d in designs):
        fam = sorted((d for d in designs if d.kind is k),
                     key=lambda d: (d.value is None, d.value or 0.0))
        out.update({d.name: c for d, c in zip(fam, k.colors(len(fam)))})
    return out


def summarize(settings, transducers, nominal, truth, designs, sim, spectra, comparison,
              timings: dict, dim: int) -> RunResult:
    """The :class:`RunResult` of a run with its warnings (``files`` is filled in when the folder
    is written).

    Parameters
    ----------
    settings : RunSettings
        The model file's name, description, path, truth kind, ``f_max_hz``, warning threshold
        and warnings (:func:`acoustics_casadi.run.settings.run_settings`).
    transducers : Transducers
        The sources by role and the microphones.
    nominal, truth : Plant
        The plants the designs were made on and closed with.
    designs : list of Design
    sim : Simulation
    spectra : Spectra
    comparison : ComparisonResult or None
    timings : dict
        Stage -> seconds (``Progress.timings``).
    dim : int
        Room dimension (sets the energy unit).
    """
    s, tr = settings, transducers
    nominal_plant, truth_plant = nominal, truth
    nominal, truth = nominal_plant.model, truth_plant.model
    weighted_s = [d.seconds for d in designs if d.generalized_plant is not None]
    colors = design_colors(designs)
    res = RunResult(
        bands=BandEdges.of(spectra.bands, s.f_max_hz) if spectra.bands else None,
        model=s.model, description=s.description, acoustics_casadi_version=__version__,
        model_file=str(s.model_file) if s.model_file else None,
        signals=Signals(primary=tr.primary, control=tr.control, sensor=tr.sensor,
                        primaries=list(tr.primaries), controls=list(tr.controls),
                        sensors=list(tr.sensors), metrics_primary=tr.primary),
        open=_open(tr, sim, spectra),
        controllers=[_controller(d, tr, sim, spectra, colors[d.name]) for d in designs],
        nominal_frequencies_hz=nominal.frequencies_hz.tolist(),
        truth_frequencies_hz=truth.frequencies_hz.tolist(),
        nominal=NominalSummary(label=nominal.label, n_modes=nominal.n_modes),
        truth=TruthSummary(label=truth.label, n_modes=truth.n_modes, kind=s.truth_kind,
                           **{k: truth.extra[k] for k in _TRUTH_FACTS if k in truth.extra}),
        units=Units(energy=energy_unit(dim), controller=nominal_plant.controller_units),
        transducers=_transducers(nominal_plant),
        single_loudspeaker_comparison=comparison,
        timings_s=Timings.of(timings, float(np.mean(weighted_s)) if weighted_s else None))
    res.warnings = run_warnings(res, s.max_increase_db, file_warnings=s.file_warnings)
    return res
