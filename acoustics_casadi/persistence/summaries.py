"""What a run's results say about itself: its signals, models, units, timings and files
(``results.json["signals"]``, ``"nominal"``, ``"truth"``, ``"units"``, ``"timings_s"``,
``"files"``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from acoustics_casadi.persistence.jsonform import JsonForm, optional

__all__ = ["Signals", "NominalSummary", "TruthSummary", "Units", "Timings", "OutputFiles",
           "energy_unit"]


def energy_unit(dim: int) -> str:
    """The unit of the energy ``E`` of a room of dimension ``dim`` (2 or 3)."""
    return "J/m (2-D, per metre of depth)" if dim == 2 else "J"


@dataclass
class Signals(JsonForm):
    """The transducers of the run (single names, or lists when there are several).

    Attributes
    ----------
    primary : str
        The first primary source, the one the controller metrics are for.
    control : str or list of str
        The control source, or the list of them when there are several (MIMO).
    sensor : str or list of str
        The microphone, or the list of them when there are several (MIMO).
    primaries : list of str
        Every primary source, in file order.
    controls : list of str
        Every control source, the controller's outputs in order.
    sensors : list of str
        Every microphone, the controller's inputs in order.
    metrics_primary : str
        The primary source of the controller metrics (``primary``).
    note : str
        Where the metrics of the other primary sources and of the microphones are.
    """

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
class NominalSummary(JsonForm):
    """The nominal model the controllers are designed on.

    Attributes
    ----------
    label : str
        The nominal modal model in words (FEM, dofs, cells, modes, eigensolver).
    n_modes : int
        ``n``, its mode count (``[nominal] n_modes``): it sets the bands of the metrics.
    """

    label: str
    n_modes: int


@dataclass
class TruthSummary(JsonForm):
    """The truth model; the FEM facts only for a FEM truth model.

    Attributes
    ----------
    label : str
        The truth model in words (analytic, or FEM truth with its mesh and modes).
    n_modes : int
        Its mode count (``[truth] n_modes``).
    kind : str
        ``[truth] kind``: ``"analytic"`` or ``"fem"``.
    truth_mesh : str
        FEM truth only: the truth mesh in words ("grid 48 x 40 (nominal x2)", a gmsh size, a file).
    n_nodes : int
        FEM truth only: nodes of the truth mesh.
    n_cells : int
        FEM truth only: cells of the truth mesh.
    refine : float
        FEM truth only: ``[truth] refine``, the truth mesh's resolution over the nominal one.
    f_top_hz : float
        FEM truth only: natural frequency of the truth model's highest mode, Hz.
    timings_s : dict
        FEM truth only: seconds spent on ``mesh``, ``assembly``, ``eigen`` and ``reduction``, s.
    """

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
class Units(JsonForm):
    """The units of the numbers of ``results.json`` (SI).

    Attributes
    ----------
    energy : str
        Unit of ``E`` (``peak_energy``, ``impulse.csv``): J/m (2-D, per metre of depth) or J (3-D).
    controller : str
        What the controller ``u = K y`` takes and gives: Pa in, 1/s out (V to V with transducers).
    frequency : str
        Unit of every frequency (``*_hz``): Hz.
    time : str
        Unit of every time (``*_s``): s.
    levels : str
        Unit of every level and level difference (``*_db``): dB, 10 log10 of an energy quantity.
    spectrum : str
        The energy spectra (``<loop>_db`` in ``spectra.csv``): sum over y_e of ``|G|^2``, dB re 1 SI.
    pressure_spectrum : str
        The pressure spectra at the microphones (``<loop>_p_<mic>_db``): ``|G|^2``, dB re 1 (Pa s)^2.
    """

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
class Timings(JsonForm):
    """Wall-clock seconds per stage, the compute stages' sum (``total``), the run (``wall``).

    Attributes
    ----------
    assembly : float
        The FEM matrices of the room, s (0 when the nominal model is given).
    modes : float
        The nominal FEM modes and the truth model, s.
    synthesis : float
        Every design (and its weights), s.
    simulation : float
        The loops with the truth model and ``E(t)`` after each primary source's impulse, s.
    spectra : float
        The energy and pressure spectra and their metrics, s.
    leaks : float
        Every design closed with the truth across the 0 Hz mode's leak, s (only when the truth
        has the mode).
    comparison : float
        The single-loudspeaker comparison, s (only when it ran).
    implementation : float
        The DSP export of ``[implementation]``, s (only when it ran).
    figures : float
        The figures, s (only when they were made).
    imports : float
        Loading python-control and the design kinds before the synthesis, s (about 0 when the
        process has them already).
    synthesis_per_controller : float or None
        Mean synthesis time of the designs with a generalized plant (H∞), s (None: none).
    total : float
        Sum of the compute stages above (not ``imports``, not ``synthesis_per_controller``, not
        writing the files), s.
    wall : float
        The run from its start (its model file read) until its results are written, imports
        and writing included, s; the time the command line prints.
    """

    assembly: float = 0.0
    modes: float = 0.0
    synthesis: float = 0.0
    simulation: float = 0.0
    spectra: float = 0.0
    leaks: float | None = optional()
    comparison: float | None = optional()
    implementation: float | None = optional()
    figures: float | None = optional()
    imports: float | None = optional()
    synthesis_per_controller: float | None = None
    total: float = 0.0
    wall: float = 0.0

    @classmethod
    def of(cls, stages: dict, synthesis_per_controller, wall: float = 0.0) -> "Timings":
        """From ``Progress.timings``; the ``writing`` stage is not counted.

        Parameters
        ----------
        stages : dict
            Stage name -> seconds.
        synthesis_per_controller : float or None
            Mean H-infinity synthesis time, s.
        wall : float
            The whole run so far, s (``Progress.total``).

        Examples
        --------
        >>> t = Timings.of({"assembly": 0.5, "imports": 1.0, "synthesis": 0.25, "writing": 2.0},
        ...                None, wall=4.0)
        >>> t.total, t.imports, t.wall
        (0.75, 1.0, 4.0)
        """
        known = {f.name for f in dataclasses.fields(cls)} - {"total", "synthesis_per_controller",
                                                             "wall"}
        kept = {k: float(v) for k, v in stages.items() if k in known}
        return cls(**kept, synthesis_per_controller=synthesis_per_controller,
                   total=float(sum(v for k, v in kept.items() if k != "imports")),
                   wall=float(wall))


@dataclass
class OutputFiles(JsonForm):
    """The files of the results folder (names relative to it).

    Attributes
    ----------
    figures : list of str
        The figure files (PNG and the other ``[report] formats``).
    systems : list of str
        The ``.npz`` files in ``systems/``: both plants, every controller and generalized plant.
    spectra : str
        The energy and pressure spectra of every loop, dB, over ``frequency_hz`` (Hz), CSV.
    impulse : str
        ``E(t)`` of every loop after a unit impulse, J/m or J, over ``time_s`` (s), CSV.
    report : str
        The report, Markdown.
    html : str
        The report as one self-contained web page.
    model : str
        The model file as given (the run repeats from it).
    resolved : str
        The resolved configuration, every default filled in, JSON.
    columns : dict
        ``spectra`` / ``impulse`` -> how the columns of that CSV file are named.
    """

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
