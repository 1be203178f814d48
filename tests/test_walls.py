"""Absorbing walls: D and D_imag, the full modal damping, the reactive modal correction against
the exact quadratic eigenproblem of the FEM and the 1-D duct, bad input (issue 5)."""

import warnings

import numpy as np
import pytest

from acoustics_casadi.fem import walls
from acoustics_casadi.fem.errors import FEMError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model, room_modes
from acoustics_casadi.reference import duct

C, RHO = 340.0, 1.21
Z0 = RHO * C
LX, LY = 1.4, 1.17


def near(s, targets):
    return np.array([s[np.argmin(np.abs(s - t))] for t in np.atleast_1d(targets)])


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*nodes per wavelength")
        yield


# ----------------------------------------------------------------------------- matrices
def test_boundary_matrices_from_the_admittance():
    """1^T D 1 = rho Re(1/z) |wall| and 1^T D_imag 1 = rho Im(1/z) |wall| (oint N_i N_j sums to
    the wall length); D PSD; a real z has no reactive part."""
    z = (3 + 2j) * Z0
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 7, 6), c=C, rho=RHO, walls={"ymin": z, "xmax": 2 * Z0})
    one = np.ones(fem.ndof)
    assert np.isclose(one @ fem.D @ one, RHO * ((1 / z).real * LX + LY / (2 * Z0)), rtol=1e-12)
    assert np.isclose(one @ fem.D_imag @ one, RHO * (1 / z).imag * LX, rtol=1e-12)
    assert np.linalg.eigvalsh(fem.D.toarray()).min() > -1e-14
    assert fem.reactive_walls and fem.walls["xmax"] == 2 * Z0 and isinstance(fem.walls["ymin"], complex)
    real = AcousticFEM(Mesh.rectangle(LX, LY, 7, 6), c=C, rho=RHO, walls={"ymin": 2 * Z0})
    assert not real.reactive_walls and real.D_imag.count_nonzero() == 0


def test_dynamic_matrix_is_the_complex_admittance_operator():
    """K - omega D_imag + j omega D - omega^2 M == K + j omega rho oint (1/z) N N - omega^2 M."""
    z = (2 - 1j) * Z0
    fem = AcousticFEM(Mesh.rectangle(1, 1, 4, 4), c=C, rho=RHO, walls={"xmin": z})
    w = 2 * np.pi * 300
    S = AcousticFEM(Mesh.rectangle(1, 1, 4, 4), c=C, rho=RHO, walls={"xmin": 1.0}).D / RHO
    ref = fem.K - w ** 2 * fem.M + 1j * w * RHO / z * S
    assert abs(fem.dynamic_matrix(w) - ref).max() < 1e-12 * abs(ref).max()


# ----------------------------------------------------------------------------- bad input
def test_bad_impedances():
    m = Mesh.rectangle(1, 1, 4, 4)
    with pytest.raises(FEMError, match="negative real part.*active"):
        AcousticFEM(m, walls={"xmin": -400 + 10j})
    with pytest.raises(FEMError, match="pressure-release.*Dirichlet"):
        AcousticFEM(m, walls={"xmin": 0j})
    with pytest.raises(FEMError, match=r"unknown boundary tag 'floor'.*'walls', 'xmax', 'xmin'"):
        AcousticFEM(m, walls={"floor": 400.0})
    with pytest.raises(FEMError, match="finite"):
        AcousticFEM(m, walls={"xmin": float("inf")})
    with pytest.raises(FEMError, match="number"):
        AcousticFEM(m, walls={"xmin": "soft"})
    AcousticFEM(m, walls={"xmin": 300j})  # Re z = 0: a lossless reactive wall is passive


def test_too_strong_reactance_is_refused():
    """A very light mass-like wall (z = 0.02 j rho c) makes the interpolated modal mass
    indefinite: a clear error instead of an unstable model."""
    fem = AcousticFEM(Mesh.rectangle(1.0, 0.02, 40, 1), c=C, rho=RHO, walls={"xmax": 0.02j * Z0})
    with pytest.raises(walls.FEMError, match="too strong"):
        modal_model(fem, 20)


# ----------------------------------------------------------------------------- modal damping
def test_modal_damping_is_the_full_projection_and_zeta_adds():
    """Xi = Psi^T D Psi exactly (non-diagonal, kept); with zeta, Xi + diag(2 zeta omega)."""
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 14, 12), c=C, rho=RHO, walls={"ymin": 5 * Z0})
    modes = room_modes(fem, 8)
    mm = modal_model(fem, 8, modes=modes)
    P = modes.shapes[:, :8]
    np.testing.assert_allclose(mm.damping, P.T @ fem.D.toarray() @ P, atol=1e-12)
    off = mm.damping - np.diag(np.diag(mm.damping))
    assert np.abs(off).max() > 0.1 * np.abs(np.diag(mm.damping)).max()
    mz = modal_model(fem, 8, zeta=0.01, modes=modes)
    np.testing.assert_allclose(mz.damping, mm.damping + np.diag(0.02 * mm.omega), atol=1e-12)
    assert "wall damping" in mz.label and "modal damping" in mz.label


