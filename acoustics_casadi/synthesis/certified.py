"""The H-infinity norm of a stable system certified from both sides.

:func:`certified_norm`: AB13DD's value, attained at its peak frequency (a lower bound, re-evaluated
here) and confirmed as an upper bound by a Hamiltonian test at ``gamma (1 + rtol)``
(:func:`acoustics_casadi.synthesis.norms.norm_below`); the frequency sweep's value only seeds and
cross-checks. The result is a :class:`NormCertificate`.

Frequencies in rad/s; the engine is :class:`acoustics_casadi.core.freqresp.FreqResp`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from slycot.exceptions import SlycotError

from acoustics_casadi.core.freqresp import FreqResp
from acoustics_casadi.synthesis.norms import (_as_abcd, _peak_sweep, _samples, _sigma_at,
                                              ab13dd_norm, hinf_norm, norm_below)

__all__ = ["NormCertificate", "certified_norm"]


@dataclass(frozen=True)
class NormCertificate:
    """The H-infinity norm of one system, certified from both sides.

    Attributes
    ----------
    value : float
        The norm: ``sigma_max`` is at least ``value (1 - rtol)`` at ``peak_rad_s`` and the
        norm is below ``value (1 + rtol)`` (when ``certified``).
    peak_rad_s : float
        Frequency of the peak (rad/s; ``inf`` for the high-frequency limit).
    sweep : float
        The frequency sweep's value (a lower bound; it only seeds and cross-checks).
    certified : bool
        The upper bound ``value (1 + rtol)`` was proven by :func:`norm_below`.
    method : str
        ``"ab13dd"`` or ``"hamiltonian"`` (the fallback when AB13DD fails or disagrees).
    rtol : float
        The relative tolerance of the statement.
    n_slicot_calls : int
        AB13DD calls made.
    """

    value: float
    peak_rad_s: float
    sweep: float
    certified: bool
    method: str
    rtol: float
    n_slicot_calls: int = 0


def certified_norm(A, B, C, D, rtol=1e-6, eig=None,
                   hamiltonian_max_states=60) -> NormCertificate:
    """H-infinity norm of a stable system by AB13DD, checked from below and above.

    AB13DD's value ``g`` (itself a certified Hamiltonian-based algorithm) is accepted when
    ``sigma_max`` at its peak frequency is at least ``g (1 - rtol)``, the sweep does not exceed
    ``g (1 + rtol)`` and, for up to ``hamiltonian_max_states`` states, the norm Hamiltonian at
    ``g (1 + rtol)`` has no imaginary-axis eigenvalue (an independent upper bound; above that
    size its ``2n x 2n`` eigenvalue problem would cost more than the synthesis); otherwise the
    own Hamiltonian bisection (:func:`hinf_norm`) gives the value, certified by the same test.
    Where the Hamiltonian test proves the upper bound, the sweep is the one evaluation of
    :func:`_samples` (poles, a coarse grid and AB13DD's peak); above that size, and on the
    fallback, it is a refined :func:`_peak_sweep`. Either way a sampled value of
    ``sigma_max``: a lower bound.

    Parameters
    ----------
    A, B, C, D : ndarray
        The system (continuous time; better conditioned when time-scaled to ``|lam| ~ 1``).
    rtol : float
        Relative tolerance of the result.
    eig : (lam, V), optional
        Eigendecomposition of A if already known.
    hamiltonian_max_states : int
        Largest order for which AB13DD's value is also confirmed by :func:`norm_below`.

    Returns
    -------
    NormCertificate
        ``value = inf`` when A is not stable.
    """
    A, B, C, D, n = _as_abcd(A, B, C, D)
    if n == 0:
        g = float(np.linalg.norm(D, 2)) if D.size else 0.0
        return NormCertificate(g, np.inf, g, True, "static", rtol)
    lam, V = eig if eig is not None else np.linalg.eig(A)
    if np.max(lam.real) >= 0:
        return NormCertificate(np.inf, np.nan, np.inf, False, "unstable", rtol)
    fr = FreqResp(A, B, C, D, eig=(lam, V))
    calls = 1
    small = n <= hamiltonian_max_states
    try:
        g, w = ab13dd_norm(A, B, C, D, tol=min(1e-10, 0.01 * rtol))
        if small:
            # the Hamiltonian test proves the upper bound: the cross-check samples the poles
            # and a coarse grid once, together with AB13DD's peak (the lower bound)
            _, _, sig = _samples(fr, lam, 8, 8, extra=[w] if np.isfinite(w) else [])
            sweep = float(np.max(sig))
            at_peak = float(sig[-1]) if np.isfinite(w) else float(np.linalg.norm(D, 2))
        else:
            # no Hamiltonian test at this size: a refined sweep (half of hinf_norm's points)
            sweep, _ = _peak_sweep(fr, lam, rtol=rtol, n_top=8, n_refine=1, n_grid=8, steps=3)
            at_peak = (float(np.linalg.norm(D, 2)) if not np.isfinite(w)
                       else float(_sigma_at(fr, [w])[0]))
        sweep = max(sweep, at_peak)
        ok = (np.isfinite(g) and at_peak >= g * (1 - rtol) and sweep <= g * (1 + rtol)
              and (not small or norm_below(A, B, C, D, g * (1 + rtol), stable=True)))
    except (SlycotError, np.linalg.LinAlgError):
        ok = False
    if ok:
        return NormCertificate(g, w, sweep, True, "ab13dd", rtol, calls)
    sweep, _ = _peak_sweep(fr, lam, rtol=rtol, n_top=8, n_refine=1, n_grid=8, steps=3)
    g, w = hinf_norm(A, B, C, D, rtol=0.25 * rtol, eig=(lam, V), return_peak=True,
                     method="hamiltonian")
    up = norm_below(A, B, C, D, g * (1 + rtol), stable=True)
    return NormCertificate(g, w, sweep, up, "hamiltonian", rtol, calls)
