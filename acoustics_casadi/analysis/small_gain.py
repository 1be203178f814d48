"""The small-gain check of the paper's Eqs. 5-6: the additive uncertainty against ``W_a``.

``Delta(jw) = P_truth(jw) - P_nom(jw)`` from the control source to the microphone. Eq. 6 asks
``|Delta| <= |W_a|`` at every frequency (``W_a`` covers ``Delta``); the loop with the truth is
then stable when the design meets Eq. 5. The condition of the actual loop is ``|Delta T| < 1``
with ``T`` the transfer from sensor noise to the control signal.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis import spectra as sp
from acoustics_casadi.analysis.loops import controller_matrices
from acoustics_casadi.core.errors import InputError

__all__ = ["small_gain_check"]


def _siso_response(model, source, sensor, f_hz):
    A, B, Cp, _ = model.state_matrices()
    G = sp.transfer_response(A, B[:, [model.source_index(source)]], Cp[[model.sensor_index(sensor)]],
                             np.zeros((1, 1)), f_hz)
    return G[0, 0]


def small_gain_check(nominal, truth, K, W_a, f_hz, control="control", sensor="mic") -> dict:
    """The paper's Eqs. 5-6 on a frequency grid: the additive uncertainty against ``W_a``.

    ``Delta(jw) = P_truth(jw) - P_nom(jw)`` (control source -> microphone, Pa per unit source
    strength); ``W_a`` covers it where ``|Delta| <= |W_a|`` (Eq. 6). The small-gain condition of
    the actual loop is ``|Delta T| < 1`` with ``T = K / (1 - K P_nom)`` the transfer from sensor
    noise to the control signal (``u = K y``).

    Parameters
    ----------
    nominal, truth : ModalModel
    K : control.StateSpace or (A, B, C, D)
        SISO controller.
    W_a : control.StateSpace or TransferFunction
        SISO actuator weight.
    f_hz : array_like
        Frequencies, Hz.
    control, sensor : str

    Returns
    -------
    dict
        ``f_hz``, ``abs_delta``, ``abs_wa``, ``abs_delta_T`` arrays; ``covered`` (bool),
        ``worst_cover_ratio`` (max ``|Delta| / |W_a|``) and its frequency, ``small_gain_peak``
        (max ``|Delta T|``) and its frequency, ``small_gain_holds``.
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    P0 = _siso_response(nominal, control, sensor, f)
    P1 = _siso_response(truth, control, sensor, f)
    Ac, Bc, Cc, Dc = controller_matrices(K)
    if Dc.shape != (1, 1):
        raise InputError("the small-gain check is for a SISO loop")
    Kf = sp.transfer_response(Ac, Bc, Cc, Dc, f)[0, 0] if Ac.size else np.full(f.size, Dc[0, 0])
    Wa = np.asarray(W_a.A), np.asarray(W_a.B), np.asarray(W_a.C), np.asarray(W_a.D)
    Wf = sp.transfer_response(*Wa, f)[0, 0]
    delta = P1 - P0
    T = Kf / (1.0 - Kf * P0)
    ratio = np.abs(delta) / np.maximum(np.abs(Wf), 1e-300)
    dT = np.abs(delta * T)
    i, j = int(np.argmax(ratio)), int(np.argmax(dT))
    return {"f_hz": f, "abs_delta": np.abs(delta), "abs_wa": np.abs(Wf), "abs_delta_T": dT,
            "covered": bool(np.all(ratio <= 1.0)), "worst_cover_ratio": float(ratio[i]),
            "worst_cover_hz": float(f[i]), "small_gain_peak": float(dT[j]),
            "small_gain_peak_hz": float(f[j]), "small_gain_holds": bool(dT[j] < 1.0)}
