"""Discrete time: exact ZOH, Tustin (with prewarping), the loop delay, and the two design routes.

Loop timing (latency ``d`` samples at the sample rate ``fs``, period ``T = 1 / fs``): the
controller reads the microphone sample ``y_k = y(k T)``, computes ``v_k`` and the loudspeaker's
zero-order hold outputs ``u(t) = v_{k-d}`` for ``k T <= t < (k + 1) T``. With ``d = 0`` the output
computed from sample ``k`` is applied within the same sample period (the controller may have a
direct feedthrough). The ``d`` samples of delay are states ``q_1 .. q_d`` of a delay line
(``q_1[k+1] = v_k``, ``q_j[k+1] = q_{j-1}[k]``, ``u_k = q_d[k]``): ``z^-d``.

Routes to a discrete controller
-------------------------------
``"discretise"`` (a): a continuous design on the generalized plant whose control path to the
sound field is delayed by ``tau = (d + 1/2) T`` (the latency plus the hold's mean delay of half a
sample; a Pade approximation of chosen order), then the controller discretised (Tustin with
prewarping at mode 1, or ZOH).

``"design-discrete"`` (b): the generalized plant discretised at ``fs`` (ZOH on every input, the
loop delay as ``z^-d`` states on the sound field's control input, the actuator weight ``W_a`` on the
undelayed controller output), transformed by the bilinear map ``z = (c + s) / (c - s)`` (``c =
2 fs``) to a continuous problem with the same H-infinity norm, solved by
:func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`, and mapped back by the inverse transform:
a discrete controller optimal for the sampled plant with its delay (no approximation of the delay).

Sign convention throughout: ``u = K y``; matrices in SI units, time in s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from acoustics_casadi.core.checks import positive, positive_int
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.synthesis.generalized import GeneralizedPlant
from acoustics_casadi.synthesis.hinf import hinf_synthesis

if TYPE_CHECKING:
    import control

__all__ = ["zoh", "c2d_zoh", "c2d_tustin", "d2c_tustin",
           "pade_system", "delayed_generalized_plant", "discrete_generalized_plant",
           "design_discretise", "design_discrete", "discretise_controller", "check_latency",
           "ROUTES"]

ROUTES = ("design-discrete", "discretise")


def _abcd(sys):
    return tuple(np.atleast_2d(np.asarray(getattr(sys, m), dtype=float)) for m in "ABCD")


def check_latency(latency) -> int:
    """The latency as an int >= 0 samples (an :class:`ImplementError` otherwise)."""
    if isinstance(latency, bool) or int(latency) != latency:
        raise ImplementError(f"latency must be a whole number of samples >= 0, got {latency!r}")
    if latency < 0:
        raise ImplementError(f"latency must be >= 0 samples (the delay from the microphone sample "
                             f"to the loudspeaker's hold), got {latency}")
    return int(latency)


def zoh(A, B, dt):
    """Exact zero-order-hold discretisation ``(Phi, Gamma)`` of ``x' = A x + B u``.

    Parameters
    ----------
    A, B : array_like
        Continuous-time matrices (time in s).
    dt : float
        Sample period, s.

    Returns
    -------
    Phi, Gamma : ndarray
        ``Phi = e^{A dt}``, ``Gamma = int_0^dt e^{A s} ds B`` (one matrix exponential of the
        block matrix ``[[A, B], [0, 0]] dt``).
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * dt, B * dt
    E = sla.expm(M)
    return E[:n, :n], E[:n, n:]


def c2d_zoh(sys, dt) -> DiscreteSystem:
    """ZOH discretisation of a continuous system (``C``, ``D`` unchanged).

    Parameters
    ----------
    sys : control.StateSpace or object with A, B, C, D
    dt : float
        Sample period, s.
    """
    A, B, C, D = _abcd(sys)
    Phi, Gam = zoh(A, B, dt)
    return DiscreteSystem(Phi, Gam, C.copy(), D.copy(), float(dt))


def _tustin_c(dt, prewarp_hz):
    if prewarp_hz is None:
        return 2.0 / dt
    w = 2 * np.pi * positive(prewarp_hz, "prewarp_hz", "Hz")
    if w * dt >= np.pi:
        raise ImplementError(f"the prewarp frequency {prewarp_hz:g} Hz must be below the Nyquist "
                             f"frequency {0.5 / dt:g} Hz")
    return w / np.tan(w * dt / 2.0)


