"""acoustics_casadi: model-based active feedback control of sound fields.

Finite-element models of the acoustic wave equation (CasADi element kernels, scipy.sparse
assembly), room modes, reduced state-space plants, the total acoustic energy as an output,
H-infinity and LQG controllers, truth models, closed loops, impulse responses and energy spectra.
"""

from acoustics_casadi.core.version import __version__  # noqa: F401

from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix  # noqa: F401
