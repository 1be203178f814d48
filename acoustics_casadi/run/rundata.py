"""What a run with a truth model computed, in memory: :class:`RunData` (made by
:func:`acoustics_casadi.run.pipeline.compute_run`, written by :mod:`acoustics_casadi.run.outputs`)."""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.persistence.results import RunResult
from acoustics_casadi.run.designs import Transducers
from acoustics_casadi.run.evaluate import Simulation, Spectra
from acoustics_casadi.run.settings import RunSettings
from acoustics_casadi.synthesis.generalized import Weights

__all__ = ["RunData"]


@dataclass
class RunData:
    """Everything a run computed, in memory (see :func:`acoustics_casadi.run.pipeline.compute_run`).

    Attributes
    ----------
    settings : RunSettings
        What the later stages take from the model file (name, figure options, the files of the
        results folder, the ``[implementation]`` export); the run keeps no ``ModelConfig``.
    nominal, truth : ModalModel
    plants : (Plant, Plant)
        The nominal and the truth model as the designs and loops use them: coupled with the
        ``[transducers]`` (volts to volts) or bare.
    fem : AcousticFEM or None
        The FEM of the room (``None`` when a nominal model was given).
    modes : ModeSet or None
        The nominal FEM modes (shapes on the mesh's nodes) the nominal model was reduced with.
    weights : (StateSpace, StateSpace) or None
        ``(W_a, W_s)`` of the H-infinity designs.
    transducers : Transducers
    designs : list of Design
    simulation : Simulation
        The loops with the truth model and ``E(t)``.
    spectra : Spectra
        The spectra and their metrics.
    results : RunResult
        What ``results.json`` holds.

    Examples
    --------
    >>> from acoustics_casadi.config import parse_model
    >>> from acoustics_casadi.run.pipeline import compute_run
    >>> run = compute_run(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}'''))
    >>> isinstance(run, RunData), run.fem.ndof, sorted(run.loops)             # 9 x 8 nodes
    (True, 72, ['lqg'])
    >>> run.impulse["lqg"].t.shape
    (50,)
    """

    settings: RunSettings
    nominal: object
    truth: object
    transducers: Transducers
    designs: list
    simulation: Simulation
    spectra: Spectra
    results: RunResult
    fem: object = None
    modes: object = None
    weights: Weights | None = None
    plants: tuple | None = None

    @property
    def open_loop(self):
        return self.simulation.open_loop

    @property
    def loops(self) -> dict:
        return self.simulation.loops

    @property
    def impulse(self) -> dict:
        """loop name -> EnergyResponse for the first primary source."""
        return self.simulation.responses[self.transducers.primary]

    @property
    def f_hz(self):
        return self.spectra.f_hz

    @property
    def spectra_db(self) -> dict:
        """loop name -> energy spectrum (dB) for the first primary source."""
        return self.spectra.energy_db[self.transducers.primary]
