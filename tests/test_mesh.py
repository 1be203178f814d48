"""Mesh: structured builders, regions, point location, validation, meshio and gmsh files."""

import meshio
import numpy as np
import pytest

from acoustics_casadi.fem.errors import MeshError
from acoustics_casadi.fem.mesh import Mesh, UnusedNodesWarning


def _facet_measure(mesh, facets):
    X = mesh.points[facets]
    if mesh.dim == 2:
        return np.linalg.norm(X[:, 1] - X[:, 0], axis=1).sum()
    return 0.5 * np.linalg.norm(np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]), axis=1).sum()


def test_paper_rectangle_counts_and_walls():
    """Paper sec. 4.1: 960 linear triangles, 525 nodes (24 x 20 grid, each rectangle split in two)."""
    m = Mesh.rectangle(1.40, 1.17, 24, 20)
    assert (m.n_cells, m.n_nodes, m.dim) == (960, 525, 2)
    assert np.isclose(m.measure, 1.40 * 1.17)
    assert np.all(m.cell_measures > 0)
    for tag, L in (("xmin", 1.17), ("xmax", 1.17), ("ymin", 1.40), ("ymax", 1.40)):
        assert np.isclose(_facet_measure(m, m.facets[tag]), L)
    assert np.isclose(_facet_measure(m, m.facets["walls"]), 2 * (1.40 + 1.17))


def test_box_counts_orientation_and_walls():
    m = Mesh.box(1.0, 0.8, 0.6, 4, 3, 2)
    assert m.n_cells == 6 * 4 * 3 * 2 and m.n_nodes == 5 * 4 * 3
    assert np.all(m.cell_measures > 0)
    assert np.isclose(m.measure, 0.48)
    areas = {"xmin": 0.48, "xmax": 0.48, "ymin": 0.6, "ymax": 0.6, "zmin": 0.8, "zmax": 0.8}
    for tag, A in areas.items():
        assert np.isclose(_facet_measure(m, m.facets[tag]), A), tag
    # conforming: every interior face is shared by exactly two cells -> boundary = 6 walls only
    assert len(m.boundary_facets()) == sum(len(m.facets[t]) for t in areas)


def test_region_box_paper_piston():
    """The primary piston [0, 0.1167] x [0, 0.117] holds the 2 x 2 corner rectangles = 8 triangles."""
    m = Mesh.rectangle(1.40, 1.17, 24, 20)
    idx = m.add_region_box("primary", [[0.0, 0.1167], [0.0, 0.117]])
    assert idx.size == 8
    assert np.isclose(m.cell_measures[idx].sum(), (2 * 1.40 / 24) * (2 * 1.17 / 20))
    with pytest.raises(MeshError, match="no cell centroid"):
        m.add_region_box("tiny", [[0.0, 0.001], [0.0, 0.001]])
    with pytest.raises(MeshError, match="box"):
        m.add_region_box("bad", [[0.0, 1.0]])


@pytest.mark.parametrize("mesh", [Mesh.rectangle(1.0, 0.7, 7, 5), Mesh.box(1.0, 0.7, 0.5, 4, 3, 3)])
def test_locate_reconstructs_points(mesh):
    rng = np.random.default_rng(1)
    pts = rng.uniform(0, 1, size=(200, mesh.dim)) * mesh.points.max(axis=0)
    cell, bary = mesh.locate(pts)
    assert np.all(bary >= -1e-10)
    np.testing.assert_allclose(bary.sum(axis=1), 1.0)
    np.testing.assert_allclose(np.einsum("pa,pad->pd", bary, mesh.points[mesh.cells[cell]]), pts,
                               atol=1e-12)
    with pytest.raises(MeshError, match="outside the mesh"):
        mesh.locate(np.full(mesh.dim, 1.5))


# ----------------------------------------------------------------------------- bad input
def test_inverted_cell_named():
    pts = [[0, 0], [1, 0], [0, 1], [1, 1]]
    with pytest.raises(MeshError, match=r"inverted.*cell 1"):
        Mesh(pts, [[0, 1, 2], [1, 2, 3]])


