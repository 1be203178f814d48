"""The small-gain check of the paper's Eqs. 5-6: the additive uncertainty against ``W_a``.

``Delta(jw) = P_truth(jw) - P_nom(jw)`` from the control input to the sensor of two
:class:`~acoustics_casadi.plant.plant.Plant` s (:meth:`~acoustics_casadi.plant.plant.Plant.freqresp`):
from the control source to the microphone of a bare room, from the loudspeaker's voltage to the
microphone's for rooms coupled with transducers. Eq. 6 asks
``|Delta| <= |W_a|`` at every frequency (``W_a`` covers ``Delta``); the loop with the truth is
then stable when the design meets Eq. 5. The condition of the actual loop is ``|Delta T| < 1``
with ``T`` the transfer from sensor noise to the control signal.

:func:`shaped_actuator_weight` fits a ``W_a`` over the measured ``|Delta|`` (Eq. 6 made to hold
on a grid, :func:`acoustics_casadi.synthesis.weight_fit.covering_weight`) instead of choosing a
high-pass by hand; Eq. 5 is then what the H-infinity design (``z1 = W_a u``) asks for.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis import spectra as sp
from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.analysis.loops import controller_matrices
from acoustics_casadi.core.checks import positive
from acoustics_casadi.synthesis.weight_fit import covering_weight

__all__ = ["measured_delta", "shaped_actuator_weight", "small_gain_check"]


def _control_channel(plant, name):
    """The control input of ``plant`` called ``name``: a control channel's name, or the source
    region its loudspeaker replaces (``plant.transducers.control``); None: the plant's one."""
    have = plant.controls
    if name is None or name in have:
        return _one(have if name is None else [name], "control", plant)
    tset = plant.transducers
    if tset is not None and name == getattr(tset, "control", None):
        return _one(have, "control", plant)
    raise AnalysisError(f"the plant has no control {name!r}; its controls are {list(have)}")


def _sensor_channel(plant, name):
    """The sensor output of ``plant`` called ``name``: a sensor channel's name or the microphone
    position it measures at; None: the plant's one."""
    sens = [s for s in plant.outputs if s.has("sensor")]
    if name is None:
        return _one([s.name for s in sens], "sensor", plant)
    hits = [s.name for s in sens if name in (s.name, s.position)]
    if not hits:
        raise AnalysisError(f"the plant has no sensor {name!r}; its sensors are "
                            f"{[s.name for s in sens]}")
    return hits[0]


def _one(names, what, plant):
    names = list(names)
    if len(names) != 1:
        raise AnalysisError(f"the uncertainty here is SISO: name one {what} of the plant "
                            f"({plant.label or 'plant'} has {names})")
    return names[0]


def _siso_response(plant, control, sensor, f_hz):
    """``P(j 2 pi f)`` from the control input to the sensor of a :class:`Plant`: source strength
    to Pa for a bare room, loudspeaker volts to microphone volts with transducers."""
    u, y = _control_channel(plant, control), _sensor_channel(plant, sensor)
    return plant.freqresp(f_hz, inputs=[u], outputs=[y])[0, 0]


def measured_delta(nominal, truth, f_hz, control=None, sensor=None) -> np.ndarray:
    """The additive uncertainty ``Delta(jw) = P_truth(jw) - P_nom(jw)`` on a frequency grid.

    Parameters
    ----------
    nominal, truth : Plant
        The design's plant and the plant standing for the real room, with the same control
        and sensor channels (:meth:`Plant.freqresp` from one to the other). Two rooms coupled
        with the same loudspeaker and microphone give ``Delta`` in V/V.
    f_hz : array_like
        Frequencies, Hz.
    control, sensor : str, optional
        The control input and the sensor, by channel name (a sensor also by its microphone
        position, a loudspeaker's control also by the source region it replaces); default each
        plant's one control and one sensor.

    Returns
    -------
    (K,) complex ndarray
        ``Delta`` at each frequency: Pa per unit source strength (Pa s) for a bare room.
    """
    for label, name in (("control", control), ("sensor", sensor)):
        if name is not None and not isinstance(name, str):
            raise AnalysisError(f"{label} must be one name (the uncertainty here is SISO: one "
                                f"control source to one microphone), got {name!r}")
    f = np.asarray(f_hz, dtype=float).ravel()
    return _siso_response(truth, control, sensor, f) - _siso_response(nominal, control, sensor, f)


