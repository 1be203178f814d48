"""The largest increase of a controlled spectrum over the open one, in every band that matters.

The headline metric of the paper (the largest increase above mode 8) misses what happens below
mode 1 and between the modes: a controller may raise the level there. :func:`increase_metrics`
gives, for one pair of spectra (or one per row), the largest ``closed - open`` level difference
and the frequency where it occurs:

* anywhere in the band ``0 < f <= f_max`` (``_any``; 0 Hz is left out: the pressure response
  of the modal model vanishes there, its level in dB is only rounding),
* below the truth model's first mode, ``f < f_1`` (``_below_mode1``),
* from the 8th truth mode to ``f_max`` (``_above_mode8``, the band of the paper's metric).

Plain arrays in (Hz and dB), no loops or models: the run (:mod:`acoustics_casadi.run.evaluate`)
calls it on the energy spectra and on the pressure spectrum at every microphone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["IncreaseMetrics", "increase_metrics", "largest_increase"]


@dataclass(frozen=True)
class IncreaseMetrics:
    """The largest increases of one closed-loop spectrum over the open one (dB, Hz).

    A value is ``None`` when its band holds no grid point (a grid starting above mode 1, or a
    truth model with fewer than 8 modes). Positive: the controller makes the level *higher*
    there; negative: the level is lower everywhere in the band.

    Attributes
    ----------
    max_increase_db_any, max_increase_hz_any : float
        Largest ``closed - open`` over the whole band ``0 < f <= f_max``, dB, and where, Hz.
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float or None
        The same for ``0 < f < f_1`` (below the truth model's first natural frequency).
    max_increase_hz_above_mode8 : float or None
        Where the largest increase from the 8th truth mode to ``f_max`` occurs, Hz.
    """

    max_increase_db_any: float | None
    max_increase_hz_any: float | None
    max_increase_db_below_mode1: float | None
    max_increase_hz_below_mode1: float | None
    max_increase_hz_above_mode8: float | None


def largest_increase(f_hz, open_db, closed_db, mask) -> tuple:
    """``(dB, Hz)`` of the largest ``closed - open`` where ``mask`` holds (rows of 2-D input).

    Parameters
    ----------
    f_hz : (K,) array_like
        Frequency grid, Hz.
    open_db, closed_db : (K,) or (n, K) array_like
        Levels, dB.
    mask : (K,) array_like of bool
        The band.

    Returns
    -------
    (ndarray, ndarray)
        Shape ``()`` or ``(n,)`` each; NaN where the band is empty.
    """
    f = np.asarray(f_hz, dtype=float)
    diff = np.asarray(closed_db, dtype=float) - np.asarray(open_db, dtype=float)
    mask = np.asarray(mask, dtype=bool)
    if diff.shape[-1] != f.size or mask.shape != f.shape:
        raise ValueError(f"spectra of {diff.shape[-1]} points on a grid of {f.size} points "
                         f"(mask {mask.shape}): give them on the same grid")
    if not mask.any():
        nan = np.full(diff.shape[:-1], np.nan)
        return nan, nan.copy()
    d = diff[..., mask]
    k = np.nanargmax(np.where(np.isnan(d), -np.inf, d), axis=-1)
    return np.take_along_axis(d, np.asarray(k)[..., None], -1)[..., 0], f[mask][k]


def _num(x):
    x = float(x)
    return None if not np.isfinite(x) else x


def increase_metrics(f_hz, open_db, closed_db, truth_freqs_hz, f_max_hz: float | None = None):
    """The :class:`IncreaseMetrics` of a closed-loop spectrum against the open one.

    Parameters
    ----------
    f_hz : (K,) array_like
        Frequency grid, Hz, ascending.
    open_db, closed_db : (K,) or (n, K) array_like
        Open and closed-loop levels, dB (any common reference); one spectrum per row for 2-D.
    truth_freqs_hz : array_like
        Natural frequencies of the truth model, Hz, ascending (mode 1 first).
    f_max_hz : float, optional
        Upper end of the bands (default: the grid's end).

    Returns
    -------
    IncreaseMetrics or list of IncreaseMetrics
        One per row for 2-D input.
    """
    f = np.asarray(f_hz, dtype=float)
    fr = np.asarray(truth_freqs_hz, dtype=float).ravel()
    if fr.size < 1:
        raise ValueError("the metrics need the truth model's natural frequencies (none given)")
    top = f[-1] if f_max_hz is None else float(f_max_hz)
    band = (f > 0) & (f <= top)
    below = band & (f < fr[0])
    above = band & (f >= fr[7]) if fr.size >= 8 else np.zeros_like(band)
    da, fa = largest_increase(f, open_db, closed_db, band)
    db, fb = largest_increase(f, open_db, closed_db, below)
    _, f8 = largest_increase(f, open_db, closed_db, above)
    rows = [IncreaseMetrics(*(_num(v) for v in vals))
            for vals in zip(np.atleast_1d(da), np.atleast_1d(fa), np.atleast_1d(db),
                            np.atleast_1d(fb), np.atleast_1d(f8))]
    return rows[0] if np.ndim(open_db) == 1 and np.ndim(closed_db) == 1 else rows
