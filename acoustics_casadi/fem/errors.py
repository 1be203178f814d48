"""The errors of :mod:`acoustics_casadi.fem`: one class for the subpackage and the few a user
catches on purpose.

:class:`FEMError` is bad input to a mesh, a room geometry, a wall model or an acoustic FEM model
(an :class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["FEMError", "MeshError", "MeshFileNotFoundError", "SelfIntersectionError",
           "GmshMissingError"]


class FEMError(InputError):
    """Invalid input to the FEM: a geometry that cannot be meshed (outline, height, element size,
    names), a wall model that cannot be reduced, physical parameters, tags, sources or sensors of
    an acoustic FEM model."""


class MeshError(FEMError):
    """A malformed mesh, a mesh file that cannot be read or written, or a request the mesh cannot
    satisfy; the message names the culprit."""


class MeshFileNotFoundError(MeshError, FileNotFoundError):
    """A mesh file that does not exist (also a ``FileNotFoundError``)."""


class SelfIntersectionError(FEMError):
    """A polygon outline whose edges cross or touch. ``edges`` holds the offending edge pair."""

    def __init__(self, message, edges):
        super().__init__(message)
        self.edges = tuple(int(e) for e in edges)


class GmshMissingError(FEMError, ImportError):
    """The gmsh Python package is not installed (also an ``ImportError``)."""