def test_zero_area_cell_named():
    pts = [[0, 0], [1, 0], [0, 1], [2, 0]]
    with pytest.raises(MeshError, match=r"zero area.*cell 1"):
        Mesh(pts, [[0, 1, 2], [0, 1, 3]])
    with pytest.raises(MeshError, match="repeats a node"):
        Mesh(pts, [[0, 1, 2], [0, 0, 2]])


def test_nan_coordinates():
    with pytest.raises(MeshError, match="NaN"):
        Mesh([[0, 0], [1, np.nan], [0, 1]], [[0, 1, 2]])


def test_no_cells_and_bad_shapes():
    with pytest.raises(MeshError, match="at least one cell"):
        Mesh([[0, 0], [1, 0], [0, 1]], np.zeros((0, 3), int))
    with pytest.raises(MeshError, match="tetrahedra"):
        Mesh(np.eye(3), [[0, 1, 2]])
    with pytest.raises(MeshError, match="outside 0..2"):
        Mesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 3]])


def test_unused_nodes_dropped_with_warning():
    pts = [[0, 0], [5, 5], [1, 0], [0, 1]]
    with pytest.warns(UnusedNodesWarning, match="1 node"):
        m = Mesh(pts, [[0, 2, 3]], facets={"w": [[0, 2]]})
    assert m.n_nodes == 3 and m.cells.tolist() == [[0, 1, 2]]
    assert m.facets["w"].tolist() == [[0, 1]]


def test_facet_not_on_boundary_and_bad_region():
    m = Mesh.rectangle(1, 1, 2, 2)
    with pytest.raises(MeshError, match="not a boundary facet"):
        Mesh(m.points, m.cells, facets={"inner": [[0, 4]]})  # a diagonal inside
    with pytest.raises(MeshError, match="holds no cell"):
        Mesh(m.points, m.cells, regions={"r": []})
    with pytest.raises(MeshError, match="outside"):
        Mesh(m.points, m.cells, regions={"r": [99]})


# ----------------------------------------------------------------------------- files
@pytest.mark.parametrize("ext", [".vtu", ".msh", ".xdmf"])
def test_write_read_round_trip(tmp_path, ext):
    if ext == ".xdmf":
        pytest.importorskip("h5py")
    m = Mesh.box(1.0, 0.7, 0.5, 3, 2, 2)
    m.add_region_box("corner", [[0, 0.4], [0, 0.4], [0, 0.3]])
    path = tmp_path / f"box{ext}"
    m.write(path, point_data={"f": m.points[:, 0]})
    r = Mesh.read(path)
    np.testing.assert_allclose(r.points, m.points)
    assert np.array_equal(r.cells, m.cells)
    if ext == ".msh":
        assert set(m.facets) <= set(r.facets)
        for tag in m.facets:
            assert {tuple(sorted(f)) for f in r.facets[tag]} == {tuple(sorted(f)) for f in m.facets[tag]}
        assert np.array_equal(r.regions["corner"], m.regions["corner"])


def test_read_reorients_negative_cells(tmp_path):
    m = Mesh.rectangle(1, 1, 3, 3)
    flipped = m.cells.copy()
    flipped[::2, [1, 2]] = flipped[::2, [2, 1]]
    pts3 = np.column_stack([m.points, np.zeros(m.n_nodes)])
    meshio.write(tmp_path / "f.vtu", meshio.Mesh(pts3, [("triangle", flipped)]))
    r = Mesh.read(tmp_path / "f.vtu")
    assert r.dim == 2 and np.all(r.cell_measures > 0)
    assert np.isclose(r.measure, 1.0)


def test_read_errors(tmp_path):
    with pytest.raises(MeshError, match="does not exist"):
        Mesh.read(tmp_path / "missing.msh")
    bad = tmp_path / "garbage.msh"
    bad.write_text("this is not a mesh\n")
    with pytest.raises(MeshError, match="garbage.msh"):
        Mesh.read(bad)
    lines = tmp_path / "lines.vtu"
    meshio.write(lines, meshio.Mesh(np.eye(3), [("line", np.array([[0, 1], [1, 2]]))]))
    with pytest.raises(MeshError, match="no triangles or tetrahedra"):
        Mesh.read(lines)


