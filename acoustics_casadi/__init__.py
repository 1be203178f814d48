"""acoustics_casadi: model-based active feedback control of sound fields.

Finite-element models of the acoustic wave equation (CasADi element kernels, scipy.sparse
assembly), room modes, reduced state-space plants, the total acoustic energy as an output,
H-infinity and LQG controllers, truth models, closed loops, impulse responses and energy spectra.
"""

__version__ = "0.1.0"

from .modal_model import ModalModel, modal_damping_matrix  # noqa: F401
