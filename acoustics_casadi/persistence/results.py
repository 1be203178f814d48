"""The typed results of a run: what ``results.json`` holds, as dataclasses.

``results.json`` is :meth:`RunResult.to_json` (``dataclasses.asdict``, numpy values turned into
Python ones, NaN/inf into ``null``); fields marked optional are left out when they are ``None``
(``per_primary`` with a single primary source, ``single_loudspeaker_comparison`` with a single
loudspeaker, the FEM-truth facts of an analytic truth model, the timings of stages not run).

Every result also answers ``result["key"]``, ``result.get("key")`` and ``result.items()`` like
the dictionaries the run returned before the results were typed, so scripts reading the JSON keys
keep working.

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

import dataclasses
from dataclasses import dataclass, field

from acoustics_casadi.persistence.bands import (BandEdges, BandMetrics, ControlledBand,
                                                PrimaryResult, ResidualBand)
from acoustics_casadi.persistence.errors import PersistenceError
from acoustics_casadi.persistence.keyed import _Keyed, optional

__all__ = ["BandEdges", "ControlledBand", "ResidualBand", "BandMetrics", "PrimaryResult",
           "OpenRoomResult", "ControllerResult", "ComparisonRow", "ComparisonResult", "RunWarning", "Signals", "NominalSummary", "TruthSummary", "Units",
           "Timings", "OutputFiles", "RunResult", "energy_unit", "optional"]


def energy_unit(dim: int) -> str:
    """The unit of the energy ``E`` of a room of dimension ``dim`` (2 or 3)."""
    return "J/m (2-D, per metre of depth)" if dim == 2 else "J"


@dataclass
class OpenPrimary(_Keyed):
    """The open room's response to one primary source."""

    decay_time_60db_s: float
    peak_energy: float


@dataclass
class OpenRoomResult(_Keyed):
    """The room without control (first primary source; ``per_primary``: every one)."""

    decay_time_60db_s: float
    peak_energy: float
    least_damped_hz: float
    least_damped_zeta: float
    mode1_peak_hz: float | None
    per_primary: dict | None = optional()


@dataclass
class ControllerResult(_Keyed):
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
    max_increase_db_residual, max_reduction_db_controlled, max_increase_hz_residual : float
        The band metrics of :class:`BandMetrics` (``bands`` of :class:`RunResult`); their JSON
        aliases ``max_increase_db_above_mode8``, ``max_reduction_db_below_mode7`` and
        ``max_increase_hz_above_mode8`` are deprecated aliases of them, kept for one release.
    microphones : dict
        microphone -> :class:`BandMetrics` of the pressure there (first primary source).
    label : str
        The legend text of the design ("H∞, α = 0.5"), from its design kind.
    color : str
        Its colour in the figures (hex), its kind's family spread over the kind's colour map.
    parameters : dict
        The design point, ``{parameter: value}`` (``{"alpha": 0.5}``, ``{"gain": 0.01}``;
        empty for a single design such as LQG).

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


@dataclass
class ComparisonRow(_Keyed):
    """One design of the single-loudspeaker comparison."""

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
class ComparisonResult(_Keyed):
    """The MIMO design against each single loudspeaker (``mimo_minus_best_single_db`` > 0:
    MIMO reduces mode 1 more than the best single loudspeaker)."""

    alpha: float
    primary: str
    designs: list
    best_single: list | None
    mimo_minus_best_single_db: float | None


@dataclass
class RunWarning(_Keyed):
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
class Signals(_Keyed):
    """The transducers of the run (single names, or lists when there are several)."""

    primary: str
    control: object
    sensor: object
    primaries: list
    controls: list
    sensors: list
    metrics_primary: str
    note: str = ("controller metrics are for the first primary source; per_primary holds every "
                 "primary source, microphones the pressure at each microphone (first primary "
                 "source)")


@dataclass
class NominalSummary(_Keyed):
    label: str
    n_modes: int


@dataclass
class TruthSummary(_Keyed):
    """The truth model; the FEM facts only for a FEM truth model."""

    label: str
    n_modes: int
    kind: str
    truth_mesh: str | None = optional()
    n_nodes: int | None = optional()
    n_cells: int | None = optional()
    refine: float | None = optional()
    f_top_hz: float | None = optional()
    timings_s: dict | None = optional()


@dataclass
class Units(_Keyed):
    energy: str
    controller: str = "microphone pressure (Pa) in, control source strength (1/s) out"
    frequency: str = "Hz"
    time: str = "s"
    levels: str = "dB (10 log10 of an energy quantity)"
    spectrum: str = "sum over y_e channels of |G(j 2 pi f)|^2, dB re 1 SI unit"
    pressure_spectrum: str = "|G_{p_mic, primary}(j 2 pi f)|^2, dB re 1 (Pa s)^2"

    @property
    def energy_symbol(self) -> str:
        """``J`` or ``J/m`` (for figure axes)."""
        return self.energy.split(" ")[0]


@dataclass
class Timings(_Keyed):
    """Wall-clock seconds per stage (``total``: their sum, without writing the files)."""

    assembly: float = 0.0
    modes: float = 0.0
    synthesis: float = 0.0
    simulation: float = 0.0
    spectra: float = 0.0
    comparison: float | None = optional()
    implementation: float | None = optional()
    figures: float | None = optional()
    synthesis_per_controller: float | None = None
    total: float = 0.0

    @classmethod
    def of(cls, stages: dict, synthesis_per_controller) -> "Timings":
        """From ``Progress.timings``; the ``writing`` stage is not counted.

        Parameters
        ----------
        stages : dict
            Stage name -> seconds.
        synthesis_per_controller : float or None
            Mean H-infinity synthesis time, s.
        """
        known = {f.name for f in dataclasses.fields(cls)} - {"total", "synthesis_per_controller"}
        kept = {k: float(v) for k, v in stages.items() if k in known}
        return cls(**kept, synthesis_per_controller=synthesis_per_controller,
                   total=float(sum(kept.values())))


@dataclass
class OutputFiles(_Keyed):
    """The files of the results folder (names relative to it)."""

    figures: list
    systems: list
    spectra: str = "spectra.csv"
    impulse: str = "impulse.csv"
    report: str = "report.md"
    html: str = "report.html"
    model: str = "model.toml"
    resolved: str = "resolved.json"
    columns: dict = field(default_factory=lambda: {
        "spectra": "<loop>[@<primary>]_db: energy spectrum (first primary without @); "
                   "<loop>_p_<mic>_db: pressure spectrum at a microphone (first primary)",
        "impulse": "E_<loop>[@<primary>]"})


@dataclass
class RunResult(_Keyed):
    """Everything ``results.json`` holds (see the module docstring).

    Attributes
    ----------
    bands : BandEdges
        The controlled and the residual band of the metrics (written first; left out when not
        given).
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
    transducers : dict
        With a ``[transducers]`` table: the loudspeaker (Thiele-Small parameters with units in
        the keys, ``fs_hz``, ``Qts``), the microphone, the control source it replaces, the
        source region's size (m^2 in 2-D, m^3 in 3-D), ``depth_m`` and ``excursion_weight``;
        the controllers then map volts to volts (``units.controller``).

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
