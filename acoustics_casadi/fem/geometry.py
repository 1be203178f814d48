"""Room geometry from a model file, meshed with gmsh.

A 2-D room is a polygon outline, a 3-D room a box or a polygon extruded to a height. The outline
is meshed with the gmsh Python API (P1 triangles or tetrahedra) and returned as the project's
:class:`~acoustics_casadi.fem.mesh.Mesh`, with one boundary-facet group per wall.

Element size from the highest frequency of interest
---------------------------------------------------
When no element size ``h`` is given it is chosen from the highest frequency of interest
``f_max_hz`` by an elements-per-wavelength rule::

    h = c / (f_max_hz * elements_per_wavelength),   elements_per_wavelength = 10 by default.

Ten linear elements per wavelength is the usual rule of thumb for P1 acoustic finite elements
(Marburg, "Six boundary elements per wavelength: is that enough?", J. Comput. Acoust. 10 (2002)
25-51, who discusses the rule's origin and limits; Ihlenburg & Babuska, "Finite element solution
of the Helmholtz equation with high wave number, Part I", Comput. Math. Appl. 30 (1995) 9-37, and
Ihlenburg, "Finite Element Analysis of Acoustic Scattering", Springer 1998, for the pollution
error that makes it a lower bound at high ``k L``). For *eigenfrequencies* the relevant error is
the dispersion of the discrete wave: for P1 elements with the consistent mass matrix the 1-D
dispersion relation gives ``omega_h / omega = 1 + (k h)^2 / 24 + O((k h)^4)`` (the frequencies are
too high), i.e. about 1.6 % at ``f_max`` for 10 elements per wavelength and less, quadratically,
below it. :func:`check_resolution` warns with these numbers when a mesh is coarser than the rule.

``h`` means the mean edge length of the mesh throughout: gmsh's triangles have a mean edge of
about ``h`` (longest about ``1.4 h``); its tetrahedra are asked for ``h / 1.3`` to get a mean edge
of about ``h`` (longest about ``1.6 h``); the structured box grid is spaced ``h / 1.28``. Measured on a
4 x 3 x 2.5 m box with ``f_max`` = its 10th mode (110 Hz) and the default rule, the first 10 P1
frequencies are 0.1-1.3 % high (structured and gmsh meshes alike).

Wall groups
-----------
Edge ``i`` of a polygon runs from vertex ``i`` to vertex ``i + 1`` (mod ``k``) in the order the
vertices are given; clockwise and counter-clockwise outlines are both accepted. ``wall_names``
is one name per edge (a name used for several edges groups them) or a dict ``{name: [edge
indices]}`` covering every edge exactly once; the default is ``"wall0" .. "wall{k-1}"``.
An extruded room adds ``"floor"`` (z = 0) and ``"ceiling"`` (z = height). ``"walls"`` is always
added as the whole boundary (as in ``Mesh.rectangle`` and ``Mesh.box``). Every boundary facet is in
exactly one of the named groups (per edge / side wall, floor, ceiling) and in ``"walls"``.
Boundary facets are returned outward-oriented (2-D: the room on the left of each edge; 3-D:
the right-hand normal of each triangle points out of the room); cells are positively oriented.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from acoustics_casadi.core.errors import InputError

__all__ = [
    "DEFAULT_ELEMENTS_PER_WAVELENGTH",
    "GeometryError",
    "SelfIntersectionError",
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

DEFAULT_ELEMENTS_PER_WAVELENGTH = 10
"""Default number of linear elements per wavelength at the highest frequency of interest."""

_RESERVED_2D = ("walls",)
_RESERVED_3D = ("walls", "floor", "ceiling")


class GeometryError(InputError):
    """A room geometry that cannot be meshed (bad outline, height, element size, names)."""


class SelfIntersectionError(GeometryError):
    """A polygon outline whose edges cross or touch. ``edges`` holds the offending edge pair."""

    def __init__(self, message, edges):
        super().__init__(message)
        self.edges = tuple(int(e) for e in edges)


class CoarseMeshWarning(UserWarning):
    """The mesh has fewer elements per wavelength than asked at the highest frequency."""


# --------------------------------------------------------------------------- element size rule
def _positive(value, name, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise GeometryError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise GeometryError(f"{name} must be finite and > 0 {unit}, got {value!r}")
    return v


def element_size(f_max_hz, c=343.0, elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH):
    """Element size (m) from the elements-per-wavelength rule ``h = c / (f_max * n_per_lambda)``.

    Parameters
    ----------
    f_max_hz : float
        Highest frequency of interest, Hz.
    c : float
        Speed of sound, m/s.
    elements_per_wavelength : float
        Linear elements per wavelength at ``f_max_hz`` (10: the usual P1 rule, see module doc).
    """
    f = _positive(f_max_hz, "f_max_hz", "Hz")
    c = _positive(c, "c", "m/s")
    n = _positive(elements_per_wavelength, "elements_per_wavelength", "")
    return c / (f * n)


def dispersion_error(h, f_hz, c=343.0):
    """Estimated relative P1 eigenfrequency error ``(k h)^2 / 24`` at frequency ``f_hz``.

    From the 1-D dispersion relation of linear elements with consistent mass (see module doc);
    an estimate of the size of the error in 2-D and 3-D, not a bound.
    """
    kh = 2.0 * np.pi * np.asarray(f_hz, dtype=float) / float(c) * float(h)
    return kh**2 / 24.0


def check_resolution(mesh_h, f_max_hz, c=343.0,
                     elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH, stacklevel=2):
    """Warn (:class:`CoarseMeshWarning`) when a mesh is too coarse for ``f_max_hz``.

    Parameters
    ----------
    mesh_h : float
        Element size of the mesh, m: the target edge length it was meshed with, or, for an
        existing mesh, its mean edge length.
    f_max_hz : float
        Highest frequency of interest (the highest retained mode), Hz.
    c : float
        Speed of sound, m/s.
    elements_per_wavelength : float
        Required linear elements per wavelength at ``f_max_hz``.

    Returns
    -------
    float
        The elements per wavelength the mesh has at ``f_max_hz`` (``c / (f_max_hz * mesh_h)``).
    """
    h = _positive(mesh_h, "mesh_h", "m")
    f = _positive(f_max_hz, "f_max_hz", "Hz")
    c = _positive(c, "c", "m/s")
    n_req = _positive(elements_per_wavelength, "elements_per_wavelength", "")
    have = c / (f * h)
    if have < n_req * (1.0 - 1e-9):
        h_req = c / (f * n_req)
        f_ok = c / (h * n_req)
        warnings.warn(
            f"mesh too coarse for {f:.4g} Hz: element size {h:.4g} m gives {have:.3g} elements "
            f"per wavelength (c = {c:.4g} m/s), {n_req:.3g} asked; estimated P1 frequency error "
            f"at {f:.4g} Hz {100 * dispersion_error(h, f, c):.2g} %. Mesh with h <= {h_req:.4g} m, "
            f"or keep modes below {f_ok:.4g} Hz.",
            CoarseMeshWarning, stacklevel=stacklevel)
    return have


def _resolve_h(h, f_max_hz, c, elements_per_wavelength):
    if h is None:
        if f_max_hz is None:
            raise GeometryError("give the element size h (m) or the highest frequency of "
                                "interest f_max_hz (Hz) to choose it from")
        return element_size(f_max_hz, c, elements_per_wavelength)
    h = _positive(h, "h", "m")
    if f_max_hz is not None:
        check_resolution(h, f_max_hz, c, elements_per_wavelength, stacklevel=4)
    return h


# --------------------------------------------------------------------------- polygon validation
def polygon_area(vertices):
    """Signed shoelace area of a polygon, m^2 (> 0 for a counter-clockwise outline)."""
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def validate_polygon(vertices):
    """Check a polygon outline and return it as a float ``(k, 2)`` array (input order kept).

    Raises
    ------
    GeometryError
        Wrong shape, NaN/inf, fewer than 3 vertices, repeated vertices, zero area.
    SelfIntersectionError
        Two edges cross, touch, or overlap; the message names them (edge ``i`` runs from vertex
        ``i`` to vertex ``i + 1``).
    """
    try:
        v = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError("polygon vertices must be a (k, 2) array of numbers (m)") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise GeometryError(f"polygon vertices must be a (k, 2) array of x, y in m, got shape "
                            f"{v.shape}")
    k = v.shape[0]
    if k < 3:
        raise GeometryError(f"a polygon needs at least 3 vertices, got {k}")
    bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1))
    if bad.size:
        raise GeometryError(f"polygon vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    scale = float(np.max(np.ptp(v, axis=0)))
    tol = 1e-9 * scale
    d = np.linalg.norm(v[:, None, :] - v[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d <= tol, 1))
    if i.size:
        hint = (" (do not repeat the first vertex at the end: the outline closes itself)"
                if (i[0], j[0]) == (0, k - 1) else "")
        raise GeometryError(f"polygon vertices {i[0]} and {j[0]} coincide at "
                            f"{v[i[0]].tolist()}{hint}")
    sv = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
    if not sv[1] > 1e-9 * sv[0]:
        raise GeometryError(f"polygon has zero area ({polygon_area(v):.3g} m^2): its vertices "
                            f"are collinear")
    _check_simple(v, tol)
    area = polygon_area(v)
    if not abs(area) > 1e-9 * scale**2:  # pragma: no cover - a simple polygon has an area
        raise GeometryError(f"polygon has zero area ({area:.3g} m^2)")
    return v


def _check_simple(v, tol):
    """Raise SelfIntersectionError if any two edges of the closed polygon meet improperly."""
    k = v.shape[0]
    p = v
    q = np.roll(v, -1, axis=0)
    e = q - p
    # adjacent edges i, i+1 share vertex i+1; they overlap when collinear and folding back
    e_next = np.roll(e, -1, axis=0)
    fold = (np.abs(_cross(e, e_next)) <= tol * (np.linalg.norm(e, axis=1)
                                                 + np.linalg.norm(e_next, axis=1))) \
        & (np.sum(e * e_next, axis=1) < 0)
    if np.any(fold):
        a = int(np.flatnonzero(fold)[0])
        b = (a + 1) % k
        raise SelfIntersectionError(
            f"polygon is self-intersecting: edge {a} (vertex {a} -> {b}) and edge {b} (vertex {b} "
            f"-> {(b + 1) % k}) overlap, the outline folds back on itself at vertex {b} "
            f"{p[b].tolist()}; remove that vertex or reorder the outline", (a, b))
    # non-adjacent pairs: closed-segment intersection test, vectorised over all pairs
    ia, ib = np.triu_indices(k, 2)
    keep = ~((ia == 0) & (ib == k - 1))
    ia, ib = ia[keep], ib[keep]
    if ia.size == 0:
        return
    p1, p2, p3, p4 = p[ia], q[ia], p[ib], q[ib]
    ea, eb = p2 - p1, p4 - p3
    la, lb = np.linalg.norm(ea, axis=1), np.linalg.norm(eb, axis=1)
    d1 = _cross(eb, p1 - p3) / lb  # signed distances of a's ends from line b
    d2 = _cross(eb, p2 - p3) / lb
    d3 = _cross(ea, p3 - p1) / la  # of b's ends from line a
    d4 = _cross(ea, p4 - p1) / la
    s1, s2, s3, s4 = (np.where(np.abs(x) <= tol, 0, np.sign(x)) for x in (d1, d2, d3, d4))
    proper = (s1 * s2 < 0) & (s3 * s4 < 0)

    def on_segment(a0, a1, pt):  # pt collinear with a0-a1: inside its bounding box?
        lo = np.minimum(a0, a1) - tol
        hi = np.maximum(a0, a1) + tol
        return np.all((pt >= lo) & (pt <= hi), axis=1)

    touch = ((s1 == 0) & on_segment(p3, p4, p1)) | ((s2 == 0) & on_segment(p3, p4, p2)) \
        | ((s3 == 0) & on_segment(p1, p2, p3)) | ((s4 == 0) & on_segment(p1, p2, p4))
    hit = np.flatnonzero(proper | touch)
    if hit.size:
        a, b = int(ia[hit[0]]), int(ib[hit[0]])
        how = "cross" if proper[hit[0]] else "touch"
        raise SelfIntersectionError(
            f"polygon is self-intersecting: edge {a} (vertex {a} -> {(a + 1) % k}, "
            f"{p[a].tolist()} -> {q[a].tolist()}) and edge {b} (vertex {b} -> {(b + 1) % k}, "
            f"{p[b].tolist()} -> {q[b].tolist()}) {how}; reorder the vertices so the outline "
            f"goes once around the room", (a, b))


def _wall_groups(wall_names, k, reserved):
    """Normalise ``wall_names`` to an ordered dict name -> sorted int array of edge indices."""
    if wall_names is None:
        return {f"wall{i}": np.array([i]) for i in range(k)}
    if isinstance(wall_names, Mapping):
        groups = {}
        owner = np.full(k, -1)
        for gi, (name, edges) in enumerate(wall_names.items()):
            idx = np.atleast_1d(np.asarray(edges))
            if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
                raise GeometryError(f"wall group {name!r} must list integer edge indices "
                                    f"0..{k - 1}, got {edges!r}")
            if np.any((idx < 0) | (idx >= k)):
                raise GeometryError(f"wall group {name!r}: edge indices must be in 0..{k - 1} "
                                    f"(edge i runs from vertex i to i+1), got {idx.tolist()}")
            dup = idx[owner[idx] >= 0]
            if dup.size or np.unique(idx).size != idx.size:
                e = int(dup[0]) if dup.size else int(idx[np.argmax(np.bincount(idx))])
                raise GeometryError(f"edge {e} is in more than one wall group; give each edge "
                                    f"exactly one name")
            owner[idx] = gi
            groups[str(name)] = np.sort(idx)
        missing = np.flatnonzero(owner < 0)
        if missing.size:
            raise GeometryError(f"edges {missing.tolist()} have no wall name; every edge needs "
                                f"exactly one group")
    else:
        if isinstance(wall_names, str) or not isinstance(wall_names, Sequence):
            raise GeometryError("wall_names must be one name per edge (a list of str) or a dict "
                                "{name: [edge indices]}")
        if len(wall_names) != k:
            raise GeometryError(f"wall_names has {len(wall_names)} names for {k} edges: give one "
                                f"name per edge (edge i runs from vertex i to i+1)")
        names = [str(n) for n in wall_names]
        groups = {n: np.flatnonzero([m == n for m in names]) for n in dict.fromkeys(names)}
    clash = [n for n in groups if n in reserved or not n]
    if clash:
        raise GeometryError(f"wall name {clash[0]!r} is reserved or empty (reserved: "
                            f"{', '.join(reserved)}); choose another name")
    return groups


# --------------------------------------------------------------------------- mesh helpers
def _local_faces(d):
    """Cell-local facets (outward for positively oriented cells) and their opposite vertex."""
    if d == 2:
        return np.array([[1, 2], [2, 0], [0, 1]]), np.array([0, 1, 2])
    return np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]), np.array([0, 1, 2, 3])


def _signed_measure(points, cells):
    p = points[cells]
    if cells.shape[1] == 3:
        return 0.5 * _cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]),
                     p[:, 3] - p[:, 0]) / 6.0


def _facet_keys(facets, n_nodes):
    s = np.sort(facets, axis=1)
    return np.ravel_multi_index(tuple(s.T), (n_nodes,) * s.shape[1])


def _boundary_facets(cells, n_nodes=None):
    """Facets that belong to exactly one cell, outward-oriented for positively oriented cells.

    Parameters
    ----------
    cells : (m, d+1) int array
        Triangles (d = 2) or tetrahedra (d = 3).
    n_nodes : int, optional
        Number of nodes (default ``cells.max() + 1``).

    Returns
    -------
    (k, d) int array
    """
    cells = np.asarray(cells)
    d = cells.shape[1] - 1
    n = int(cells.max()) + 1 if n_nodes is None else int(n_nodes)
    local, _ = _local_faces(d)
    faces = cells[:, local].reshape(-1, d)
    _, first, counts = np.unique(_facet_keys(faces, n), return_index=True, return_counts=True)
    return faces[first[counts == 1]]


def _edge_lengths(points, cells):
    """Lengths (m) of the distinct edges of a triangle or tetrahedron mesh."""
    points = np.asarray(points, dtype=float)
    cells = np.asarray(cells)
    pairs = np.array(list(itertools.combinations(range(cells.shape[1]), 2)))
    e = cells[:, pairs].reshape(-1, 2)
    e = np.unique(np.sort(e, axis=1), axis=0)
    return np.linalg.norm(points[e[:, 1]] - points[e[:, 0]], axis=1)


def _orient(points, cells):
    """Make every cell positively oriented; error on degenerate cells."""
    vol = _signed_measure(points, cells)
    tiny = 1e-12 * float(np.max(np.abs(vol))) if vol.size else 0.0
    bad = np.flatnonzero(np.abs(vol) <= tiny)
    if bad.size:
        raise GeometryError(f"gmsh produced {bad.size} degenerate cells (first: {bad[0]}); try "
                            f"a smaller element size h")
    neg = vol < 0
    cells = cells.copy()
    cells[neg, 0], cells[neg, 1] = cells[neg, 1], cells[neg, 0].copy()
    return cells


def _assemble(points, cells, facet_groups):
    """Compact nodes, orient cells and facets, add "walls"; return (points, cells, facets).

    "walls" (the whole boundary) is not a gmsh physical group: a facet in two physical groups
    keeps only one of them when a .msh file is read with meshio.
    """
    used, inv = np.unique(cells, return_inverse=True)
    cells = inv.reshape(cells.shape)
    remap = np.full(int(max(used.max(), max((f.max() for f in facet_groups.values()),
                                            default=0))) + 1, -1)
    remap[used] = np.arange(used.size)
    points = points[used]
    cells = _orient(points, cells)
    bnd = _boundary_facets(cells, points.shape[0])
    bkeys = _facet_keys(bnd, points.shape[0])
    order = np.argsort(bkeys)
    bkeys, bnd = bkeys[order], bnd[order]
    facets = {}
    for name, f in facet_groups.items():
        f = remap[f]
        if np.any(f < 0):
            raise GeometryError(f"wall {name!r}: boundary facet nodes not in the volume mesh")
        keys = _facet_keys(f, points.shape[0])
        pos = np.searchsorted(bkeys, keys)
        pos = np.minimum(pos, bkeys.size - 1)
        if not np.all(bkeys[pos] == keys):
            raise GeometryError(f"wall {name!r}: facets that are not on the mesh boundary")
        facets[name] = bnd[pos]
    facets["walls"] = bnd
    return points, cells, facets


def _make_mesh(points, cells, facets, regions=None):
    from acoustics_casadi.fem.mesh import Mesh
    return Mesh(points, cells, facets=facets, regions=regions)


# --------------------------------------------------------------------------- gmsh session
def _import_gmsh():
    try:
        import gmsh
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("meshing a room outline needs the gmsh Python package: "
                          "pip install 'acoustics_casadi[geometry]' (or pip install gmsh)") from exc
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


_GMSH_3D_SIZE_FACTOR = 1.3
"""gmsh's 3-D Delaunay, asked for size ``s``, gives tetrahedra whose mean edge is about ``1.24 s``
(its triangles in 2-D: about ``0.97 s``). It is asked for ``h / 1.3`` so that the mean edge of a
tetrahedral mesh is about ``h``, as in 2-D; the longest edges are then about ``1.6 h``."""


_KUHN_MEAN_EDGE = (3.0 + 3.0 * math.sqrt(2.0) + math.sqrt(3.0)) / 7.0
"""Mean edge of the 6-tetrahedra-per-cube (Kuhn) grid in units of its spacing."""


_MESHERS_3D = {"delaunay": 1, "hxt": 10}


@contextlib.contextmanager
def _gmsh_model(name, h, extra=None):
    """A fresh gmsh model; initialise/finalise gmsh unless the caller already runs it.

    Options are set for the meshing and restored afterwards when gmsh was already running.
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


