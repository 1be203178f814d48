"""A discrete controller as a cascade of second-order sections (``scipy.signal`` conventions).

Each row of ``sos`` is ``[b0, b1, b2, a0, a1, a2]`` with ``a0 = 1``; the cascade is
``H(z) = prod_i (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2)`` and the overall gain is folded
into the first section. Poles (eigenvalues of ``A``) and zeros (the transmission zeros, generalized
eigenvalues of ``[[A, B], [C, D]]``) are taken from the state space directly: expanding a
16th-order polynomial and factoring it again loses several dB near the lightly damped poles.
Zeros at infinity (a relative degree ``m > 0``) become ``z^-1`` factors of the numerators, so the
cascade keeps the controller's delay. Poles are paired with their nearest zeros; sections are
ordered by increasing pole radius (the poles closest to the unit circle last).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError

__all__ = ["SosCheck", "ss_to_sos", "sos_response", "sos_filter", "check_sos",
           "zeros_poles"]


def zeros_poles(K: DiscreteSystem, inf_tol=1e8):
    """``(finite zeros, poles)`` of a SISO discrete controller from its state space.

    Parameters
    ----------
    K : DiscreteSystem
    inf_tol : float
        Generalized eigenvalues larger than this (in modulus) are zeros at infinity.
    """
    if K.D.shape != (1, 1):
        raise ImplementError(f"the SOS cascade needs a SISO controller, got {K.D.shape[0]} outputs x "
                             f"{K.D.shape[1]} inputs")
    n = K.order
    M = np.block([[K.A, K.B], [K.C, K.D]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    z = sla.eigvals(M, N)
    z = z[np.isfinite(z) & (np.abs(z) < inf_tol)]
    return z, np.linalg.eigvals(K.A)


def _groups(roots, tol=1e-9):
    """Complex roots as conjugate pairs (upper member), real roots as singles."""
    roots = np.asarray(roots, dtype=complex)
    scale = max(1.0, np.max(np.abs(roots))) if roots.size else 1.0
    is_real = np.abs(roots.imag) <= tol * scale
    cplx = roots[~is_real]
    upper = np.sort_complex(cplx[cplx.imag > 0])
    n_lower = np.sum(cplx.imag < 0)
    if upper.size != n_lower:
        raise NumericalError("the controller's complex roots do not come in conjugate pairs")
    return list(upper), list(np.sort(roots[is_real].real))


def _pair(zeros, poles):
    """Sections as ``(zeros, poles)`` lists of length 1 or 2 (``np.inf``: a zero at infinity)."""
    pc, pr = _groups(poles)
    zc, zr = _groups(zeros)
    n_inf = len(poles) - len(zeros)
    if n_inf < 0:
        raise ImplementError("the controller has more zeros than poles (it is not causal)")
    singles = list(zr) + [np.inf] * n_inf
    sections = [[p, np.conj(p)] for p in pc]
    pr = sorted(pr, key=abs)
    if len(pr) % 2:
        sections.append([pr.pop(0)])
    sections += [[pr[i], pr[i + 1]] for i in range(0, len(pr), 2)]
    # closest to the unit circle first when choosing zeros; listed by radius at the end
    sections.sort(key=lambda s: -max(abs(x) for x in s))
    sections.sort(key=lambda s: len(s) != 1)         # the first-order section first (needs a single)
    out = []
    for ps in sections:
        p = ps[0]
        dist = lambda z: abs(z - p) if np.isfinite(z) else np.inf  # noqa: E731
        if len(ps) == 1:
            k = int(np.argmin([dist(z) for z in singles])) if singles else None
            out.append(([singles.pop(k)], ps))
            continue
        best_c = min(range(len(zc)), key=lambda i: dist(zc[i]), default=None)
        order_s = sorted(range(len(singles)), key=lambda i: dist(singles[i]))
        d_single = dist(singles[order_s[1]]) if len(singles) >= 2 else None
        if best_c is not None and (d_single is None or dist(zc[best_c]) <= d_single
                                   or len(singles) < 2):
            zq = zc.pop(best_c)
            out.append(([zq, np.conj(zq)], ps))
        else:
            i, j = sorted(order_s[:2], reverse=True)
            out.append(([singles.pop(i), singles.pop(j)], ps))
    out.sort(key=lambda s: max(abs(x) for x in s[1]))
    return out


def _poly(roots, length=3):
    """Coefficients in ``z^-1`` of ``prod (1 - r z^-1)`` (``r = inf``: the factor ``z^-1``)."""
    c = np.array([1.0 + 0j])
    for r in roots:
        c = np.convolve(c, [0.0, 1.0] if not np.isfinite(r) else [1.0, -r])
    c = np.real_if_close(c, tol=1e6).real
    return np.concatenate([c, np.zeros(length - c.size)])


def ss_to_sos(K: DiscreteSystem) -> np.ndarray:
    """The cascade of second-order sections of ``K`` (float64, gain in the first section).

    Parameters
    ----------
    K : DiscreteSystem
        SISO discrete controller.

    Returns
    -------
    (n_sections, 6) ndarray

    Examples
    --------
    Rows ``[b0, b1, b2, 1, a1, a2]``; the Tustin low-pass ``1 / (1e-3 s + 1)`` at 8 kHz has its pole
    at ``z = (2 fs - 1000) / (2 fs + 1000) = 15 / 17``:

    >>> import numpy as np, control
    >>> from acoustics_casadi.implement.discretise import discretise_controller
    >>> K = discretise_controller(control.ss(control.tf([1.0], [1e-3, 1.0])), 1 / 8000)
    >>> sos = ss_to_sos(K)
    >>> sos.shape, bool(np.isclose(-sos[0, 4], 15 / 17))
    ((1, 6), True)
    """
    z, p = zeros_poles(K)
    secs = _pair(z, p)
    sos = np.zeros((len(secs), 6))
    for i, (zs, ps) in enumerate(secs):
        sos[i, :3] = _poly(zs)
        sos[i, 3:] = _poly(ps)
    # the gain from the state space at the controller's peak (a well-conditioned point)
    fs = 1.0 / K.dt
    f = np.linspace(0.0, fs / 2.0, 2049)[1:-1]
    H = K.response(f)[0, 0]
    i = int(np.argmax(np.abs(H)))
    Hs = sos_response(sos, f[[i]], fs)[0]
    g = H[i] / Hs
    if abs(g.imag) > 1e-6 * abs(g):
        raise NumericalError(f"the SOS cascade's phase does not match the state space's "
                             f"(gain {g:.6g}): the zeros or poles were not paired correctly")
    sos[0, :3] *= g.real
    return sos


def sos_response(sos, f_hz, fs_hz) -> np.ndarray:
    """Frequency response of a cascade at ``f_hz`` (Hz) for the sample rate ``fs_hz`` (Hz).

    Parameters
    ----------
    sos : (n, 6) array_like
    f_hz : array_like
    fs_hz : float

    Examples
    --------
    The same low-pass is 1 at DC and about ``1 / sqrt(2)`` at its corner ``1000 / (2 pi)`` Hz:

    >>> import numpy as np, control
    >>> from acoustics_casadi.implement.discretise import discretise_controller
    >>> sos = ss_to_sos(discretise_controller(control.ss(control.tf([1.0], [1e-3, 1.0])), 1 / 8000))
    >>> np.round(np.abs(sos_response(sos, [0.0, 1000 / (2 * np.pi)], 8000.0)), 2)
    array([1.  , 0.71])
    """
    _, h = sig.sosfreqz(np.asarray(sos, dtype=float), worN=np.asarray(f_hz, dtype=float),
                        fs=fs_hz)
    return h


def sos_filter(sos, x, dtype=np.float64) -> np.ndarray:
    """Run the cascade (transposed direct form II) on ``x`` in ``dtype`` arithmetic.

    Every operation is rounded to ``dtype`` in the order of the C routine of
    :mod:`acoustics_casadi.implement.codegen` (``y = b0 x + s1; s1 = b1 x - a1 y + s2;
    s2 = b2 x - a2 y``), so float32 results are those of the C ``float`` routine.

    Parameters
    ----------
    sos : (n, 6) array_like
    x : (k,) array_like
        Input samples.
    dtype : numpy dtype
        ``np.float64`` or ``np.float32``.
    """
    t = np.dtype(dtype).type
    c = np.asarray(sos, dtype=float).astype(dtype)
    if t is np.float64:
        return sig.sosfilt(c, np.asarray(x, dtype=float))
    s = np.zeros((c.shape[0], 2), dtype=dtype)
    y = np.empty(len(x), dtype=dtype)
    rows = [tuple(t(v) for v in row) for row in c]
    for k, xk in enumerate(np.asarray(x, dtype=dtype)):
        v = t(xk)
        for i, (b0, b1, b2, _, a1, a2) in enumerate(rows):
            w = t(b0 * v) + s[i, 0]
            s[i, 0] = t(t(b1 * v) - t(a1 * w)) + s[i, 1]
            s[i, 1] = t(b2 * v) - t(a2 * w)
            v = w
        y[k] = v
    return y


@dataclass(frozen=True)
class SosCheck:
    """The cascade against the state space, and float32 against float64.

    Attributes
    ----------
    max_dev_ss_db : float
        Largest ``|20 log10 |H_sos / H_ss||`` where ``|H_ss|`` is within 60 dB of its peak, dB.
    max_dev_float32_db : float
        Largest ``|20 log10 |H_sos32 / H_sos64||`` over 0 .. fs/2 (coefficients rounded to
        float32), where the float64 response is within 120 dB of its peak (its exact zeros, e.g.
        a Tustin controller's at fs/2, excluded), dB.
    max_pole_radius_float32 : float
        Largest pole modulus after rounding the coefficients to float32.
    max_pole_radius_float64 : float
    """

    max_dev_ss_db: float
    max_dev_float32_db: float
    max_pole_radius_float32: float
    max_pole_radius_float64: float

    @property
    def stable_float32(self) -> bool:
        return self.max_pole_radius_float32 < 1.0


def _pole_radius(sos):
    r = [np.abs(np.roots(row[3:])) for row in np.asarray(sos, dtype=float)]
    return float(max((x.max() for x in r if x.size), default=0.0))


def check_sos(K: DiscreteSystem, sos, n_points=8192) -> SosCheck:
    """Compare the cascade with the state space and its float32 rounding with float64.

    Parameters
    ----------
    K : DiscreteSystem
    sos : (n, 6) ndarray
        From :func:`ss_to_sos`.
    n_points : int
        Grid points over 0 .. fs/2 (plus the poles' frequencies).
    """
    fs = 1.0 / K.dt
    fp = np.abs(np.angle(np.linalg.eigvals(K.A))) * fs / (2 * np.pi)
    f = np.unique(np.concatenate([np.linspace(0.0, fs / 2.0, n_points), fp]))
    Hss = np.abs(K.response(f)[0, 0])
    H64 = np.abs(sos_response(sos, f, fs))
    sos32 = np.asarray(sos).astype(np.float32).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        # rounding may put a pole on the unit circle (one very close to z = 1): the response is
        # then infinite there and the deviation not finite, which the export's report explains
        H32 = np.abs(sos_response(sos32, f, fs))
    keep = Hss >= Hss.max() * 1e-3
    # float32 against float64 wherever float64 is not an exact zero (a Tustin controller has
    # zeros exactly at z = -1, i.e. fs/2): within 120 dB of the peak, below float32's range
    live = H64 >= H64.max() * 1e-6
    with np.errstate(divide="ignore"):
        dev_ss = np.max(np.abs(20 * np.log10(H64[keep] / Hss[keep])))
        dev32 = np.max(np.abs(20 * np.log10(np.maximum(H32[live], 1e-300) / H64[live])))
    return SosCheck(max_dev_ss_db=float(dev_ss), max_dev_float32_db=float(dev32),
                    max_pole_radius_float32=_pole_radius(sos32),
                    max_pole_radius_float64=_pole_radius(sos))
