"""The ``simulation``, ``spectra`` and ``comparison`` stages: every controller with the truth model.

* :func:`simulate`: the open room and each controller closed with the truth model, stability
  from the closed-loop poles, ``E(t)`` after a unit impulse of every primary source (CasADi
  CVODES, :func:`acoustics_casadi.analysis.timeresponse.impulse_energy`).
* :func:`spectra`: the energy spectra of every stable loop for every primary source, the
  pressure spectra at the microphones (first primary source), and their metrics.
* :func:`compare_single_loudspeakers`: the MIMO H-infinity design against one design per single
  loudspeaker.

An unstable closed loop has no responses, spectra or metrics (its energy grows without bound);
the open room is always simulated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.metrics import Bands, frequency_bands, increase_metrics
from acoustics_casadi.core.parallel import fork_split
from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid, pressure_metrics,
                                               pressure_spectrum, spectrum_metrics, to_db)
from acoustics_casadi.analysis.timeresponse import impulse_energy
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.run.designs import PipelineError, Transducers, design_hinf
from acoustics_casadi.persistence.results import BandMetrics, ComparisonResult, ComparisonRow
from acoustics_casadi.run.rooms import Room

__all__ = ["Simulation", "Spectra", "simulate", "spectra", "truth_zeta", "evaluate_controller",
           "compare_single_loudspeakers"]


def truth_zeta(cfg) -> float:
    """The modal damping ratio of the truth model (sets the controlled band's top edge)."""
    if cfg.truth.modal_ratio is not None:
        return cfg.truth.modal_ratio
    return cfg.damping.modal_ratio or 0.01


@dataclass
class Simulation:
    """The loops with the truth model and their impulse responses.

    Attributes
    ----------
    open_loop : ClosedLoop
        The room without control (inputs: every primary source).
    loops : dict
        controller name -> ClosedLoop.
    poles : dict
        ``"open"`` and every controller name -> PoleSummary.
    responses : dict
        primary source -> {``"open"`` or controller name -> EnergyResponse} (stable loops only).
    """

    open_loop: object
    loops: dict
    poles: dict
    responses: dict

    def stable(self, name: str) -> bool:
        """The loop ``name`` is stable."""
        return bool(self.poles[name].stable)


@dataclass
class Spectra:
    """Spectra on one frequency grid and their metrics (stable loops only).

    Attributes
    ----------
    f_hz : (K,) ndarray
        Uniform grid plus the damped natural frequencies of the loops, Hz.
    energy_db : dict
        primary -> {loop name -> (K,) energy spectrum, dB}.
    pressure_db : dict
        loop name -> (n_mic, K) pressure spectra at the microphones (first primary), dB.
    metrics : dict
        primary -> {controller name -> SpectrumMetrics}.
    microphones : dict
        controller name -> {microphone -> SpectrumMetrics}.
    increases : dict
        primary -> {controller name -> IncreaseMetrics} of the energy spectra.
    microphone_increases : dict
        controller name -> {microphone -> IncreaseMetrics} of the pressure spectra.
    bands : Bands
        The controlled and residual bands of the metrics
        (:func:`~acoustics_casadi.analysis.metrics.frequency_bands`, ``n = [nominal] n_modes``).
    """

    f_hz: np.ndarray
    energy_db: dict
    pressure_db: dict
    metrics: dict
    microphones: dict
    increases: dict
    microphone_increases: dict
    bands: Bands | None = None


def simulate(cfg, truth, designs, progress: Progress | None = None) -> Simulation:
    """Close every design with the truth model and integrate ``E(t)`` of the stable loops.

    Parameters
    ----------
    cfg : ModelConfig
        ``[simulation] duration_s, n_samples``.
    truth : ModalModel or Room
        The truth model (a :class:`~acoustics_casadi.run.rooms.Room` coupled with
        ``[transducers]`` closes volts-to-volts controllers).
    designs : list of Design
    progress : Progress, optional
        A note per unstable loop.
    """
    progress = progress or Progress(quiet=True)
    tr, sim, room = Transducers.of(cfg), cfg.simulation, Room.of(truth)
    ol = room.open_loop(tr)
    loops = {d.name: room.close_loop(d.controller, tr, label=d.name) for d in designs}
    poles = {"open": ol.summary()} | {n: cl.summary() for n, cl in loops.items()}
    jobs = []
    for name, loop in ({"open": ol} | loops).items():
        if name != "open" and not poles[name].stable:
            progress.note(f"{name}: UNSTABLE with the truth model (max Re p = "
                          f"{poles[name].max_real:.3g} 1/s)")
            continue
        jobs += [(p, name, loop, i) for i, p in enumerate(tr.primaries)]

    def integrate(part):
        return [impulse_energy(loop, sim.duration_s, sim.n_samples, input_index=i)
                for _, _, loop, i in part]

    k = (len(jobs) + 1) // 2  # two halves at once (core.parallel), the same numbers either way
    first, second = fork_split(lambda: integrate(jobs[:k]), lambda: integrate(jobs[k:]))
    responses = {p: {} for p in tr.primaries}
    for (p, name, _, _), resp in zip(jobs, first + second):
        responses[p][name] = resp
    return Simulation(open_loop=ol, loops=loops, poles=poles, responses=responses)


def spectra(cfg, truth, simulation: Simulation) -> Spectra:
    """Energy and pressure spectra of every stable loop and their metrics.

    Parameters
    ----------
    cfg : ModelConfig
        ``[spectra] f_max_hz, n_points``; ``[nominal] n_modes`` is the ``n`` of the bands (the
        controlled band ends at truth mode ``n``, the residual band starts at ``n + 1``).
    truth : ModalModel or Room
        Its natural frequencies set the bands of the metrics.
    simulation : Simulation
    """
    tr, sp, sim = Transducers.of(cfg), cfg.spectra, simulation
    truth = Room.of(truth).model
    ol = sim.open_loop
    stable = {n: cl for n, cl in sim.loops.items() if sim.stable(n)}
    f = frequency_grid(sp.f_max_hz, sp.n_points, [ol.poles()] + [cl.poles() for cl in stable.values()])
    zeta, fr, n = truth_zeta(cfg), truth.frequencies_hz, cfg.nominal.n_modes
    energy = {p: {"open": to_db(energy_spectrum(ol, f, i))} for i, p in enumerate(tr.primaries)}
    pressure = {"open": to_db(pressure_spectrum(ol, f, list(tr.sensors), 0))}
    metrics, mics = {p: {} for p in tr.primaries}, {}
    incs, mic_incs = {p: {} for p in tr.primaries}, {}
    for name, cl in stable.items():
        for i, p in enumerate(tr.primaries):
            energy[p][name] = to_db(energy_spectrum(cl, f, i))
            metrics[p][name] = spectrum_metrics(f, energy[p]["open"], energy[p][name], fr, ol, cl,
                                                zeta=zeta, f_max_hz=sp.f_max_hz, input_index=i,
                                                n_controlled=n)
            incs[p][name] = increase_metrics(f, energy[p]["open"], energy[p][name], fr, sp.f_max_hz,
                                             n)
        pressure[name] = to_db(pressure_spectrum(cl, f, list(tr.sensors), 0))
        mics[name] = pressure_metrics(f, pressure["open"], pressure[name], fr, ol, cl,
                                      list(tr.sensors), metrics[tr.primary][name].mode1_peak_hz, 0,
                                      zeta=zeta, f_max_hz=sp.f_max_hz, n_controlled=n)
        rows = increase_metrics(f, np.atleast_2d(pressure["open"]), np.atleast_2d(pressure[name]),
                                fr, sp.f_max_hz, n)
        mic_incs[name] = dict(zip(tr.sensors, rows))
    return Spectra(f_hz=f, energy_db=energy, pressure_db=pressure, metrics=metrics, microphones=mics,
                   increases=incs, microphone_increases=mic_incs,
                   bands=frequency_bands(fr, n, zeta, sp.f_max_hz))


def evaluate_controller(cfg, truth, K, primaries, controls, sensors, f_hz, open_loop_,
                        open_db=None, label="closed loop", n_controlled=None):
    """Close ``K`` with the truth model and give stability and the energy metrics per primary.

    Parameters
    ----------
    cfg : ModelConfig
    truth : ModalModel
    K : control.StateSpace
        ``u = K y``.
    primaries, controls, sensors : list of str
    f_hz : (K,) ndarray
        Frequency grid, Hz.
    open_loop_ : ClosedLoop
        The open room with the same primaries.
    open_db : dict, optional
        primary -> open-loop energy spectrum (dB) on ``f_hz``.
    label : str
    n_controlled : int, optional
        The nominal model's mode count (the bands); default ``[nominal] n_modes``.

    Returns
    -------
    (ClosedLoop, PoleSummary, dict)
        The loop, its pole summary and, when stable, ``{primary: SpectrumMetrics}``.
    """
    cl = close_loop(truth, K, primaries, controls, sensors, label=label)
    summ = cl.summary()
    metrics = {}
    if summ.stable:
        for i, p in enumerate(primaries):
            od = open_db[p] if open_db is not None else to_db(energy_spectrum(open_loop_, f_hz, i))
            cd = to_db(energy_spectrum(cl, f_hz, i))
            metrics[p] = spectrum_metrics(f_hz, od, cd, truth.frequencies_hz, open_loop_, cl,
                                          zeta=truth_zeta(cfg), f_max_hz=cfg.spectra.f_max_hz,
                                          input_index=i, n_controlled=n_controlled
                                          or cfg.nominal.n_modes)
    return cl, summ, metrics


def compare_single_loudspeakers(cfg, nominal, truth, weights, alpha=None, mimo=None, f_hz=None,
                                progress: Progress | None = None,
                                hinf_design=None) -> ComparisonResult:
    """The MIMO H-infinity design against one design per single loudspeaker (same alpha, weights,
    microphones and nominal model), each closed with the truth model.

    Every single-loudspeaker design uses one control source and *all* microphones, so the only
    difference from the MIMO design is the number of loudspeakers. Energy metrics are for the
    first primary source.

    Parameters
    ----------
    cfg : ModelConfig
    nominal, truth : ModalModel
    weights : (StateSpace, StateSpace)
        ``(W_a, W_s)``.
    alpha : float, optional
        Default: the largest of ``[hinf] alphas``.
    mimo : Design, optional
        The MIMO design at this alpha if already computed.
    f_hz : array_like, optional
        Frequency grid (default: ``[spectra]`` uniform grid plus the open-loop pole frequencies).
    progress : Progress, optional
    hinf_design : callable, optional
        See :func:`acoustics_casadi.run.designs.design_hinf`.
    """
    progress = progress or Progress(quiet=True)
    tr = Transducers.of(cfg)
    primaries, sensors = list(tr.primaries), list(tr.sensors)
    if alpha is None:
        if not cfg.hinf.alphas:
            raise PipelineError("the comparison needs an alpha ([hinf] alphas is empty)")
        alpha = max(cfg.hinf.alphas)
    ol = open_loop(truth, primaries, sensors)
    if f_hz is None:
        f_hz = frequency_grid(cfg.spectra.f_max_hz, cfg.spectra.n_points, [ol.poles()])
    open_db = {p: to_db(energy_spectrum(ol, f_hz, i)) for i, p in enumerate(primaries)}
    rows = []
    for ctrl in [list(tr.controls)] + [[c] for c in tr.controls]:
        if mimo is not None and ctrl == list(tr.controls):
            d = mimo
        else:
            d = design_hinf(cfg, nominal, alpha, ctrl[0] if len(ctrl) == 1 else ctrl, tr.sensor,
                            weights, hinf_design)
        _, summ, met = evaluate_controller(cfg, truth, d.controller, primaries, ctrl, sensors, f_hz,
                                           ol, open_db, label=f"H-inf {'+'.join(ctrl)}")
        m = BandMetrics.of(met.get(primaries[0]))
        rows.append(ComparisonRow(controls=ctrl, sensors=sensors, gamma=d.gamma,
                                  stable_with_truth=bool(summ.stable), synthesis_s=d.seconds,
                                  **vars(m)))
        progress.note(f"comparison {'+'.join(ctrl)}: stable {summ.stable}, mode 1 "
                      f"{m.reduction_db_at_mode1} dB")
    singles = [r for r in rows[1:] if r.reduction_db_at_mode1 is not None]
    best = max(singles, key=lambda r: r.reduction_db_at_mode1) if singles else None
    diff = (rows[0].reduction_db_at_mode1 - best.reduction_db_at_mode1
            if best is not None and rows[0].reduction_db_at_mode1 is not None else None)
    return ComparisonResult(alpha=float(alpha), primary=primaries[0], designs=rows,
                            best_single=best.controls if best else None,
                            mimo_minus_best_single_db=diff)
