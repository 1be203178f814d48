"""implement: controllers a DSP can run. Order reduction (balanced truncation), discrete time
with the loop delay, second-order sections, C code, the sampled-data check with the truth model
(:func:`implement_controller`, all of it from plain objects) and the export folder.

>>> import control
>>> from acoustics_casadi import implement
>>> K = control.ss(control.tf([1.0], [1e-3, 1.0]))              # a 159 Hz low-pass
>>> sos = implement.ss_to_sos(implement.discretise_controller(K, 1 / 8000))
>>> sos.shape                                                    # one second-order section
(1, 6)
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Implementation": "acoustics_casadi.implement.design",
    "implement_controller": "acoustics_casadi.implement.design",
    "export_design": "acoustics_casadi.implement.export",
    "ExportResult": "acoustics_casadi.implement.export",
    "balanced_truncation": "acoustics_casadi.implement.reduce",
    "discretise_controller": "acoustics_casadi.implement.discretise",
    "ss_to_sos": "acoustics_casadi.implement.sos",
    "sos_response": "acoustics_casadi.implement.sos",
})
