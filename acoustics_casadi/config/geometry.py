"""The ``[geometry]`` table of a model file: the room, one table class per ``kind``.

``[geometry]`` is a union discriminated by ``kind`` (:data:`GeometryConfig`); each kind accepts
only its own keys, the keys of the other kinds read as None. Lengths are in metres and lie within
1 cm ... 1 km (:data:`~acoustics_casadi.config.base.LENGTH_RANGE_M`), element counts within
1 ... 20000 per direction (the cost estimate, :mod:`acoustics_casadi.config.cost`, refuses a mesh
that would not fit the machine).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BeforeValidator, Discriminator, Field, Tag, model_validator

from acoustics_casadi.config import checks
from acoustics_casadi.config.base import (COORD_RANGE_M, LENGTH_HINT, LENGTH_RANGE_M, Interval,
                                          Number, Table, _f, _tupled)

__all__ = ["RectangleGeometry", "BoxGeometry", "PolygonGeometry", "ExtrudedPolygonGeometry",
           "MeshGeometry", "GeometryConfig", "GEOMETRY_KINDS", "GEOMETRY_KEYS", "_GEOMETRIES"]

_L = dict(unit="m", gt=0, range=LENGTH_RANGE_M, hint=LENGTH_HINT)
_N = dict(unit="", ge=1, range=(1, 20000))
_H = dict(unit="m", gt=0, range=(1e-4, 100.0), hint=LENGTH_HINT)
_FMAX = dict(unit="Hz", gt=0, range=(1.0, 100000.0))
_EPW = dict(gt=0, range=(1.0, 100.0))


class RectangleGeometry(Table):
    """A 2-D rectangle ``[0, lx] x [0, ly]`` on a structured grid (walls xmin, xmax, ymin, ymax)."""

    kind: Literal["rectangle"] = _f(doc="geometry kind")
    lx: Number = _f(doc="side length along x", **_L)
    ly: Number = _f(doc="side length along y", **_L)
    nx: int = _f(doc="elements along x", **_N)
    ny: int = _f(doc="elements along y", **_N)


class BoxGeometry(Table):
    """A 3-D box ``[0, lx] x [0, ly] x [0, lz]`` (walls xmin ... zmax)."""

    kind: Literal["box"] = _f(doc="geometry kind")
    lx: Number = _f(doc="side length along x", **_L)
    ly: Number = _f(doc="side length along y", **_L)
    lz: Number = _f(doc="side length along z", **_L)
    nx: int = _f(doc="elements along x", **_N)
    ny: int = _f(doc="elements along y", **_N)
    nz: int = _f(doc="elements along z", **_N)


_Vertices = Annotated[tuple[Interval, ...], BeforeValidator(_tupled), Field(max_length=10000)]
_WallNames = (Annotated[tuple[str, ...], BeforeValidator(_tupled)]
              | dict[str, Annotated[tuple[int, ...], BeforeValidator(_tupled)]] | None)


class _Outline(Table):
    """The checks of a polygon outline (shared by the 2-D and the extruded polygon)."""

    @model_validator(mode="after")
    def _outline(self):
        checks.polygon(self)
        return self


class PolygonGeometry(_Outline):
    """A 2-D polygon outline meshed by gmsh (walls: ``wall_names``, default wall0, wall1, ...)."""

    kind: Literal["polygon"] = _f(doc="geometry kind")
    vertices: _Vertices = _f(doc="outline [[x, y], ...] (edge i from vertex i to i+1)",
                             unit="m", min_length=3, range=COORD_RANGE_M, hint=LENGTH_HINT)
    h: Number | None = _f(None, doc="element size (default: from f_max_hz)", **_H)
    f_max_hz: Number | None = _f(None, doc="highest frequency the mesh must resolve", **_FMAX)
    elements_per_wavelength: Number | None = _f(None, doc="mesh rule at f_max_hz (default 10)",
                                                **_EPW)
    wall_names: _WallNames = _f(None, doc="one name per edge, or wall name -> list of edge "
                                          "indices", range=(0, 9999))


class ExtrudedPolygonGeometry(_Outline):
    """A 3-D room: the polygon (x, y) extruded along z (walls: the edges' names, floor, ceiling)."""

    kind: Literal["extruded_polygon"] = _f(doc="geometry kind")
    vertices: _Vertices = _f(doc="outline [[x, y], ...] in the x-y plane (edge i from vertex i "
                                 "to i+1)", unit="m", min_length=3, range=COORD_RANGE_M,
                             hint=LENGTH_HINT)
    height: Number = _f(doc="extrusion height (along z)", **_L)
    h: Number | None = _f(None, doc="element size (default: from f_max_hz)", **_H)
    f_max_hz: Number | None = _f(None, doc="highest frequency the mesh must resolve", **_FMAX)
    elements_per_wavelength: Number | None = _f(None, doc="mesh rule at f_max_hz (default 10)",
                                                **_EPW)
    wall_names: _WallNames = _f(None, doc="one name per profile edge, or wall name -> list of "
                                          "edge indices", range=(0, 9999))


class MeshGeometry(Table):
    """A mesh file (any format meshio reads); walls and regions are its tagged groups."""

    kind: Literal["mesh"] = _f(doc="geometry kind")
    file: str = _f(doc="mesh file, relative to the model file", min_length=1)


_GEOMETRIES = {"rectangle": RectangleGeometry, "box": BoxGeometry, "polygon": PolygonGeometry,
               "extruded_polygon": ExtrudedPolygonGeometry, "mesh": MeshGeometry}
GEOMETRY_KINDS = tuple(_GEOMETRIES)
GEOMETRY_KEYS = ("kind", "lx", "ly", "lz", "nx", "ny", "nz", "vertices", "height", "h", "f_max_hz",
                 "elements_per_wavelength", "wall_names", "file")
# the keys of the other kinds read as None (one attribute API for every geometry)
for _cls in _GEOMETRIES.values():
    for _key in GEOMETRY_KEYS:
        if _key not in _cls.model_fields:
            setattr(_cls, _key, property(lambda self: None))


def _geometry_kind(value):
    return value.get("kind") if isinstance(value, dict) else getattr(value, "kind", None)


GeometryConfig = Annotated[Union[tuple(Annotated[cls, Tag(k)] for k, cls in _GEOMETRIES.items())],
                           Discriminator(_geometry_kind)]
