"""Room geometry meshed with gmsh: polygon rooms, extruded polygon rooms, boxes, mesh files.

A 2-D room is a polygon outline, a 3-D room a box or a polygon extruded to a height. The outline
is checked (:mod:`acoustics_casadi.fem.polygons`), meshed with the gmsh Python API (P1 triangles
or tetrahedra, :mod:`acoustics_casadi.fem.gmsh_mesher`) and returned as the project's
:class:`~acoustics_casadi.fem.mesh.Mesh`, with one boundary-facet group per wall.

Element size
------------
Either ``h`` (m) is given, or it follows from the highest frequency of interest ``f_max_hz`` by
the elements-per-wavelength rule ``h = c / (f_max_hz * elements_per_wavelength)`` (see
:mod:`acoustics_casadi.fem.polygons`). ``h`` means the mean edge length of the mesh throughout:
gmsh's triangles have a mean edge of about ``h`` (longest about ``1.4 h``); its tetrahedra are
asked for ``h / 1.3`` to get a mean edge of about ``h`` (longest about ``1.6 h``); the
structured box grid is spaced ``h / 1.28``. On a 4 x 3 x 2.5 m box with ``f_max`` = its 10th
mode (110 Hz) and the default rule, the first 10 P1 frequencies are 0.1-1.3 % high (structured
and gmsh meshes alike).

Wall groups
-----------
Edge ``i`` of a polygon runs from vertex ``i`` to vertex ``i + 1`` (mod ``k``); ``wall_names``
names the edges (see :func:`~acoustics_casadi.fem.polygons.wall_groups`), by default ``"wall0" ..
"wall{k-1}"``. An extruded room adds ``"floor"`` (z = 0) and ``"ceiling"`` (z = height).
``"walls"`` is always added as the whole boundary (as in ``Mesh.rectangle`` and ``Mesh.box``).
Every boundary facet is in exactly one of the named groups (per edge / side wall, floor, ceiling)
and in ``"walls"``. Boundary facets are returned outward-oriented (2-D: the room on the left of
each edge; 3-D: the right-hand normal of each triangle points out of the room); cells are
positively oriented.
"""

from __future__ import annotations

import math

import numpy as np

from acoustics_casadi.core.checks import positive
from acoustics_casadi.fem.errors import FEMError
from acoustics_casadi.fem.gmsh_mesher import (GMSH_3D_SIZE_FACTOR, KUHN_MEAN_EDGE, MESHERS_3D,
                                              add_outline, assemble, check_write_path, gmsh_model,
                                              make_mesh, read_gmsh)
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.polygons import (DEFAULT_ELEMENTS_PER_WAVELENGTH, RESERVED_2D,
                                           RESERVED_3D, CoarseMeshWarning, check_resolution,
                                           dispersion_error, element_size, polygon_area, resolve_h,
                                           validate_polygon, wall_groups)
from acoustics_casadi.fem.simplices import boundary_facets, edge_lengths

__all__ = [
    "DEFAULT_ELEMENTS_PER_WAVELENGTH",
    "CoarseMeshWarning",
    "element_size",
    "check_resolution",
    "dispersion_error",
    "polygon_area",
    "validate_polygon",
    "mesh_polygon",
    "mesh_extruded_polygon",
    "mesh_box",
    "mesh_file",
]


