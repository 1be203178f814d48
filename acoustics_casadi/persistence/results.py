"""The typed results of a run: what ``results.json`` holds, as dataclasses.

``results.json`` is :meth:`RunResult.to_json` (``dataclasses.asdict``, numpy values turned into
Python ones, NaN/inf into ``null``); fields marked optional are left out when they are ``None``
(``per_primary`` with a single primary source, ``single_loudspeaker_comparison`` with a single
loudspeaker, the FEM-truth facts of an analytic truth model, the timings of stages not run).

In Python the values are attributes (``result.controllers[0].reduction_db_at_mode1``,
``result.units.energy``) named as the JSON keys; ``result.to_json()`` is the file's data.

Keys (SI units; frequencies in Hz, times in s, levels in dB):

* ``bands`` (first): :class:`Bands`, the model's controlled band (0 Hz to truth mode ``n``, ``n``
  the nominal model's mode count, with the ``1 + 3 zeta`` allowance at the top) and residual band
  (truth mode ``n + 1`` to ``[spectra] f_max_hz``) the band metrics are taken in.
* ``open``: :class:`OpenRoomResult`, the room without control.
* ``controllers``: one :class:`ControllerResult` per design, the metrics of the first primary
  source; ``microphones`` the pressure metrics at each microphone (:class:`BandMetrics`),
  ``per_primary`` (several primary sources) those of each (:class:`PrimaryResult`).
* ``single_loudspeaker_comparison``: :class:`ComparisonResult` (several loudspeakers).
* ``warnings``: a list of :class:`RunWarning` (``category``, ``controller``, ``message``):
  loops unstable with the truth model, decays slower than the open room's, increases above
  ``[report] max_increase_db``; ``acoustics-casadi run --strict`` exits with 3 when it is not
  empty.
* ``implementation`` (with an ``[implementation]`` table): the DSP export of one controller,
  ``export.json`` of ``implementation/`` (fs, latency, order, route, the metrics of the sampled
  loop with the truth model under the controller keys, the files).
* ``leak`` (the truth model has the 0 Hz mode): :class:`LeakResult`, the leak time constant,
  each design's DC loop gain and its stability across a sweep of leak time constants.
* ``units``: :class:`Units`; ``energy`` is ``J`` for a 3-D room and ``J/m`` (per metre of
  depth) for a 2-D one.
* ``timings_s``: :class:`Timings`; ``files``: :class:`OutputFiles`.

Deprecated aliases (kept for one release, in the JSON only, next to the key they copy; see
:data:`acoustics_casadi.analysis.metrics.DEPRECATED_ALIASES`): wherever a band metric is written
(controllers, ``microphones``, ``per_primary``, the comparison, ``implementation``)

* ``max_increase_db_above_mode8``: deprecated alias of ``max_increase_db_residual``, kept for
  one release;
* ``max_increase_hz_above_mode8``: deprecated alias of ``max_increase_hz_residual``, kept for
  one release;
* ``max_reduction_db_below_mode7``: deprecated alias of ``max_reduction_db_controlled``, kept
  for one release.

The former names hold for the paper's 7 nominal modes only; with ``n`` nominal modes the
residual band starts at truth mode ``n + 1`` whatever the alias says.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from acoustics_casadi.persistence.bands import (BandEdges, BandMetrics, ControlledBand,
                                                PrimaryResult, ResidualBand)
from acoustics_casadi.persistence.errors import PersistenceError
from acoustics_casadi.persistence.comparison import ComparisonResult, ComparisonRow
from acoustics_casadi.persistence.jsonform import JsonForm, optional
from acoustics_casadi.persistence.leaks import LeakDesign, LeakResult
from acoustics_casadi.persistence.summaries import (NominalSummary, OutputFiles, Signals,
                                                    Timings, TruthSummary, Units, energy_unit)

__all__ = ["BandEdges", "ControlledBand", "ResidualBand", "BandMetrics", "PrimaryResult",
           "OpenRoomResult", "ControllerResult", "ComparisonRow", "ComparisonResult", "RunWarning", "Signals", "NominalSummary", "TruthSummary", "Units",
           "Timings", "OutputFiles", "RunResult", "LeakResult", "LeakDesign", "energy_unit",
           "optional"]


@dataclass
class OpenPrimary(JsonForm):
    """The open room's response to one primary source.

    Attributes
    ----------
    decay_time_60db_s : float or None
        Last time ``E(t)`` after a unit impulse is >= peak - 60 dB, s (None: not in the response).
    peak_energy : float
        Peak of ``E(t)`` after that impulse, J/m (2-D, per metre of depth) or J (3-D).
    """

    decay_time_60db_s: float
    peak_energy: float


@dataclass
class OpenRoomResult(JsonForm):
    """The room without control (first primary source; ``per_primary``: every one).

    Attributes
    ----------
    decay_time_60db_s : float or None
        Last time ``E(t)`` after a unit impulse is >= peak - 60 dB, s (None: not in the response).
    peak_energy : float
        Peak of ``E(t)`` after a unit impulse, J/m (2-D, per metre of depth) or J (3-D).
    least_damped_hz : float
        ``|Im p| / 2 pi`` of the least-damped pole of the truth model without control, Hz.
    least_damped_zeta : float
        Its damping ratio ``-Re p / |p|`` (dimensionless).
    mode1_peak_hz : float or None
        Where the open-room energy peaks at mode 1 (near truth mode 1), Hz (None: no stable loop).
    per_primary : dict
        Several primary sources only: source -> ``decay_time_60db_s`` (s), ``peak_energy`` (J/m, J).
    """

    decay_time_60db_s: float
    peak_energy: float
    least_damped_hz: float
    least_damped_zeta: float
    mode1_peak_hz: float | None
    per_primary: dict | None = optional()


@dataclass
class ControllerResult(JsonForm):
    """One controller closed with the truth model (``None`` metrics when that loop is unstable).

    The energy metrics of the first primary source are those of :class:`BandMetrics` (the
    largest increase anywhere, below mode 1 and in the residual band with their frequencies);
    ``microphones`` holds the same for the pressure at each microphone.

    Attributes
    ----------
    max_increase_db_any, max_increase_hz_any : float
        Largest increase of the energy over the open room anywhere in ``0 < f <= f_max``, dB,
        and its frequency, Hz.
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float
        The same below the truth model's first mode.
    max_increase_db_residual : float
        Largest increase of the energy over the open room in the residual band (truth mode
        ``n + 1``'s frequency to ``f_max``, ``n`` the nominal model's mode count), dB. JSON
        alias ``max_increase_db_above_mode8`` (deprecated, kept for one release).
    max_reduction_db_controlled : float
        Largest reduction of the energy below the open room in the controlled band (0 Hz to
        truth mode ``n`` times ``1 + 3 zeta``), dB. JSON alias ``max_reduction_db_below_mode7``
        (deprecated, kept for one release).
    max_increase_hz_residual : float
        Where the largest increase in the residual band occurs, Hz. JSON alias
        ``max_increase_hz_above_mode8`` (deprecated, kept for one release).
    microphones : dict
        microphone -> :class:`BandMetrics` of the pressure there (first primary source).
    name : str
        The design's name in results and files (``hinf_alpha0.5``, ``rate_feedback_gain0.01``).
    kind : str
        The design kind's name in the registry (``hinf``, ``lqg``, ``rate_feedback``, ...).
    alpha : float or None
        The H∞ weight α, dimensionless (None for other kinds; every design point: ``parameters``).
    gamma : float or None
        Achieved closed-loop H∞ norm (frequency sweep, SLICOT AB13DD); None for kinds without one.
    order : int
        Number of states of the controller ``K`` (0 for a static gain).
    n_controls : int
        Number of control sources, the controller's outputs.
    n_sensors : int
        Number of microphones, the controller's inputs.
    stable_with_truth : bool
        Every closed-loop pole with the truth model has ``Re p < 0`` (else every metric is None).
    reduction_db_at_mode1 : float or None
        Open minus closed energy level at the open-loop peak of mode 1 (first primary source), dB.
    decay_time_60db_s : float or None
        Last time ``E(t)`` after a unit impulse is >= peak - 60 dB, s (None: not in the response).
    least_damped_hz : float
        ``|Im p| / 2 pi`` of the closed-loop pole (truth model) with the smallest damping ratio, Hz.
    least_damped_zeta : float
        Its damping ratio ``-Re p / |p|``, dimensionless (negative for an unstable pole).
    max_real_pole : float
        Largest real part of the closed-loop poles with the truth model, 1/s (>= 0: unstable).
    nominal_closed_loop_stable : bool or None
        The design closed with its own nominal plant is stable (None: that loop cannot be formed).
    synthesis_s : float
        Wall-clock time of the design's synthesis, s.
    per_primary : dict
        Several primary sources only: source -> :class:`PrimaryResult` (energy metrics, decay time).
    label : str
        The legend text of the design ("H∞, α = 0.5"), from its design kind.
    color : str
        Its colour in the figures (hex), its kind's family spread over the kind's colour map.
    parameters : dict
        The design point, ``{parameter: value}`` (``{"alpha": 0.5}``, ``{"gain": 0.01}``;
        empty for a single design such as LQG).
    settings : dict
        The settings of its table that define it besides the design point: LQG's
        ``control_weight`` (r in ``J = int (E + r u^2) dt``), ``process_noise`` and
        ``sensor_noise``; the collocated law's ``cutoff_hz`` (Hz) and ``order``; empty for H∞
        (its weights are the run's ``[weights]``, in ``resolved.json``).

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.config import parse_model
    >>> result = ac.compute_run(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}''')).results
    >>> lqg = result.controller("lqg")
    >>> isinstance(lqg, ControllerResult), lqg.stable_with_truth, lqg.reduction_db_at_mode1 > 0
    (True, True, True)
    """

    name: str
    kind: str
    alpha: float | None
    gamma: float | None
    order: int
    n_controls: int
    n_sensors: int
    stable_with_truth: bool
    reduction_db_at_mode1: float | None
    max_increase_db_residual: float | None
    max_reduction_db_controlled: float | None
    decay_time_60db_s: float | None
    least_damped_hz: float
    least_damped_zeta: float
    max_real_pole: float
    nominal_closed_loop_stable: bool | None
    synthesis_s: float
    max_increase_hz_residual: float | None = None
    max_increase_db_any: float | None = None
    max_increase_hz_any: float | None = None
    max_increase_db_below_mode1: float | None = None
    max_increase_hz_below_mode1: float | None = None
    microphones: dict = field(default_factory=dict)
    per_primary: dict | None = optional()
    label: str = ""
    color: str = ""
    parameters: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)


@dataclass
class RunWarning(JsonForm):
    """One warning of a run (also printed on the terminal and listed in ``report.md``).

    Attributes
    ----------
    category : str
        ``"unstable_with_truth"`` (the loop with the truth model has a pole with Re p >= 0),
        ``"slow_decay"`` (the 60 dB decay time is longer than the open room's) or
        ``"increase"`` (the energy, or the pressure at a microphone, rises more than
        ``[report] max_increase_db`` over the open room at some frequency of the band).
    controller : str
        The controller's name (``results.json["controllers"][i]["name"]``).
    message : str
        One line for a person.
    """

    category: str
    controller: str
    message: str


@dataclass
class RunResult(JsonForm):
    """Everything ``results.json`` holds (see the module docstring).

    Attributes
    ----------
    bands : BandEdges
        The controlled and the residual band of the metrics (written first; left out when not
        given).
    model : str
        ``[model] name``, the model's short identifier.
    description : str
        ``[model] description``, one line for people.
    acoustics_casadi_version : str
        The version of acoustics_casadi that made the results.
    model_file : str or None
        The model file's absolute path (None for a model parsed from text).
    signals : Signals
        The primary sources, control sources and microphones of the run.
    open : OpenRoomResult
        The room without control, with the truth model.
    controllers : list of ControllerResult
        One per design, in design order, each closed with the truth model.
    nominal_frequencies_hz : list of float
        Natural frequencies of the nominal model's modes, Hz, ascending.
    truth_frequencies_hz : list of float
        Natural frequencies of the truth model's modes, Hz, ascending (they set the bands).
    nominal : NominalSummary
        The nominal model the controllers are designed on.
    truth : TruthSummary
        The truth model the controllers are closed with.
    units : Units
        The units of the numbers (energy J/m in 2-D, J in 3-D).
    single_loudspeaker_comparison : ComparisonResult
        Several control sources and an H∞ design only: MIMO against each single loudspeaker.
    warnings : list of RunWarning
        Loops unstable with the truth model, decays slower than the open room's, increases
        above ``[report] max_increase_db`` (``run --strict`` exits with 3 when not empty).
    implementation : dict
        With an ``[implementation]`` table: the DSP export of one controller (fs, latency,
        order, route, ``metrics`` of the sampled loop with the truth model, ``files`` under
        ``implementation/``).
    actuator_weight : dict
        With ``[weights.actuator] kind = "measured"``: the fit of ``W_a`` over the additive
        uncertainty (order, margin, floor, grid, ``cover_ratio``, ``overbound_db_median`` /
        ``_max``, ``gain``, ``zeros_hz``, ``poles_hz``).
    leak : LeakResult
        With the 0 Hz mode in the truth model: the leak time constant, the DC loop gain of each
        design and its stability across a sweep of leak time constants
        (:mod:`acoustics_casadi.persistence.leaks`).
    transducers : dict
        With a ``[transducers]`` table: the loudspeaker (Thiele-Small parameters with units in
        the keys, ``fs_hz``, ``Qts``), the microphone, the control source it replaces, the
        source region's size (m^2 in 2-D, m^3 in 3-D), ``depth_m`` and ``excursion_weight``;
        the controllers then map volts to volts (``units.controller``).
    timings_s : Timings
        Wall-clock seconds per stage, s.
    files : OutputFiles
        The files of the results folder (left out of a run kept in memory).

    Examples
    --------
    A run of a tiny model (3 nominal modes, an LQG design by default) in memory:

    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.config import parse_model
    >>> result = ac.compute_run(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}''')).results
    >>> isinstance(result, RunResult), [c.name for c in result.controllers]
    (True, ['lqg'])
    >>> round(result.truth_frequencies_hz[0], 1), "controllers" in result.to_json()   # 343 / 2.80
    (122.5, True)
    """

    bands: BandEdges | None = field(default=None, kw_only=True, metadata={"optional": True})
    model: str
    description: str
    acoustics_casadi_version: str
    model_file: str | None
    signals: Signals
    open: OpenRoomResult
    controllers: list
    nominal_frequencies_hz: list
    truth_frequencies_hz: list
    nominal: NominalSummary
    truth: TruthSummary
    units: Units
    single_loudspeaker_comparison: ComparisonResult | None = optional()
    warnings: list = field(default_factory=list)
    implementation: dict | None = optional()
    transducers: dict | None = optional()
    leak: LeakResult | None = optional()
    actuator_weight: dict | None = optional()
    timings_s: Timings = field(default_factory=Timings)
    files: OutputFiles | None = optional()

    def controller(self, name: str) -> ControllerResult:
        """The controller called ``name``."""
        for c in self.controllers:
            if c.name == name:
                return c
        raise PersistenceError(f"no controller {name!r}; the run has "
                               f"{[c.name for c in self.controllers]}")
