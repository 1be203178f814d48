"""From a design to a DSP controller checked on the truth model (plain objects only).

:func:`implement_controller` checks the sample rate and latency, designs by one of the two routes
of :mod:`acoustics_casadi.implement.discretise` (an H-infinity design: from its generalized plant)
or takes the controller of a design without a generalized plant (direct collocated feedback),
reduces the order (a given order, or the lowest one keeping the full design's performance),
discretises, forms the cascade of sections and verifies the sampled loop with the truth plant.
Nothing here reads files: the command line (and a run) pass the generalized plant or the
controller, the truth plant and the numbers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import control
import numpy as np

from acoustics_casadi.analysis.loops import controller_matrices
from acoustics_casadi.core.checks import positive
from acoustics_casadi.core.errors import InputError
from acoustics_casadi.implement import discretise as dis
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.implement.reduce import (Reduced, balanced_truncation, check_order,
                                               lowest_order)
from acoustics_casadi.implement.sampled import (SampledMetrics, sampled_loop, sampled_metrics,
                                                sampled_open_loop)
from acoustics_casadi.implement.sos import SosCheck, check_sos, ss_to_sos
from acoustics_casadi.synthesis.generalized import GeneralizedPlant

__all__ = ["Implementation", "implement_controller", "check_sample_rate", "ws_cutoff_hz"]


def ws_cutoff_hz(gp: GeneralizedPlant | None) -> float | None:
    """W_s's corner frequency estimated from its poles (largest ``|p| / 2 pi``, Hz); None
    without a generalized plant or without its weights."""
    ws = None if gp is None or gp.weights is None else gp.weights.W_s
    if ws is None:
        return None
    A = np.atleast_2d(np.asarray(control.ss(ws).A, dtype=float))
    if A.size == 0:
        return None
    return float(np.max(np.abs(np.linalg.eigvals(A))) / (2 * np.pi))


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
        raise ImplementError(
            f"fs = {fs:g} Hz is below twice the highest nominal mode ({f_top:.1f} Hz): the "
            f"controller cannot act on it; use fs >= {2 * f_top:.0f} Hz")
    if ws_cutoff is not None and fs < 2 * ws_cutoff:
        raise ImplementError(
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
        Route ``"discretise"``: the continuous design (with the Pade states), or the controller
        taken as given.
    reduced : Reduced or None
        The reduction (continuous for ``"discretise"``, discrete for ``"design-discrete"``).
    sos : ndarray
        Cascade of sections (float64), gain in the first.
    sos_check : SosCheck
    metrics : SampledMetrics
        Sampled loop with the truth model, final controller.
    metrics_full : SampledMetrics
        The same with the full-order discrete controller.
    fs_hz, latency, route, method, pade_order, prewarp_hz : as used
    gamma : float or None
        The H-infinity norm of the design for the sample rate (None for a controller taken as
        given, without a generalized plant).
    orders_tried : list of (int, dict)
    timings : dict
        Seconds per step.
    inputs, outputs : tuple of str
        The controller's input (the truth plant's sensor) and output (its control).

    Examples
    --------
    Direct collocated feedback (a small gain) put on a DSP at 8 kHz with one sample of delay:

    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> nominal, truth = (ac.modal_plant(ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01,
    ...                   src, {"mic": [1.34, 1.11]}), "primary", "control", "mic") for n in (3, 7))
    >>> impl = implement_controller(None, truth, 8000.0, 1, nominal=nominal, duration_s=0.1,
    ...                             controller=ac.rate_feedback_controller(1e-4, cutoff_hz=1000.0))
    >>> isinstance(impl, Implementation), impl.controller.dt, impl.route          # dt = 1 / fs
    (True, 0.000125, 'discretise')
    """

    controller: DiscreteSystem
    full_discrete: DiscreteSystem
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
    gamma: float | None
    orders_tried: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    spectra: tuple | None = None
    inputs: tuple = ("mic",)
    outputs: tuple = ("control",)


