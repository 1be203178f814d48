"""The ``simulation``, ``spectra`` and ``comparison`` stages: every controller with the truth model.

* :func:`simulate`: the open room and each controller closed with the truth model, stability
  from the closed-loop poles, ``E(t)`` after a unit impulse of every primary source (CasADi
  CVODES, all loops at once: :func:`acoustics_casadi.analysis.timeresponse.impulse_energies`).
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
from acoustics_casadi.analysis.spectra import (LOG_SPAN, energy_spectrum, frequency_grid,
                                               pressure_metrics, pressure_spectrum,
                                               spectrum_metrics, to_db)
from acoustics_casadi.analysis.timeresponse import impulse_energies
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.persistence.results import BandMetrics, ComparisonResult, ComparisonRow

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


def simulate(truth, designs, duration_s, n_samples, progress: Progress | None = None) -> Simulation:
    """Close every design with the truth plant and integrate ``E(t)`` of the stable loops.

    Parameters
    ----------
    truth : Plant
        The truth plant (bare, or with the transducers: volts-to-volts controllers).
    designs : list of Design
    duration_s : float
        Impulse-response horizon, s.
    n_samples : int
        Points of the output time grid.
    progress : Progress, optional
        A note per unstable loop.
    """
    progress = progress or Progress(quiet=True)
    ol = open_loop(truth)
    loops = {d.name: close_loop(truth, d.controller, label=d.name) for d in designs}
    poles = {"open": ol.summary()} | {n: cl.summary() for n, cl in loops.items()}
    jobs = []
    for name, loop in ({"open": ol} | loops).items():
        if name != "open" and not poles[name].stable:
            progress.note(f"{name}: UNSTABLE with the truth model (max Re p = "
                          f"{poles[name].max_real:.3g} 1/s)")
            continue
        jobs += [(p, name, loop, i) for i, p in enumerate(truth.disturbances)]

    energies = impulse_energies([(loop, i) for _, _, loop, i in jobs], duration_s, n_samples,
                                processes=2)        # the groups in two halves where fork works
    responses = {p: {} for p in truth.disturbances}
    for (p, name, _, _), resp in zip(jobs, energies):
        responses[p][name] = resp
    return Simulation(open_loop=ol, loops=loops, poles=poles, responses=responses)


def spectra(truth, simulation: Simulation, f_max_hz, n_points, zeta, n_controlled) -> Spectra:
    """Energy and pressure spectra of every stable loop and their metrics.

    Parameters
    ----------
    truth : Plant
        Its natural frequencies set the bands of the metrics.
    simulation : Simulation
    f_max_hz : float
        Top of the spectra, Hz.
    n_points : int
        Points of the uniform grid (the loops' pole frequencies are added).
    zeta : float
        Modal damping ratio of the truth model (sets the allowance at the band edge).
    n_controlled : int
        The nominal model's mode count ``n``: the controlled band ends at truth mode ``n``, the
        residual band starts at ``n + 1``.
    """
    sim, primaries, mics = simulation, list(truth.disturbances), list(truth.pressures)
    ol = sim.open_loop
    stable = {n: cl for n, cl in sim.loops.items() if sim.stable(n)}
    # a sealed room (the 0 Hz mode without a leak) has a pole at s = 0: the grid starts one step up
    f_min = f_max_hz / (n_points - 1) if truth.leak_time_s == float("inf") else 0.0
    f = frequency_grid(f_max_hz, n_points, [ol.poles()] + [cl.poles() for cl in stable.values()],
                       f_min_hz=f_min)
    # log-spaced points below mode 1, where the 0 Hz mode acts (the figures' log axis)
    f = np.union1d(f, np.geomspace(f_max_hz / LOG_SPAN, truth.modal_frequencies_hz[0], 100))
    fr, n = truth.modal_frequencies_hz, n_controlled
    energy = {p: {"open": to_db(energy_spectrum(ol, f, i))} for i, p in enumerate(primaries)}
    pressure = {"open": to_db(pressure_spectrum(ol, f, mics, 0))}
    metrics, mic_metrics = {p: {} for p in primaries}, {}
    incs, mic_incs = {p: {} for p in primaries}, {}
    for name, cl in stable.items():
        for i, p in enumerate(primaries):
            energy[p][name] = to_db(energy_spectrum(cl, f, i))
            metrics[p][name] = spectrum_metrics(f, energy[p]["open"], energy[p][name], fr, ol, cl,
                                                zeta=zeta, f_max_hz=f_max_hz, input_index=i,
                                                n_controlled=n)
            incs[p][name] = increase_metrics(f, energy[p]["open"], energy[p][name], fr, f_max_hz,
                                             n)
        pressure[name] = to_db(pressure_spectrum(cl, f, mics, 0))
        mic_metrics[name] = pressure_metrics(f, pressure["open"], pressure[name], fr, ol, cl, mics,
                                             metrics[primaries[0]][name].mode1_peak_hz, 0,
                                             zeta=zeta, f_max_hz=f_max_hz, n_controlled=n)
        rows = increase_metrics(f, np.atleast_2d(pressure["open"]), np.atleast_2d(pressure[name]),
                                fr, f_max_hz, n)
        mic_incs[name] = dict(zip(mics, rows))
    return Spectra(f_hz=f, energy_db=energy, pressure_db=pressure, metrics=metrics,
                   microphones=mic_metrics, increases=incs, microphone_increases=mic_incs,
                   bands=frequency_bands(fr, n, zeta, f_max_hz))


def evaluate_controller(truth, K, f_hz, open_loop_, zeta, f_max_hz, n_controlled, open_db=None,
                        label="closed loop"):
    """Close ``K`` with the truth plant and give stability and the energy metrics per primary.

    Parameters
    ----------
    truth : Plant
    K : control.StateSpace
        ``u = K y``.
    f_hz : (K,) ndarray
        Frequency grid, Hz.
    open_loop_ : ClosedLoop
        The open room with the same disturbances.
    zeta : float
        Modal damping ratio of the truth model.
    f_max_hz : float
        Top of the spectra, Hz.
    n_controlled : int
        The nominal model's mode count (the bands).
    open_db : dict, optional
        primary -> open-loop energy spectrum (dB) on ``f_hz``.
    label : str

    Returns
    -------
    (ClosedLoop, PoleSummary, dict, dict)
        The loop, its pole summary and, when stable, ``{primary: SpectrumMetrics}`` and
        ``{primary: IncreaseMetrics}``.
    """
    cl = close_loop(truth, K, label=label)
    summ = cl.summary()
    metrics, increases = {}, {}
    if summ.stable:
        fr = truth.modal_frequencies_hz
        for i, p in enumerate(truth.disturbances):
            od = open_db[p] if open_db is not None else to_db(energy_spectrum(open_loop_, f_hz, i))
            cd = to_db(energy_spectrum(cl, f_hz, i))
            metrics[p] = spectrum_metrics(f_hz, od, cd, fr, open_loop_, cl, zeta=zeta,
                                          f_max_hz=f_max_hz, input_index=i,
                                          n_controlled=n_controlled)
            increases[p] = increase_metrics(f_hz, od, cd, fr, f_max_hz, n_controlled)
    return cl, summ, metrics, increases


def compare_single_loudspeakers(request, nominal, truth, weights, mimo, f_hz, zeta, f_max_hz,
                                progress: Progress | None = None) -> ComparisonResult:
    """A MIMO design against one design per single loudspeaker (same kind, design point,
    weights, microphones and nominal model), each closed with the truth plant.

    Every single-loudspeaker design uses one control channel and *all* microphones, so the only
    difference from the MIMO design is the number of loudspeakers. Energy metrics are for the
    first primary source.

    Parameters
    ----------
    request : DesignRequest
        The design to compare (the largest alpha of the H-infinity designs in a run).
    nominal, truth : Plant
    weights : Weights
    mimo : Design or None
        The MIMO design of ``request`` if already computed.
    f_hz : array_like
        Frequency grid, Hz.
    zeta : float
        Modal damping ratio of the truth model.
    f_max_hz : float
    progress : Progress, optional
    """
    progress = progress or Progress(quiet=True)
    primaries, sensors = list(truth.disturbances), list(truth.sensors)
    ol = open_loop(truth)
    open_db = {p: to_db(energy_spectrum(ol, f_hz, i)) for i, p in enumerate(primaries)}
    rows = []
    for ctrl in [list(nominal.controls)] + [[c] for c in nominal.controls]:
        if mimo is not None and ctrl == list(nominal.controls):
            d = mimo
        else:
            d = request.kind.design(nominal.with_controls(ctrl), weights, request.table,
                                    request.value)
        _, summ, met, inc = evaluate_controller(truth.with_controls(ctrl), d.controller, f_hz, ol,
                                                zeta, f_max_hz, nominal.n_modes, open_db,
                                                label=f"{d.kind.title} {'+'.join(ctrl)}")
        m = BandMetrics.of(met.get(primaries[0]), inc.get(primaries[0]))
        rows.append(ComparisonRow(controls=ctrl, sensors=sensors, gamma=d.gamma,
                                  stable_with_truth=bool(summ.stable), synthesis_s=d.seconds,
                                  **vars(m)))
        progress.note(f"comparison {'+'.join(ctrl)}: stable {summ.stable}, mode 1 "
                      f"{m.reduction_db_at_mode1} dB")
    singles = [r for r in rows[1:] if r.reduction_db_at_mode1 is not None]
    best = max(singles, key=lambda r: r.reduction_db_at_mode1) if singles else None
    diff = (rows[0].reduction_db_at_mode1 - best.reduction_db_at_mode1
            if best is not None and rows[0].reduction_db_at_mode1 is not None else None)
    return ComparisonResult(alpha=float(request.value), primary=primaries[0], designs=rows,
                            best_single=best.controls if best else None,
                            mimo_minus_best_single_db=diff)