def _mode_frequencies(models, f):
    """The natural frequencies (Hz) of the models inside the grid's range."""
    fn = np.concatenate([np.asarray(m.modal_frequencies_hz, dtype=float).ravel()
                         for m in models])
    return fn[(fn > f.min()) & (fn < f.max())]


def shaped_actuator_weight(nominal, truth, f_hz, order=4, margin=1.25, control=None,
                           sensor=None, floor=0.01, include_modes=True, full_output=False,
                           **fit_options):
    """An actuator weight ``W_a`` fitted over the measured ``|Delta|`` (the paper's Eq. 6).

    ``W_a`` is the stable, minimum-phase, biproper filter of
    :func:`~acoustics_casadi.synthesis.weight_fit.covering_weight` with
    ``|W_a(jw)| >= margin |Delta(jw)|`` at every frequency of the grid, ``Delta`` =
    :func:`measured_delta`. Its units are those of ``Delta``, Pa per unit source strength
    (Pa s): in the generalized plant ``z1 = W_a u`` then stands for the pressure error at the
    microphone that the control signal ``u`` causes through the model error.

    ``floor`` keeps ``W_a`` away from zero where ``Delta`` vanishes (``Delta -> 0`` as
    ``w -> 0`` for two models with the same static response, and at crossings of the two
    responses): the fit follows ``max(|Delta| envelope, floor max|Delta|)``. A weight with a
    zero near the imaginary axis would put an invariant zero of the generalized plant there
    (assumption A3 of the H-infinity problem) and ask for no robustness where the model is
    merely lucky. ``floor = 0.01`` puts the floor 40 dB below the peak of ``|Delta|``.

    Parameters
    ----------
    nominal, truth : Plant
        The design's nominal plant and the truth plant.
    f_hz : array_like
        Frequencies, Hz, > 0. A log-spaced grid (e.g. ``np.geomspace(1, f_max, 2000)``)
        resolves the resonances of ``Delta`` (half-power width ``2 zeta f``) equally at every
        frequency.
    order : int
        Order of ``W_a`` (states per control channel of the generalized plant), >= 0.
    margin : float
        Cover factor, > 0 (``1.25``: W_a at least 1.9 dB above ``|Delta|``, room for the peaks
        between grid points).
    control, sensor : str, optional
        Control input and sensor (as in :func:`measured_delta`; default the plants' own).
    floor : float
        Smallest ``|W_a|`` as a fraction of ``max |Delta|``, in ``[0, 1)``.
    include_modes : bool
        Add both models' natural frequencies inside the grid's range to the grid (the peaks of
        ``|Delta|`` lie there).
    full_output : bool
        Return ``(W_a, info)``: ``info`` from ``covering_weight`` plus ``f_hz`` (the grid used)
        and ``abs_delta``.
    **fit_options
        ``envelope_octaves``, ``undercover_weight`` of ``covering_weight``.

    Returns
    -------
    control.StateSpace
        SISO ``W_a`` (named ``"W_a"``), or ``(W_a, info)``.

    Examples
    --------
    A weight that covers the model error of a 3-mode nominal plant against a 7-mode truth with the
    margin 1.25 at every frequency of the grid:

    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> room = [ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01, src,
    ...                                  {"mic": [1.34, 1.11]}) for n in (3, 7)]
    >>> nominal, truth = (ac.modal_plant(r, "primary", "control", "mic") for r in room)
    >>> f = np.geomspace(10.0, 400.0, 400)
    >>> W_a = shaped_actuator_weight(nominal, truth, f, order=4)
    >>> W_a.nstates, small_gain_check(nominal, truth, 0.0, W_a, f)["covered"]
    (4, True)
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise AnalysisError("f_hz must be finite frequencies > 0 Hz (the fit is over log "
                            "frequency)")
    rel = positive(floor, "floor (of W_a, fraction of max |Delta|)", allow_zero=True)
    if rel >= 1.0:
        raise AnalysisError(f"floor is a fraction of max |Delta| and must be < 1, got {rel}")
    if include_modes:
        f = np.union1d(f, _mode_frequencies((nominal, truth), f))
    mag = np.abs(measured_delta(nominal, truth, f, control, sensor))
    peak = float(mag.max())
    if not peak > 0:
        raise AnalysisError("Delta = truth - nominal is zero on the whole grid: the truth equals "
                            "the nominal model there, no uncertainty to shape W_a from; use a "
                            "fixed W_a")
    W, info = covering_weight(f, mag, order=order, margin=margin, floor=rel * peak, name="W_a",
                              full_output=True, **fit_options)
    if not full_output:
        return W
    return W, info | {"f_hz": f, "abs_delta": mag, "floor_fraction": rel}


def small_gain_check(nominal, truth, K, W_a, f_hz, control=None, sensor=None) -> dict:
    """The paper's Eqs. 5-6 on a frequency grid: the additive uncertainty against ``W_a``.

    ``Delta(jw) = P_truth(jw) - P_nom(jw)`` (control source -> microphone, Pa per unit source
    strength); ``W_a`` covers it where ``|Delta| <= |W_a|`` (Eq. 6). The small-gain condition of
    the actual loop is ``|Delta T| < 1`` with ``T = K / (1 - K P_nom)`` the transfer from sensor
    noise to the control signal (``u = K y``).

    Parameters
    ----------
    nominal, truth : Plant
    K : control.StateSpace or (A, B, C, D)
        SISO controller.
    W_a : control.StateSpace or TransferFunction
        SISO actuator weight.
    f_hz : array_like
        Frequencies, Hz.
    control, sensor : str, optional
        As in :func:`measured_delta` (default the plants' own).

    Returns
    -------
    dict
        ``f_hz``, ``abs_delta``, ``abs_wa``, ``abs_delta_T`` arrays; ``covered`` (bool),
        ``worst_cover_ratio`` (max ``|Delta| / |W_a|``) and its frequency, ``small_gain_peak``
        (max ``|Delta T|``) and its frequency, ``small_gain_holds``.

    Examples
    --------
    Without a controller (``K = 0``) the small-gain condition ``|Delta T| < 1`` holds trivially:

    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> room = [ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01, src,
    ...                                  {"mic": [1.34, 1.11]}) for n in (3, 7)]
    >>> nominal, truth = (ac.modal_plant(r, "primary", "control", "mic") for r in room)
    >>> f = np.geomspace(10.0, 400.0, 200)
    >>> check = small_gain_check(nominal, truth, 0.0, ac.chebyshev1_highpass(3, 380.0, 0.5), f)
    >>> check["small_gain_holds"], check["f_hz"].shape
    (True, (200,))
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    P0 = _siso_response(nominal, control, sensor, f)
    delta = measured_delta(nominal, truth, f, control, sensor)
    Ac, Bc, Cc, Dc = controller_matrices(K)
    if Dc.shape != (1, 1):
        raise AnalysisError("the small-gain check is for a SISO loop")
    Kf = sp.transfer_response(Ac, Bc, Cc, Dc, f)[0, 0] if Ac.size else np.full(f.size, Dc[0, 0])
    Wa = tuple(np.asarray(m, dtype=float) for m in (W_a.A, W_a.B, W_a.C, W_a.D))
    Wf = sp.transfer_response(*Wa, f)[0, 0] if Wa[0].size else np.full(f.size, Wa[3][0, 0])
    T = Kf / (1.0 - Kf * P0)
    ratio = np.abs(delta) / np.maximum(np.abs(Wf), 1e-300)
    dT = np.abs(delta * T)
    i, j = int(np.argmax(ratio)), int(np.argmax(dT))
    return {"f_hz": f, "abs_delta": np.abs(delta), "abs_wa": np.abs(Wf), "abs_delta_T": dT,
            "covered": bool(np.all(ratio <= 1.0)), "worst_cover_ratio": float(ratio[i]),
            "worst_cover_hz": float(f[i]), "small_gain_peak": float(dT[j]),
            "small_gain_peak_hz": float(f[j]), "small_gain_holds": bool(dT[j] < 1.0)}
