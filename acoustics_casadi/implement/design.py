"""From a generalized plant to a DSP controller checked on the truth model (plain objects only).

:func:`implement_controller` checks the sample rate and latency, designs by one of the two routes
of :mod:`acoustics_casadi.implement.discretise`, reduces the order (a given order, or the lowest
one keeping the full design's performance), forms the cascade of sections and verifies the
sampled loop with the truth model. Nothing here reads files: the command line (and a run) pass
the generalized plant, the truth room and the numbers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from acoustics_casadi.core.checks import positive
from acoustics_casadi.core.errors import InputError
from acoustics_casadi.implement import discretise as dis
from acoustics_casadi.implement.reduce import (Reduced, UnstableReductionError,
                                               balanced_truncation, check_order, lowest_order)
from acoustics_casadi.implement.sampled import (SampledMetrics, sampled_loop, sampled_metrics,
                                                sampled_open_loop)
from acoustics_casadi.implement.sos import SosCheck, check_sos, ss_to_sos
from acoustics_casadi.synthesis.generalized import GeneralizedPlant

__all__ = ["Implementation", "implement_controller", "check_sample_rate", "ws_cutoff_hz"]


def ws_cutoff_hz(gp: GeneralizedPlant) -> float | None:
    """W_s's corner frequency estimated from its poles (largest ``|p| / 2 pi``, Hz)."""
    ws = gp.info.get("W_s")
    if ws is None or np.size(ws[0]) == 0:
        return None
    return float(np.max(np.abs(np.linalg.eigvals(np.atleast_2d(ws[0])))) / (2 * np.pi))


def check_sample_rate(fs_hz, nominal_freqs_hz, ws_cutoff=None) -> float:
    """``fs_hz`` if at least twice the highest nominal mode and twice W_s's cut-off.

    Parameters
    ----------
    fs_hz : float
        Sample rate, Hz.
    nominal_freqs_hz : array_like
        Natural frequencies of the nominal model, Hz.
    ws_cutoff : float, optional
        W_s's cut-off frequency, Hz.
    """
    fs = positive(fs_hz, "fs", "Hz")
    f_top = float(np.max(nominal_freqs_hz))
    if fs < 2 * f_top:
        raise dis.DiscreteError(
            f"fs = {fs:g} Hz is below twice the highest nominal mode ({f_top:.1f} Hz): the "
            f"controller cannot act on it; use fs >= {2 * f_top:.0f} Hz")
    if ws_cutoff is not None and fs < 2 * ws_cutoff:
        raise dis.DiscreteError(
            f"fs = {fs:g} Hz is below twice W_s's cut-off ({ws_cutoff:.1f} Hz): the performance "
            f"weight is not representable; use fs >= {2 * ws_cutoff:.0f} Hz")
    return fs


@dataclass
class Implementation:
    """A discrete controller ready for a DSP, with its verification.

    Attributes
    ----------
    controller : DiscreteSystem
        The final (reduced) discrete controller, ``u = K y``.
    full_discrete : DiscreteSystem
        The full-order discrete controller of the route.
    full_continuous : object or None
        Route ``"discretise"``: the continuous design (with the Pade states).
    reduced : Reduced or None
        The reduction (continuous for ``"discretise"``, discrete for ``"design-discrete"``).
    sos : ndarray
        Cascade of sections (float64), gain in the first.
    sos_check : SosCheck
    metrics : SampledMetrics
        Sampled loop with the truth model, final controller.
    metrics_full : SampledMetrics
        The same with the full-order discrete controller.
    fs_hz, latency, route, method, pade_order, prewarp_hz, gamma : as used
    orders_tried : list of (int, dict)
    timings : dict
        Seconds per step.
    """

    controller: dis.DiscreteSystem
    full_discrete: dis.DiscreteSystem
    full_continuous: object
    reduced: Reduced | None
    sos: np.ndarray
    sos_check: SosCheck
    metrics: SampledMetrics
    metrics_full: SampledMetrics
    fs_hz: float
    latency: int
    route: str
    method: str
    pade_order: int | None
    prewarp_hz: float | None
    gamma: float
    orders_tried: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    spectra: tuple | None = None


