"""The ``[transducers]`` table: a loudspeaker and a microphone in the plant (volts to volts).

With the table, ``run`` and ``robustness`` couple the room (nominal and truth) with a moving-coil
loudspeaker at the control source and a microphone at the sensor
(:func:`acoustics_casadi.plant.transducers.transducer_plant`), so the controller maps
microphone volts to loudspeaker volts. Every key has a default: ``[transducers]`` alone gives the
documented generic 6.5-inch woofer (:data:`~acoustics_casadi.plant.transducers.DEFAULT_WOOFER`)
and a 0.05 V/Pa microphone with a 10 Hz first-order high-pass.

::

    [transducers]
    depth = 1.0                # 2-D rooms only: the slab thickness the cone radiates into, m
    excursion_weight = 1.0     # H-infinity output z3 = excursion_weight * x_d

    [transducers.loudspeaker]  # Thiele-Small parameters, SI (any key left out: the default woofer)
    Re = 5.6
    Bl = 6.5

    [transducers.microphone]
    sensitivity = 0.05
    cutoff_hz = 10.0
    order = 1
"""

from __future__ import annotations

from typing import Literal

from acoustics_casadi.config.base import Number, Table, _f

__all__ = ["LoudspeakerConfig", "MicrophoneConfig", "TransducersConfig"]

# The generic 6.5-inch woofer of acoustics_casadi.plant.transducers.DEFAULT_WOOFER (config sits
# below synthesis in the layering, so the values are repeated here; a test checks they agree).
_WOOFER = dict(Re=5.6, Le=0.5e-3, Bl=6.5, Mms=0.015, Cms=1.0e-3, Rms=1.0, Sd=0.0132)


class LoudspeakerConfig(Table):
    Re: Number = _f(_WOOFER["Re"], doc="voice-coil DC resistance", unit="ohm", gt=0,
                    range=(0.01, 1000.0))
    Le: Number = _f(_WOOFER["Le"], doc="voice-coil inductance (0: the current is algebraic)",
                    unit="H", ge=0, range=(0.0, 1.0))
    Bl: Number = _f(_WOOFER["Bl"], doc="force factor", unit="T m", gt=0, range=(0.01, 1000.0))
    Mms: Number = _f(_WOOFER["Mms"], doc="moving mass including the air load", unit="kg", gt=0,
                     range=(1e-6, 100.0))
    Cms: Number = _f(_WOOFER["Cms"], doc="suspension compliance", unit="m/N", gt=0,
                     range=(1e-8, 1.0))
    Rms: Number = _f(_WOOFER["Rms"], doc="mechanical resistance of the suspension", unit="kg/s",
                     ge=0, range=(0.0, 1e4))
    Sd: Number = _f(_WOOFER["Sd"], doc="effective piston area", unit="m^2", gt=0,
                    range=(1e-6, 10.0))
    name: str = _f("generic 6.5-inch woofer", doc="a label for the report", min_length=1)


class MicrophoneConfig(Table):
    sensitivity: Number = _f(0.05, doc="pass-band sensitivity", unit="V/Pa", gt=0,
                             range=(1e-6, 1000.0))
    cutoff_hz: Number = _f(10.0, doc="high-pass corner", unit="Hz", gt=0, range=(0.001, 1e4))
    order: Literal[1, 2] = _f(1, doc="high-pass order: 1 (s / (s + wc)) or 2 (Butterworth)")
    name: str = _f("microphone", doc="a label for the report", min_length=1)


class TransducersConfig(Table):
    loudspeaker: LoudspeakerConfig = _f(LoudspeakerConfig(), doc="[transducers.loudspeaker]: the "
                                        "driver at the control source (default: the generic "
                                        "6.5-inch woofer)")
    microphone: MicrophoneConfig = _f(MicrophoneConfig(), doc="[transducers.microphone]: the "
                                      "microphone at the sensor")
    depth: Number | None = _f(None, doc="2-D rooms: thickness of the slab the cone's volume "
                                        "velocity spreads over (default 1 m, the unit depth of a "
                                        "2-D model); not in 3-D", unit="m", gt=0,
                        range=(0.001, 1000.0))
    excursion_weight: Number = _f(1.0, doc="H-infinity output z3 = excursion_weight x_d on the "
                                           "cone displacement (keeps the plant free of a zero at "
                                           "s = 0)", unit="1/m", gt=0, range=(1e-6, 1e6))