# --------------------------------------------------------------------------- public builders
def mesh_polygon(vertices, h=None, f_max_hz=None, c=343.0,
                 elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH, wall_names=None,
                 write=None):
    """Mesh a 2-D room outline with P1 triangles (gmsh).

    Parameters
    ----------
    vertices : (k, 2) array_like
        Polygon vertices in m, clockwise or counter-clockwise, without repeating the first.
        Edge ``i`` runs from vertex ``i`` to vertex ``i + 1`` (mod k).
    h : float, optional
        Target element edge length, m. Default: ``c / (f_max_hz * elements_per_wavelength)``.
    f_max_hz : float, optional
        Highest frequency of interest, Hz. With ``h`` given, only checked
        (:class:`CoarseMeshWarning` when ``h`` is too coarse for it).
    c : float
        Speed of sound, m/s (only for the element-size rule).
    elements_per_wavelength : float
        See the module doc (10 by default).
    wall_names : list of str or dict {name: [edge indices]}, optional
        Wall groups; default ``"wall0" .. "wall{k-1}"``. ``"walls"`` (all edges) is added.
        Several names may share an edge only through ``"walls"``; split a wall into named parts
        by putting a vertex on it (collinear vertices are allowed).
    write : path-like, optional
        Also write the gmsh mesh to this ``.msh`` file, with one physical group per wall group
        (not ``"walls"``: :func:`mesh_file` adds it on reading) and ``"room"`` for the cells.

    Returns
    -------
    Mesh
        Counter-clockwise triangles; ``facets[name]`` the outward-oriented boundary edges of each
        wall group and of ``"walls"``.
    """
    v = validate_polygon(vertices)
    check_write_path(write)
    groups = wall_groups(wall_names, v.shape[0], RESERVED_2D)
    h = resolve_h(h, f_max_hz, c, elements_per_wavelength)
    with gmsh_model("room2d", h) as gmsh:
        lines, surface = add_outline(gmsh, v, h)
        gmsh.model.geo.synchronize()
        ptags = {name: gmsh.model.addPhysicalGroup(1, [lines[i] for i in idx], name=name)
                 for name, idx in groups.items()}
        gmsh.model.addPhysicalGroup(2, [surface], name="room")
        points, cells, facets = read_gmsh(gmsh, 2, ptags, write)
    return make_mesh(*assemble(points, cells, facets))


def mesh_extruded_polygon(vertices, height, h=None, f_max_hz=None, c=343.0,
                          elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH,
                          wall_names=None, write=None, mesher="delaunay"):
    """Mesh a 3-D room, a polygon floor plan extruded to ``height``, with P1 tetrahedra (gmsh).

    Parameters
    ----------
    vertices : (k, 2) array_like
        Floor outline (z = 0) in m; see :func:`mesh_polygon`.
    height : float
        Room height, m (> 0); the ceiling is at z = height.
    h, f_max_hz, c, elements_per_wavelength, write
        See :func:`mesh_polygon`.
    wall_names : list of str or dict, optional
        Names of the side walls, one per floor edge (or groups), as in :func:`mesh_polygon`.
    mesher : {"delaunay", "hxt"}
        gmsh's 3-D algorithm. "delaunay" (default): the better tetrahedra (longest edge about
        1.6 h). "hxt": faster on large meshes (see the README's
        benchmarks), with longer extreme edges (about 2 h) and slightly larger frequency errors.

    Returns
    -------
    Mesh
        Positive-volume tetrahedra; facets per side-wall group, ``"floor"``, ``"ceiling"`` and
        ``"walls"`` (the whole boundary), outward-oriented triangles.

    Notes
    -----
    gmsh's 3-D Delaunay mesher, asked for an element size ``s``, returns tetrahedra whose mean edge
    is about ``1.24 s``; it is asked for ``h / 1.3`` so that the mean edge is about ``h`` (the
    longest edges are then about ``1.6 h``), as for the triangles of :func:`mesh_polygon`.
    """
    v = validate_polygon(vertices)
    check_write_path(write)
    groups = wall_groups(wall_names, v.shape[0], RESERVED_3D)
    height = positive(height, "height (room height)", "m", error=FEMError)
    if mesher not in MESHERS_3D:
        raise FEMError(f"unknown 3-D mesher {mesher!r}; use one of "
                       f"{', '.join(map(repr, MESHERS_3D))}")
    h = resolve_h(h, f_max_hz, c, elements_per_wavelength)
    h_gmsh = h / GMSH_3D_SIZE_FACTOR
    with gmsh_model("room3d", h_gmsh, {"Mesh.Algorithm3D": MESHERS_3D[mesher]}) as gmsh:
        lines, floor = add_outline(gmsh, v, h_gmsh)
        out = gmsh.model.geo.extrude([(2, floor)], 0.0, 0.0, height)
        gmsh.model.geo.synchronize()
        ceiling, volume = out[0][1], out[1][1]
        sides = [t for d, t in out[2:] if d == 2]
        if len(sides) != len(lines):  # pragma: no cover - gmsh contract
            raise FEMError("gmsh extrusion returned an unexpected number of side walls")
        ptags = {name: gmsh.model.addPhysicalGroup(2, [sides[i] for i in idx], name=name)
                 for name, idx in groups.items()}
        ptags["floor"] = gmsh.model.addPhysicalGroup(2, [floor], name="floor")
        ptags["ceiling"] = gmsh.model.addPhysicalGroup(2, [ceiling], name="ceiling")
        gmsh.model.addPhysicalGroup(3, [volume], name="room")
        points, cells, facets = read_gmsh(gmsh, 3, ptags, write)
    return make_mesh(*assemble(points, cells, facets))


