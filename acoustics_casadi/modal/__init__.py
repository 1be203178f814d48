"""modal: from an FEM to a few modes. Eigensolvers of ``K v = lam M v``, the room modes
(:class:`ModeSet`), the reduced :class:`ModalModel` and the truth models a design is checked
against (the analytic rectangle and box, a finer FEM).

>>> from acoustics_casadi import fem, modal
>>> room = fem.AcousticFEM(fem.Mesh.rectangle(1.40, 1.17, 24, 20), c=340.0, rho=1.21)
>>> model = modal.modal_model(room, 3, zeta=0.01)
>>> [round(float(f), 1) for f in model.frequencies_hz]      # analytic: 121.4, 145.3, 189.4 Hz
[121.5, 145.4, 189.8]
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ModeSet": "acoustics_casadi.modal.modes",
    "ModalModel": "acoustics_casadi.modal.model",
    "room_modes": "acoustics_casadi.modal.modes",
    "modal_model": "acoustics_casadi.modal.modes",
    "lowest_eigenpairs": "acoustics_casadi.modal.eigensolvers",
    "cuboid_modes": "acoustics_casadi.modal.truth",
    "rectangle_modal_model": "acoustics_casadi.modal.truth",
    "box_modal_model": "acoustics_casadi.modal.truth",
})
