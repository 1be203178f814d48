"""Driving gmsh: a meshing session, reading its nodes, cells and wall groups, tidying the result.

Private machinery of :mod:`acoustics_casadi.fem.geometry`. The gmsh Python package is imported
only when a mesh is made (a missing gmsh is a :class:`GmshMissingError` saying how to install it).
Options are set for one meshing and restored afterwards when the caller already runs gmsh.
"""

from __future__ import annotations

import contextlib
import math
import os

import numpy as np

from acoustics_casadi.fem.errors import FEMError, GmshMissingError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.simplices import boundary_facets, facet_positions, signed_measure

__all__ = ["check_write_path", "gmsh_model", "read_gmsh", "add_outline",
           "assemble", "make_mesh", "MESHERS_3D", "GMSH_3D_SIZE_FACTOR", "KUHN_MEAN_EDGE"]


def _orient(points, cells):
    """Make every cell positively oriented; error on degenerate cells."""
    vol = signed_measure(points, cells)
    tiny = 1e-12 * float(np.max(np.abs(vol))) if vol.size else 0.0
    bad = np.flatnonzero(np.abs(vol) <= tiny)
    if bad.size:
        raise FEMError(f"gmsh produced {bad.size} degenerate cells (first: {bad[0]}); try "
                       f"a smaller element size h")
    neg = vol < 0
    cells = cells.copy()
    cells[neg, 0], cells[neg, 1] = cells[neg, 1], cells[neg, 0].copy()
    return cells


def assemble(points, cells, facet_groups):
    """Compact nodes, orient cells and facets, add "walls"; return (points, cells, facets).

    "walls" (the whole boundary) is not a gmsh physical group: a facet in two physical groups
    keeps only one of them when a .msh file is read with meshio.

    Parameters
    ----------
    points : (n, d) ndarray
        gmsh's nodes, m (geometry points that no cell uses included).
    cells : (m, d + 1) int ndarray
        Cells, in any orientation.
    facet_groups : dict of str -> (k, d) int ndarray
        Wall name -> boundary facets, in any node order.
    """
    used, inv = np.unique(cells, return_inverse=True)
    cells = inv.reshape(cells.shape)
    remap = np.full(int(max(used.max(), max((f.max() for f in facet_groups.values() if f.size),
                                            default=0))) + 1, -1)
    remap[used] = np.arange(used.size)
    points = points[used]
    cells = _orient(points, cells)
    bnd = boundary_facets(cells)
    facets = {}
    for name, f in facet_groups.items():
        f = remap[f]
        if np.any(f < 0):
            raise FEMError(f"wall {name!r}: boundary facet nodes not in the volume mesh")
        pos = facet_positions(f, bnd)
        if np.any(pos < 0):
            raise FEMError(f"wall {name!r}: facets that are not on the mesh boundary")
        facets[name] = bnd[pos]
    facets["walls"] = bnd
    return points, cells, facets


def make_mesh(points, cells, facets, regions=None):
    """A :class:`~acoustics_casadi.fem.mesh.Mesh` (checked by its constructor).

    Parameters
    ----------
    points, cells, facets, regions
        As for :class:`~acoustics_casadi.fem.mesh.Mesh`.
    """
    return Mesh(points, cells, facets=facets, regions=regions)


def check_write_path(write) -> None:
    """Refuse a mesh output path whose folder does not exist (before any meshing)."""
    if write is None:
        return
    folder = os.path.dirname(os.path.abspath(os.fspath(write)))
    if not os.path.isdir(folder):
        raise FEMError(f"cannot write the mesh to {os.fspath(write)!r}: the folder "
                       f"{folder!r} does not exist; create it first")


def _import_gmsh():
    try:
        import gmsh  # optional: gmsh, imported only where used
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise GmshMissingError("meshing a room outline needs the gmsh Python package: "
                               "pip install 'acoustics_casadi[geometry]' (or pip install gmsh)"
                               ) from exc
    return gmsh


_MESH_OPTIONS = {
    "General.Terminal": 0,
    "General.NumThreads": 1,          # deterministic meshes
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.MeshSizeExtendFromBoundary": 1,
    "Mesh.MeshSizeFromPoints": 1,
    "Mesh.ElementOrder": 1,
    "Mesh.Algorithm": 6,              # Frontal-Delaunay triangles
    "Mesh.Algorithm3D": 1,            # Delaunay tetrahedra
    "Mesh.Optimize": 1,
}


