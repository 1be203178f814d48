"""analysis: what a controller does to the room. Loops open and closed (:class:`ClosedLoop`),
energy and pressure spectra, the energy ``E(t)`` after an impulse (CasADi CVODES), the
frequency bands of the metrics and the small-gain check of the paper's Eqs. 5-6.

>>> import acoustics_casadi as ac
>>> from acoustics_casadi import analysis
>>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
...                                 {"primary": {"point": [0.0, 0.0]},
...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
>>> loop = analysis.open_loop(ac.modal_plant(room, "primary", "control", "mic"))
>>> s = analysis.energy_spectrum(loop, [100.0, 121.4, 150.0])   # the first mode: 340 / 2.80 Hz
>>> bool(s[1] > s[0] and s[1] > s[2])
True
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ClosedLoop": "acoustics_casadi.analysis.loops",
    "open_loop": "acoustics_casadi.analysis.loops",
    "close_loop": "acoustics_casadi.analysis.loops",
    "energy_spectrum": "acoustics_casadi.analysis.spectra",
    "pressure_spectrum": "acoustics_casadi.analysis.spectra",
    "impulse_energy": "acoustics_casadi.analysis.timeresponse",
    "impulse_energies": "acoustics_casadi.analysis.timeresponse",
    "frequency_bands": "acoustics_casadi.analysis.metrics",
    "shaped_actuator_weight": "acoustics_casadi.analysis.small_gain",
    "small_gain_check": "acoustics_casadi.analysis.small_gain",
})
