"""Electro-acoustic transducers in the plant: a moving-coil loudspeaker and a microphone.

The paper (section 3.1, its reference [17]) couples the FEM sound field with the loudspeaker's
equation of motion and leaves the transducers out for simplicity. Here they are put back, so a
controller designed on the
generalized plant of the coupled :class:`~acoustics_casadi.plant.plant.Plant`
(:func:`acoustics_casadi.synthesis.generalized.generalized_plant`) maps microphone volts to
loudspeaker volts.

The models of the loudspeaker and the microphone alone are in
:mod:`acoustics_casadi.plant.transducer_models`; here they are coupled with the room.

Coupling
--------
The loudspeaker's equation of motion in the room::

    Le i' + Re i + Bl v = e
    Mms v' + Rms v + x_d / Cms = Bl i - Sd p_c

``p_c`` is the room's pressure on the cone, the mean pressure over the control-source region.
The cone's volume velocity ``Q = Sd v`` (m^3/s) enters the room as the control source: the
source density ``q = Q / V_src`` over the source region of size ``V_src`` (m^3 in 3-D, m^2 in
2-D), so its modal load is ``b Q`` with ``b = G_u / V_src`` (``G_u`` the model's coupling of that
source for unit density) and the mean pressure is ``p_c = rho b^T xi'``. This is the two-way
coupling: the pressure the cone makes acts back on the cone. In 2-D the room is a slab of
thickness ``depth`` (m): ``q = Sd v / (depth V_src)``.

With ``Le = 0`` the current is algebraic, ``i = (e - Bl v) / Re``; ``Re = inf`` (open circuit)
gives ``i = 0``. Energy: ``W = depth E_room + Mms v^2 / 2 + x_d^2 / (2 Cms) + Le i^2 / 2`` obeys
``W' = e i - Re i^2 - Rms v^2 - (room damping)``: without losses the coupled system conserves it.

The coupled plant (:func:`transducer_plant`) has the state ``[x_room; x_d, v(, i); x_mic]`` with
``x_room = [Omega xi; xi']`` of the :class:`~acoustics_casadi.modal.model.ModalModel`, the inputs
``[primary source strength(s) (1/s); voltage (V)]`` and the outputs ``[mic voltage (V); pressure
at the microphone (Pa); cone displacement (m); y_e]`` with ``|y_e|^2 = E`` the room's acoustic energy (J, J/m in 2-D).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.plant.errors import PlantError
from acoustics_casadi.plant.modal import energy_signals, modal_energy_output, room_parts
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.plant.signals import Signal, select
from acoustics_casadi.plant.transducer_models import (DEFAULT_MICROPHONE, DEFAULT_WOOFER,
                                                      Loudspeaker, Microphone, param)

__all__ = ["PlantError", "TransducerSet", "transducer_plant"]


@dataclass(frozen=True)
class TransducerSet:
    """The loudspeaker and the microphone in a coupled plant, and where they are.

    Attributes
    ----------
    speaker : Loudspeaker
    microphone : Microphone
    control : str
        The source region the loudspeaker's cone replaces.
    sensor : str
        The microphone position.
    source_volume : float
        Size of the control-source region, m^2 (2-D) or m^3 (3-D).
    depth : float
        Thickness of a 2-D room, m (1 in 3-D).
    excursion_weight : float
        Weight of the cone displacement in the H-infinity output ``z3``, 1/m.

    Examples
    --------
    What a coupled plant knows of its loudspeaker and microphone:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> t = ac.transducer_plant(room, "primary", "control", "mic", source_volume=0.01).transducers
    >>> isinstance(t, TransducerSet), t.control, t.sensor, t.source_volume
    (True, 'control', 'mic', 0.01)
    """

    speaker: Loudspeaker
    microphone: Microphone
    control: str
    sensor: str
    source_volume: float
    depth: float
    excursion_weight: float = 1.0

    def describe(self) -> str:
        """One line: the drivers and what the state holds."""
        spk = self.speaker
        return (f"coupled with {spk.name} (fs {spk.fs_hz:.1f} Hz, Qts {spk.Qts:.2f}) and "
                f"{self.microphone.name}; state [Omega xi; xi'(; x_0); x_d, v(, i); x_mic], inputs primary "
                f"source strengths (1/s) and loudspeaker voltage (V), outputs microphone voltage "
                f"(V) and y_e (|y_e|^2 = E)")


def _coupled_matrices(model, iw, iu, iy, V_src, depth, speaker, microphone):
    """``(A, Bw, Bu, Cy, Cp, Ce, Cx, parts)`` of the room coupled with the transducers."""
    Ar, Br, Cpr, _ = model.state_matrices()
    Cer = modal_energy_output(model)
    m2 = Ar.shape[0]
    # modal load per unit volume velocity, over the room's states (zero on Omega xi; G / V_src on
    # xi'; G_0 / V_src on the 0 Hz mode's state when the model has it)
    b = Br[:, iu] / V_src
    rho, Sd = model.rho, speaker.Sd
    Ad, Bd, Cd, Dd = speaker.state_matrices()
    if np.any(Dd[0] != 0):
        raise PlantError("internal: the cone velocity must be a state output")
    Am, Bm, Cm, Dm = microphone.state_matrices()
    kd, km = Ad.shape[0], Am.shape[0]
    N = m2 + kd + km
    rs, ds, ms = slice(0, m2), slice(m2, m2 + kd), slice(m2 + kd, N)
    A = np.zeros((N, N))
    A[rs, rs] = Ar
    # room <- cone volume velocity Q = Sd v / depth (v = Cd[0] x_d)
    A[rs, ds] = np.outer(b * Sd / depth, Cd[0])
    # cone <- force -Sd p_c, p_c = rho b^T x_room (the mean pressure over the source region)
    A[ds, ds] = Ad
    A[ds, rs] = np.outer(Bd[:, 1], -Sd * rho * b)
    # microphone <- pressure at the sensor
    p_row = Cpr[iy]
    A[ms, rs] = Bm @ p_row[None, :]
    A[ms, ms] = Am
    Bw = np.zeros((N, len(iw)))
    Bw[rs] = Br[:, iw]
    Bu = np.zeros((N, 1))
    Bu[ds, 0] = Bd[:, 0]
    Cp = np.zeros((1, N))
    Cp[0, rs] = p_row
    Cy = np.zeros((1, N))
    Cy[0, rs] = Dm[0, 0] * p_row
    Cy[0, ms] = Cm[0]
    Ce = np.zeros((Cer.shape[0], N))
    Ce[:, rs] = Cer
    Cx = np.zeros((1, N))
    Cx[0, m2] = 1.0                                          # x_d is the driver's first state
    parts = room_parts(model, 0) | {"loudspeaker": ds, "microphone": ms}
    return A, Bw, Bu, Cy, Cp, Ce, Cx, parts


def transducer_plant(model: ModalModel, primary, control: str, sensor: str,
                     source_volume: float, speaker: Loudspeaker = DEFAULT_WOOFER,
                     microphone: Microphone = DEFAULT_MICROPHONE,
                     depth: float = 1.0, excursion_weight: float = 1.0) -> Plant:
    """Couple a modal room model with a loudspeaker at ``control`` and a microphone at ``sensor``.

    Parameters
    ----------
    model : ModalModel
        Nominal or truth model (its ``source_coupling`` column ``control`` is the coupling of a
        unit source density over the loudspeaker's region).
    primary : str or list of str
        The disturbance source(s) (inputs in source strength, 1/s).
    control : str
        The source the loudspeaker's cone replaces.
    sensor : str
        The microphone position.
    source_volume : float
        Size of the control-source region: m^2 in 2-D, m^3 in 3-D (for a point source, give 1
        with the point coupling ``Psi(r_s)`` of the model: then ``b = Psi(r_s)``).
    speaker : Loudspeaker
        Default :data:`DEFAULT_WOOFER`.
    microphone : Microphone
        Default :data:`DEFAULT_MICROPHONE`.
    depth : float
        Thickness of a 2-D room, m (the cone's volume velocity is spread over it); 1 in 3-D.
    excursion_weight : float
        Weight of the cone displacement in the H-infinity output ``z3`` (1/m), > 0.

    Returns
    -------
    Plant
        Inputs ``[primary... (1/s), "voltage" (V)]``; outputs ``[f"{sensor}_V"`` (the
        microphone voltage, the sensor), ``sensor`` (the pressure there, Pa), ``"excursion"``
        (the cone displacement, m, a penalty output), ``e0 ..]``; parts ``room``,
        ``loudspeaker``, ``microphone``; :attr:`Plant.transducers` a :class:`TransducerSet`.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"box": [[0.0, 0.1], [0.0, 0.1]]},
    ...                                  "control": {"box": [[1.3, 1.4], [1.07, 1.17]]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant = ac.transducer_plant(room, "primary", "control", "mic", source_volume=0.01)
    >>> plant.n_states, plant.controls, plant.sensors, plant.pressures
    (18, ('voltage',), ('mic_V',), ('mic',))
    """
    if not isinstance(model, ModalModel):
        raise PlantError(f"transducer_plant needs a ModalModel, got {type(model).__name__}")
    if not isinstance(speaker, Loudspeaker) or not isinstance(microphone, Microphone):
        raise PlantError("speaker must be a Loudspeaker and microphone a Microphone")
    if not isinstance(control, str) or not isinstance(sensor, str):
        raise PlantError("one loudspeaker (control: a source name) and one microphone "
                              "(sensor: a sensor name) per transducer plant")
    V_src = param("source_volume", source_volume, "m^2 (2-D) or m^3 (3-D)")
    depth = param("depth", depth, "m")
    wx = param("excursion_weight", excursion_weight, "1/m")
    iw, pnames = select(primary, model.source_names, "source")
    (iu,), _ = select(control, model.source_names, "source")
    (iy,), _ = select(sensor, model.sensor_names, "sensor")
    if iu in iw:
        raise PlantError(f"the source {control!r} cannot be both primary and the loudspeaker")
    A, Bw, Bu, Cy, Cp, Ce, Cx, parts = _coupled_matrices(model, iw, iu, iy, V_src, depth, speaker,
                                                         microphone)
    inputs = (tuple(Signal(n, ("disturbance",), "1/s", "primary source strength") for n in pnames)
              + (Signal("voltage", ("control",), "V", "loudspeaker voltage"),))
    outputs = ((Signal(f"{sensor}_V", ("sensor",), "V", "microphone voltage",
                       noise_per_pa=microphone.sensitivity, position=sensor),
                Signal(sensor, ("pressure",), "Pa", "pressure at the microphone"),
                Signal("excursion", ("penalty",), "m", "cone displacement", weight=wx))
               + energy_signals(Ce.shape[0]))
    C = np.vstack([Cy, Cp, Cx, Ce])
    tset = TransducerSet(speaker=speaker, microphone=microphone, control=control, sensor=sensor,
                         source_volume=V_src, depth=depth, excursion_weight=wx)
    return Plant(A=A, B=np.hstack([Bw, Bu]), C=C, D=np.zeros((C.shape[0], len(inputs))),
                 inputs=inputs, outputs=outputs, modal_frequencies_hz=model.frequencies_hz,
                 noise_states=parts["room"], label=model.label,
                 description=f"{model.label} {tset.describe()}", parts=parts, transducers=tset,
                 model=model)
