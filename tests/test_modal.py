"""The eigen-solve, rigid-mode handling and the ModeSet."""

import numpy as np
import pytest
import scipy.linalg as sla

from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.modal.eigensolvers import lowest_eigenpairs
from acoustics_casadi.modal.modes import ModeSet
from acoustics_casadi.modal.modes import room_modes, modal_model


def _small():
    rng = np.random.default_rng(3)
    m = Mesh.rectangle(1.1, 0.7, 14, 9)
    pts = m.points.copy()
    inner = np.setdiff1d(np.arange(m.n_nodes), np.unique(m.boundary_facets()))
    pts[inner] += 0.02 * rng.uniform(-1, 1, (inner.size, 2))
    return AcousticFEM(Mesh(pts, m.cells), c=343.0)


def _quiet_modes(fem, n):
    import warnings
    from acoustics_casadi.modal.modes import UnderResolvedModesWarning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnderResolvedModesWarning)
        return room_modes(fem, n)


def test_lowest_eigenpairs_match_dense_generalized_eigh():
    """Shift-invert Lanczos equals LAPACK's dense K v = lam M v (scipy.linalg.eigh)."""
    fem = _small()
    lam, vecs = lowest_eigenpairs(fem.K, fem.M, 8)
    lam_d = sla.eigh(fem.K.toarray(), fem.M.toarray(), eigvals_only=True)[:8]
    np.testing.assert_allclose(lam[1:], lam_d[1:], rtol=1e-9)
    assert abs(lam[0]) < 1e-8 * lam[1]
    np.testing.assert_allclose(vecs.T @ fem.M @ vecs, np.eye(8), atol=1e-10)
    np.testing.assert_allclose(fem.K @ vecs, fem.M @ vecs * lam, atol=1e-7 * lam[-1] * np.abs(fem.M @ vecs).max())


def test_modeset_excludes_rigid_mode():
    fem = _small()
    ms = _quiet_modes(fem, 5)
    assert isinstance(ms, ModeSet) and ms.rigid_mode and ms.n == 5
    assert ms.shapes.shape == (fem.ndof, 5) and np.all(ms.omega > 0)
    np.testing.assert_allclose(ms.frequencies_hz, ms.omega / (2 * np.pi))
    assert np.allclose(ms.rigid_shape, ms.rigid_shape[0])  # constant
    lam_d = sla.eigh(fem.K.toarray(), fem.M.toarray(), eigvals_only=True)[1:6]
    np.testing.assert_allclose(ms.omega ** 2, lam_d, rtol=1e-9)


def test_explicit_sigma_and_errors():
    fem = _small()
    a = room_modes(fem, 4).omega
    b = room_modes(fem, 4, sigma=-1.0).omega
    np.testing.assert_allclose(a, b, rtol=1e-10)
    with pytest.raises(ValueError, match="sigma must be < 0"):
        lowest_eigenpairs(fem.K, fem.M, 3, sigma=10.0)
    with pytest.raises(ValueError, match="at most"):
        room_modes(fem, fem.ndof)
    with pytest.raises(ValueError, match=">= 1"):
        room_modes(fem, 0)


def test_disconnected_mesh_is_an_error():
    """Two separate squares: K has a two-dimensional null space."""
    a = Mesh.rectangle(1, 1, 3, 3)
    pts = np.vstack([a.points, a.points + [2.0, 0.0]])
    cells = np.vstack([a.cells, a.cells + a.n_nodes])
    fem = AcousticFEM(Mesh(pts, cells))
    with pytest.raises(ValueError, match="disconnected"):
        room_modes(fem, 3)


def test_modal_model_without_walls_is_undamped_and_truncates():
    fem = AcousticFEM(Mesh.rectangle(1.4, 1.17, 12, 10), sources={"s": [[0, 0.3], [0, 0.3]]})
    ms = room_modes(fem, 6)
    mm = modal_model(fem, 4, modes=ms)
    assert mm.n_modes == 4 and np.all(mm.damping == 0)
    np.testing.assert_allclose(mm.omega, ms.omega[:4])
    np.testing.assert_allclose(mm.source_coupling[:, 0], ms.shapes[:, :4].T @ fem.F[:, 0])
    z = np.array([0.01, 0.02, 0.03, 0.04])
    np.testing.assert_allclose(np.diag(modal_model(fem, 4, zeta=z, modes=ms).damping), 2 * z * ms.omega[:4])
