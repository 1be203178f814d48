"""Tests of acoustics_casadi.geometry: polygon / extruded / box rooms meshed with gmsh."""

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

gmsh = pytest.importorskip("gmsh")

from acoustics_casadi.fem import geometry as geo
from acoustics_casadi.fem.errors import FEMError, SelfIntersectionError  # noqa: E402
from acoustics_casadi.fem.geometry import CoarseMeshWarning  # noqa: E402
from acoustics_casadi.modal.modes import room_modes

C = 343.0
# L-shaped room made of three unit squares: [0, 2]^2 minus (1, 2]^2
L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
# a car-cabin-like section (non-convex, ~1.5 m x 1.2 m), counter-clockwise
CABIN = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 0.55], [1.15, 0.62], [0.95, 1.2],
                  [0.35, 1.15], [0.0, 0.6]])
TRIANGLE_CW = np.array([[0.0, 0.0], [0.0, 1.0], [1.3, 0.2]])


def shoelace(v):
    """Shoelace formula for the area of a simple polygon."""
    x, y = np.asarray(v, float).T
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def unique_edge_lengths(mesh):
    pairs = np.array(list(itertools.combinations(range(mesh.cells.shape[1]), 2)))
    e = np.unique(np.sort(mesh.cells[:, pairs].reshape(-1, 2), axis=1), axis=0)
    return np.linalg.norm(mesh.points[e[:, 1]] - mesh.points[e[:, 0]], axis=1)


def topological_boundary(cells):
    """Facets (sorted node tuples) that belong to exactly one cell, computed here from scratch."""
    d = cells.shape[1] - 1
    faces = np.sort(np.concatenate([np.delete(cells, i, axis=1) for i in range(d + 1)]), axis=1)
    uniq, counts = np.unique(faces, axis=0, return_counts=True)
    return {tuple(f) for f in uniq[counts == 1]}


def facet_area_vectors(mesh, facets):
    """Length/area-weighted normals of facets, using the right-hand rule of the node order."""
    p = mesh.points[facets]
    if mesh.dim == 2:
        t = p[:, 1] - p[:, 0]
        return np.column_stack([t[:, 1], -t[:, 0]])  # room on the left: outward to the right
    return 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


# --------------------------------------------------------------------------- areas and volumes
@pytest.mark.parametrize("vertices", [L_SHAPE, L_SHAPE[::-1], CABIN, TRIANGLE_CW],
                         ids=["L-ccw", "L-cw", "cabin", "triangle-cw"])
def test_polygon_mesh_area_is_shoelace_area(vertices):
    """Sum of triangle areas = shoelace area; every triangle counter-clockwise (positive)."""
    mesh = geo.mesh_polygon(vertices, h=0.1)
    area = mesh.cell_measures
    assert mesh.dim == 2 and mesh.cells.shape[1] == 3
    assert np.all(area > 0)
    assert area.sum() == pytest.approx(shoelace(vertices), rel=1e-12)


def test_extruded_L_volume_and_wall_areas():
    """Extruded L: volume = floor area x height (3 m^2 x 1.5 m); floor and ceiling areas = 3 m^2;
    side wall k has area |edge k| x height."""
    height = 1.5
    mesh = geo.mesh_extruded_polygon(L_SHAPE, height, h=0.2)
    assert mesh.dim == 3 and mesh.cells.shape[1] == 4
    vol = mesh.cell_measures
    assert np.all(vol > 0)
    assert vol.sum() == pytest.approx(3.0 * height, rel=1e-12)
    for name in ("floor", "ceiling"):
        a = np.linalg.norm(facet_area_vectors(mesh, mesh.facets[name]), axis=1).sum()
        assert a == pytest.approx(3.0, rel=1e-12)
    edges = np.linalg.norm(np.roll(L_SHAPE, -1, axis=0) - L_SHAPE, axis=1)
    for k, length in enumerate(edges):
        a = np.linalg.norm(facet_area_vectors(mesh, mesh.facets[f"wall{k}"]), axis=1).sum()
        assert a == pytest.approx(length * height, rel=1e-12)
    z = mesh.points[:, 2]
    assert np.allclose(z[mesh.facets["floor"]], 0.0) and np.allclose(
        z[mesh.facets["ceiling"]], height)