def implement_controller(gp: GeneralizedPlant, truth, fs_hz, latency, *, route="discretise",
                         order=None, auto_order=False, primary="primary", control="control",
                         sensor="mic", nominal_freqs_hz=None, ws_cutoff=None, pade_order=3,
                         method="tustin", prewarp_hz=None, f_max_hz=1000.0, zeta=0.01,
                         duration_s=1.5, n_points=4000, hinf_kwargs=None,
                         n_controlled=None) -> Implementation:
    """Design, reduce, discretise and verify a controller for a DSP.

    Parameters
    ----------
    gp : GeneralizedPlant
        The continuous generalized plant of Eq. 20 (its ``info`` holds the state partition).
    truth : ModalModel or RoomSystem
        The truth model for the verification.
    fs_hz : float
        Sample rate, Hz (>= twice the highest nominal mode and twice W_s's cut-off).
    latency : int
        Loop delay in samples (>= 0).
    route : {"discretise", "design-discrete"}
        See :mod:`acoustics_casadi.implement.discretise`.
    order : int, optional
        Controller order after balanced truncation (default: the full order).
    auto_order : bool
        Choose the lowest order keeping the mode-1 reduction within 0.5 dB and the largest
        increase in the residual band within +0.5 dB of the full-order sampled loop.
    primary, control, sensor : str
        Signal names in ``truth``.
    nominal_freqs_hz : array_like, optional
        Nominal modes (Hz) for the sample-rate check (default: from ``gp.info["nominal"]``).
    ws_cutoff : float, optional
        W_s's cut-off, Hz (default: estimated from its poles).
    pade_order : int
        Route ``"discretise"``: order of the Pade delay.
    method : {"tustin", "zoh"}
        Route ``"discretise"``: discretisation of the controller.
    prewarp_hz : float, optional
        Tustin prewarp frequency (default: the truth model's mode 1), Hz.
    f_max_hz, zeta, duration_s, n_points
        As in :func:`acoustics_casadi.implement.sampled.sampled_metrics`.
    hinf_kwargs : dict, optional
        Passed to :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`.
    n_controlled : int, optional
        The nominal model's mode count ``n`` (the controlled band ends at truth mode ``n``, the
        residual band starts at ``n + 1``); default: the number of ``nominal_freqs_hz``.
    """
    t0 = time.perf_counter()
    timings = {}
    latency = dis.check_latency(latency)
    if route not in dis.ROUTES:
        raise InputError(f"route must be one of {dis.ROUTES}, got {route!r}")
    if order is not None and auto_order:
        raise InputError("give either order or auto_order, not both")
    if nominal_freqs_hz is None:
        nominal_freqs_hz = gp.info["nominal"].frequencies_hz
    n_controlled = int(np.size(nominal_freqs_hz)) if n_controlled is None else n_controlled
    fs = check_sample_rate(fs_hz, nominal_freqs_hz, ws_cutoff if ws_cutoff is not None
                           else ws_cutoff_hz(gp))
    dt = 1.0 / fs
    truth_f = np.asarray(truth.frequencies_hz, dtype=float)
    prewarp_hz = float(truth_f[0]) if prewarp_hz is None and method == "tustin" else prewarp_hz
    hk = dict(hinf_kwargs or {})

    if route == "discretise":
        Kd_full, design = dis.design_discretise(gp, fs, latency, pade_order, method, prewarp_hz,
                                                **hk)
        Kc_full = design.controller
        full_order = Kc_full.nstates

        def to_discrete(red):
            return dis.discretise_controller(red, dt, method, prewarp_hz)
    else:
        Kd_full, design = dis.design_discrete(gp, fs, latency, **hk)
        Kc_full = None
        full_order = Kd_full.order

        def to_discrete(red):
            return red.discrete()
    timings["design"] = time.perf_counter() - t0
    if order is not None:
        order = check_order(order, full_order)

    ol = sampled_open_loop(truth, fs, primary, sensor)

    def evaluate(Kd):
        lp = sampled_loop(truth, Kd, latency, primary, control, sensor)
        return sampled_metrics(truth, lp, ol, f_max_hz=f_max_hz, n_points=n_points, zeta=zeta,
                               duration_s=duration_s, n_controlled=n_controlled)

    t = time.perf_counter()
    m_full = evaluate(Kd_full)
    timings["verify_full"] = time.perf_counter() - t
    base = Kc_full if route == "discretise" else Kd_full
    reduced, tried = None, []
    t = time.perf_counter()
    if auto_order:
        if not m_full.stable_with_truth:
            raise UnstableReductionError("the full-order discrete controller already "
                                         "destabilises the truth model: lower alpha, the latency "
                                         "or raise fs")
        cache = {}

        def ev_red(red):
            cache[red.order] = (red, evaluate(to_discrete(red)))
            return cache[red.order][1].as_dict()
        reduced, _, tried = lowest_order(base, ev_red, m_full.as_dict())
        Kd, m = to_discrete(reduced), cache[reduced.order][1]
    elif order is not None and order < full_order:
        reduced = balanced_truncation(base, order)
        Kd = to_discrete(reduced)
        m = evaluate(Kd)
        if not m.stable_with_truth:
            low = None
            for r in range(1, full_order + 1):
                try:
                    red_r = balanced_truncation(base, r)
                except InputError:
                    continue
                if evaluate(to_discrete(red_r)).stable_with_truth:
                    low = red_r.order
                    break
            raise UnstableReductionError(
                f"the controller reduced to order {reduced.order} destabilises the truth model "
                f"(sampled loop, spectral radius {m.spectral_radius:.6f}); "
                + (f"the lowest stable order found is {low}: use --order {low} or higher, or "
                   "--auto-order" if low is not None else
                   "no reduced order is stable: use the full order"))
    else:
        Kd, m = Kd_full, m_full
    timings["reduce_verify"] = time.perf_counter() - t
    if not m.stable_with_truth:
        raise UnstableReductionError(
            f"the discrete controller (order {Kd.order}, route {route}) destabilises the truth "
            f"model in the sampled loop at fs = {fs:g} Hz with latency {latency} (spectral radius "
            f"{m.spectral_radius:.6f}): raise fs, lower the latency or alpha, or try the other "
            "route")
    t = time.perf_counter()
    sos = ss_to_sos(Kd)
    chk = check_sos(Kd, sos)
    timings["sos"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return Implementation(controller=Kd, full_discrete=Kd_full, full_continuous=Kc_full,
                          reduced=reduced, sos=sos, sos_check=chk, metrics=m, metrics_full=m_full,
                          fs_hz=fs, latency=latency, route=route,
                          method=method if route == "discretise" else "bilinear",
                          pade_order=pade_order if route == "discretise" else None,
                          prewarp_hz=prewarp_hz if route == "discretise" else None,
                          gamma=float(design.gamma), orders_tried=tried, timings=timings)