def _gmsh_rectangle(path, lx=1.2, ly=0.8, h=0.2):
    gmsh = pytest.importorskip("gmsh")
    gmsh.initialize(["-noenv"], readConfigFiles=False, interruptible=False)  # keeps SIGINT
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("room")
        occ = gmsh.model.occ
        rect = occ.addRectangle(0, 0, 0, lx, ly)
        occ.synchronize()
        curves = [t for _, t in gmsh.model.getBoundary([(2, rect)], oriented=False)]
        bottom = [c for c in curves if abs(gmsh.model.occ.getCenterOfMass(1, c)[1]) < 1e-9]
        others = [c for c in curves if c not in bottom]
        gmsh.model.addPhysicalGroup(1, bottom, name="floor")
        gmsh.model.addPhysicalGroup(1, others, name="hard")
        gmsh.model.addPhysicalGroup(2, [rect], name="air")
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def test_gmsh_physical_groups_become_named_tags(tmp_path):
    """A .msh written by gmsh's Python API: physical curve groups -> walls, surface -> region."""
    path = tmp_path / "room.msh"
    _gmsh_rectangle(path)
    m = Mesh.read(path)
    assert m.dim == 2 and set(m.facets) == {"floor", "hard"} and set(m.regions) == {"air"}
    assert np.isclose(_facet_measure(m, m.facets["floor"]), 1.2)
    assert np.isclose(_facet_measure(m, m.facets["hard"]), 1.2 + 2 * 0.8)
    assert m.regions["air"].size == m.n_cells
    assert np.isclose(m.measure, 1.2 * 0.8) and np.all(m.cell_measures > 0)


_RANDOM_BYTES = bytes((37 * i + 11) % 256 for i in range(400))  # not UTF-8


@pytest.mark.parametrize("name, content, expect", [
    ("garbage.msh", "this is not a mesh\n", r"could not be parsed as \.msh \(gmsh"),
    ("garbage.vtu", "this is not a mesh\n", r"could not be parsed as \.vtu \(vtu"),
    ("random.msh", _RANDOM_BYTES, r"could not be parsed as \.msh"),
    ("truncated.msh", "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0\n",
     r"could not be parsed as \.msh"),
    ("room.xyz", "1 2 3\n", r"extension '\.xyz' is not a mesh format"),
    ("empty.msh", "", r"is empty"),
])
def test_garbage_files_give_one_clean_line(tmp_path, capfd, name, content, expect):
    """One MeshError naming the file and the fix; meshio prints nothing (it would print to
    stdout and stderr and call sys.exit on its own)."""
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    with pytest.raises(MeshError, match=expect) as err:
        Mesh.read(path)
    msg = str(err.value)
    assert "\n" not in msg and repr(str(path)) in msg
    assert "use a format meshio knows" not in msg
    assert "export" in msg or ".vtu" in msg  # what to do
    out, errout = capfd.readouterr()
    assert out == "" and errout == ""


def test_missing_file_is_a_file_not_found_error(tmp_path):
    from acoustics_casadi.core.errors import AcousticsError
    with pytest.raises(FileNotFoundError) as err:
        Mesh.read(tmp_path / "nope.vtu")
    assert isinstance(err.value, AcousticsError) and "nope.vtu" in str(err.value)


@pytest.mark.parametrize("mesh", [Mesh.rectangle(1.4, 1.17, 7, 5), Mesh.box(1.0, 0.7, 0.5, 3, 2, 2)],
                         ids=["rectangle", "box"])