# --------------------------------------------------------------------------- wall tags
def _check_partition(mesh, names):
    """The named groups partition the topological boundary; "walls" is the whole boundary."""
    boundary = topological_boundary(mesh.cells)
    seen = []
    for name in names:
        seen.extend(tuple(f) for f in np.sort(mesh.facets[name], axis=1))
    assert len(seen) == len(set(seen)), "a boundary facet is in two wall groups"
    assert set(seen) == boundary, "wall groups do not cover the boundary"
    walls = {tuple(f) for f in np.sort(mesh.facets["walls"], axis=1)}
    assert walls == boundary and len(mesh.facets["walls"]) == len(boundary)


def test_wall_tags_partition_the_2d_boundary_and_point_outward():
    """Each boundary edge lies in exactly one per-edge group, on its polygon edge, and the facets
    are outward-oriented: divergence theorem oint x . n ds = 2 |Omega| (2-D)."""
    for vertices in (L_SHAPE, L_SHAPE[::-1], CABIN):
        mesh = geo.mesh_polygon(vertices, h=0.1)
        k = len(vertices)
        names = [f"wall{i}" for i in range(k)]
        assert set(mesh.facets) == set(names) | {"walls"}
        _check_partition(mesh, names)
        area = shoelace(vertices)
        for name in ("walls",):
            f = mesh.facets[name]
            flux = np.sum(mesh.points[f].mean(axis=1) * facet_area_vectors(mesh, f))
            assert flux == pytest.approx(2.0 * area, rel=1e-12)
        # facets of wall i lie on edge i (distance to the edge's line ~ 0)
        for i in range(k):
            a, b = vertices[i], vertices[(i + 1) % k]
            t = (b - a) / np.linalg.norm(b - a)
            rel = mesh.points[mesh.facets[f"wall{i}"]].reshape(-1, 2) - a
            assert np.abs(rel[:, 0] * t[1] - rel[:, 1] * t[0]).max() < 1e-9
            s = rel @ t
            assert s.min() > -1e-9 and s.max() < np.linalg.norm(b - a) + 1e-9


def test_wall_tags_partition_the_3d_boundary_and_point_outward():
    """Extruded cabin: side walls + floor + ceiling partition the boundary; outward triangles
    (divergence theorem oint x . n dS = 3 |Omega|); floor normals -z, ceiling +z."""
    height = 1.1
    mesh = geo.mesh_extruded_polygon(CABIN[::-1], height, h=0.15)
    k = len(CABIN)
    names = [f"wall{i}" for i in range(k)] + ["floor", "ceiling"]
    assert set(mesh.facets) == set(names) | {"walls"}
    _check_partition(mesh, names)
    f = mesh.facets["walls"]
    flux = np.sum(mesh.points[f].mean(axis=1) * facet_area_vectors(mesh, f))
    assert flux == pytest.approx(3.0 * shoelace(CABIN) * height, rel=1e-12)
    assert np.all(facet_area_vectors(mesh, mesh.facets["floor"])[:, 2] < 0)
    assert np.all(facet_area_vectors(mesh, mesh.facets["ceiling"])[:, 2] > 0)


def test_hxt_mesher_gives_a_valid_room():
    """The faster HXT mesher: same volume, same wall partition, mean edge ~ h."""
    h = 0.2
    mesh = geo.mesh_extruded_polygon(L_SHAPE, 1.5, h=h, mesher="hxt")
    assert mesh.cell_measures.sum() == pytest.approx(4.5, rel=1e-12)
    _check_partition(mesh, [f"wall{i}" for i in range(6)] + ["floor", "ceiling"])
    assert 0.85 * h <= unique_edge_lengths(mesh).mean() <= 1.1 * h
    with pytest.raises(FEMError, match="unknown 3-D mesher"):
        geo.mesh_extruded_polygon(L_SHAPE, 1.5, h=h, mesher="netgen")


