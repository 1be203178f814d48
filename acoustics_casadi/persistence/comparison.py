"""The single-loudspeaker comparison of a MIMO run (``results.json["single_loudspeaker_comparison"]``)."""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.persistence.jsonform import JsonForm

__all__ = ["ComparisonRow", "ComparisonResult"]


@dataclass
class ComparisonRow(JsonForm):
    """One design of the single-loudspeaker comparison (energy metrics of the first primary source).

    Attributes
    ----------
    controls : list of str
        The control sources of the design: all of them (the MIMO row, first) or a single one.
    sensors : list of str
        The microphones of the design (all of them, in every row).
    gamma : float or None
        Achieved closed-loop H∞ norm (frequency sweep, SLICOT AB13DD); None for kinds without one.
    stable_with_truth : bool
        Every closed-loop pole with the truth model has ``Re p < 0`` (else every metric is None).
    reduction_db_at_mode1 : float or None
        Open minus closed energy level at the open-loop peak of mode 1, dB.
    max_increase_db_residual : float or None
        Largest closed minus open energy level in the residual band (``bands.residual``), dB.
    max_reduction_db_controlled : float or None
        Largest open minus closed energy level in the controlled band (``bands.controlled``), dB.
    synthesis_s : float
        Wall-clock time of the design's synthesis, s (the MIMO row: that of the run's design).
    max_increase_hz_residual : float or None
        Where the residual band's largest increase is, Hz.
    max_increase_db_any, max_increase_hz_any : float or None
        Largest closed minus open energy level in ``0 < f <= f_max``, dB, and where, Hz.
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float or None
        The same below truth mode 1, dB and Hz.
    """

    controls: list
    sensors: list
    gamma: float | None
    stable_with_truth: bool
    reduction_db_at_mode1: float | None
    max_increase_db_residual: float | None
    max_reduction_db_controlled: float | None
    synthesis_s: float
    max_increase_hz_residual: float | None = None
    max_increase_db_any: float | None = None
    max_increase_hz_any: float | None = None
    max_increase_db_below_mode1: float | None = None
    max_increase_hz_below_mode1: float | None = None


@dataclass
class ComparisonResult(JsonForm):
    """The MIMO design against each single loudspeaker (``mimo_minus_best_single_db`` > 0:
    MIMO reduces mode 1 more than the best single loudspeaker).

    Attributes
    ----------
    alpha : float
        The design point compared: the largest H∞ weight α of the run (dimensionless).
    primary : str
        The primary source whose energy metrics are compared (the first).
    designs : list of ComparisonRow
        The MIMO design first, then one design per single loudspeaker.
    best_single : list of str or None
        ``[control source]`` of the stable single design reducing mode 1 most (None: none stable).
    mimo_minus_best_single_db : float or None
        MIMO's ``reduction_db_at_mode1`` minus the best single design's, dB (None: either missing).
    """

    alpha: float
    primary: str
    designs: list
    best_single: list | None
    mimo_minus_best_single_db: float | None
