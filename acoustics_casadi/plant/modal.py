"""The bare room as a :class:`~acoustics_casadi.plant.plant.Plant`: a modal model with named roles.

State ``x = [Omega xi; xi']`` of the :class:`~acoustics_casadi.modal.model.ModalModel`; inputs the
source strengths (1/s) of the disturbance and control sources, outputs the pressure (Pa) at the
microphones (sensors and pressure outputs at once) and the energy channels
``y_e = C_e x`` with ``|y_e|^2 = E``, ``C_e`` derived from the CasADi energy expression
(:mod:`acoustics_casadi.plant.energy`). The controller maps pressure (Pa) to source strength (1/s).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.core.checks import ArgumentTypeError
from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.plant import energy
from acoustics_casadi.plant.errors import SignalError
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.plant.signals import Signal, select

__all__ = ["modal_plant", "modal_energy_output", "energy_signals"]

_DESCRIPTION = ("state [Omega xi; xi'], inputs source strengths (1/s), outputs pressure (Pa) and "
                "y_e (|y_e|^2 = E)")


def modal_energy_output(model: ModalModel) -> np.ndarray:
    """``C_e`` of a modal model, derived from the CasADi energy expression.

    ``E(x)`` from :func:`energy.energy_expression`, ``R`` = half its CasADi Hessian, ``C_e`` from
    :func:`energy.energy_factor` (here ``sqrt(rho/2) I``).

    Examples
    --------
    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.plant.modal import modal_energy_output
    >>> room = ac.rectangle_modal_model(1.4, 1.17, 340.0, 1.21, 2, 0.01,
    ...                                 {"s": {"point": [0.0, 0.0]}}, {"m": [1.0, 1.0]})
    >>> bool(np.allclose(modal_energy_output(room), np.sqrt(1.21 / 2) * np.eye(4)))
    True
    """
    E, x = energy.energy_expression(model)
    R = energy.energy_weight(E, x, sparse=False)
    return energy.energy_factor(R)


def energy_signals(n: int) -> tuple:
    """The ``n`` energy channels ``e0`` to ``e{n-1}`` (``|y_e|^2 = E``).

    Examples
    --------
    >>> from acoustics_casadi.plant.modal import energy_signals
    >>> [s.name for s in energy_signals(2)]
    ['e0', 'e1']
    """
    return tuple(Signal(f"e{k}", ("energy",), "sqrt(J)", "energy channel") for k in range(n))


def room_parts(model: ModalModel, start: int) -> dict:
    """``{"room": ...}`` (and ``"compliance"``, the 0 Hz mode's state, last of the room's) for a
    room whose states begin at ``start``."""
    parts = {"room": slice(start, start + model.n_states)}
    if model.compliance is not None:
        k = start + model.n_states - 1
        parts["compliance"] = slice(k, k + 1)
    return parts


def _names(names, available, kind):
    return select(names, available, kind)


def modal_plant(model: ModalModel, disturbances=None, controls=None, sensors=None,
                label: str | None = None) -> Plant:
    """A modal model as a :class:`Plant` with disturbance and control sources and microphones.

    Parameters
    ----------
    model : ModalModel
        Nominal or truth model.
    disturbances : str or list of str, optional
        The noise sources (default: none).
    controls : str or list of str, optional
        The control sources (default: none; a plant without controls is an open room).
    sensors : str or list of str, optional
        The microphones (default: all of the model's).
    label : str, optional
        Default the model's label.

    Returns
    -------
    Plant
        Inputs ``[disturbances..., controls...]`` (source strength, 1/s), outputs
        ``[microphones... (Pa), e0 ..]``, ``D = 0``.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> plant.n_states, plant.disturbances, plant.controller_units
    (14, ('primary',), 'microphone pressure (Pa) in, control source strength (1/s) out')
    """
    if not isinstance(model, ModalModel):
        raise ArgumentTypeError(f"modal_plant needs a ModalModel, got {type(model).__name__}")
    iw, wnames = ([], []) if disturbances is None else _names(disturbances, model.source_names,
                                                              "source")
    iu, unames = ([], []) if controls is None else _names(controls, model.source_names, "source")
    both = set(wnames) & set(unames)
    if both:
        raise SignalError(f"source(s) {sorted(both)} cannot be both a disturbance and a control")
    iy, ynames = _names(sensors, model.sensor_names, "sensor")
    A, B, Cp, _ = model.state_matrices()
    Ce = modal_energy_output(model)
    inputs = (tuple(Signal(n, ("disturbance",), "1/s", "primary source strength") for n in wnames)
              + tuple(Signal(n, ("control",), "1/s", "control source strength") for n in unames))
    outputs = (tuple(Signal(n, ("sensor", "pressure"), "Pa", "microphone pressure")
                     for n in ynames) + energy_signals(Ce.shape[0]))
    C = np.vstack([Cp[iy], Ce])
    return Plant(A=A, B=B[:, iw + iu], C=C, D=np.zeros((C.shape[0], len(inputs))),
                 inputs=inputs, outputs=outputs, modal_frequencies_hz=model.frequencies_hz,
                 noise_states=slice(0, A.shape[0]), label=label or model.label,
                 description=f"{label or model.label}; {_DESCRIPTION}",
                 parts=room_parts(model, 0), model=model)
