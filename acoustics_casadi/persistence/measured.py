"""The typed results of a run whose truth is measured data (``[truth] kind = "measured"``).

A measured truth has no states: there is no truth simulation, no energy and no spectra of a
truth model. The run designs as usual on the nominal plant and judges every design on the measured
responses (:func:`acoustics_casadi.measure.verify.verify_on_data`); ``results.json`` is
:meth:`MeasuredRunResult.to_json` with the ``measured`` section (:class:`MeasuredSection`), one
:class:`MeasuredDesign` per design.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from acoustics_casadi.persistence.jsonform import JsonForm, optional
from acoustics_casadi.persistence.summaries import NominalSummary, Signals, TruthSummary

__all__ = ["MeasuredDesign", "MeasuredSection", "MeasuredRunResult", "REDUCTION_DEFINITION",
           "SIGN_CONVENTION"]

SIGN_CONVENTION = ("u = K y (positive feedback): y = (I - G K)^-1 P_d d; the critical point of "
                   "the loop gain L = G K is +1; stable iff the counter-clockwise windings of "
                   "det(I - G K) around 0 equal the unstable poles of K (the measured plant is "
                   "stable)")
REDUCTION_DEFINITION = ("open minus closed level (dB) of the pressure at each microphone at the "
                        "open-loop peak of mode 1 (the run's reduction_db_at_mode1 of the pressure "
                        "spectra; on data the peak of the summed squared measured pressures of "
                        "the disturbance, within +-5 % of the nominal model's mode 1)")


@dataclass
class MeasuredDesign(JsonForm):
    """One design judged on the measured responses.

    Attributes
    ----------
    name, kind, label : str
        The design's name, its kind in the registry and its legend text.
    gamma : float or None
        Achieved H-infinity norm on the nominal plant (None for kinds without one).
    order : int
        States of the controller.
    synthesis_s : float
        Synthesis time, s.
    parameters : dict
        The design point.
    settings : dict
        The settings of its table that define it besides the design point: LQG's
        ``control_weight`` (r in ``J = int (E + r u^2) dt``), ``process_noise`` and
        ``sensor_noise``; the collocated law's ``cutoff_hz`` (Hz) and ``order``; empty for H∞
        (its weights are the run's ``[weights]``, in ``resolved.json``).
    stable_on_data : bool
        By the Nyquist test on the measured data.
    winding_number : int
        Counter-clockwise windings of ``det(I - G K)`` around 0.
    n_unstable_controller : int
        Unstable poles of the controller.
    gain_margin_db, gain_margin_hz : float or None
        Gain margin on the data (closest to 0 dB; negative: a gain reduction destabilises), dB,
        and its frequency, Hz (None: no phase crossover in the measured band).
    phase_margin_deg, phase_margin_hz : float or None
        Phase margin on the data, degrees, and its frequency, Hz.
    disk_margin, disk_margin_hz : float
        Symmetric disk margin ``alpha`` (Seiler et al. 2020) and the frequency of its worst case.
    disk_gain_margin_db, disk_phase_margin_deg : float
        The gain (dB, +-) and phase (deg, +-) variation the disk margin tolerates together.
    margin_channel : str or None
        MIMO: the loop-at-a-time channel of the disk margin.
    mode1_peak_hz : dict
        disturbance -> frequency of the mode-1 comparison, Hz.
    predicted_reduction_db : dict
        disturbance -> {microphone -> predicted mode-1 reduction, dB} (None when unstable).
    sampled : dict or None
        The sampled loop with the measured FIR (``stable``, ``reduction_db``, ``fir_length``,
        ``n_samples``, ``latency``, ``seconds``, ``decayed``); None without impulse responses or
        when unstable.
    warnings : list of str
        Margins below 6 dB / 45 deg, instability, disagreement of the sampled loop.
    """

    name: str
    kind: str
    label: str
    gamma: float | None
    order: int
    synthesis_s: float
    parameters: dict
    stable_on_data: bool
    winding_number: int
    n_unstable_controller: int
    gain_margin_db: float | None
    gain_margin_hz: float | None
    phase_margin_deg: float | None
    phase_margin_hz: float | None
    disk_margin: float
    disk_margin_hz: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    margin_channel: str | None
    mode1_peak_hz: dict
    predicted_reduction_db: dict
    sampled: dict | None = None
    warnings: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    @classmethod
    def of(cls, design, v) -> "MeasuredDesign":
        """From a run's Design and its :class:`~acoustics_casadi.measure.verify.MeasuredVerification`."""
        m = v.margins
        return cls(name=design.name, kind=design.kind.name, label=design.label,
                   gamma=design.gamma, order=int(design.order), synthesis_s=float(design.seconds),
                   parameters=dict(design.parameters), settings=dict(design.settings),
                   stable_on_data=bool(v.stable),
                   winding_number=int(v.winding_number),
                   n_unstable_controller=int(v.nyquist.n_unstable_controller),
                   gain_margin_db=m.gain_margin_db, gain_margin_hz=m.gain_margin_hz,
                   phase_margin_deg=m.phase_margin_deg, phase_margin_hz=m.phase_margin_hz,
                   disk_margin=m.disk_margin, disk_margin_hz=m.disk_margin_hz,
                   disk_gain_margin_db=m.disk_gain_margin_db,
                   disk_phase_margin_deg=m.disk_phase_margin_deg, margin_channel=m.channel,
                   mode1_peak_hz=dict(v.mode1_peak_hz),
                   predicted_reduction_db=v.predicted_reduction_db,
                   sampled=None if v.sampled is None else v.sampled.to_json(),
                   warnings=list(v.warnings))


@dataclass
class MeasuredSection(JsonForm):
    """``results.json["measured"]``: the data and every design judged on it.

    Attributes
    ----------
    fs_hz : float or None
        Sample rate of the measured impulse responses, Hz (None: frequency responses).
    band_hz : list of float
        The measured band, Hz.
    paths : list of dict
        Every measured path (source, sensor, file, channel, rate, length, noise floor).
    latency_samples : int
        The loop latency in the loop on the data (``[implementation] latency_samples``, else 0).
    sign_convention : str
    reduction_definition : str
    designs : list of MeasuredDesign
    """

    fs_hz: float | None
    band_hz: list
    paths: list
    latency_samples: int
    designs: list
    sign_convention: str = SIGN_CONVENTION
    reduction_definition: str = REDUCTION_DEFINITION

    def design(self, name: str) -> MeasuredDesign:
        """The design called ``name``."""
        return next(d for d in self.designs if d.name == name)


@dataclass
class MeasuredRunResult(JsonForm):
    """``results.json`` of a run with a measured truth.

    Attributes
    ----------
    model, description : str
        ``[model] name`` and ``description``.
    acoustics_casadi_version : str
    model_file : str or None
    signals : Signals
    nominal_frequencies_hz : list of float
        The nominal model's modes, Hz.
    nominal : NominalSummary
    truth : TruthSummary
        ``kind = "measured"``, ``n_modes = 0`` (data have no modes).
    units : dict
        ``controller`` (what ``K`` takes and gives), ``frequency``, ``levels``.
    measured : MeasuredSection
    warnings : list of RunWarning
        The verification's warnings (category ``"measured"``) and the model file's.
    actuator_weight : dict or None
        A measured ``W_a`` fit (over ``|G_measured - G_nominal|``).
    implementation : dict or None
        With ``[implementation]``: the DSP export (its ``metrics`` with the nominal plant) and
        ``on_data``, the exported discrete controller judged on the measured data.
    timings_s : dict
        Wall-clock seconds per stage (``verification`` among them) and ``wall``, the run from
        its start until its results are written (what the command line prints), s.
    files : dict or None
        ``figures``, ``systems``, ``report`` of the results folder.
    """

    model: str
    description: str
    acoustics_casadi_version: str
    model_file: str | None
    signals: Signals
    nominal_frequencies_hz: list
    nominal: NominalSummary
    truth: TruthSummary
    units: dict
    measured: MeasuredSection
    warnings: list = field(default_factory=list)
    actuator_weight: dict | None = optional()
    implementation: dict | None = optional()
    timings_s: dict = field(default_factory=dict)
    files: dict | None = optional()

    def _wall(self) -> float:
        """The run's wall time (a results file without ``wall``: its stages' sum)."""
        t = self.timings_s
        return t["wall"] if "wall" in t else sum(t.values())

    def console_lines(self, out) -> list:
        """What ``acoustics-casadi run`` prints of the results folder ``out``."""
        f = self.files or {}
        lines = [f"wrote {out}: results.json, report.md, model.toml, resolved.json, "
                 f"{len(f.get('figures', []))} figures, {len(f.get('systems', []))} systems "
                 f"({self._wall():.1f} s); truth: measured data"]
        for d in self.measured.designs:
            gm = "n/a" if d.gain_margin_db is None else f"{d.gain_margin_db:.1f} dB"
            red = next(iter(d.predicted_reduction_db.values()), {})
            red = ", ".join(f"{m} {'n/a' if r is None else f'{r:.1f}'} dB" for m, r in red.items())
            lines.append(f"  {d.name:>16}: stable on the data {d.stable_on_data}, GM {gm}, disk "
                         f"margin {d.disk_margin:.3f}, mode 1 {red}")
        return lines