def implement_controller(gp: GeneralizedPlant | None, truth, fs_hz, latency, *,
                         controller=None, nominal=None, route="discretise", order=None,
                         auto_order=False, primary=None, nominal_freqs_hz=None, ws_cutoff=None,
                         pade_order=3, method="tustin", prewarp_hz=None, f_max_hz=1000.0,
                         zeta=0.01, duration_s=1.5, n_points=4000,
                         hinf_kwargs=None, n_controlled=None) -> Implementation:
    """Design (or take), reduce, discretise and verify a controller for a DSP.

    Two ways in:

    * a generalized plant ``gp`` (an H-infinity design): the controller is designed again for
      the sample rate and the loop delay by ``route``;
    * ``gp=None`` with a ``controller`` designed without one (direct collocated feedback): the
      continuous ``controller`` is reduced by plain balanced truncation (``order`` /
      ``auto_order``) and discretised (``method``, ``prewarp_hz``); the latency enters only the
      sampled loop with the truth. ``nominal`` is the plant it was designed on (its modes for
      the sample-rate check).

    Parameters
    ----------
    gp : GeneralizedPlant or None
        The continuous generalized plant of Eq. 20 (its :attr:`~GeneralizedPlant.partition`
        says where the control enters the sound field), or None (give ``controller``).
    truth : Plant
        The truth plant for the verification (its disturbance, control, sensor and energy
        channels).
    fs_hz : float
        Sample rate, Hz (>= twice the highest nominal mode and twice W_s's cut-off).
    latency : int
        Loop delay in samples (>= 0).
    controller : control.StateSpace or (A, B, C, D), optional
        Without ``gp``: the continuous controller ``u = K y`` (sensor in, control out).
    nominal : Plant, optional
        Without ``gp``: the plant the controller was designed on (default ``gp.plant``).
    route : {"discretise", "design-discrete"}
        See :mod:`acoustics_casadi.implement.discretise`; without ``gp`` only ``"discretise"``.
    order : int, optional
        Controller order after balanced truncation (default: the full order).
    auto_order : bool
        Choose the lowest order keeping the mode-1 reduction within 0.5 dB and the largest
        increase in the residual band within +0.5 dB of the full-order sampled loop.
    primary : str, optional
        The disturbance input of ``truth`` the verification's impulse enters (default its
        first).
    nominal_freqs_hz : array_like, optional
        Nominal modes (Hz) for the sample-rate check (default: the nominal plant's
        ``modal_frequencies_hz``).
    ws_cutoff : float, optional
        W_s's cut-off, Hz (default: estimated from the poles of ``gp.weights.W_s``).
    pade_order : int
        Route ``"discretise"`` with ``gp``: order of the Pade delay.
    method : {"tustin", "zoh"}
        Route ``"discretise"``: discretisation of the controller.
    prewarp_hz : float, optional
        Tustin prewarp frequency (default: the truth model's mode 1), Hz.
    f_max_hz, zeta, duration_s, n_points
        As in :func:`acoustics_casadi.implement.sampled.sampled_metrics`.
    hinf_kwargs : dict, optional
        With ``gp``: passed to :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`.
    n_controlled : int, optional
        The nominal model's mode count ``n`` (the controlled band ends at truth mode ``n``, the
        residual band starts at ``n + 1``); default: the number of ``nominal_freqs_hz``.

    Examples
    --------
    The second-order controller becomes one second-order section at ``dt = 1 / 8000`` s, and its
    sampled loop with the truth plant is stable:

    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> nominal, truth = (ac.modal_plant(ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01,
    ...                   src, {"mic": [1.34, 1.11]}), "primary", "control", "mic") for n in (3, 7))
    >>> impl = implement_controller(None, truth, 8000.0, 1, nominal=nominal, duration_s=0.1,
    ...                             controller=ac.rate_feedback_controller(1e-4, cutoff_hz=1000.0))
    >>> impl.controller.dt, impl.sos.shape, impl.metrics.stable_with_truth
    (0.000125, (1, 6), True)
    >>> bool(impl.metrics.spectral_radius < 1.0)                  # the sampled loop's poles
    True
    """
    t0 = time.perf_counter()
    timings = {}
    latency = dis.check_latency(latency)
    _check_ways_in(gp, controller, route, order, auto_order)
    fs, n_controlled = _sample_rate(gp, fs_hz, nominal, nominal_freqs_hz, ws_cutoff, n_controlled)
    truth_f = np.asarray(truth.modal_frequencies_hz, dtype=float)
    prewarp_hz = float(truth_f[0]) if prewarp_hz is None and method == "tustin" else prewarp_hz
    Kd_full, Kc_full, full_order, gamma, to_discrete = _full_controller(
        gp, controller, route, fs, latency, pade_order, method, prewarp_hz,
        dict(hinf_kwargs or {}))
    timings["design"] = time.perf_counter() - t0
    if order is not None:
        order = check_order(order, full_order)
    evaluate = _evaluator(truth, fs, latency, primary, f_max_hz=f_max_hz, n_points=n_points,
                          zeta=zeta, duration_s=duration_s, n_controlled=n_controlled)
    t = time.perf_counter()
    m_full = evaluate(Kd_full)
    timings["verify_full"] = time.perf_counter() - t
    base = Kc_full if route == "discretise" else Kd_full
    t = time.perf_counter()
    reduced, Kd, m, tried = _reduce(base, full_order, order, auto_order, Kd_full, m_full,
                                    evaluate, to_discrete)
    timings["reduce_verify"] = time.perf_counter() - t
    if not m.stable_with_truth:
        remedy = ("lower alpha (the gain), or try the other route" if gp is not None else
                  "or give the design less gain in the model file (for LQG a larger "
                  "control_weight r)")       # no generalized plant: no alpha, one route
        raise ImplementError(
            f"the discrete controller (order {Kd.order}, route {route}) destabilises the truth "
            f"model in the sampled loop at fs = {fs:g} Hz with latency {latency} (spectral radius "
            f"{m.spectral_radius:.6f}): raise fs, lower the latency, {remedy}")
    t = time.perf_counter()
    sos = ss_to_sos(Kd)
    chk = check_sos(Kd, sos)
    timings["sos"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    designed = gp is not None and route == "discretise"
    return Implementation(controller=Kd, full_discrete=Kd_full, full_continuous=Kc_full,
                          reduced=reduced, sos=sos, sos_check=chk, metrics=m, metrics_full=m_full,
                          fs_hz=fs, latency=latency, route=route,
                          method=method if route == "discretise" else "bilinear",
                          pade_order=pade_order if designed else None,
                          prewarp_hz=prewarp_hz if route == "discretise" else None,
                          gamma=gamma, orders_tried=tried, timings=timings,
                          inputs=tuple(truth.sensors), outputs=tuple(truth.controls))


def _check_ways_in(gp, controller, route, order, auto_order):
    """The two ways in of :func:`implement_controller`: a generalized plant or a controller."""
    if route not in dis.ROUTES:
        raise ImplementError(f"route must be one of {dis.ROUTES}, got {route!r}")
    if order is not None and auto_order:
        raise ImplementError("give either order or auto_order, not both")
    if gp is None:
        if controller is None:
            raise ImplementError("give the generalized plant of an H-infinity design, or the "
                                 "controller (and the nominal plant) of a design without one")
        if route != "discretise":
            raise ImplementError(f"route {route!r} designs the controller again on the generalized "
                                 f"plant; a design without one takes route 'discretise' (the "
                                 f"controller reduced and discretised)")
    elif controller is not None:
        raise ImplementError("give either the generalized plant (the controller is designed again "
                             "for the sample rate) or the controller, not both")


def _sample_rate(gp, fs_hz, nominal, nominal_freqs_hz, ws_cutoff, n_controlled):
    """``(fs, n_controlled)``: the sample rate checked against the nominal modes and W_s's
    cut-off (:func:`check_sample_rate`), and the nominal model's mode count."""
    if nominal is None and gp is not None:
        nominal = gp.plant
    if nominal_freqs_hz is None:
        if nominal is None:
            raise ImplementError("the sample-rate check needs the nominal modes: give "
                                 "nominal_freqs_hz or the nominal plant")
        nominal_freqs_hz = nominal.modal_frequencies_hz
    if gp is None:
        ws_cutoff = None                       # no performance weight in a design without gp
    elif ws_cutoff is None:
        ws_cutoff = ws_cutoff_hz(gp)
    n_controlled = int(np.size(nominal_freqs_hz)) if n_controlled is None else n_controlled
    return check_sample_rate(fs_hz, nominal_freqs_hz, ws_cutoff), n_controlled


def _full_controller(gp, controller, route, fs, latency, pade_order, method, prewarp_hz, hk):
    """The full-order controller by the way in: ``(Kd_full, Kc_full, full_order, gamma,
    to_discrete)``, ``to_discrete`` mapping a :class:`Reduced` to a discrete controller."""
    dt = 1.0 / fs

    def discretised(red):
        return dis.discretise_controller(red, dt, method, prewarp_hz)
    if gp is None:
        Kc_full = control.ss(*controller_matrices(controller))
        return discretised(Kc_full), Kc_full, Kc_full.nstates, None, discretised
    if route == "discretise":
        Kd_full, design = dis.design_discretise(gp, fs, latency, pade_order, method, prewarp_hz,
                                                **hk)
        Kc_full = design.controller
        return Kd_full, Kc_full, Kc_full.nstates, float(design.gamma), discretised
    Kd_full, design = dis.design_discrete(gp, fs, latency, **hk)
    return Kd_full, None, Kd_full.order, float(design.gamma), lambda red: red.discrete()


def _evaluator(truth, fs, latency, primary, **metrics_kwargs):
    """``evaluate(Kd)``: the sampled loop of a discrete controller with the truth plant and its
    :class:`SampledMetrics` (the open loop formed once)."""
    ol = sampled_open_loop(truth, fs, primary)

    def evaluate(Kd):
        lp = sampled_loop(truth, Kd, latency, primary)
        return sampled_metrics(truth, lp, ol, **metrics_kwargs)
    return evaluate


def _reduce(base, full_order, order, auto_order, Kd_full, m_full, evaluate, to_discrete):
    """The reduction of ``base`` (a given order, the lowest one keeping the full design's
    performance, or none): ``(Reduced or None, Kd, metrics, orders tried)``."""
    if auto_order:
        if not m_full.stable_with_truth:
            raise ImplementError("the full-order discrete controller already "
                                 "destabilises the truth model: lower alpha (the gain), "
                                 "the latency or raise fs")
        cache = {}

        def ev_red(red):
            cache[red.order] = (red, evaluate(to_discrete(red)))
            return cache[red.order][1].as_dict()
        reduced, _, tried = lowest_order(base, ev_red, m_full.as_dict())
        return reduced, to_discrete(reduced), cache[reduced.order][1], tried
    if order is None or order >= full_order:
        return None, Kd_full, m_full, []
    reduced = balanced_truncation(base, order)
    Kd = to_discrete(reduced)
    m = evaluate(Kd)
    if not m.stable_with_truth:
        low = _lowest_stable_order(base, full_order, evaluate, to_discrete)
        raise ImplementError(
            f"the controller reduced to order {reduced.order} destabilises the truth model "
            f"(sampled loop, spectral radius {m.spectral_radius:.6f}); "
            + (f"the lowest stable order found is {low}: use --order {low} or higher, or "
               "--auto-order" if low is not None else
               "no reduced order is stable: use the full order"))
    return reduced, Kd, m, []


def _lowest_stable_order(base, full_order, evaluate, to_discrete):
    """The lowest order whose balanced truncation keeps the sampled loop stable (None if none)."""
    for r in range(1, full_order + 1):
        try:
            red_r = balanced_truncation(base, r)
        except InputError:
            continue
        if evaluate(to_discrete(red_r)).stable_with_truth:
            return red_r.order
    return None
