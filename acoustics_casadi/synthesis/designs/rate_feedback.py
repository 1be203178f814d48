"""Direct collocated feedback (Clark, Saunders and Gibbs; the paper's ref. [5]), a design kind.

A loudspeaker and a microphone at (nearly) the same place. Pressure ``p`` and volume velocity
``Q`` are the power-conjugate pair: a source of strength ``u`` (density over its region) in a
room of energy ``E`` gives ``dE/dt = rho xi'^T G u - (losses)``, which is ``p_c u`` with ``p_c``
the pressure averaged over the source region. So the law

    u = -g p                          (bare room: pressure (Pa) in, source strength (1/s) out)

removes power ``g p_c p``: passive (stable for every ``g > 0``) when the microphone sees
``p_c``. A real microphone sits at one point of the piston (``p != p_c`` for the modes whose
shape varies over it) and the law is band-limited by a low-pass ``L(s)`` at ``cutoff_hz``
(order 1 or 2), so at a large enough gain the loop with the truth model loses stability.

With a loudspeaker in the plant (volts in) the cone is mass-controlled above its resonance
(``Q ~ e / (j w)``), so the same passive loop needs the rate law

    u = -g dp_V/dt                    (microphone volts in, loudspeaker volts out)

Sign convention of the project: ``u = K y``; here ``K(s) = -g L(s)`` (bare) or
``K(s) = -g s L(s)`` (with transducers), one loop per (sensor, control) pair.
"""

from __future__ import annotations

import control
import numpy as np

from acoustics_casadi.core.checks import positive
from acoustics_casadi.synthesis.designs import SynthesisError, DesignKind, register

__all__ = ["KIND", "rate_feedback_controller"]


def _lowpass(cutoff_hz, order):
    wc = 2 * np.pi * positive(cutoff_hz, "[rate_feedback] cutoff_hz", "Hz")
    if order == 1:
        return control.tf([wc], [1.0, wc])
    if order == 2:
        return control.tf([wc * wc], [1.0, np.sqrt(2.0) * wc, wc * wc])
    raise SynthesisError(f"[rate_feedback] order must be 1 or 2, got {order!r}")


def rate_feedback_controller(gain, n_loops=1, cutoff_hz=1000.0, order=2, rate=False,
                             inputs=None, outputs=None) -> control.StateSpace:
    """``K(s) = -g L(s) I`` (or ``-g s L(s) I`` with ``rate``), ``n_loops`` collocated pairs.

    Parameters
    ----------
    gain : float
        ``g`` > 0: (1/s)/Pa for the bare room, V/(V/s) = s with ``rate``.
    n_loops : int
        Collocated (sensor, control) pairs; sensor k drives control k.
    cutoff_hz : float
        Low-pass cut-off, Hz.
    order : {1, 2}
        Low-pass order (Butterworth for 2).
    rate : bool
        Feed back the rate ``dp/dt`` (a plant with volts in).
    inputs, outputs : list of str, optional
        Signal names.

    Examples
    --------
    >>> import numpy as np
    >>> from acoustics_casadi.synthesis.designs.rate_feedback import rate_feedback_controller
    >>> K = rate_feedback_controller(0.01, cutoff_hz=500.0, order=1)
    >>> round(complex(K(0.0)).real, 6)          # -g at DC
    -0.01
    """
    g = positive(gain, "[rate_feedback] gains", "(1/s)/Pa or s")
    L = _lowpass(cutoff_hz, order)
    if rate:
        L = control.tf([1.0, 0.0], [1.0]) * L
    siso = control.ss(-g * L)
    K = control.append(*([siso] * n_loops)) if n_loops > 1 else siso
    return control.ss(K.A, K.B, K.C, K.D, inputs=inputs, outputs=outputs,
                      states=[f"xk{k}" for k in range(K.nstates)], name="K_rate")


def _synthesize(plant, weights, table, gain):
    if len(plant.sensors) != len(plant.controls):
        raise SynthesisError(f"direct collocated feedback pairs each sensor with a control: the plant "
                          f"has {len(plant.sensors)} sensor(s) and {len(plant.controls)} "
                          f"control(s)")
    K = rate_feedback_controller(gain, len(plant.sensors), table.cutoff_hz, table.order,
                                 rate=plant.transducers is not None,
                                 inputs=list(plant.sensors), outputs=list(plant.controls))
    return K, None, None


def _points(table) -> list:
    return [float(g) for g in (table.gains or ())]


#: Direct collocated feedback, one design per gain (orange-red family).
KIND = register(DesignKind(name="rate_feedback", title="collocated", synthesize=_synthesize,
                           points=_points, parameter="gain", symbol="g", colormap="autumn",
                           settings=("cutoff_hz", "order")))