def _read_gmsh(gmsh, dim, wall_groups, write=None):
    """Nodes, cells of type P1 simplex of ``dim`` and facets per physical group of dim - 1."""
    gmsh.model.mesh.generate(dim)
    if write is not None:
        gmsh.write(os.fspath(write))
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


def _outline(gmsh, v, h):
    geo = gmsh.model.geo
    pts = [geo.addPoint(float(x), float(y), 0.0, h) for x, y in v]
    k = len(pts)
    lines = [geo.addLine(pts[i], pts[(i + 1) % k]) for i in range(k)]
    surface = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    return lines, surface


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
    groups = _wall_groups(wall_names, v.shape[0], _RESERVED_2D)
    h = _resolve_h(h, f_max_hz, c, elements_per_wavelength)
    with _gmsh_model("room2d", h) as gmsh:
        lines, surface = _outline(gmsh, v, h)
        gmsh.model.geo.synchronize()
        ptags = {name: gmsh.model.addPhysicalGroup(1, [lines[i] for i in idx], name=name)
                 for name, idx in groups.items()}
        gmsh.model.addPhysicalGroup(2, [surface], name="room")
        points, cells, facets = _read_gmsh(gmsh, 2, ptags, write)
    return _make_mesh(*_assemble(points, cells, facets))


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
        1.6 h). "hxt": 2-3x faster on large meshes (a 130k-node box: about 25 s against 50-70 s
        here) with longer extreme edges (about 2 h) and slightly larger frequency errors.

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
    groups = _wall_groups(wall_names, v.shape[0], _RESERVED_3D)
    try:
        height = _positive(height, "height", "m")
    except GeometryError as exc:
        raise GeometryError(f"{exc} (room height)") from None
    if mesher not in _MESHERS_3D:
        raise GeometryError(f"unknown 3-D mesher {mesher!r}; use one of "
                            f"{', '.join(map(repr, _MESHERS_3D))}")
    h = _resolve_h(h, f_max_hz, c, elements_per_wavelength)
    h_gmsh = h / _GMSH_3D_SIZE_FACTOR
    with _gmsh_model("room3d", h_gmsh, {"Mesh.Algorithm3D": _MESHERS_3D[mesher]}) as gmsh:
        lines, floor = _outline(gmsh, v, h_gmsh)
        out = gmsh.model.geo.extrude([(2, floor)], 0.0, 0.0, height)
        gmsh.model.geo.synchronize()
        ceiling, volume = out[0][1], out[1][1]
        sides = [t for d, t in out[2:] if d == 2]
        if len(sides) != len(lines):  # pragma: no cover - gmsh contract
            raise GeometryError("gmsh extrusion returned an unexpected number of side walls")
        ptags = {name: gmsh.model.addPhysicalGroup(2, [sides[i] for i in idx], name=name)
                 for name, idx in groups.items()}
        ptags["floor"] = gmsh.model.addPhysicalGroup(2, [floor], name="floor")
        ptags["ceiling"] = gmsh.model.addPhysicalGroup(2, [ceiling], name="ceiling")
        gmsh.model.addPhysicalGroup(3, [volume], name="room")
        points, cells, facets = _read_gmsh(gmsh, 3, ptags, write)
    return _make_mesh(*_assemble(points, cells, facets))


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
    """
    lx, ly, lz = (_positive(val, name, "m") for val, name in ((lx, "lx"), (ly, "ly"), (lz, "lz")))
    h = _resolve_h(h, f_max_hz, c, elements_per_wavelength)
    if structured:
        from acoustics_casadi.fem.mesh import Mesh
        n = [max(1, math.ceil(length * _KUHN_MEAN_EDGE / h - 1e-9)) for length in (lx, ly, lz)]
        return Mesh.box(lx, ly, lz, *n)
    rect = [[0.0, 0.0], [lx, 0.0], [lx, ly], [0.0, ly]]
    mesh = mesh_extruded_polygon(rect, lz, h=h, wall_names=["ymin", "xmax", "ymax", "xmin"],
                                 mesher=mesher)
    facets = dict(mesh.facets)
    facets["zmin"], facets["zmax"] = facets["floor"], facets["ceiling"]
    return _make_mesh(mesh.points, mesh.cells, facets, getattr(mesh, "regions", None))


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

    Returns
    -------
    Mesh
        With ``"walls"`` (the whole boundary) added when the file has no group of that name.
    """
    from acoustics_casadi.fem.mesh import Mesh
    if not os.path.exists(path):
        raise GeometryError(f"mesh file {os.fspath(path)!r} does not exist")
    mesh = Mesh.read(path)
    if "walls" not in mesh.facets:
        facets = dict(mesh.facets)
        facets["walls"] = _boundary_facets(mesh.cells, mesh.n_nodes)
        mesh = _make_mesh(mesh.points, mesh.cells, facets, mesh.regions)
    if f_max_hz is not None:
        check_resolution(float(np.mean(_edge_lengths(mesh.points, mesh.cells))), f_max_hz, c,
                         elements_per_wavelength, stacklevel=3)
    return mesh
