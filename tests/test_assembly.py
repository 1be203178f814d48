"""Sparse assembly: patch checks, identities and an independent reference (scikit-fem)."""

import numpy as np
import pytest
import scipy.sparse as sp

from acoustics_casadi.fem.assembly import (SparsityPattern, assemble_facet_mass, assemble_load,
                                       assemble_mass_stiffness, evaluate_mapped, element_coordinates)
from acoustics_casadi.fem.elements import expand_upper, mass_stiffness_kernel
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh

MESHES = {"rect": lambda: Mesh.rectangle(1.3, 0.9, 9, 7), "box": lambda: Mesh.box(1.0, 0.8, 0.6, 4, 3, 3)}


def _perturbed(mesh, seed=0):
    """Same topology, interior nodes moved: an unstructured-looking mesh."""
    rng = np.random.default_rng(seed)
    bnd = np.unique(mesh.boundary_facets())
    pts = mesh.points.copy()
    inner = np.setdiff1d(np.arange(mesh.n_nodes), bnd)
    pts[inner] += 0.15 * mesh.h_max * rng.uniform(-1, 1, size=(inner.size, mesh.dim))
    return Mesh(pts, mesh.cells)


@pytest.fixture(params=list(MESHES))
def mesh(request):
    return _perturbed(MESHES[request.param]())


def test_pattern_scatter_equals_coo_sum(mesh):
    """The precomputed-pattern scatter equals the naive COO sum of full element matrices."""
    X = element_coordinates(mesh.points, mesh.cells)
    Me, Ke, _ = evaluate_mapped(mass_stiffness_kernel(mesh.dim), X)
    k = mesh.dim + 1
    rows = np.repeat(mesh.cells, k, axis=1).ravel()
    cols = np.tile(mesh.cells, (1, k)).ravel()
    p = SparsityPattern(mesh.cells, mesh.n_nodes)
    for vals in (Me, Ke):
        ref = sp.coo_matrix((expand_upper(vals, k).ravel(), (rows, cols)),
                            shape=(mesh.n_nodes,) * 2).tocsr()
        A = p.assemble(vals, mesh.cells)
        assert A.has_sorted_indices
        assert abs(A - ref).max() <= 1e-14 * abs(ref).max()


def test_against_scikit_fem(mesh):
    """Independent reference: scikit-fem's P1 mass and Laplace forms on the same mesh."""
    skfem = pytest.importorskip("skfem")
    from skfem.helpers import dot, grad
    cls, el = (skfem.MeshTri, skfem.ElementTriP1) if mesh.dim == 2 else (skfem.MeshTet, skfem.ElementTetP1)
    basis = skfem.Basis(cls(mesh.points.T, mesh.cells.T), el())
    Ms = skfem.BilinearForm(lambda u, v, w: u * v).assemble(basis)
    Ks = skfem.BilinearForm(lambda u, v, w: dot(grad(u), grad(v))).assemble(basis)
    M0, K, _ = assemble_mass_stiffness(mesh)
    assert abs(M0 - Ms).max() <= 1e-12 * abs(Ms).max()
    assert abs(K - Ks).max() <= 1e-12 * abs(Ks).max()


def test_patch_identities(mesh):
    """K 1 = 0; 1^T M 1 = |Omega| / c^2; x^T K x = |Omega| (int |grad x|^2); linear fields are
    K-harmonic at interior nodes (the P1 patch test); symmetry."""
    c = 343.0
    fem = AcousticFEM(mesh, c=c)
    one = np.ones(fem.ndof)
    vol = mesh.measure
    assert np.abs(fem.K @ one).max() <= 1e-12 * abs(fem.K).max()
    assert np.isclose(one @ fem.M @ one, vol / c ** 2, rtol=1e-12)
    for ax in range(mesh.dim):
        x = mesh.points[:, ax]
        assert np.isclose(x @ fem.K @ x, vol, rtol=1e-12)
    inner = np.setdiff1d(np.arange(fem.ndof), np.unique(mesh.boundary_facets()))
    u = 0.3 + mesh.points @ np.arange(1, mesh.dim + 1)
    assert np.abs((fem.K @ u)[inner]).max() <= 1e-11 * np.abs(u).max() * abs(fem.K).max()
    for A in (fem.M, fem.K):
        assert abs(A - A.T).max() <= 1e-15 * abs(A).max()


