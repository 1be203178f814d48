"""The frequency bands of the metrics and the largest increase of a controlled spectrum.

The metrics are named by the model's own bands, set by the nominal model's mode count ``n``
(``[nominal] n_modes``; the paper's ``n = 7``) and the truth model's natural frequencies
``f_1 < f_2 < ...`` (:func:`frequency_bands`, :class:`Bands`):

* the *controlled band*, ``0 <= f <= f_n (1 + 3 zeta)``: the modes the controller was designed
  on (the allowance ``1 + 3 zeta`` puts the whole peak of mode ``n``, half-power width
  ``2 zeta f_n``, inside); ``max_reduction_db_controlled`` is taken there;
* the *residual band*, ``f_{n+1} <= f <= f_max``: the truth modes the nominal model does not
  have; ``max_increase_db_residual`` (the paper's headline metric, "above mode 8" for
  ``n = 7``) and ``max_increase_hz_residual`` are taken there.

A controller may also raise the level below mode 1 and between the modes: :func:`increase_metrics`
gives, for one pair of spectra (or one per row), the largest ``closed - open`` level difference
and the frequency where it occurs

* anywhere in the band ``0 < f <= f_max`` (``_any``; 0 Hz is left out: the pressure response
  of the modal model vanishes there, its level in dB is only rounding),
* below the truth model's first mode, ``f < f_1`` (``_below_mode1``),
* in the residual band (``_residual``).

Plain arrays in (Hz and dB), no loops or models: the run (:mod:`acoustics_casadi.run.evaluate`)
calls it on the energy spectra and on the pressure spectrum at every microphone.

``results.json`` and ``export.json`` also carry, for one release, the former names of three
band metrics (:data:`DEPRECATED_ALIASES`, written by :func:`with_deprecated_aliases`); the
package itself uses the band names only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.core.checks import positive_int

__all__ = ["Bands", "frequency_bands", "IncreaseMetrics", "increase_metrics", "largest_increase",
           "PAPER_N_CONTROLLED", "DEPRECATED_ALIASES", "with_deprecated_aliases"]

#: The nominal mode count of the paper (7 modes): the default only where a caller has no
#: nominal model to take ``n`` from.
PAPER_N_CONTROLLED = 7

#: Band-named key -> its deprecated alias in ``results.json`` / ``export.json`` (kept for one
#: release, the same value; named after the paper's 7 nominal modes).
DEPRECATED_ALIASES = {"max_increase_db_residual": "max_increase_db_above_mode8",
                      "max_increase_hz_residual": "max_increase_hz_above_mode8",
                      "max_reduction_db_controlled": "max_reduction_db_below_mode7"}


@dataclass(frozen=True)
class Bands:
    """The controlled and the residual band of a model (Hz).

    Attributes
    ----------
    n_controlled : int
        ``n``, the nominal model's mode count.
    controlled_f_high_hz : float or None
        Top of the controlled band, ``f_n (1 + 3 zeta)``, Hz (``None``: the truth model has
        fewer than ``n`` modes). The band starts at 0 Hz.
    residual_f_low_hz : float or None
        Bottom of the residual band, ``f_{n+1}``, Hz (``None``: the truth model has no mode
        ``n + 1``, the band is empty).
    f_max_hz : float or None
        Top of the residual band, Hz (``None``: the end of the grid).
    """

    n_controlled: int
    controlled_f_high_hz: float | None
    residual_f_low_hz: float | None
    f_max_hz: float | None = None

    def controlled(self, f_hz) -> np.ndarray:
        """Mask of the grid points ``f_hz`` (Hz) in the controlled band, ``0 <= f <= f_high``."""
        f = np.asarray(f_hz, dtype=float)
        if self.controlled_f_high_hz is None:
            return np.zeros(f.shape, dtype=bool)
        return f <= self.controlled_f_high_hz

    def residual(self, f_hz) -> np.ndarray:
        """Mask of the grid points ``f_hz`` (Hz) in the residual band, ``f_low <= f <= f_max``."""
        f = np.asarray(f_hz, dtype=float)
        if self.residual_f_low_hz is None:
            return np.zeros(f.shape, dtype=bool)
        top = f[-1] if self.f_max_hz is None else self.f_max_hz
        return (f >= self.residual_f_low_hz) & (f <= top)


def frequency_bands(truth_freqs_hz, n_controlled: int = PAPER_N_CONTROLLED, zeta: float = 0.01,
                    f_max_hz: float | None = None) -> Bands:
    """The :class:`Bands` of a model with ``n_controlled`` nominal modes.

    Parameters
    ----------
    truth_freqs_hz : array_like
        Natural frequencies of the truth model, Hz, ascending (mode 1 first).
    n_controlled : int
        ``n``, the nominal model's mode count (``[nominal] n_modes``). The default, the paper's
        7, is only for callers that have no nominal model.
    zeta : float
        Modal damping ratio of the truth model (the ``1 + 3 zeta`` allowance of the controlled
        band's top).
    f_max_hz : float, optional
        Top of the residual band, Hz (default: the end of the grid the masks are taken on).

    Examples
    --------
    Three controlled modes: the controlled band reaches the third mode (times ``1 + 3 zeta``),
    the residual band starts at the fourth:

    >>> bands = frequency_bands([121.4, 145.3, 189.4, 242.9, 269.2], n_controlled=3, zeta=0.01)
    >>> round(bands.controlled_f_high_hz, 1), bands.residual_f_low_hz       # 189.4 x 1.03
    (195.1, 242.9)
    """
    n = positive_int(n_controlled, "n_controlled")
    fr = np.asarray(truth_freqs_hz, dtype=float).ravel()
    high = float(fr[n - 1] * (1 + 3 * zeta)) if fr.size >= n else None
    low = float(fr[n]) if fr.size > n else None
    return Bands(n, high, low, None if f_max_hz is None else float(f_max_hz))


@dataclass(frozen=True)
class IncreaseMetrics:
    """The largest increases of one closed-loop spectrum over the open one (dB, Hz).

    A value is ``None`` when its band holds no grid point (a grid starting above mode 1, or a
    truth model without mode ``n + 1``). Positive: the controller makes the level *higher*
    there; negative: the level is lower everywhere in the band.

    Attributes
    ----------
    max_increase_db_any, max_increase_hz_any : float
        Largest ``closed - open`` over the whole band ``0 < f <= f_max``, dB, and where, Hz.
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float or None
        The same for ``0 < f < f_1`` (below the truth model's first natural frequency).
    max_increase_hz_residual : float or None
        Where the largest increase in the residual band (``f_{n+1} <= f <= f_max``) occurs, Hz.
    """

    max_increase_db_any: float | None
    max_increase_hz_any: float | None
    max_increase_db_below_mode1: float | None
    max_increase_hz_below_mode1: float | None
    max_increase_hz_residual: float | None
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
        raise AnalysisError(f"spectra of {diff.shape[-1]} points on a grid of {f.size} points "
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


def increase_metrics(f_hz, open_db, closed_db, truth_freqs_hz, f_max_hz: float | None = None,
                     n_controlled: int = PAPER_N_CONTROLLED):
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
    n_controlled : int
        The nominal model's mode count ``n`` (the residual band starts at truth mode ``n + 1``);
        the default, the paper's 7, only for callers without a nominal model.

    Returns
    -------
    IncreaseMetrics or list of IncreaseMetrics
        One per row for 2-D input.
    """
    f = np.asarray(f_hz, dtype=float)
    fr = np.asarray(truth_freqs_hz, dtype=float).ravel()
    if fr.size < 1:
        raise AnalysisError("the metrics need the truth model's natural frequencies (none given)")
    top = f[-1] if f_max_hz is None else float(f_max_hz)
    band = (f > 0) & (f <= top)
    below = band & (f < fr[0])
    residual = band & frequency_bands(fr, n_controlled, f_max_hz=top).residual(f)
    da, fa = largest_increase(f, open_db, closed_db, band)
    db, fb = largest_increase(f, open_db, closed_db, below)
    _, fres = largest_increase(f, open_db, closed_db, residual)
    rows = [IncreaseMetrics(*(_num(v) for v in vals))
            for vals in zip(np.atleast_1d(da), np.atleast_1d(fa), np.atleast_1d(db),
                            np.atleast_1d(fb), np.atleast_1d(fres))]
    return rows[0] if np.ndim(open_db) == 1 and np.ndim(closed_db) == 1 else rows


def with_deprecated_aliases(data):
    """JSON data with each :data:`DEPRECATED_ALIASES` key copied under its former name.

    Every dictionary (at any depth) holding a band-named key gains the alias, with the same
    value, right after it; nothing else changes. For writers of ``results.json`` and
    ``export.json`` only (the aliases are a file-format promise, kept for one release).

    Parameters
    ----------
    data : dict, list or scalar
        JSON-ready data.
    """
    if isinstance(data, dict):
        out = {}
        for key, value in data.items():
            out[key] = with_deprecated_aliases(value)
            if key in DEPRECATED_ALIASES:
                out[DEPRECATED_ALIASES[key]] = out[key]
        return out
    if isinstance(data, (list, tuple)):
        return [with_deprecated_aliases(v) for v in data]
    return data
