"""Total acoustic energy as a CasADi expression (Eq. 14), R, C_e and Eq. 16."""


import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.plant import energy
from acoustics_casadi.plant.errors import PlantError

from paper_case import C, RHO, SENSORS, SOURCES, paper_fem as _paper_fem, paper_nominal as _paper_nominal  # noqa: F401,E501


def test_modal_energy_weight_is_rho_over_two_identity():
    """Eq. A.8 (E = rho V/(2c^2) (eta^T Om^2 eta + eta'^T eta')) with the mass-normalised shapes
    Psi = (c/sqrt V) psi, i.e. xi = sqrt(V)/c eta, becomes E = rho/2 |[Om xi; xi']|^2."""
    m = _paper_nominal()
    E, x = energy.energy_expression(m)
    R = energy.energy_weight(E, x, sparse=False)
    np.testing.assert_allclose(R, 0.5 * RHO * np.eye(14), rtol=1e-14, atol=1e-14)
    Ce = energy.energy_factor(R)
    np.testing.assert_allclose(Ce, np.sqrt(RHO / 2) * np.eye(14), rtol=1e-14)


def test_fem_energy_weight_is_blockdiag_K_M():
    """Eq. 14: R = blkdiag(rho/2 K, rho/2 M) for the FEM state [phi; phi']."""
    fem = AcousticFEM(Mesh.rectangle(1.0, 0.8, 6, 5), c=C, rho=RHO)
    E, x = energy.energy_expression(fem)
    R = energy.energy_weight(E, x, sparse=True)
    assert sp.issparse(R)
    ref = sp.block_diag([0.5 * RHO * fem.K, 0.5 * RHO * fem.M])
    assert abs(R - ref).max() <= 1e-12 * abs(ref).max()


@pytest.mark.parametrize("mesh", [Mesh.rectangle(1.0, 0.8, 6, 5), Mesh.box(1.0, 0.8, 0.6, 3, 2, 2)],
                         ids=["2d", "3d"])
def test_element_factor_is_exact(mesh):
    """The per-element factor reproduces blkdiag(rho/2 K, rho/2 M) to round-off (P1 element
    matrices: K_e = V_e G^T G, M_e = V_e/(c^2 (d+1)(d+2)) (I + 11^T); Zienkiewicz & Taylor)."""
    fem = AcousticFEM(mesh, c=C, rho=RHO)
    Ce = energy.element_energy_factor(fem)
    R = (Ce.T @ Ce).toarray()
    ref = sp.block_diag([0.5 * RHO * fem.K, 0.5 * RHO * fem.M]).toarray()
    np.testing.assert_allclose(R, ref, atol=1e-12 * np.abs(ref).max())


def test_semidefinite_factor_drops_rigid_mode():
    """K 1 = 0 (rigid mode, no potential energy): R has rank 2 ndof - 1 and C_e^T C_e = R."""
    fem = AcousticFEM(Mesh.rectangle(1.0, 0.8, 6, 5), c=C, rho=RHO)
    E, x = energy.energy_expression(fem)
    R = energy.energy_weight(E, x, sparse=True)
    Ce = energy.energy_factor(R)
    n = fem.K.shape[0]
    assert Ce.shape == (2 * n - 1, 2 * n)
    np.testing.assert_allclose(Ce.T @ Ce, R.toarray(), atol=1e-10 * abs(R).max())


def test_factor_of_random_semidefinite_matrix():
    rng = np.random.default_rng(0)
    L = rng.standard_normal((9, 5))
    R = L @ L.T
    Ce = energy.energy_factor(R)
    assert Ce.shape == (5, 9)
    np.testing.assert_allclose(Ce.T @ Ce, R, atol=1e-12 * np.abs(R).max())


@pytest.mark.parametrize("R,match", [
    (np.diag([1.0, -1.0]), "negative"),
    (np.array([[1.0, 2.0], [0.0, 1.0]]), "not symmetric"),
    (np.array([[1.0, 2.0], [2.0, 1.0]]), "semidefinite"),
    (np.zeros((3, 3)), "zero"),
])
def test_bad_energy_weights(R, match):
    with pytest.raises(PlantError, match=match):
        energy.energy_factor(R)


def test_eq16_energy_identity_random_initial_state():
    """Eq. 16: ||y_e||_2^2 = int_0^inf E dt. Left: Lyapunov Gramian of (A, C_e),
    A^T W + W A + C_e^T C_e = 0, ||y_e||^2 = x0^T W x0. Right: the CasADi expression E(x)
    integrated along the free response by CVODES (quadrature) to T = 2 s, plus the Gramian tail
    x(T)^T W x(T) (< 1e-12 of the total)."""
    m = _paper_nominal()
    A, _, _, Ce = m.state_matrices()
    E, x = energy.energy_expression(m)
    R = energy.energy_weight(E, x, sparse=False)
    Ce = energy.energy_factor(R)
    W = sla.solve_continuous_lyapunov(A.T, -Ce.T @ Ce)
    x0 = np.random.default_rng(1).standard_normal(A.shape[0])
    lhs = x0 @ W @ x0
    T = 2.0
    F = ca.integrator("F", "cvodes", {"x": x, "ode": ca.mtimes(ca.DM(A), x), "quad": E}, 0.0, T,
                      {"abstol": 1e-14, "reltol": 1e-12, "max_num_steps": 200000})
    res = F(x0=x0)
    xT = np.asarray(res["xf"]).ravel()
    rhs = float(res["qf"]) + xT @ W @ xT
    assert (xT @ W @ xT) < 1e-12 * lhs
    assert rhs == pytest.approx(lhs, rel=1e-6)


def test_energy_expression_needs_inputs():
    with pytest.raises(PlantError):
        energy.energy_expression()
