"""The design registry: every controller design kind is a plug-in.

A design kind is a :class:`DesignKind`: its name (also the name of its model-file table), its
label, symbol and colour map for figures, whether it is continuous or discrete, the design
points of its table (``[hinf] alphas``, ``[rate_feedback] gains``, one LQG design) and its
synthesis function (a :class:`~acoustics_casadi.plant.plant.Plant` and the weights in, a
:class:`Design` out). The run, the figures, the report, ``export`` and ``robustness`` iterate
over :func:`kinds` and ask each design; none of them tests a kind's name.

Adding a kind: a module here that ends with ``register(DesignKind(...))``, its table in
:mod:`acoustics_casadi.config.designs`, and its module path in :data:`PLUGINS`.

>>> from acoustics_casadi.synthesis.designs import kinds
>>> [k.name for k in kinds()]
['hinf', 'lqg', 'rate_feedback']
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from acoustics_casadi.synthesis.errors import SynthesisError

__all__ = ["DesignKind", "Design", "register", "kinds", "kind", "PLUGINS"]

#: The design modules, in the order their designs appear in results and figures.
PLUGINS = ("acoustics_casadi.synthesis.designs.hinf", "acoustics_casadi.synthesis.designs.lqg",
           "acoustics_casadi.synthesis.designs.rate_feedback")

_KINDS: dict = {}


@dataclass(frozen=True, repr=False)
class DesignKind:
    """One kind of controller design.

    Attributes
    ----------
    name : str
        Its name in results (``ControllerResult.kind``) and its model-file table.
    title : str
        What figures and reports call it ("H∞", "LQG").
    synthesize : callable
        ``synthesize(plant, weights, table, value) -> (controller, generalized_plant, gamma)``:
        the controller ``u = K y`` (``control.StateSpace``) designed on the nominal ``plant``
        with the design point ``value``; ``generalized_plant`` and ``gamma`` may be None.
    points : callable
        ``points(table) -> list``: the design points of the table (parameter values; ``[None]``
        for a kind with a single design).
    parameter : str or None
        The name of the design point (``"alpha"``, ``"gain"``), None for a single design.
    symbol : str
        Its symbol in labels (``"α"``, ``"g"``).
    colormap : str or None
        Matplotlib colour map of the family (None: :attr:`color` for every design).
    color : str
        The colour of a single design, or the fallback.
    discrete : bool
        The controller is a discrete-time system.
    needs_weights : bool
        The synthesis needs the weights ``W_a``, ``W_s`` of ``[weights]``.
    exportable : bool
        ``export`` can put it on a DSP (reduction, discretisation, SOS, C code).
    paper_impulse, paper_spectra : str
        The paper's figures its impulse responses and spectra correspond to (captions).
    settings : tuple of str
        The keys of its table that define a design besides the design point (LQG's
        ``control_weight`` r, ``process_noise``, ``sensor_noise``), recorded with each design
        (:attr:`Design.settings`, ``results.json``).

    Examples
    --------
    >>> kind("rate_feedback")
    DesignKind('rate_feedback': ...)
    >>> kind("hinf").label(0.5), kind("hinf").design_name(0.5)
    ('H∞, α = 0.5', 'hinf_alpha0.5')
    """

    name: str
    title: str
    synthesize: Callable
    points: Callable
    parameter: str | None = None
    symbol: str = ""
    colormap: str | None = None
    color: str = "#d62728"
    discrete: bool = False
    needs_weights: bool = False
    exportable: bool = True
    paper_impulse: str = ""
    paper_spectra: str = ""
    settings: tuple = ()

    def __repr__(self):
        pts = f", one design per {self.parameter}" if self.parameter else ""
        return (f"DesignKind({self.name!r}: {self.title}, table [{self.name}]{pts}, "
                f"{'discrete' if self.discrete else 'continuous'})")

    def design_name(self, value) -> str:
        """``<name>_<parameter><value>`` (``hinf_alpha0.5``) or ``<name>`` for a single design."""
        if self.parameter is None or value is None:
            return self.name
        return f"{self.name}_{self.parameter}{value:g}"

    def label(self, value) -> str:
        """The legend text of the design at ``value`` ("H∞, α = 0.5")."""
        if self.parameter is None or value is None:
            return self.title
        return f"{self.title}, {self.symbol} = {value:g}"

    def colors(self, n: int) -> list:
        """Colours of the family's ``n`` designs, ordered by their design point (hex)."""
        if self.colormap is None or n == 0:
            return [self.color] * n
        from matplotlib import colormaps, colors

        cmap = colormaps[self.colormap]
        # not the dark end of a map (viridis' violet reads as the open room's black): the part
        # from 0.3 on has a contrast ratio against black of at least 3
        pos = np.linspace(0.3, 0.85, n) if n > 1 else np.array([0.45])
        return [colors.to_hex(cmap(p)) for p in pos]

    def design(self, plant, weights, table, value) -> "Design":
        """Design on ``plant`` at ``value`` (timed)."""
        t = time.perf_counter()
        K, gp, gamma = self.synthesize(plant, weights, table, value)
        return Design(name=self.design_name(value), kind=self, value=value, controller=K,
                      generalized_plant=gp, gamma=gamma, seconds=time.perf_counter() - t,
                      plant=plant, settings={k: getattr(table, k) for k in self.settings})


