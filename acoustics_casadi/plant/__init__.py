"""plant: the one plant type and its implementations.

A :class:`Plant` is a room as a linear system with named, typed channels (disturbances,
controls, sensors, pressures, energy, penalties) and ``freqresp``; :func:`modal_plant` makes one
of a modal model (the bare room), :func:`transducer_plant` of a room with a loudspeaker and a
microphone in it. The total acoustic energy as a CasADi expression lives here too
(:mod:`.energy`), and the full FEM state space of Eq. 13 (:mod:`.full`).

>>> import acoustics_casadi as ac
>>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
...                                 {"primary": {"point": [0.0, 0.0]},
...                                  "control": {"point": [1.40, 1.17]}},
...                                 {"mic": [1.34, 1.11]})
>>> plant = ac.modal_plant(room, disturbances="primary", controls="control", sensors="mic")
>>> plant.freqresp([121.4]).shape
(1, 1, 1)
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Plant": "acoustics_casadi.plant.plant",
    "FrequencyResponse": "acoustics_casadi.plant.plant",
    "Signal": "acoustics_casadi.plant.signals",
    "modal_plant": "acoustics_casadi.plant.modal",
    "transducer_plant": "acoustics_casadi.plant.transducers",
    "Loudspeaker": "acoustics_casadi.plant.transducer_models",
    "Microphone": "acoustics_casadi.plant.transducer_models",
    "TransducerSet": "acoustics_casadi.plant.transducers",
}, unlisted={"PlantError": "acoustics_casadi.plant.errors",
             "SignalError": "acoustics_casadi.plant.errors"})
