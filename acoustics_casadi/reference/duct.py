"""Analytic 1-D duct: rigid end at ``x = 0``, normal impedance ``z`` at ``x = L``.

Plane waves, time dependence ``exp(+j omega t)``, ``k = omega / c``, velocity potential ``phi``
with ``p = rho phi_t`` and ``v = -dphi/dx`` (the conventions of :mod:`.fem`). With ``p = A cos kx``
(rigid end), ``v = -j A sin(kx) / (rho c)`` and the end condition ``p = z v`` at ``x = L`` give

    tan(k L) = j rho c / z,     k_n L = n pi + j artanh(rho c / z)

(Kinsler, Frey, Coppens, Sanders, *Fundamentals of Acoustics*, 4th ed., ch. 10, the pipe closed
by a mechanical/acoustic impedance; Kuttruff, *Room Acoustics*, ch. 2, normal-incidence reflection
factor ``R = (z - rho c) / (z + rho c)``). So the poles are ``s_n = j c k_n``:

    s_n = (c / L) (j n pi - artanh(rho c / z)),
    decay rate  sigma = -Re s_n = (c / 2L) ln(1 / |R|)     (all n),

the resonance frequencies shift by ``-(c / L) Im artanh(rho c / z)`` (zero for real ``z``). For
``z = rho c`` (``R = 0``) there is no pole at all: the duct is anechoic, and a source at the rigid
end sees an infinite duct (flat ``|p|``).

Driven duct: a source of uniform density ``u`` (1/s) over ``0 <= x <= a`` (its image in the rigid
end makes ``[-a, a]`` in an infinite duct, Green's function ``exp(-jk|x|) / (2jk)``) gives, for
``x >= a``,

    phi = P exp(-jkx) + H cos(kx),   P = u sin(ka) / (j k^2),
    H = j P exp(-jkL) (z - rho c) / (j rho c cos kL - z sin kL)

(``H`` from the end condition), ``p = j omega rho phi``; for ``z = rho c``:
``|p| = rho c u |sin(ka)| / k``.
"""

from __future__ import annotations

import numpy as np
from acoustics_casadi.core.errors import InputError

__all__ = ["reflection_coefficient", "decay_rate", "duct_poles", "duct_pressure"]


def _z(z):
    zc = complex(z)
    if zc == 0 or zc.real < 0 or not np.isfinite(abs(zc)):
        raise InputError(f"the end impedance must be finite, non-zero, with Re z >= 0; got {z!r}")
    return zc


def reflection_coefficient(z, rho: float, c: float) -> complex:
    """Normal-incidence pressure reflection factor ``R = (z - rho c) / (z + rho c)``."""
    zc, z0 = _z(z), rho * c
    return (zc - z0) / (zc + z0)


def decay_rate(length: float, z, rho: float, c: float) -> float:
    """Amplitude decay rate ``sigma = (c / 2L) ln(1/|R|)`` of every duct mode, 1/s (inf if R = 0)."""
    R = abs(reflection_coefficient(z, rho, c))
    return float("inf") if R == 0 else float(c / (2 * length) * np.log(1.0 / R))


def duct_poles(n, length: float, z, rho: float, c: float) -> np.ndarray:
    """Poles ``s_n = (c / L) (j n pi - artanh(rho c / z))`` (rad/s) of the duct modes ``n``.

    ``n`` (int or array of ints >= 0) counts the modes of the rigid duct (``n = 0``, the 0 Hz
    mode of a closed duct, becomes a decaying, and for complex ``z`` oscillating, pole); the
    principal branch of ``artanh`` keeps ``s_n`` on the branch continued from the rigid duct as
    ``|z|`` grows.

    Raises
    ------
    ValueError
        For ``z = rho c`` (no poles: the anechoic duct).
    """
    zc = _z(z)
    y = rho * c / zc
    if np.isclose(y, 1.0, rtol=1e-12, atol=0):
        raise InputError("z = rho c: the duct has no resonances (R = 0)")
    n = np.asarray(n)
    if np.any(n < 0) or np.any(n != np.round(n)):
        raise InputError(f"mode indices must be integers >= 0, got {n!r}")
    return (c / length) * (1j * np.pi * n - np.arctanh(complex(y)))


def duct_pressure(x, frequencies_hz, length: float, z, rho: float, c: float, a: float,
                  u: float = 1.0) -> np.ndarray:
    """Complex pressure at ``x`` (``a <= x <= L``) for a source ``u`` (1/s) on ``[0, a]``.

    Returns a ``(k,)`` complex array over ``frequencies_hz`` (Hz, > 0), Pa.
    """
    zc, z0 = _z(z), rho * c
    f = np.asarray(frequencies_hz, dtype=float)
    k = 2 * np.pi * f / c
    P = u * np.sin(k * a) / (1j * k ** 2)
    H = 1j * P * np.exp(-1j * k * length) * (zc - z0) / (
        1j * z0 * np.cos(k * length) - zc * np.sin(k * length))
    phi = P * np.exp(-1j * k * x) + H * np.cos(k * x)
    return 1j * 2 * np.pi * f * rho * phi
