"""The shift-invert factorisations of acoustics_casadi.modal.factorize.

Each backend must solve ``(K - sigma M) x = b`` for a 3-D room to round-off (checked by the
residual, independent of the backend), agree on the lowest room modes of a box with the
analytic rigid-wall frequencies ``f = c/2 sqrt((l/Lx)^2 + (m/Ly)^2 + (n/Lz)^2)`` (Kuttruff,
*Room Acoustics*, Eq. 3.14) to the P1 discretisation error, and with each other to 1e-10, and
refuse a shift above the lowest eigenvalue.
"""

import numpy as np
import pytest

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal import eigensolvers as es, factorize as fz
from acoustics_casadi.modal.errors import ModalError

HAVE = fz.available_backends()
BOX = (1.3, 1.0, 0.7)
C = 343.0


@pytest.fixture(scope="module")
def box():
    fem = AcousticFEM(Mesh.box(*BOX, 16, 12, 9), c=C, rho=1.21)
    return fem.K.tocsr(), fem.M.tocsr()


def test_splu_always_available():
    assert "splu" in HAVE
    assert fz.default_backend() in HAVE


@pytest.mark.parametrize("backend", HAVE)
def test_solve_residual(box, backend):
    """A x = b to round-off (normwise backward error), for one vector and a block of three."""
    K, M = box
    A = (K + (2 * np.pi * 100.0) ** 2 * M).tocsr()  # SPD, the scale of a 100 Hz shift
    F = fz.factorize(A, backend)
    assert F.backend == backend and F.n == A.shape[0]
    rng = np.random.default_rng(1)
    b = rng.standard_normal(A.shape[0])
    x = F.solve(b)
    a1 = abs(A).sum(axis=0).max()
    assert np.linalg.norm(A @ x - b) <= 1e-13 * (a1 * np.linalg.norm(x) + np.linalg.norm(b))
    B = rng.standard_normal((A.shape[0], 3))
    X = F.solve(B)
    assert X.shape == B.shape
    assert np.linalg.norm(A @ X - B) <= 1e-13 * (a1 * np.linalg.norm(X) + np.linalg.norm(B))
    assert np.allclose(X[:, 0], F.solve(B[:, 0]), rtol=1e-10, atol=0)


@pytest.mark.parametrize("backend", HAVE)
def test_not_positive_definite_refused(box, backend):
    """A shift above the first room mode makes K - sigma M indefinite: refused, not solved."""
    K, M = box
    lam1 = (2 * np.pi * C / 2 / BOX[0]) ** 2
    with pytest.raises(NumericalError, match="positive definite"):
        fz.factorize((K - 2.0 * lam1 * M).tocsr(), backend)


def test_unknown_backend(box):
    with pytest.raises(ModalError, match="unknown factorisation"):
        fz.factorize(box[0], "umfpack")


@pytest.mark.parametrize("method", [m for m in ("pardiso", "cholmod") if m in HAVE])
def test_eigenvalues_match_splu_and_box(box, method):
    """Same 12 lowest eigenvalues as SuperLU to 1e-10, and near the analytic box modes."""
    K, M = box
    lam, vecs, info = es.lowest_eigenpairs(K, M, 13, method=method, return_info=True)
    ref, _ = es.lowest_eigenpairs(K, M, 13, method="splu")
    assert info["method"] == method
    assert np.max(np.abs(lam[1:] / ref[1:] - 1)) < 1e-10
    assert np.abs(vecs.T @ (M @ vecs) - np.eye(13)).max() < 1e-10
    r = range(4)
    f = sorted(C / 2 * np.sqrt((i / BOX[0]) ** 2 + (j / BOX[1]) ** 2 + (k / BOX[2]) ** 2)
               for i in r for j in r for k in r)[1:13]
    fem_hz = np.sqrt(lam[1:]) / (2 * np.pi)
    assert np.max(np.abs(fem_hz / np.array(f) - 1)) < 0.03


def test_progress_lines_while_iterating(box):
    """The counting operator reports its solves."""
    K, M = box
    F = fz.factorize((K + M).tocsr(), "splu")
    lines = []
    op = fz.shift_invert_operator(F, log=lines.append, every=0.0)
    op.matvec(np.ones(K.shape[0]))
    op.matvec(np.ones(K.shape[0]))
    assert op.solves[0] == 2 and len(lines) == 2 and "2 solves" in lines[1]
