"""Weighting filters of the mixed-sensitivity problem (Eqs. 18-19 of the paper).

``W_a(s)`` bounds the plant uncertainty seen by the control signal (a high-pass, Chebyshev type I
in the paper), ``W_s(s)`` shapes the energy output ``y_e`` (a low-pass, Butterworth in the paper);
the weighting factor ``alpha`` multiplies ``W_s`` in
:func:`acoustics_casadi.synthesis.generalized.generalized_plant`, not here.

All filters are analog prototypes (``scipy.signal.cheby1`` / ``butter`` with ``analog=True``)
designed at a normalised cut-off of 1 rad/s and then frequency-scaled, ``A = wc A_1, B = wc B_1``,
so the realisation has entries of the order of the cut-off ``wc`` instead of the ``wc**order``
of a companion form at the physical cut-off. Cut-off frequencies are given in Hz; inside, rad/s.

A user can pass any python-control system instead; :func:`check_weight` validates it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from acoustics_casadi.core.checks import positive, positive_int, type_error
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.synthesis.errors import SynthesisError

if TYPE_CHECKING:
    import control

__all__ = [
    "chebyshev1_highpass",
    "butterworth_lowpass",
    "check_weight",
    "weight_filter",
    "from_config",
]


def _design(design, what: str, fix: str):
    """``design()`` (a scipy filter design); a failure of the library as a NumericalError."""
    try:
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            b, a = design()
    except (ZeroDivisionError, FloatingPointError, ValueError, OverflowError,
            np.linalg.LinAlgError) as exc:
        raise NumericalError(f"the design of {what} failed ({type(exc).__name__}: {exc}): "
                             f"{fix}") from None
    if not (np.all(np.isfinite(b)) and np.all(np.isfinite(a))):
        raise NumericalError(f"the design of {what} gave non-finite coefficients: {fix}")
    return b, a


def _scaled_prototype(b, a, wc, name):
    """State-space of the normalised prototype b/a (cut-off 1 rad/s) scaled to cut-off wc rad/s."""
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only at design time
    from scipy import signal  # deferred: heavy (scipy.signal)

    A1, B1, C1, D1 = signal.tf2ss(b, a)
    if not np.isfinite(wc) or not all(np.all(np.isfinite(wc * m)) for m in (A1, B1)):
        raise NumericalError(f"{name}: the cut-off {wc / (2 * np.pi):g} Hz makes the filter's "
                             f"matrices non-finite: give a cut-off within 0.01 Hz ... 1 MHz")
    sys = control.ss(wc * A1, wc * B1, C1, D1, inputs=["in"], outputs=["out"], name=name)
    return check_weight(sys, name)


def chebyshev1_highpass(order, cutoff_hz, ripple_db) -> control.StateSpace:
    """Analog Chebyshev type-I high-pass filter.

    Parameters
    ----------
    order : int
        Filter order (number of states), >= 1.
    cutoff_hz : float
        Pass-band edge in Hz: above it the gain stays within ``ripple_db`` of 1 (odd orders reach
        1 at infinite frequency, even orders ``10**(-ripple_db/20)``); at it the gain is
        ``10**(-ripple_db/20)``.
    ripple_db : float
        Pass-band ripple in dB, > 0.

    Returns
    -------
    control.StateSpace
        SISO, continuous time, proper and stable; ``D = 1`` for odd orders.

    Examples
    --------
    A Chebyshev type-I high-pass is ``10^(-ripple / 20)`` at its cutoff and ~1 well above it:

    >>> import numpy as np, control
    >>> W = chebyshev1_highpass(3, 380.0, 0.5)
    >>> W.nstates, np.round(np.abs(control.evalfr(W, 2j * np.pi * np.array([380.0, 1e5]))), 3)
    (3, array([0.944, 1.   ]))
    """
    order = positive_int(order, "order (of the Chebyshev high-pass)", error=SynthesisError)
    fc = positive(cutoff_hz, "cutoff_hz (of the Chebyshev high-pass)", "Hz", error=SynthesisError)
    rp = positive(ripple_db, "ripple_db (pass-band ripple of the Chebyshev high-pass)", "dB",
                  error=SynthesisError)
    from scipy import signal  # deferred: heavy (scipy.signal)

    b, a = _design(lambda: signal.cheby1(order, rp, 1.0, btype="highpass", analog=True),
                   f"a Chebyshev high-pass of order {order} with {rp:g} dB ripple",
                   "give ripple_db within 0.01 ... 3 dB and an order within 1 ... 12")
    return _scaled_prototype(b, a, 2.0 * np.pi * fc, "W_a")


def butterworth_lowpass(order, cutoff_hz) -> control.StateSpace:
    """Analog Butterworth low-pass filter.

    Parameters
    ----------
    order : int
        Filter order (number of states), >= 1.
    cutoff_hz : float
        -3 dB frequency in Hz.

    Returns
    -------
    control.StateSpace
        SISO, continuous time, strictly proper (``D = 0``), stable, unit DC gain.

    Examples
    --------
    A Butterworth low-pass is 1 at DC and ``1 / sqrt(2)`` at its cutoff:

    >>> import numpy as np, control
    >>> W = butterworth_lowpass(2, 500.0)
    >>> W.nstates, np.round(np.abs(control.evalfr(W, 2j * np.pi * np.array([0.0, 500.0]))), 4)
    (2, array([1.    , 0.7071]))
    """
    order = positive_int(order, "order (of the Butterworth low-pass)", error=SynthesisError)
    fc = positive(cutoff_hz, "cutoff_hz (of the Butterworth low-pass)", "Hz", error=SynthesisError)
    from scipy import signal  # deferred: heavy (scipy.signal)

    b, a = _design(lambda: signal.butter(order, 1.0, btype="lowpass", analog=True),
                   f"a Butterworth low-pass of order {order}", "give an order within 1 ... 12")
    return _scaled_prototype(b, a, 2.0 * np.pi * fc, "W_s")



def check_weight(sys, name="weight") -> control.StateSpace:
    """Validate a weighting filter and return it as a ``control.StateSpace``.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time filter.
    name : str
        Used in error messages ("W_a", "W_s", ...).

    Raises
    ------
    SynthesisError
        If the filter is not a python-control system, is discrete-time, improper (more zeros
        than poles), unstable or marginally stable (a pole with real part >= 0), or holds NaN/inf.
    """
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only at design time

    if isinstance(sys, control.TransferFunction):
        for i in range(sys.noutputs):
            for j in range(sys.ninputs):
                num = np.trim_zeros(np.atleast_1d(sys.num[i][j]), "f")
                den = np.trim_zeros(np.atleast_1d(sys.den[i][j]), "f")
                if num.size > den.size:
                    raise SynthesisError(
                        f"{name} is not proper (numerator degree {num.size - 1} > denominator "
                        f"degree {den.size - 1}): a weight must have at least as many poles as "
                        "zeros; add poles above the band of interest (e.g. s/(s/wh + 1)).")
        sys = control.ss(sys)
    if not isinstance(sys, control.StateSpace):
        raise type_error(SynthesisError)(f"{name} must be a control.StateSpace or "
                                      f"control.TransferFunction, got {type(sys).__name__}")
    if sys.dt not in (0, None):
        raise SynthesisError(f"{name} is discrete-time (dt={sys.dt}); give a continuous-time filter")
    for label, mat in (("A", sys.A), ("B", sys.B), ("C", sys.C), ("D", sys.D)):
        if not np.all(np.isfinite(mat)):
            raise SynthesisError(f"{name}: matrix {label} holds NaN or inf")
    if sys.nstates:
        poles = np.linalg.eigvals(sys.A)
        worst = poles[np.argmax(poles.real)]
        if worst.real >= 0:
            raise SynthesisError(
                f"{name} is not stable: pole at {worst:.6g} rad/s has real part >= 0. A weight "
                "must be stable (its states become states of the generalized plant); move the "
                "pole into the left half plane, e.g. replace 1/s by 1/(s + eps).")
    return sys


def weight_filter(kind, order, cutoff_hz, ripple_db=None) -> control.StateSpace:
    """A weighting filter by its prototype name.

    Parameters
    ----------
    kind : str
        ``"chebyshev1_highpass"`` (:func:`chebyshev1_highpass`) or ``"butterworth_lowpass"``
        (:func:`butterworth_lowpass`).
    order : int
        Filter order, >= 1.
    cutoff_hz : float
        Cut-off, Hz.
    ripple_db : float, optional
        Pass-band ripple, dB (the Chebyshev filter needs it).
    """
    if kind == "chebyshev1_highpass":
        if ripple_db is None:
            raise SynthesisError("chebyshev1_highpass needs ripple_db (pass-band ripple in dB)")
        return chebyshev1_highpass(order, cutoff_hz, ripple_db)
    if kind == "butterworth_lowpass":
        return butterworth_lowpass(order, cutoff_hz)
    raise SynthesisError(f"unknown filter kind {kind!r}; use 'chebyshev1_highpass' or "
                         "'butterworth_lowpass', or pass a control.StateSpace directly")


def from_config(filter_cfg) -> control.StateSpace:
    """A filter described by a mapping (or an object) with the :func:`weight_filter` keys.

    Parameters
    ----------
    filter_cfg : dict or object
        ``kind``, ``order``, ``cutoff_hz`` (Hz) and, for the Chebyshev filter, ``ripple_db`` (dB);
        :func:`acoustics_casadi.synthesis.generalized.generalized_plant` takes weights so.
    """
    def get(key):
        if isinstance(filter_cfg, dict):
            return filter_cfg.get(key)
        return getattr(filter_cfg, key, None)

    return weight_filter(get("kind"), get("order"), get("cutoff_hz"), get("ripple_db"))
