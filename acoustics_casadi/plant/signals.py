"""Named channels of a plant: what each input and output is, its role and its unit.

A :class:`Signal` is one input or output channel of a :class:`~acoustics_casadi.plant.plant.Plant`.
Its *roles* say what the control side does with it:

inputs
    ``"disturbance"`` (a noise source the controller fights), ``"control"`` (driven by the
    controller, ``u = K y``).
outputs
    ``"sensor"`` (measured, the controller's input), ``"pressure"`` (the sound pressure at a
    microphone position, Pa, for the spectra), ``"energy"`` (a channel of ``y_e`` with
    ``|y_e|^2 = E``, the total acoustic energy), ``"penalty"`` (a further performance output of
    the H-infinity design, weighted by :attr:`Signal.weight`, e.g. the cone excursion).

A bare room's microphone is both a sensor and a pressure output; a microphone with its
electronics is a sensor (V) beside the pressure (Pa) at its position.
"""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.plant.errors import SignalError

__all__ = ["Signal", "INPUT_ROLES", "OUTPUT_ROLES", "select"]

#: Roles of plant inputs.
INPUT_ROLES = ("disturbance", "control")
#: Roles of plant outputs.
OUTPUT_ROLES = ("sensor", "pressure", "energy", "penalty")


@dataclass(frozen=True)
class Signal:
    """One channel of a plant.

    Parameters
    ----------
    name : str
        Unique among the plant's inputs (or outputs).
    roles : tuple of str
        Among :data:`INPUT_ROLES` or :data:`OUTPUT_ROLES`.
    unit : str
        SI unit of the channel (``"1/s"`` for a source strength, ``"Pa"``, ``"V"``, ``"sqrt(J)"``).
    quantity : str
        What it is, in words ("control source strength", "microphone voltage").
    noise_per_pa : float
        Sensors only: the output per pascal of acoustic noise at the sensor (1 for a pressure
        sensor, the sensitivity in V/Pa for a microphone with electronics); it scales the
        sensor-noise input ``w1`` of the generalized plant.
    weight : float
        Penalty outputs only: the weight of the channel in the H-infinity output ``z3``
        (1/unit).
    position : str
        Sensors only: the microphone position it measures at (default its own name); the
        sensor-noise input of the generalized plant is named after it (``w1_<position>``).

    Examples
    --------
    >>> from acoustics_casadi.plant.signals import Signal
    >>> mic = Signal("mic", ("sensor", "pressure"), "Pa", "microphone pressure")
    >>> mic.has("sensor"), mic.has("control")
    (True, False)
    """

    name: str
    roles: tuple
    unit: str
    quantity: str = ""
    noise_per_pa: float = 1.0
    weight: float = 1.0
    position: str = ""

    def __post_init__(self):
        roles = (self.roles,) if isinstance(self.roles, str) else tuple(self.roles)
        unknown = [r for r in roles if r not in INPUT_ROLES + OUTPUT_ROLES]
        if unknown or not roles:
            raise SignalError(f"signal {self.name!r}: unknown role(s) {unknown or roles}; "
                              f"roles are {INPUT_ROLES} for inputs, {OUTPUT_ROLES} for outputs")
        object.__setattr__(self, "roles", roles)

    def has(self, role: str) -> bool:
        """The channel plays ``role``."""
        return role in self.roles


def select(names, available, kind):
    """Indices of ``names`` (a name, a list of names or None = all) in ``available``.

    Parameters
    ----------
    names : str, list of str or None
        The names asked for (None: all of ``available``).
    available : sequence of str
        The names there are.
    kind : str
        What they are (``"source"``, ``"sensor"``, ``"control"``, ...), for the message.

    Returns
    -------
    idx : list of int
    names : list of str

    Raises
    ------
    SignalError
        An unknown or repeated name, or an empty list.

    Examples
    --------
    >>> from acoustics_casadi.plant.signals import select
    >>> select("mic", ("primary", "mic"), "sensor")
    ([1], ['mic'])
    """
    available = tuple(available)
    if names is None:
        return list(range(len(available))), list(available)
    if isinstance(names, str):
        names = [names]
    names = list(names)
    if not names:
        raise SignalError(f"no {kind} given; there are {list(available)}")
    idx = []
    for nm in names:
        if nm not in available:
            raise SignalError(f"unknown {kind} {nm!r}; there are {list(available)}. Name one of "
                              f"these (see the [[sources]] / [[sensors]] entries of the model "
                              f"file).")
        idx.append(available.index(nm))
    if len(set(idx)) != len(idx):
        raise SignalError(f"{kind} names repeated: {names}")
    return idx, names