def test_wall_names_list_and_groups():
    """A list names each edge (repeated names group edges); a dict groups edge indices."""
    names = ["floor", "front", "step", "step", "back", "roof"]
    mesh = geo.mesh_polygon(L_SHAPE, h=0.2, wall_names=names)
    assert set(mesh.facets) == {"floor", "front", "step", "back", "roof", "walls"}
    _check_partition(mesh, ["floor", "front", "step", "back", "roof"])
    step = mesh.points[mesh.facets["step"]].reshape(-1, 2)
    # edges 2 and 3 are y = 1 (x in [1, 2]) and x = 1 (y in [1, 2])
    assert np.all(np.isclose(step[:, 1], 1.0) | np.isclose(step[:, 0], 1.0))
    groups = {"absorber": [0], "hard": [1, 2, 3, 4, 5]}
    mesh = geo.mesh_extruded_polygon(L_SHAPE, 1.0, h=0.25, wall_names=groups)
    _check_partition(mesh, ["absorber", "hard", "floor", "ceiling"])
    assert np.allclose(mesh.points[mesh.facets["absorber"]][..., 1], 0.0)


@pytest.mark.parametrize("names, match", [
    (["a", "b"], "2 names for 6 edges"),
    ({"a": [0, 1, 2], "b": [3, 4]}, r"edges \[5\] have no wall name"),
    ({"a": [0, 1, 2], "b": [2, 3, 4, 5]}, "edge 2 is in more than one"),
    ({"a": [0, 1, 2, 3, 4, 9]}, "edge indices must be in 0..5"),
    (["walls", "b", "c", "d", "e", "f"], "reserved"),
    ("abc", "one name per edge"),
])
def test_bad_wall_names(names, match):
    with pytest.raises(FEMError, match=match):
        geo.mesh_polygon(L_SHAPE, h=0.2, wall_names=names)
    with pytest.raises(FEMError, match="reserved"):
        geo.mesh_extruded_polygon(L_SHAPE, 1.0, h=0.3, wall_names=["floor"] + list("abcde"))


# --------------------------------------------------------------------------- element size
def test_element_size_rule():
    """h = c / (f_max * elements per wavelength): 343 m/s, 343 Hz, 10 -> 0.1 m."""
    assert geo.element_size(343.0, c=343.0) == pytest.approx(0.1)
    assert geo.element_size(500.0, c=340.0, elements_per_wavelength=6) == pytest.approx(
        340.0 / 3000.0)
    with pytest.raises(FEMError, match="f_max_hz"):
        geo.element_size(0.0)


def test_dispersion_error_matches_1d_p1_dispersion():
    """(k h)^2 / 24 is the leading term of the P1 (consistent mass) 1-D dispersion error:
    omega_h^2 = (6 c^2 / h^2) (1 - cos kh) / (2 + cos kh) (e.g. Ihlenburg 1998, sec. 4.3;
    Thompson & Pinsky 1994)."""
    for n_per_lambda in (10.0, 20.0, 40.0):
        kh = 2 * np.pi / n_per_lambda
        exact = np.sqrt(6 * (1 - np.cos(kh)) / (2 + np.cos(kh))) / kh - 1.0
        est = geo.dispersion_error(C / (100.0 * n_per_lambda), 100.0, C)
        assert est == pytest.approx(exact, rel=3 * kh**2 / 10)


def test_h_is_respected_2d():
    """Triangles: longest edge <= 1.5 h and mean edge ~ h, for h given or chosen from f_max."""
    for vertices, kwargs, h in ((L_SHAPE, {"h": 0.05}, 0.05),
                                (CABIN, {"f_max_hz": 600.0}, C / 6000.0)):
        mesh = geo.mesh_polygon(vertices, **kwargs)
        e = unique_edge_lengths(mesh)
        assert e.max() <= 1.5 * h
        assert 0.85 * h <= e.mean() <= 1.1 * h


def test_h_is_respected_3d():
    """Tetrahedra (gmsh Delaunay): mean edge ~ h, 99 % of edges <= 1.5 h, none above 1.7 h."""
    h = 0.12
    mesh = geo.mesh_extruded_polygon(L_SHAPE, 1.2, h=h)
    e = unique_edge_lengths(mesh)
    assert 0.85 * h <= e.mean() <= 1.1 * h
    assert np.percentile(e, 99) <= 1.5 * h
    assert e.max() <= 1.7 * h