def test_definiteness_small_dense():
    """M positive definite; K positive semidefinite with a one-dimensional null space (constants)."""
    for mesh in (_perturbed(Mesh.rectangle(1.0, 0.8, 6, 5)), _perturbed(Mesh.box(1.0, 0.8, 0.6, 3, 3, 2))):
        fem = AcousticFEM(mesh)
        lm = np.linalg.eigvalsh(fem.M.toarray())
        lk = np.linalg.eigvalsh(fem.K.toarray())
        assert lm.min() > 0
        tol = 1e-10 * lk.max()
        assert lk.min() > -tol and np.sum(np.abs(lk) < tol) == 1


def test_facet_mass_and_load():
    """D: 1^T D 1 = rho/z * wall length/area, PSD. F: column sum = source area/volume."""
    m = Mesh.box(1.0, 0.8, 0.6, 4, 3, 3)
    rho, z = 1.21, 415.0
    fem = AcousticFEM(m, rho=rho, walls={"zmin": z, "xmax": 2 * z},
                      sources={"corner": [[0, 0.5], [0, 0.54], [0, 0.4]], "pt": {"point": [0.3, 0.2, 0.1]}})
    one = np.ones(fem.ndof)
    assert np.isclose(one @ fem.D @ one, rho / z * 0.8 + rho / (2 * z) * 0.48, rtol=1e-12)
    assert np.linalg.eigvalsh(fem.D.toarray()).min() > -1e-14
    idx = m.cells_in_box([[0, 0.5], [0, 0.54], [0, 0.4]])
    assert np.isclose(fem.F[:, 0].sum(), m.cell_measures[idx].sum())
    assert np.isclose(fem.F[:, 1].sum(), 1.0) and np.count_nonzero(fem.F[:, 1]) <= 4
    # D lives in the pattern of M and K
    assert np.array_equal(fem.D.indptr, fem.K.indptr) and np.array_equal(fem.D.indices, fem.K.indices)


def test_sensor_rows_interpolate_linear_fields():
    m = _perturbed(Mesh.rectangle(1.4, 1.17, 12, 10))
    r = np.array([[1.3417, 1.1115], [0.2, 0.9], [0.7, 0.585]])
    fem = AcousticFEM(m, sensors={f"s{i}": p for i, p in enumerate(r)})
    u = 2.0 - 0.5 * m.points[:, 0] + 3.0 * m.points[:, 1]
    np.testing.assert_allclose(fem.Cs @ u, 2.0 - 0.5 * r[:, 0] + 3.0 * r[:, 1], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(fem.Cs.sum(axis=1)).ravel(), 1.0)
    assert fem.sensor_names == ("s0", "s1", "s2")


def test_thread_map_equals_serial():
    m = Mesh.box(1, 1, 1, 3, 3, 3)
    Ms, Ks, _ = assemble_mass_stiffness(m)
    Mt, Kt, _ = assemble_mass_stiffness(m, parallelization="thread")
    assert abs(Ms - Mt).max() == 0 and abs(Ks - Kt).max() == 0


def test_load_matches_quadrature_of_constant():
    m = Mesh.rectangle(1, 1, 4, 4)
    f = assemble_load(m, np.arange(m.n_cells))
    assert np.isclose(f.sum(), 1.0)
    M0, _, p = assemble_mass_stiffness(m)
    np.testing.assert_allclose(f, M0 @ np.ones(m.n_nodes), rtol=1e-12)  # int N_i = int N_i * 1
    B = assemble_facet_mass(m, m.facets["xmin"], np.ones(len(m.facets["xmin"])), p)
    assert np.isclose(B.sum(), 1.0)


@pytest.mark.parametrize("n", [300, 16384 + 1000])
def test_compiled_kernel_equals_casadi_vm(n):
    """The code-generated, compiled batch kernel (chunks + padded remainder) equals the SX VM."""
    from acoustics_casadi.fem.assembly import compiled_kernel
    from acoustics_casadi.fem.elements import facet_mass_kernel
    fn = mass_stiffness_kernel(3)
    if compiled_kernel(fn) is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(n)
    X = (np.eye(4, 3, k=-1)[None] + 0.1 * rng.normal(size=(n, 4, 3))).reshape(n, -1)
    for f in (fn, facet_mass_kernel(3)):
        Xf = X[:, :f.size1_in(0)]
        a = evaluate_mapped(f, Xf, backend="vm")
        b = evaluate_mapped(f, Xf, backend="compiled")
        for x, y in zip(a, b):
            np.testing.assert_allclose(y, x, rtol=1e-13, atol=1e-13 * np.abs(x).max())