def test_boundary_facets_point_outward(mesh):
    """Every boundary facet of a convex box is outward: its right-hand normal (2-D: (dy, -dx) of
    the edge a -> b; 3-D: (b - a) x (c - a)) points from the domain centre to the facet."""
    f = mesh.boundary_facets()
    X = mesh.points[f]
    centre = mesh.points.mean(axis=0)
    if mesh.dim == 2:
        e = X[:, 1] - X[:, 0]
        normal = np.column_stack([e[:, 1], -e[:, 0]])
    else:
        normal = np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
    assert np.all(np.einsum("ij,ij->i", normal, X.mean(axis=1) - centre) > 0)
    area = np.linalg.norm(normal, axis=1) / (1 if mesh.dim == 2 else 2)
    lengths = np.ptp(mesh.points, axis=0)
    expected = 2 * lengths.sum() if mesh.dim == 2 else 2 * (lengths[0] * lengths[1] + lengths[1]
                                                           * lengths[2] + lengths[0] * lengths[2])
    assert np.isclose(area.sum(), expected)


@pytest.mark.parametrize("name, match", [
    ("room.xyz", r"extension '\.xyz' is not a mesh format"),
    ("no/such/folder/room.vtu", "does not exist; create it first"),
    ("no/such/folder/room.msh", "does not exist; create it first"),
])
def test_write_errors_are_mesh_errors(tmp_path, name, match):
    from acoustics_casadi.fem.errors import MeshError
    with pytest.raises(MeshError, match=match):
        Mesh.rectangle(1.0, 1.0, 2, 2).write(tmp_path / name)
    assert not (tmp_path / name).exists()


def test_a_folder_is_not_a_mesh_file(tmp_path):
    with pytest.raises(MeshError, match="is a folder"):
        Mesh.read(tmp_path)


def test_facet_keys_beyond_int64_agree_with_the_small_case():
    """With more than ~2 million nodes n^3 overflows int64; the fallback keys must identify the
    same facets (same nodes in any order) as the direct ones."""
    from acoustics_casadi.fem.simplices import boundary_facets, facet_keys, facet_positions
    m = Mesh.box(1.0, 1.0, 1.0, 2, 2, 2)
    bnd = boundary_facets(m.cells)
    shuffled = bnd[::-1][:, [2, 0, 1]]
    small = facet_keys(np.vstack([bnd, shuffled]), m.n_nodes)
    big = facet_keys(np.vstack([bnd, shuffled]), 10 ** 7)
    for keys in (small, big):
        k1, k2 = keys[:len(bnd)], keys[len(bnd):]
        assert np.array_equal(k1, k2[::-1]) and np.unique(k1).size == len(bnd)
    np.testing.assert_array_equal(facet_positions(shuffled, bnd), np.arange(len(bnd))[::-1])
    big = boundary_facets(m.cells + 3_000_000)  # node indices beyond the int64 bound for n^3
    assert {tuple(f) for f in big - 3_000_000} == {tuple(f) for f in bnd}  # and orientation


def test_locate_brute_force_and_tree_agree(monkeypatch, rng):
    """The two search paths of ``Mesh.locate`` (every cell at once on small meshes, a centroid
    tree on large ones) find the same cells and barycentric coordinates, which reproduce the
    points: sum_i lam_i x_i = p."""
    from acoustics_casadi.fem import mesh as mesh_mod

    m = Mesh.box(1.0, 0.8, 0.6, 6, 5, 4)
    pts = rng.uniform([0, 0, 0], [1.0, 0.8, 0.6], size=(40, 3))
    c1, b1 = m.locate(pts)
    monkeypatch.setattr(mesh_mod, "_BRUTE_FORCE_PAIRS", 0)
    m2 = Mesh.box(1.0, 0.8, 0.6, 6, 5, 4)
    c2, b2 = m2.locate(pts)
    assert hasattr(m2, "_tree") and not hasattr(m, "_tree")
    for c, b in ((c1, b1), (c2, b2)):
        assert b.min() >= -1e-10
        np.testing.assert_allclose(np.einsum("pi,pij->pj", b, m.points[m.cells[c]]), pts, atol=1e-12)
    # a point on a shared face may go to either neighbour: compare the interpolated positions
    np.testing.assert_allclose(np.einsum("pi,pij->pj", b1, m.points[m.cells[c1]]),
                               np.einsum("pi,pij->pj", b2, m.points[m.cells[c2]]), atol=1e-12)