def test_mesh_box_size_and_tags():
    """Structured and gmsh boxes: volume lx ly lz, mean edge <= h, the six axis wall tags."""
    h = 0.5
    for structured in (True, False):
        mesh = geo.mesh_box(4.0, 3.0, 2.5, h=h, structured=structured)
        assert mesh.cell_measures.sum() == pytest.approx(30.0, rel=1e-12)
        e = unique_edge_lengths(mesh)
        assert 0.8 * h <= e.mean() <= 1.05 * h and e.max() <= 1.7 * h
        names = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
        _check_partition(mesh, names)
        for ax, name in itertools.product(range(3), ("min", "max")):
            x = mesh.points[mesh.facets["xyz"[ax] + name]][..., ax]
            assert np.allclose(x, 0.0 if name == "min" else (4.0, 3.0, 2.5)[ax])


def test_collinear_vertex_splits_a_wall():
    """A vertex on a straight wall splits it into two named parts of the right lengths."""
    rect = [[0, 0], [0.5, 0], [1.4, 0], [1.4, 1.17], [0, 1.17]]
    mesh = geo.mesh_polygon(rect, h=0.1, wall_names=["panel", "floor", "right", "top", "left"])
    length = {n: np.linalg.norm(facet_area_vectors(mesh, f), axis=1).sum()
              for n, f in mesh.facets.items()}
    assert length["panel"] == pytest.approx(0.5, rel=1e-12)
    assert length["floor"] == pytest.approx(0.9, rel=1e-12)
    assert length["walls"] == pytest.approx(2 * (1.4 + 1.17), rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.3, 1.0)), min_size=3, max_size=9,
                unique_by=lambda t: round(t[0], 3)))
def test_star_shaped_polygons_are_accepted_and_meshed_exactly(polar):
    """A polygon whose vertices go round a centre by increasing angle is simple: it validates,
    and its mesh area equals the shoelace area."""
    ang = 2 * np.pi * np.sort(np.array([p[0] for p in polar]))
    assume(np.all(np.diff(np.r_[ang, ang[0] + 2 * np.pi]) > 0.05))
    assume(np.all(np.diff(np.r_[ang, ang[0] + 2 * np.pi]) < np.pi - 0.05))
    r = np.array([p[1] for p in polar])
    v = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    geo.validate_polygon(v)
    mesh = geo.mesh_polygon(v, h=0.15)
    assert mesh.cell_measures.sum() == pytest.approx(shoelace(v), rel=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.integers(4, 12), st.data())
def test_any_vertex_swap_of_a_convex_polygon_self_intersects(k, data):
    """Points in convex position form a simple polygon only in their convex (cyclic) order, so
    swapping any two vertices of a regular k-gon (k >= 4) makes two edges cross, except swapping
    opposite corners of a square, which only reverses the order."""
    i = data.draw(st.integers(0, k - 1))
    j = data.draw(st.integers(0, k - 1).filter(lambda x: x != i))
    assume(not (k == 4 and abs(i - j) == 2))
    ang = 2 * np.pi * np.arange(k) / k
    v = np.column_stack([np.cos(ang), np.sin(ang)])
    v[[i, j]] = v[[j, i]]
    with pytest.raises(SelfIntersectionError) as info:
        geo.validate_polygon(v)
    a, b = info.value.edges
    assert 0 <= a < b < k


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("vertices, edges", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], (0, 2)),                     # bow tie: edges cross
    ([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]], (0, 2)),             # vertex 3 touches edge 0
    ([[0, 0], [3, 0], [3, 1], [2, 1], [2, -1], [1, -1], [1, 1], [0, 1]], (0, 3)),
    ([[0, 0], [2, 0], [1, 0], [1, 1]], (0, 1)),                     # folds back on edge 0
])
def test_self_intersecting_polygon_names_the_edges(vertices, edges):
    with pytest.raises(SelfIntersectionError) as info:
        geo.mesh_polygon(vertices, h=0.1)
    assert info.value.edges == edges
    assert f"edge {edges[0]}" in str(info.value) and f"{edges[1]}" in str(info.value)
    assert isinstance(info.value, ValueError)
    with pytest.raises(SelfIntersectionError):
        geo.mesh_extruded_polygon(vertices, 1.0, h=0.1)


@pytest.mark.parametrize("vertices, match", [
    ([[0, 0], [1, 0]], "at least 3 vertices"),
    ([[0, 0], [1, 0], [1, 1], [0, 0]], "do not repeat the first vertex"),
    ([[0, 0], [1, 0], [1, 1], [1, 0], [0, 1]], "vertices 1 and 3 coincide"),
    ([[0, 0], [1, 0], [2, 0]], "zero area"),
    ([[0, 0], [1, np.nan], [1, 1]], "vertex 1 is not finite"),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 0]], r"\(k, 2\)"),
])
def test_bad_polygons(vertices, match):
    with pytest.raises(FEMError, match=match):
        geo.mesh_polygon(vertices, h=0.1)