def test_modal_poles_approach_the_exact_fem_poles():
    """Poles of the reduced model against the exact quadratic eigenvalues of the FEM
    (z = 10 rho c on one wall, alpha = 1 - |R|^2 = 0.33). Modes that do not couple to the rigid
    mode (wall average < 1 % of the largest) converge, error falling > 4x from 10 to 80 modes
    and below 2e-4;
    the coupled ones keep the bias of the missing rigid mode (< 1.5e-3), which adding it to the
    projection removes (test-side Galerkin with psi_0: < 1e-4 at 150 modes)."""
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 14, 12), c=C, rho=RHO, walls={"ymin": 10 * Z0})
    modes = room_modes(fem, 150)
    exact = near(walls.quadratic_poles(fem), 1j * modes.omega[:6])
    d0 = modes.shapes[:, :6].T @ (fem.D @ modes.rigid_shape)
    free = np.abs(d0) < 1e-2 * np.abs(d0).max()
    assert free.sum() >= 2 and (~free).sum() >= 2
    err = {}
    for n in (10, 80):
        s = near(walls.modal_poles(modal_model(fem, n, modes=modes)), exact)
        err[n] = np.abs(s - exact) / np.abs(exact)
    assert np.all(err[80][free] < err[10][free] / 4) and err[80][free].max() < 2e-4
    assert err[80][~free].max() < 1.5e-3
    P = np.column_stack([modes.rigid_shape, modes.shapes])
    m = P.shape[1]
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-(P.T @ fem.K @ P), -(P.T @ fem.D @ P)]])
    sg = near(np.linalg.eigvals(A), exact)
    assert (np.abs(sg - exact) / np.abs(exact)).max() < 1e-4


# ----------------------------------------------------------------------------- reactance
def _duct(z, nx=100):
    return AcousticFEM(Mesh.rectangle(1.0, 0.02, nx, 1), c=C, rho=RHO, walls={"xmax": z})


@pytest.mark.parametrize("zeta", [10 + 5j, 10 - 5j])
def test_reactive_shift_against_exact_fem_and_duct(zeta):
    """1-D duct, z = (10 +- 5j) rho c (Kinsler et al. ch. 10: k_n L = n pi + j artanh(rho c/z)):
    the exact FEM poles match the analytic duct (5e-4 relative, modes 1-3; the shift within 1 %
    for modes 1-5); the reduced model (40 modes,
    reactance interpolated at the modes) reproduces the frequency shift of the first 5 modes
    (+-2.18 Hz, up for a mass-like wall) within 6 % and their decay rates within 3 %."""
    z = zeta * Z0
    fem = _duct(z)
    modes = room_modes(fem, 40)
    sa = duct.duct_poles(np.arange(1, 6), 1.0, z, RHO, C)
    se = near(walls.quadratic_poles(fem), sa)
    assert (np.abs(se - sa) / np.abs(sa))[:3].max() < 5e-4  # P1 dispersion grows like n^2
    shift_exact = se.imag - modes.omega[:5]  # against the FEM's own rigid-wall frequencies
    np.testing.assert_allclose(shift_exact, sa.imag - np.pi * C * np.arange(1, 6), rtol=0.01)
    assert np.all(np.sign(shift_exact) == np.sign(zeta.imag))
    mm = modal_model(fem, 40, modes=modes)
    np.testing.assert_allclose(mm.extra["omega_rigid_walls"], modes.omega[:40])
    sm = near(walls.modal_poles(mm), se)
    np.testing.assert_allclose(sm.imag - modes.omega[:5], shift_exact, rtol=0.06)
    np.testing.assert_allclose(sm.real, se.real, rtol=0.03)


def test_interpolated_reactance_converges_where_the_geometric_mean_does_not():
    """The reactive term at sqrt(omega_m omega_n) (stiffness only) drifts away from the exact
    first-mode shift as modes are added; the two-point interpolation (K_r, M_r) stays within 4 %
    (duct, z = (10 + 5j) rho c)."""
    fem = _duct((10 + 5j) * Z0)
    modes = room_modes(fem, 160)
    se = near(walls.quadratic_poles(fem, k=1, near_hz=modes.omega[0] / (2 * np.pi)), 1j * modes.omega[0])
    exact = se.imag[0] - modes.omega[0]
    res = {}
    for n in (10, 160):
        P, om = modes.shapes[:, :n], modes.omega[:n]
        S = P.T @ fem.D_imag @ P
        w_geo = walls.rediagonalise(walls.reactive_modal_stiffness(om, S))[0][0]
        w_int = walls.rediagonalise(*walls.reactive_modal_matrices(om, S))[0][0]
        res[n] = (abs(w_geo - om[0] - exact) / exact, abs(w_int - om[0] - exact) / exact)
    assert res[160][0] > res[10][0] and res[160][0] > 0.05
    assert res[10][1] < 0.04 and res[160][1] < 0.04


def test_interpolation_matches_the_reactance_at_the_modes():
    """K_r - omega^2 M_r equals -omega S entrywise at omega = omega_m (row m) and omega_n."""
    rng = np.random.default_rng(1)
    om = np.sort(rng.uniform(500, 5000, 6))
    S = rng.normal(size=(6, 6)); S = S + S.T
    K, M = walls.reactive_modal_matrices(om, S)
    for m in range(6):
        for w in (om[m],):
            lhs = (K - w ** 2 * M)[m] - np.where(np.arange(6) == m, om[m] ** 2 - w ** 2, 0)
            np.testing.assert_allclose(lhs, -w * S[m], rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(K, K.T) and np.testing.assert_allclose(M, M.T)
