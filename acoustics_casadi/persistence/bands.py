"""The band metrics of a loop and the bands they are taken in (parts of ``results.json``).

:class:`BandEdges` is the ``bands`` entry of ``results.json``: the controlled band, 0 Hz to truth
mode ``n`` (``n`` the nominal model's mode count, ``[nominal] n_modes``) times ``1 + 3 zeta``, and
the residual band, truth mode ``n + 1`` to ``[spectra] f_max_hz``
(:func:`acoustics_casadi.analysis.metrics.frequency_bands`). :class:`BandMetrics` holds the
metrics of one spectrum taken in them.
"""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.persistence.jsonform import JsonForm

__all__ = ["BandEdges", "ControlledBand", "ResidualBand", "BandMetrics", "PrimaryResult"]


@dataclass
class ControlledBand(JsonForm):
    """The controlled band: ``f_low_hz <= f <= f_high_hz``.

    Attributes
    ----------
    n_modes : int
        ``n``, the nominal model's mode count (the truth modes 1 .. n are in the band).
    f_low_hz : float
        0 Hz.
    f_high_hz : float or None
        Truth mode ``n``'s frequency times ``1 + 3 zeta`` (its whole peak inside), Hz;
        ``None`` when the truth model has fewer than ``n`` modes.
    """

    n_modes: int
    f_low_hz: float
    f_high_hz: float | None


@dataclass
class ResidualBand(JsonForm):
    """The residual band: ``f_low_hz <= f <= f_high_hz``, the truth modes the nominal model lacks.

    Attributes
    ----------
    first_mode : int
        ``n + 1``, the first truth mode of the band.
    f_low_hz : float or None
        Truth mode ``n + 1``'s frequency, Hz (``None``: the truth model has no such mode, the
        band and its metrics are empty).
    f_high_hz : float
        ``[spectra] f_max_hz``, Hz.
    """

    first_mode: int
    f_low_hz: float | None
    f_high_hz: float


@dataclass
class BandEdges(JsonForm):
    """The ``bands`` entry of ``results.json``: where the band metrics are taken (Hz).

    Attributes
    ----------
    controlled : ControlledBand
        0 Hz to truth mode ``n`` times ``1 + 3 zeta``, Hz (``n`` the nominal model's mode count).
    residual : ResidualBand
        Truth mode ``n + 1`` to ``[spectra] f_max_hz``, Hz.

    Examples
    --------
    The bands of a model with 3 nominal modes: the controlled band ends above mode 3, the residual
    band starts at mode 4:

    >>> edges = BandEdges(ControlledBand(n_modes=3, f_low_hz=0.0, f_high_hz=196.8),
    ...                   ResidualBand(first_mode=4, f_low_hz=245.0, f_high_hz=1000.0))
    >>> edges.controlled.f_high_hz < edges.residual.f_low_hz, edges.residual.first_mode
    (True, 4)
    """

    controlled: ControlledBand
    residual: ResidualBand

    @classmethod
    def of(cls, bands, f_max_hz: float) -> "BandEdges":
        """From :class:`acoustics_casadi.analysis.metrics.Bands`.

        Parameters
        ----------
        bands : Bands
        f_max_hz : float
            Top of the residual band, Hz.
        """
        n = int(bands.n_controlled)
        return cls(ControlledBand(n, 0.0, bands.controlled_f_high_hz),
                   ResidualBand(n + 1, bands.residual_f_low_hz, float(f_max_hz)))


@dataclass
class BandMetrics(JsonForm):
    """Spectrum metrics of one controller, dB and Hz (every value ``null`` for a loop unstable
    with the truth model).

    Attributes
    ----------
    reduction_db_at_mode1 : float
        Open minus closed level at the open-loop peak of mode 1, dB (positive: less).
    max_increase_db_residual : float
        Largest closed minus open level in the residual band (truth mode ``n + 1``'s frequency
        to ``f_max``, ``n`` the nominal model's mode count; ``bands.residual``), dB. JSON alias
        ``max_increase_db_above_mode8``: deprecated alias of ``max_increase_db_residual``, kept
        for one release.
    max_reduction_db_controlled : float
        Largest open minus closed level in the controlled band (0 Hz to truth mode ``n`` times
        ``1 + 3 zeta``; ``bands.controlled``), dB. JSON alias ``max_reduction_db_below_mode7``:
        deprecated alias of ``max_reduction_db_controlled``, kept for one release.
    max_increase_hz_residual : float
        Where the largest increase in the residual band occurs, Hz. JSON alias
        ``max_increase_hz_above_mode8``: deprecated alias of ``max_increase_hz_residual``, kept
        for one release.
    max_increase_db_any, max_increase_hz_any : float
        Largest closed minus open level anywhere in ``0 < f <= f_max``, dB, and where, Hz
        (:class:`~acoustics_casadi.analysis.metrics.IncreaseMetrics`).
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float
        The same below the truth model's first natural frequency.
    """

    reduction_db_at_mode1: float | None = None
    max_increase_db_residual: float | None = None
    max_reduction_db_controlled: float | None = None
    max_increase_hz_residual: float | None = None
    max_increase_db_any: float | None = None
    max_increase_hz_any: float | None = None
    max_increase_db_below_mode1: float | None = None
    max_increase_hz_below_mode1: float | None = None

    @classmethod
    def of(cls, m, inc=None) -> "BandMetrics":
        """From a ``SpectrumMetrics`` and an ``IncreaseMetrics`` (``None``: an unstable loop,
        every metric ``None``).

        Parameters
        ----------
        m : SpectrumMetrics or None
        inc : IncreaseMetrics, optional
        """
        if m is None:
            return cls()
        extra = {} if inc is None else vars(inc)
        return cls(m.reduction_db_at_mode1, m.max_increase_db_residual,
                   m.max_reduction_db_controlled, **extra)


@dataclass
class PrimaryResult(BandMetrics):
    """Energy metrics and decay time for one primary source.

    Attributes
    ----------
    decay_time_60db_s : float or None
        Last time ``E(t)`` after a unit impulse is >= peak - 60 dB, s (None: not in the response).
    """

    decay_time_60db_s: float | None = None