@pytest.mark.parametrize("height", [0.0, -1.0, np.nan, np.inf, "high"])
def test_bad_height(height):
    with pytest.raises(FEMError, match="height"):
        geo.mesh_extruded_polygon(L_SHAPE, height, h=0.2)


def test_bad_size_arguments():
    with pytest.raises(FEMError, match="give the element size h"):
        geo.mesh_polygon(L_SHAPE)
    with pytest.raises(FEMError, match="h must be finite and > 0"):
        geo.mesh_polygon(L_SHAPE, h=-0.1)
    with pytest.raises(FEMError, match="lz"):
        geo.mesh_box(4.0, 3.0, 0.0, h=0.5)


# --------------------------------------------------------------------------- coarse mesh warning
def test_check_resolution_warns_with_numbers():
    """0.5 m at 200 Hz, c = 343: 343 / (200 * 0.5) = 3.43 elements per wavelength < 10; the fix
    is h <= 343 / 2000 = 0.1715 m, or modes below 343 / (0.5 * 10) = 68.6 Hz."""
    with pytest.warns(CoarseMeshWarning) as rec:
        have = geo.check_resolution(0.5, 200.0, 343.0, 10)
    assert have == pytest.approx(3.43)
    msg = str(rec[0].message)
    for number in ("3.43", "0.1715", "68.6", "200"):
        assert number in msg
    assert issubclass(CoarseMeshWarning, UserWarning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert geo.check_resolution(0.1, 300.0, 343.0, 10) == pytest.approx(343 / 30)


def test_builders_warn_when_h_too_coarse_for_f_max():
    with pytest.warns(CoarseMeshWarning, match="too coarse for 500 Hz"):
        geo.mesh_polygon(L_SHAPE, h=0.2, f_max_hz=500.0)
    with pytest.warns(CoarseMeshWarning):
        geo.mesh_box(4.0, 3.0, 2.5, h=1.0, f_max_hz=100.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        geo.mesh_polygon(L_SHAPE, h=0.05, f_max_hz=500.0)  # 13.7 per wavelength: fine


def test_mesh_file_round_trip_and_warning(tmp_path):
    """A gmsh .msh written by mesh_polygon reads back (Mesh.read) with the same area and wall
    tags; mesh_file warns when its mean edge is too coarse for f_max."""
    path = tmp_path / "cabin.msh"
    mesh = geo.mesh_polygon(CABIN, h=0.1, write=path)
    back = geo.mesh_file(path)
    assert back.n_cells == mesh.n_cells
    assert back.cell_measures.sum() == pytest.approx(shoelace(CABIN), rel=1e-12)
    assert set(back.facets) == set(mesh.facets)
    for name, f in mesh.facets.items():
        assert {tuple(x) for x in np.sort(back.facets[name], axis=1)} == {
            tuple(x) for x in np.sort(f, axis=1)}
    with pytest.warns(CoarseMeshWarning):
        geo.mesh_file(path, f_max_hz=1000.0)
    with pytest.raises(FEMError, match="does not exist"):
        geo.mesh_file(tmp_path / "missing.msh")


def test_running_gmsh_session_is_left_running():
    """A caller's own gmsh session and options survive a meshing call."""
    gmsh.initialize(argv=[], readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("Mesh.MeshSizeMax", 7.0)
        gmsh.model.add("callers_model")
        geo.mesh_polygon(L_SHAPE, h=0.2)
        assert gmsh.isInitialized()
        assert gmsh.option.getNumber("Mesh.MeshSizeMax") == 7.0
        assert "callers_model" in gmsh.model.list()
    finally:
        gmsh.finalize()


# --------------------------------------------------------------------------- FEM on these meshes
def fem_frequencies(mesh, n, c=C):
    """The n lowest non-rigid FEM frequencies (Hz) of a rigid-walled room."""
    fem_mod = pytest.importorskip("acoustics_casadi.fem.model")
    fem = fem_mod.AcousticFEM(mesh, c=c, rho=1.21)
    return np.asarray(room_modes(fem, n).frequencies_hz)


def box_frequencies(lengths, n, c=C):
    """Rigid-walled box: f = c/2 sqrt((l/lx)^2 + (m/ly)^2 + (n/lz)^2) (Kuttruff, Room Acoustics,
    ch. 3), the n lowest non-zero ones."""
    idx = np.array(list(itertools.product(range(10), repeat=len(lengths))))
    f = c / 2 * np.sqrt(((idx / np.asarray(lengths)) ** 2).sum(axis=1))
    return np.sort(f[f > 0])[:n]


@pytest.mark.parametrize("structured", [True, False], ids=["Mesh.box", "gmsh"])
def test_box_default_mesh_first_10_modes_within_1p5_percent(structured):
    """4 x 3 x 2.5 m box, element size from the rule with f_max = the 10th mode (about 110 Hz)
    and the default 10 elements per wavelength: the 10 lowest non-rigid FEM frequencies are
    within 1.5 % of analytic (issue 5's default-mesh target)."""
    exact = box_frequencies((4.0, 3.0, 2.5), 10)
    mesh = geo.mesh_box(4.0, 3.0, 2.5, f_max_hz=exact[-1], structured=structured)
    f = fem_frequencies(mesh, 10)
    err = np.abs(f - exact) / exact
    assert err.max() < 0.015, f"relative errors {np.round(100 * err, 2)} %"
    assert np.all(f >= exact * (1 - 1e-9)), "P1 with consistent mass overestimates frequencies"


@pytest.fixture(scope="module")
def l_shape_sweep():
    """FEM frequencies of the L-shaped room (three unit squares) at h = 0.2, 0.1, 0.05 m and a
    reference at h = 0.0125 m."""
    n = 8
    ref = fem_frequencies(geo.mesh_polygon(L_SHAPE, h=0.0125), n)
    with warnings.catch_warnings():  # the coarsest mesh is meant to under-resolve mode 8
        warnings.simplefilter("ignore", UserWarning)
        runs = np.array([fem_frequencies(geo.mesh_polygon(L_SHAPE, h=h), n)
                         for h in (0.2, 0.1, 0.05)])
    return runs, ref


def test_l_shape_converges_at_second_order(l_shape_sweep):
    """Error against the fine reference falls >= 3.5x per halving of h for the modes with smooth
    shapes (P1 eigenvalue error O(h^2), Strang & Fix, "An Analysis of the Finite Element Method",
    ch. 6). Mode 1 is limited by the 270-degree re-entrant corner: its shape behaves like
    r^(2/3) cos(2 theta / 3) there, so its eigenvalue error is O(h^(4/3)) (ratio 2^(4/3) = 2.5)."""
    runs, ref = l_shape_sweep
    err = np.abs(runs - ref) / ref
    ratio = err[:-1] / err[1:]
    smooth = [1, 2, 3, 4, 6]  # 0-based: modes 2, 3, 4, 5 and 7
    assert np.all(ratio[:, smooth] >= 3.5), np.round(ratio, 2)
    assert np.all((ratio[:, 0] > 2.0) & (ratio[:, 0] < 3.3)), np.round(ratio[:, 0], 2)
    assert np.all(runs >= ref * (1 - 1e-9))


def test_l_shape_exact_modes(l_shape_sweep):
    """cos(pi x) and cos(pi y) satisfy the rigid-wall condition on every edge of the L made of
    unit squares (their normal derivatives vanish at x, y in {0, 1, 2}), so f = c/2 = 171.5 Hz is
    an exact (double) eigenfrequency; the FEM converges to it at second order."""
    runs, ref = l_shape_sweep
    exact = C / 2
    assert np.allclose(ref[2:4], exact, rtol=1e-4)
    err = np.abs(runs[:, 2:4] - exact) / exact
    assert np.all(err[:-1] / err[1:] >= 3.5), np.round(err[:-1] / err[1:], 2)


def test_write_to_a_missing_folder_is_refused_before_meshing(tmp_path):
    with pytest.raises(FEMError, match="does not exist; create it first"):
        geo.mesh_polygon(L_SHAPE, h=0.2, write=tmp_path / "no" / "room.msh")
    assert not (tmp_path / "no").exists()
