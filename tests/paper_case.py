"""The paper's case (section 4.1), shared by the tests: the 1.40 m x 1.17 m rectangle on the
24 x 20 mesh (960 triangles, 525 nodes), c = 340 m/s, rho = 1.21 kg/m^3, primary source and
control source as 2 x 2-cell pistons in opposite corners, the microphone on the control piston,
7 nominal modes with modal damping 0.01 (see models/paper2d.toml)."""

import functools

from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.modal.modes import modal_model

RHO, C = 1.21, 340.0
LX, LY, NX, NY = 1.40, 1.17, 24, 20
SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}


@functools.lru_cache(maxsize=None)
def paper_fem(extra_sensors=()):
    """The paper's FEM; ``extra_sensors``: ((name, (x, y)), ...) added microphones."""
    sensors = dict(SENSORS) | {name: list(p) for name, p in extra_sensors}
    return AcousticFEM(Mesh.rectangle(LX, LY, NX, NY), c=C, rho=RHO, sources=SOURCES,
                       sensors=sensors)


@functools.lru_cache(maxsize=None)
def paper_nominal(n_modes=7, zeta=0.01):
    """The nominal modal model: the lowest ``n_modes`` non-rigid FEM modes."""
    return modal_model(paper_fem(), n_modes, zeta=zeta)


@functools.lru_cache(maxsize=None)
def paper_truth(n_modes=51, zeta=0.01):
    """The paper's truth model: analytic rectangle modes up to the 51st (about 995 Hz), Eq. A.7."""
    from acoustics_casadi.modal.truth import rectangle_modal_model

    return rectangle_modal_model(LX, LY, C, RHO, n_modes, zeta,
                                 {name: {"box": box} for name, box in SOURCES.items()}, SENSORS)