@dataclass(repr=False)
class Design:
    """One designed controller (``u = K y``, physical time, SI units).

    Attributes
    ----------
    name : str
        ``hinf_alpha0.5``, ``lqg``, ``rate_feedback_gain0.01``: its name in results and files.
    kind : DesignKind
    value : float or None
        The design point.
    controller : control.StateSpace
    generalized_plant : GeneralizedPlant or None
    gamma : float or None
        The achieved H-infinity norm of an H-infinity design.
    seconds : float
        Synthesis wall time, s.
    plant : Plant
        The nominal plant it was designed on.
    settings : dict
        Its table's settings named by :attr:`DesignKind.settings` (``{"control_weight": 1.0,
        ...}`` for LQG; empty for H∞, whose weights are the run's ``[weights]``).

    Examples
    --------
    A design of direct collocated feedback (a static gain through a low-pass) on a 3-mode room:

    >>> from types import SimpleNamespace
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> d = kind("rate_feedback").design(plant, None, SimpleNamespace(cutoff_hz=500.0, order=1), 0.01)
    >>> d
    Design(rate_feedback_gain0.01: ..., order 1, 1 in x 1 out)
    >>> d.parameters, d.settings
    ({'gain': 0.01}, {'cutoff_hz': 500.0, 'order': 1})
    """

    name: str
    kind: DesignKind
    value: float | None
    controller: object
    generalized_plant: object = None
    gamma: float | None = None
    seconds: float = 0.0
    plant: object = field(default=None, repr=False)
    settings: dict = field(default_factory=dict)

    def __repr__(self):
        g = "" if self.gamma is None else f", gamma = {self.gamma:.4g}"
        K = self.controller
        return (f"Design({self.name}: {self.label}, order {self.order}, {K.ninputs} in x "
                f"{K.noutputs} out{g})")

    @property
    def order(self) -> int:
        return int(self.controller.nstates)

    @property
    def label(self) -> str:
        return self.kind.label(self.value)

    @property
    def parameters(self) -> dict:
        """``{parameter: value}`` of the design point (empty for a single design)."""
        return {} if self.kind.parameter is None else {self.kind.parameter: self.value}


def register(k: DesignKind) -> DesignKind:
    """Add a design kind to the registry (its module calls this once, at import)."""
    if k.name in _KINDS and _KINDS[k.name] is not k:
        raise SynthesisError(f"design kind {k.name!r} is registered twice")
    _KINDS[k.name] = k
    return k


def kinds() -> list:
    """Every registered design kind, in the order of :data:`PLUGINS`.

    Examples
    --------
    >>> [k.name for k in kinds()]
    ['hinf', 'lqg', 'rate_feedback']
    """
    for mod in PLUGINS:
        importlib.import_module(mod)
    order = {m.rsplit(".", 1)[1]: i for i, m in enumerate(PLUGINS)}
    return sorted(_KINDS.values(), key=lambda k: order.get(k.name, len(order)))


def kind(name: str) -> DesignKind:
    """The design kind called ``name`` (:class:`SynthesisError` naming the known ones)."""
    known = {k.name: k for k in kinds()}
    if name not in known:
        raise SynthesisError(f"unknown design kind {name!r}; the registered kinds are {list(known)}")
    return known[name]