GMSH_3D_SIZE_FACTOR = 1.3
"""gmsh's 3-D Delaunay, asked for size ``s``, gives tetrahedra whose mean edge is about ``1.24 s``
(its triangles in 2-D: about ``0.97 s``). It is asked for ``h / 1.3`` so that the mean edge of a
tetrahedral mesh is about ``h``, as in 2-D; the longest edges are then about ``1.6 h``."""


KUHN_MEAN_EDGE = (3.0 + 3.0 * math.sqrt(2.0) + math.sqrt(3.0)) / 7.0
"""Mean edge of the 6-tetrahedra-per-cube (Kuhn) grid in units of its spacing."""


MESHERS_3D = {"delaunay": 1, "hxt": 10}


@contextlib.contextmanager
def gmsh_model(name, h, extra=None):
    """A fresh gmsh model; initialise/finalise gmsh unless the caller already runs it.

    Options are set for the meshing and restored afterwards when gmsh was already running.

    Parameters
    ----------
    name : str
        The gmsh model name.
    h : float
        The largest element size, m (``Mesh.MeshSizeMax``).
    extra : dict of str -> float, optional
        More gmsh options.
    """
    gmsh = _import_gmsh()
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(argv=[], readConfigFiles=False, interruptible=False)
    saved = {}
    try:
        opts = dict(_MESH_OPTIONS)
        opts["Mesh.MeshSizeMax"] = h
        opts["Mesh.MeshSizeMin"] = 0.0
        opts.update(extra or {})
        for k, val in opts.items():
            saved[k] = gmsh.option.getNumber(k)
            gmsh.option.setNumber(k, val)
        gmsh.model.add(name)
        yield gmsh
    finally:
        if own:
            gmsh.finalize()
        else:
            with contextlib.suppress(Exception):
                gmsh.model.remove()
            for k, val in saved.items():
                gmsh.option.setNumber(k, val)


def read_gmsh(gmsh, dim, wall_groups, write=None):
    """Mesh the model; its nodes, P1 cells of dimension ``dim`` and facets per physical group.

    Parameters
    ----------
    gmsh : module
        The running gmsh.
    dim : int
        2 (triangles) or 3 (tetrahedra).
    wall_groups : dict of str -> int
        Wall name -> physical group tag of dimension ``dim - 1``.
    write : path-like, optional
        Also write the gmsh mesh to this file.
    """
    gmsh.model.mesh.generate(dim)
    if write is not None:
        check_write_path(write)
        try:
            gmsh.write(os.fspath(write))
        except Exception as exc:  # gmsh raises a bare Exception
            raise FEMError(f"gmsh cannot write {os.fspath(write)!r}: {exc}; use a .msh "
                           f"file in a folder you may write to") from exc
    tags, coords, _ = gmsh.model.mesh.getNodes()
    tags = tags.astype(np.int64)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags] = np.arange(tags.size)
    points = coords.reshape(-1, 3)[:, :dim]
    cell_type = 2 if dim == 2 else 4
    facet_type = 1 if dim == 2 else 2
    _, ntags = gmsh.model.mesh.getElementsByType(cell_type)
    cells = lookup[ntags.astype(np.int64)].reshape(-1, dim + 1)
    facets = {}
    for name, ptag in wall_groups.items():
        parts = []
        for ent in gmsh.model.getEntitiesForPhysicalGroup(dim - 1, ptag):
            types, _, nodes = gmsh.model.mesh.getElements(dim - 1, int(ent))
            for t, nd in zip(types, nodes):
                if t == facet_type:
                    parts.append(lookup[nd.astype(np.int64)].reshape(-1, dim))
        facets[name] = np.concatenate(parts) if parts else np.zeros((0, dim), dtype=np.int64)
    return points, cells, facets


def add_outline(gmsh, v, h):
    """Add the polygon ``v`` (m) with point size ``h`` (m); return its lines and plane surface.

    Parameters
    ----------
    gmsh : module
        The running gmsh.
    v : (k, 2) ndarray
        The outline, m.
    h : float
        Element size at its vertices, m.
    """
    geo = gmsh.model.geo
    pts = [geo.addPoint(float(x), float(y), 0.0, h) for x, y in v]
    k = len(pts)
    lines = [geo.addLine(pts[i], pts[(i + 1) % k]) for i in range(k)]
    surface = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    return lines, surface