def c2d_tustin(sys, dt, prewarp_hz=None) -> DiscreteSystem:
    """Tustin (bilinear) discretisation ``s = c (z - 1) / (z + 1)``, exact at ``prewarp_hz``.

    Parameters
    ----------
    sys : control.StateSpace or object with A, B, C, D
        Continuous system (time in s).
    dt : float
        Sample period, s.
    prewarp_hz : float, optional
        Frequency (Hz) where the discrete response equals the continuous one exactly
        (``c = w_p / tan(w_p dt / 2)``); default ``c = 2 / dt``.

    Returns
    -------
    DiscreteSystem
        ``A_d = (cI - A)^-1 (cI + A)``, ``B_d = sqrt(2c) (cI - A)^-1 B``,
        ``C_d = sqrt(2c) C (cI - A)^-1``, ``D_d = D + C (cI - A)^-1 B`` (a balanced scaling of B and
        C; :func:`d2c_tustin` is its exact inverse).
    """
    A, B, C, D = _abcd(sys)
    c = _tustin_c(dt, prewarp_hz)
    n = A.shape[0]
    F = np.linalg.inv(c * np.eye(n) - A)
    r = np.sqrt(2.0 * c)
    return DiscreteSystem(F @ (c * np.eye(n) + A), r * F @ B, r * C @ F, D + C @ F @ B, float(dt))


