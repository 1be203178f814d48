"""The ``synthesis`` stage of a run: the design requests of the model file and the controllers.

Every registered design kind (:mod:`acoustics_casadi.synthesis.designs`) whose table the model
file has contributes one design per design point of the table. Every control channel of the
nominal plant is a controller output and every sensor a controller input (MIMO when there are
several): ``K`` is ``n_u x n_y``, ``u = K y``.
"""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.core.progress import Progress
from acoustics_casadi.run.errors import RunError
from acoustics_casadi.synthesis.designs import Design, DesignKind, kinds

__all__ = ["Transducers", "DesignRequest", "design_requests",
           "design_controllers", "needs_weights"]


def _one_or_list(names):
    return names[0] if len(names) == 1 else list(names)


@dataclass(frozen=True)
class Transducers:
    """The sources by role and the microphones, in file order."""

    primaries: tuple
    controls: tuple
    sensors: tuple

    @classmethod
    def of(cls, cfg) -> "Transducers":
        """From a model file; refuses one without a primary, a control source or a microphone."""
        prim, ctrl, sens = cfg.primary_sources, cfg.control_sources, cfg.sensor_names
        if len(prim) < 1:
            raise RunError("the model file needs a source with role = \"primary\" (the noise)")
        if len(ctrl) < 1:
            raise RunError("the model file needs at least one source with role = \"control\" "
                           "(a loudspeaker)")
        if len(sens) < 1:
            raise RunError("the model file needs at least one [[sensors]] microphone")
        return cls(tuple(prim), tuple(ctrl), tuple(sens))

    @property
    def primary(self) -> str:
        """The first primary source (the one ``results.json`` reports the metrics for)."""
        return self.primaries[0]

    @property
    def control(self):
        """The control source name, or the list of them (MIMO)."""
        return _one_or_list(self.controls)

    @property
    def sensor(self):
        """The microphone name, or the list of them (MIMO)."""
        return _one_or_list(self.sensors)


@dataclass(frozen=True)
class DesignRequest:
    """One design the model file asks for: a kind, its table and a design point."""

    kind: DesignKind
    table: object
    value: float | None


def design_requests(cfg, design_kinds=None) -> list:
    """Every design of the model file, kind by kind in registry order, point by point.

    Parameters
    ----------
    cfg : ModelConfig
    design_kinds : list of DesignKind, optional
        The kinds to design (default every registered kind; tests replace or drop some).

    Examples
    --------
    One request per design point of every design kind in the model file (``[lqg]`` by default):

    >>> from acoustics_casadi.config import parse_model
    >>> cfg = parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... rate_feedback.gains = [0.005, 0.01]
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}''')
    >>> [(r.kind.name, r.value) for r in design_requests(cfg)]
    [('lqg', None), ('rate_feedback', 0.005), ('rate_feedback', 0.01)]
    """
    out = []
    for k in design_kinds if design_kinds is not None else kinds():
        table = getattr(cfg, k.name, None)
        if table is not None:
            out += [DesignRequest(k, table, v) for v in k.points(table)]
    return out


def needs_weights(requests) -> bool:
    """Some requested design needs ``[weights]``."""
    return any(r.kind.needs_weights for r in requests)


def design_controllers(requests, nominal, weights, progress: Progress | None = None) -> list:
    """The controllers of ``requests`` on the nominal plant.

    Parameters
    ----------
    requests : list of DesignRequest
    nominal : Plant
        The nominal (FEM, reduced) plant, with transducers or not.
    weights : Weights or None
        ``(W_a, W_s)``; needed when a request needs them.
    progress : Progress, optional
        One note per design.

    Returns
    -------
    list of Design
    """
    progress = progress or Progress(quiet=True)
    if needs_weights(requests) and weights is None:
        raise RunError("H-infinity designs need [weights.actuator] and [weights.performance]")
    designs = []
    for r in requests:
        d = r.kind.design(nominal, weights, r.table, r.value)
        designs.append(d)
        gamma = "" if d.gamma is None else f"gamma = {d.gamma:.4g}, "
        progress.note(f"{d.name}: {gamma}order {d.order}, {len(nominal.controls)}x"
                      f"{len(nominal.sensors)}, {d.seconds:.2f} s")
    return designs


__all__ += ["Design"]
