"""The sizes behind a run's cost estimate (:mod:`acoustics_casadi.config.cost`), from the file.

Plain functions of a validated :class:`~acoustics_casadi.config.schema.ModelConfig`: the FEM node
count of the room (structured grids, gmsh outlines, the ``$Nodes`` header of a gmsh file), the
room's dimension, the key that sets the mesh's size, and about the highest truth mode.
"""

from __future__ import annotations

import math
from pathlib import Path

from acoustics_casadi.config.checks import dimension
from acoustics_casadi.config.sanity import room_extent

__all__ = ["msh_nodes", "outline_area", "element_size", "fem_nodes", "room_dimension",
           "mesh_key", "top_frequency_hz"]


def msh_nodes(path: Path) -> int | None:
    """The node count of an ASCII gmsh file from its ``$Nodes`` header (None otherwise)."""
    try:
        with open(path, "rb") as f:
            fmt = None
            for _ in range(100000):                    # the header sections are short
                line = f.readline()
                if not line:
                    return None
                if line.startswith(b"$MeshFormat"):
                    parts = f.readline().split()
                    fmt = parts if len(parts) >= 2 else None
                    if fmt is None or fmt[1] != b"0":  # binary: not read
                        return None
                elif line.startswith(b"$Nodes"):
                    parts = f.readline().split()
                    if fmt is not None and fmt[0].startswith(b"4") and len(parts) >= 2:
                        return int(parts[1])
                    return int(parts[0]) if parts else None
    except (OSError, ValueError):
        return None
    return None


def outline_area(vertices) -> float:
    """Area of a simple polygon (shoelace), m^2."""
    s = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(vertices, vertices[1:] + vertices[:1]))
    return abs(0.5 * s)


def element_size(geo, c: float) -> float:
    """The element size of a gmsh outline, m: ``[geometry] h``, else ``c / (f_max epw)``."""
    if geo.h is not None:
        return float(geo.h)
    epw = geo.elements_per_wavelength or 10.0
    return c / (float(geo.f_max_hz) * epw)


def fem_nodes(cfg, refine: int = 1) -> int | None:
    """FEM nodes of the room at ``refine`` x its resolution (None: a mesh file not read)."""
    geo = cfg.geometry
    if geo.kind == "rectangle":
        return (refine * geo.nx + 1) * (refine * geo.ny + 1)
    if geo.kind == "box":
        return (refine * geo.nx + 1) * (refine * geo.ny + 1) * (refine * geo.nz + 1)
    if geo.kind in ("polygon", "extruded_polygon"):
        h = element_size(geo, cfg.medium.c) / refine
        area = outline_area(list(geo.vertices))
        if geo.kind == "polygon":     # a Delaunay triangulation: about 1.15 A / h^2 nodes
            return int(1.15 * area / h ** 2) + len(geo.vertices)
        return int(1.5 * area * geo.height / h ** 3) + 2 * len(geo.vertices)
    path = Path(geo.file)
    path = path if path.is_absolute() else cfg.base_dir / path
    if refine != 1:
        truth = cfg.truth.mesh_file
        if truth is None:
            return None
        path = Path(truth) if Path(truth).is_absolute() else cfg.base_dir / truth
    return msh_nodes(path) if path.suffix == ".msh" else None


def room_dimension(cfg) -> int | None:
    """2 or 3, from the geometry or the first sensor's position (None: not known)."""
    d = dimension(cfg.geometry)
    return d if d is not None else (len(cfg.sensors[0].position) if cfg.sensors else None)


def mesh_key(geo) -> tuple:
    """The key that sets the nominal mesh's size (for the message of a refusal)."""
    if geo.kind in ("rectangle", "box"):
        return ("geometry", "nx")
    if geo.kind in ("polygon", "extruded_polygon"):
        return ("geometry", "h") if geo.h is not None else ("geometry", "f_max_hz")
    return ("geometry", "file")


def top_frequency_hz(cfg) -> float:
    """About the highest truth mode, Hz (the modal density of the room's volume or area)."""
    ext = room_extent(cfg)
    c, n = cfg.medium.c, cfg.truth.n_modes
    if ext is None:
        return float(cfg.spectra.f_max_hz)
    d, size = ext
    # N(f) ~ (4 pi / 3) V f^3 / c^3 in 3-D, ~ pi A f^2 / c^2 in 2-D (size: V or A)
    if d == 3:
        return c * (3.0 * n / (4.0 * math.pi * size)) ** (1.0 / 3.0)
    return c * math.sqrt(n / (math.pi * size))