def d2c_tustin(A, B, C, D, c):
    """Inverse of :func:`c2d_tustin`: the continuous ``(A, B, C, D)`` with ``H_c(c (z-1)/(z+1)) =
    H_d(z)``.

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete system (no eigenvalue at ``z = -1``).
    c : float
        Bilinear constant (``2 / dt`` without prewarping), 1/s.
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C, D))
    n = A.shape[0]
    try:
        F = np.linalg.inv(A + np.eye(n))
    except np.linalg.LinAlgError as exc:
        raise ImplementError("the discrete system has a pole at z = -1 (the Nyquist frequency): "
                             "the bilinear transform is undefined; change fs") from exc
    r = np.sqrt(2.0 * c)
    return c * F @ (A - np.eye(n)), r * F @ B, r * C @ F, D - C @ F @ B


def pade_system(tau, order) -> control.StateSpace:
    """Pade approximation of ``e^{-s tau}`` as a state space (``tau = 0``: the gain 1).

    Parameters
    ----------
    tau : float
        Delay, s.
    order : int
        Order of the approximation (>= 1).
    """
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    tau = positive(tau, "tau", "s", allow_zero=True)
    if tau == 0:
        return control.ss([], [], [], [[1.0]])
    order = positive_int(order, "pade_order")
    fix = ("the delay (latency_samples + 1/2) / fs_hz must lie within 1e-12 ... 1e6 s: change "
           "[implementation] fs_hz or latency_samples")
    try:
        num, den = control.pade(tau, order)
        sys = control.ss(control.tf(num, den))
    except (ZeroDivisionError, ValueError, OverflowError, FloatingPointError,
            np.linalg.LinAlgError) as exc:
        raise NumericalError(f"the Pade approximation of a {tau:g} s delay (order {order}) "
                             f"failed ({type(exc).__name__}: {exc}): {fix}") from None
    if sys.nstates != order or not all(np.all(np.isfinite(m)) for m in (sys.A, sys.B, sys.C,
                                                                         sys.D)):
        raise NumericalError(f"the Pade approximation of a {tau:g} s delay (order {order}) is "
                             f"not finite: {fix}")
    return sys


def _split_control(gp: GeneralizedPlant):
    """``B2`` split into its actuator-weight part (rows of ``x_a``) and its sound-field part."""
    sa = None if gp.partition is None else gp.partition.x_a
    if sa is None:
        raise ImplementError("the loop delay needs a generalized plant from generalized_plant() "
                             "(its state partition says where the control enters the sound field)")
    B2a = np.zeros_like(gp.B2)
    B2a[sa] = gp.B2[sa]
    return B2a, gp.B2 - B2a


def delayed_generalized_plant(gp: GeneralizedPlant, tau, pade_order=3) -> GeneralizedPlant:
    """The generalized plant with ``e^{-s tau}`` (Pade) between the controller and the sound field.

    ``W_a`` still sees the undelayed controller output (the uncertainty weight is on the signal the
    controller produces). Extra states are appended after ``x_p``.

    Parameters
    ----------
    gp : GeneralizedPlant
        From :func:`acoustics_casadi.synthesis.generalized.generalized_plant` (``D22 = 0``).
    tau : float
        Loop delay, s.
    pade_order : int
        Order of the Pade approximation.
    """
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    B2a, B2p = _split_control(gp)
    P = pade_system(tau, pade_order)
    Ad, Bd, Cd, Dd = _abcd(P) if P.nstates else (np.zeros((0, 0)), np.zeros((0, 1)),
                                                 np.zeros((1, 0)), np.atleast_2d(P.D))
    nu, n, nd = gp.nu, gp.nx, Ad.shape[0] * gp.nu
    Ad, Bd, Cd, Dd = (np.kron(np.eye(nu), M) for M in (Ad, Bd, Cd, Dd))
    A = np.block([[gp.A, B2p @ Cd], [np.zeros((nd, n)), Ad]])
    B1 = np.vstack([gp.B1, np.zeros((nd, gp.nw))])
    B2 = np.vstack([B2a + B2p @ Dd, Bd])
    C = np.hstack([gp.C, np.zeros((gp.nz + gp.ny, nd))])
    D = gp.D
    sys = control.ss(A, np.hstack([B1, B2]), C, D)
    out = GeneralizedPlant.from_statespace(sys, gp.ny, gp.nu, alpha=gp.alpha)
    out.plant, out.weights, out.Bw = gp.plant, gp.weights, gp.Bw
    out.partition = gp.partition          # the delay's states come after x_p: the slices hold
    return out


def discrete_generalized_plant(gp: GeneralizedPlant, fs_hz, latency):
    """The generalized plant sampled at ``fs_hz`` (ZOH on every input) with the loop delay.

    Parameters
    ----------
    gp : GeneralizedPlant
        Continuous plant of Eq. 20 (``D22 = 0``).
    fs_hz : float
        Sample rate, Hz.
    latency : int
        Loop delay ``d`` in samples (``z^-d`` states on the sound field's control input).

    Returns
    -------
    (A, B, C, D) : ndarray
        Discrete plant with inputs ``[w, v]`` (``v`` the controller output) and outputs
        ``[z, y]``; states ``[x_gp, q_1 .. q_d]``.
    """
    d = check_latency(latency)
    dt = 1.0 / positive(fs_hz, "fs", "Hz")
    B2a, B2p = _split_control(gp)
    nw, nu, n = gp.nw, gp.nu, gp.nx
    Phi, Gam = zoh(gp.A, np.hstack([gp.B1, B2a, B2p]), dt)
    G1, Ga, Gp = Gam[:, :nw], Gam[:, nw:nw + nu], Gam[:, nw + nu:]
    nq = d * nu
    A = np.zeros((n + nq, n + nq))
    A[:n, :n] = Phi
    B1 = np.vstack([G1, np.zeros((nq, nw))])
    B2 = np.zeros((n + nq, nu))
    if d == 0:
        B2[:n] = Ga + Gp
    else:
        B2[:n] = Ga
        A[:n, n + nq - nu:] = Gp                         # u_k = q_d
        B2[n:n + nu] = np.eye(nu)                        # q_1[k+1] = v_k
        for j in range(1, d):
            A[n + j * nu:n + (j + 1) * nu, n + (j - 1) * nu:n + j * nu] = np.eye(nu)
    C = np.hstack([gp.C, np.zeros((gp.nz + gp.ny, nq))])
    return A, np.hstack([B1, B2]), C, gp.D.copy()


def design_discrete(gp: GeneralizedPlant, fs_hz, latency, **hinf_kwargs):
    """Route (b): H-infinity design for the sampled generalized plant with its loop delay.

    Parameters
    ----------
    gp : GeneralizedPlant
        Continuous plant of Eq. 20.
    fs_hz : float
        Sample rate, Hz.
    latency : int
        Loop delay in samples.
    **hinf_kwargs
        Passed to :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`; ``suboptimal`` defaults
        to 1 here (the central controller at the lowest feasible gamma of the bisection): the
        sampled problem's central controllers lose mode-1 reduction quickly above the optimum
        (``scripts/dsp_tables.py`` prints it for the paper case).

    Returns
    -------
    (DiscreteSystem, HinfDesign)
        The discrete controller (``u = K y``, order ``gp.nx + latency``) and the design of the
        equivalent continuous problem (its ``gamma`` is the discrete closed loop's norm).
    """
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    dt = 1.0 / positive(fs_hz, "fs", "Hz")
    A, B, C, D = discrete_generalized_plant(gp, fs_hz, latency)
    c = 2.0 / dt
    Ac, Bc, Cc, Dc = d2c_tustin(A, B, C, D, c)
    ny, nu = gp.ny, gp.nu
    # the transform gives D22 != 0; design for y0 = y - D22 u and close that loop back afterwards
    D22 = Dc[-ny:, -nu:].copy()
    Dc0 = Dc.copy()
    Dc0[-ny:, -nu:] = 0.0
    gpc = GeneralizedPlant.from_statespace(control.ss(Ac, Bc, Cc, Dc0), ny, nu, alpha=gp.alpha)
    hinf_kwargs.setdefault("omega0", c)
    hinf_kwargs.setdefault("suboptimal", 1.0)
    design = hinf_synthesis(gpc, **hinf_kwargs)
    Ak, Bk, Ck, Dk = _abcd(design.controller)
    # u = K0 (y - D22 u)  ->  u = (I + K0 D22)^-1 K0 y, realised in state space
    M = np.linalg.inv(np.eye(nu) + Dk @ D22)
    Ak2 = Ak - Bk @ D22 @ M @ Ck
    Bk2 = Bk - Bk @ D22 @ M @ Dk
    Ck2 = M @ Ck
    Dk2 = M @ Dk
    Kd = c2d_tustin(control.ss(Ak2, Bk2, Ck2, Dk2), dt)
    return Kd, design


def design_discretise(gp: GeneralizedPlant, fs_hz, latency, pade_order=3, method="tustin",
                      prewarp_hz=None, **hinf_kwargs):
    """Route (a): continuous design with a Pade delay of ``(latency + 1/2) / fs``, discretised.

    Parameters
    ----------
    gp : GeneralizedPlant
        Continuous plant of Eq. 20.
    fs_hz : float
        Sample rate, Hz.
    latency : int
        Loop delay in samples.
    pade_order : int
        Order of the Pade approximation of the delay.
    method : {"tustin", "zoh"}
        Discretisation of the controller.
    prewarp_hz : float, optional
        Tustin prewarp frequency (Hz), e.g. mode 1.
    **hinf_kwargs
        Passed to :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`.

    Returns
    -------
    (DiscreteSystem, HinfDesign)
        The discrete controller and the continuous design (controller with the Pade states).
    """
    d = check_latency(latency)
    dt = 1.0 / positive(fs_hz, "fs", "Hz")
    gpd = delayed_generalized_plant(gp, (d + 0.5) * dt, pade_order)
    design = hinf_synthesis(gpd, **hinf_kwargs)
    return discretise_controller(design.controller, dt, method, prewarp_hz), design


def discretise_controller(K, dt, method="tustin", prewarp_hz=None) -> DiscreteSystem:
    """A continuous controller in discrete time (``"tustin"`` with optional prewarp, or ``"zoh"``).

    Parameters
    ----------
    K : control.StateSpace or object with A, B, C, D
    dt : float
        Sample period, s.
    method : {"tustin", "zoh"}
    prewarp_hz : float, optional
        Tustin prewarp frequency, Hz.

    Examples
    --------
    A first-order low-pass at 8 kHz by Tustin: one state, the same DC gain, ``dt = 1 / fs``:

    >>> import control
    >>> Kd = discretise_controller(control.ss(control.tf([1.0], [1e-3, 1.0])), 1 / 8000)
    >>> Kd.A.shape, Kd.dt, round(float((Kd.D + Kd.C @ Kd.B / (1 - Kd.A)).item()), 6)
    ((1, 1), 0.000125, 1.0)
    """
    if method == "tustin":
        return c2d_tustin(K, dt, prewarp_hz)
    if method == "zoh":
        return c2d_zoh(K, dt)
    raise ImplementError(f"method must be 'tustin' or 'zoh', got {method!r}")