def mesh_box(lx, ly, lz, h=None, f_max_hz=None, c=343.0,
             elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH, structured=True,
             mesher="delaunay"):
    """Mesh a rectangular room ``[0, lx] x [0, ly] x [0, lz]`` with P1 tetrahedra.

    Parameters
    ----------
    lx, ly, lz : float
        Room dimensions, m.
    h, f_max_hz, c, elements_per_wavelength
        See :func:`mesh_polygon`. ``h`` is the mean edge length either way: the structured grid
        of cubes cut into 6 tetrahedra has edges ``a`` (3 per node), ``a sqrt 2`` (3) and
        ``a sqrt 3`` (1) for a spacing ``a``, mean ``1.28 a``, so its spacing along each axis is
        ``l / ceil(1.28 l / h)``.
    structured : bool
        True: ``Mesh.box`` (a structured grid of cubes split into tetrahedra). False: gmsh
        (unstructured, :func:`mesh_extruded_polygon` of the floor rectangle, with ``mesher``).

    Returns
    -------
    Mesh
        Wall tags ``"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"`` and ``"walls"`` (the whole
        boundary) either way; the gmsh path also has ``"floor"`` (= zmin) and ``"ceiling"``
        (= zmax).

    Examples
    --------
    >>> mesh = mesh_box(1.0, 0.8, 0.6, h=0.2)
    >>> mesh.dim, round(float(mesh.cell_measures.sum()), 6)    # the volume, m^3
    (3, 0.48)
    """
    lx, ly, lz = (positive(val, name, "m", error=FEMError)
                  for val, name in ((lx, "lx"), (ly, "ly"), (lz, "lz")))
    h = resolve_h(h, f_max_hz, c, elements_per_wavelength)
    if structured:
        n = [max(1, math.ceil(length * KUHN_MEAN_EDGE / h - 1e-9)) for length in (lx, ly, lz)]
        return Mesh.box(lx, ly, lz, *n)
    rect = [[0.0, 0.0], [lx, 0.0], [lx, ly], [0.0, ly]]
    mesh = mesh_extruded_polygon(rect, lz, h=h, wall_names=["ymin", "xmax", "ymax", "xmin"],
                                 mesher=mesher)
    facets = dict(mesh.facets)
    facets["zmin"], facets["zmax"] = facets["floor"], facets["ceiling"]
    return make_mesh(mesh.points, mesh.cells, facets, getattr(mesh, "regions", None))


def mesh_file(path, f_max_hz=None, c=343.0,
              elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH):
    """Read any mesh file (``Mesh.read``, via meshio) and check its resolution.

    Parameters
    ----------
    path : path-like
        A mesh file meshio reads (``.msh`` with physical groups for the wall tags, ``.vtu``, ...).
    f_max_hz : float, optional
        Highest frequency of interest, Hz: warns (:class:`CoarseMeshWarning`) when the mean edge
        length is coarser than ``c / (f_max_hz * elements_per_wavelength)``.
    c : float
        Speed of sound, m/s (for the resolution check).
    elements_per_wavelength : float
        Required linear elements per wavelength at ``f_max_hz``.

    Returns
    -------
    Mesh
        With ``"walls"`` (the whole boundary) added when the file has no group of that name.
    """
    if f_max_hz is not None:
        f_max_hz = positive(f_max_hz, "f_max_hz", "Hz", error=FEMError)
    c = positive(c, "c", "m/s", error=FEMError)
    positive(elements_per_wavelength, "elements_per_wavelength", error=FEMError)
    mesh = Mesh.read(path)
    if "walls" not in mesh.facets:
        facets = dict(mesh.facets)
        facets["walls"] = boundary_facets(mesh.cells)
        mesh = make_mesh(mesh.points, mesh.cells, facets, mesh.regions)
    if f_max_hz is not None:
        check_resolution(float(np.mean(edge_lengths(mesh.points, mesh.cells))), f_max_hz, c,
                         elements_per_wavelength, stacklevel=3)
    return mesh
