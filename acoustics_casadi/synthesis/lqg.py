"""LQG controller for comparison with the H-infinity design (the paper's reference [9]).

State feedback ``u = -K_lqr x^`` minimising ``int (E(x) + u^T R_u u) dt`` with the energy weight
``Q = C_e^T C_e`` (the plant's energy channels, from the CasADi Hessian of E,
:mod:`acoustics_casadi.plant.energy`), and a
Kalman filter with the noise model of the H-infinity design: process noise ``w2`` on every state
(``B_w = I``, intensity ``process_noise``) and sensor noise ``w1`` on each microphone (intensity
``sensor_noise``). The controller, with ``u = K y`` (the project's sign convention)::

    x^' = (A - B K_lqr - L C) x^ + L y,     u = -K_lqr x^.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from acoustics_casadi.core.checks import finite_array, positive, type_error
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.synthesis.errors import SynthesisError

__all__ = ["LQGDesign", "lqg_design"]


@dataclass
class LQGDesign:
    """Result of :func:`lqg_design`.

    Attributes
    ----------
    controller : control.StateSpace
        ``u = K y``: input microphone pressure(s) (Pa), output control source strength(s) (1/s).
    K_lqr : ndarray
        State-feedback gain (``u = -K_lqr x``).
    L_kalman : ndarray
        Kalman gain.
    closed_loop_poles : ndarray
        Poles of the nominal closed loop, ``eig(A - B K_lqr)`` and ``eig(A - L C)`` (rad/s).
    S_lqr, P_kalman : ndarray
        Riccati solutions of the regulator and the filter.

    Examples
    --------
    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> d = ac.lqg_design(ac.modal_plant(room, "primary", "control", "mic"), 2e-3)
    >>> isinstance(d, LQGDesign), d.K_lqr.shape, d.L_kalman.shape      # 1 control, 6 states, 1 mic
    (True, (1, 6), (6, 1))
    """

    controller: control.StateSpace
    K_lqr: np.ndarray
    L_kalman: np.ndarray
    closed_loop_poles: np.ndarray
    S_lqr: np.ndarray
    P_kalman: np.ndarray


def _weight_matrix(value, n, what):
    """A scalar (> 0, times the identity) or an ``n x n`` positive definite matrix."""
    if np.ndim(value) == 0:
        return positive(value, what, error=SynthesisError) * np.eye(n)
    W = np.atleast_2d(finite_array(value, what, error=SynthesisError))
    if W.size == 1:
        W = positive(float(W[0, 0]), what, error=SynthesisError) * np.eye(n)
    if W.shape != (n, n):
        raise SynthesisError(f"{what} must be a scalar or a {n}x{n} matrix, got shape {W.shape}")
    if np.min(np.linalg.eigvalsh(0.5 * (W + W.T))) <= 0:
        raise SynthesisError(f"{what} must be positive definite (> 0), got {value!r}")
    return W


def _riccati(fn, what, *args):
    """``control.lqr`` / ``control.lqe`` with a solver failure as a :class:`NumericalError`."""
    try:
        return fn(*args)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise NumericalError(f"the LQG {what} Riccati equation could not be solved ({exc}); "
                             f"change [lqg] control_weight, process_noise or sensor_noise by a "
                             f"few orders of magnitude") from exc


def lqg_design(plant: Plant, control_weight=1.0, process_noise=1.0, sensor_noise=1.0,
               Bw=None) -> LQGDesign:
    """LQG controller on a nominal plant (bare room or with transducers).

    Parameters
    ----------
    plant : Plant
        The design model; its controls are ``u``, its sensors ``y``, its energy channels give
        ``Q = C_e^T C_e`` (the CasADi energy weight). With transducers the controller maps volts
        to volts and ``R_u`` is per V^2.
    control_weight : float or (nu, nu) array_like
        ``R_u`` in ``int (E(x) + u^T R_u u) dt``, > 0 (J per squared control unit).
    process_noise : float or (nw, nw) array_like
        Intensity of w2 (entering through ``B_w``, default the identity on the room's states), > 0.
    sensor_noise : float or (ny, ny) array_like
        Intensity of the sensor noise w1 (Pa^2 s, or V^2 s), > 0.
    Bw : array_like, optional
        Process-noise input matrix (default :meth:`Plant.noise_input`, as the H-infinity design).

    Raises
    ------
    SynthesisError
        A weight that is not a number > 0 or a positive definite matrix of the right size
        (a string or bool is an error of the TypeError kind too); a plant that is not a Plant.
    NumericalError
        A Riccati equation the solver cannot solve.

    Examples
    --------
    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> d = ac.lqg_design(ac.modal_plant(room, "primary", "control", "mic"), 2e-3)
    >>> d.controller.nstates, bool(np.all(d.closed_loop_poles.real < 0))
    (14, True)
    """
    if not isinstance(plant, Plant):
        raise type_error(SynthesisError)(f"lqg_design needs a Plant, got {type(plant).__name__}; make "
                                   f"one with modal_plant(model, disturbances, controls, sensors)")
    A, B, C, Ce = plant.A, plant.columns("control"), plant.rows("sensor"), plant.Ce
    unames, ynames = list(plant.controls), list(plant.sensors)
    if not unames or not ynames:
        raise SynthesisError(f"the plant needs controls and sensors for a design; it has controls "
                             f"{unames}, sensors {ynames}")
    Q = Ce.T @ Ce
    n = A.shape[0]
    Ru = _weight_matrix(control_weight, len(unames), "control_weight")
    Bw = plant.noise_input() if Bw is None else finite_array(Bw, "Bw", ndim=2, error=SynthesisError)
    if Bw.shape[0] != n:
        raise SynthesisError(f"Bw must have {n} rows, got shape {Bw.shape}")
    Qn = _weight_matrix(process_noise, Bw.shape[1], "process_noise")
    Rn = _weight_matrix(sensor_noise, len(ynames), "sensor_noise")
    K, S, _ = _riccati(control.lqr, "regulator", A, B, Q, Ru)
    L, P, _ = _riccati(control.lqe, "filter", A, Bw, C, Qn, Rn)
    K, L = np.asarray(K), np.asarray(L)
    Ak = A - B @ K - L @ C
    ctrl = control.ss(Ak, L, -K, np.zeros((len(unames), len(ynames))), inputs=ynames,
                      outputs=unames, states=[f"xk{k}" for k in range(n)], name="K_lqg")
    poles = np.concatenate([np.linalg.eigvals(A - B @ K), np.linalg.eigvals(A - L @ C)])
    return LQGDesign(controller=ctrl, K_lqr=K, L_kalman=L, closed_loop_poles=poles,
                     S_lqr=np.asarray(S), P_kalman=np.asarray(P))
