"""fem: the finite-element model of the wave equation. Meshes (:class:`Mesh`, the room
meshers, mesh files), the CasADi element kernels and their sparse assembly, and
:class:`AcousticFEM`: mass and stiffness, walls, sources and microphones of a room.

>>> from acoustics_casadi import fem
>>> room = fem.AcousticFEM(fem.Mesh.rectangle(1.40, 1.17, 6, 5), c=340.0, rho=1.21)
>>> room.ndof                                      # (6 + 1) x (5 + 1) nodes
42
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Mesh": "acoustics_casadi.fem.mesh",
    "AcousticFEM": "acoustics_casadi.fem.model",
    "mesh_box": "acoustics_casadi.fem.geometry",
    "read_mesh": "acoustics_casadi.fem.mesh_io",
    "assemble_mass_stiffness": "acoustics_casadi.fem.assembly",
    "element_size": "acoustics_casadi.fem.polygons",
})
