"""Honest increase metrics: the largest level increase anywhere in the band, not only above mode 8.

A controller can raise the level between or below the modes it damps (the H-infinity design of
the paper case at alpha = 0.5 raises the energy spectrum below mode 1). :func:`increase_metrics`
gives, from two spectra in dB, the largest increase (closed minus open) over the whole band with
its frequency, and the same restricted to below the truth's first mode and above its 8th mode.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["IncreaseMetrics", "increase_metrics"]


@dataclass(frozen=True)
class IncreaseMetrics:
    """Largest increases (closed minus open, dB; negative: a reduction everywhere in the band).

    Attributes
    ----------
    max_increase_db, max_increase_hz : float
        Over the whole grid (up to ``f_max_hz``), and where (Hz).
    below_mode1_db, below_mode1_hz : float
        Over ``f < f_1`` (the truth's first natural frequency); NaN if the grid has no point there.
    above_mode8_db, above_mode8_hz : float
        Over ``f_8 <= f <= f_max``; NaN if the truth has fewer than 8 modes or no grid point lies
        in the band.
    """

    max_increase_db: float
    max_increase_hz: float
    below_mode1_db: float
    below_mode1_hz: float
    above_mode8_db: float
    above_mode8_hz: float

    def as_dict(self) -> dict:
        return asdict(self)


def _band_max(f, diff, mask):
    if not np.any(mask):
        return float("nan"), float("nan")
    idx = np.flatnonzero(mask)
    k = idx[int(np.argmax(diff[idx]))]
    return float(diff[k]), float(f[k])


def increase_metrics(f_hz, open_db, closed_db, truth_freqs_hz, f_max_hz: float | None = None
                     ) -> IncreaseMetrics:
    """The largest increase of ``closed_db`` over ``open_db``: anywhere, below mode 1, above mode 8.

    Parameters
    ----------
    f_hz : (K,) array_like
        Frequency grid, Hz, ascending.
    open_db, closed_db : (K,) array_like
        Levels on the grid (dB), e.g. energy spectra or a microphone's pressure spectrum.
    truth_freqs_hz : array_like
        Natural frequencies of the truth model, Hz, ascending (at least 1).
    f_max_hz : float, optional
        Upper end of the band (default: the grid's end).

    Returns
    -------
    IncreaseMetrics
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    od = np.asarray(open_db, dtype=float).ravel()
    cd = np.asarray(closed_db, dtype=float).ravel()
    fr = np.asarray(truth_freqs_hz, dtype=float).ravel()
    if od.shape != f.shape or cd.shape != f.shape:
        raise ValueError(f"open_db and closed_db need one value per frequency ({f.size}), got "
                         f"{od.size} and {cd.size}")
    if fr.size < 1:
        raise ValueError("increase_metrics needs at least the truth model's first mode")
    if f.size == 0 or not np.all(np.isfinite(od)) or not np.all(np.isfinite(cd)):
        raise ValueError("the spectra must be finite (an unstable loop has no spectrum)")
    top = f[-1] if f_max_hz is None else float(f_max_hz)
    band = f <= top
    diff = cd - od
    inc, inc_f = _band_max(f, diff, band)
    lo, lo_f = _band_max(f, diff, band & (f < fr[0]))
    if fr.size >= 8:
        hi, hi_f = _band_max(f, diff, band & (f >= fr[7]))
    else:
        hi, hi_f = float("nan"), float("nan")
    return IncreaseMetrics(inc, inc_f, lo, lo_f, hi, hi_f)
