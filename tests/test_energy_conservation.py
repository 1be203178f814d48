"""Energy: conserved by the time integration on a rigid room, decaying on every absorbing model,
and the FEM identity dE/dt = -rho phi'^T D phi' (issue 5).

E = rho/2 (phi'^T M phi' + phi^T K phi) for the FEM (rho/2 int |grad phi|^2 + phi_t^2 / c^2, the
acoustic energy, e.g. Kinsler et al., Fundamentals of Acoustics, sec. 5.8) and E = rho/2 |x|^2 in
the modal state x = [Omega xi; xi'] (DESIGN.md).
"""

import warnings

import numpy as np
import pytest

from acoustics_casadi.fem import walls
from acoustics_casadi.analysis.loops import open_loop
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.analysis.timeresponse import impulse_energy, simulate_linear
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.plant.modal import modal_plant

C, RHO, LX, LY = 340.0, 1.21, 1.40, 1.17
Z0 = RHO * C
PISTON = {"box": [[0.0, 2 * LX / 24], [0.0, 2 * LY / 20]]}
MIC = [1.3, 1.1]


def _fem(walls_=None, nx=24, ny=20):
    piston = {"box": [[0.0, 2 * LX / nx], [0.0, 2 * LY / ny]]}
    return AcousticFEM(Mesh.rectangle(LX, LY, nx, ny), c=C, rho=RHO, walls=walls_ or {},
                       sources={"primary": piston}, sensors={"mic": MIC})


# ----------------------------------------------------------------------------- rigid room
@pytest.mark.parametrize("which", ["truth51", "fem7"])
def test_rigid_room_energy_conserved_over_one_second(which):
    """D = 0, no modal damping: CVODES (impulse_energy, Adams-Newton) keeps E(t) = E(0) to 1e-8
    relative over 1 s. It needs reltol = 1e-13 (with the default abstol 1e-13 |x0|): the default
    reltol 1e-10 drifts by ~4e-7 on the 51-mode truth model (up to ~1 kHz, 1000 periods) and
    1e-12 by 5e-8 on the 7-mode FEM model (limited by abstol there)."""
    if which == "truth51":
        m = rectangle_modal_model(LX, LY, C, RHO, 51, 0.0, {"primary": PISTON["box"]}, {"mic": MIC})
    else:
        m = modal_model(_fem(), 7)
        assert np.all(m.damping == 0)
    ol = open_loop(modal_plant(m, disturbances="primary", sensors="mic"))
    r = impulse_energy(ol, duration_s=1.0, n_samples=1001, reltol=1e-13)
    assert np.abs(r.energy / r.energy[0] - 1).max() < 1e-8


# ----------------------------------------------------------------------------- FEM identity
def test_fem_energy_rate_identity():
    """dE/dt = rho phi'^T (M phi'' + K phi) = -rho phi'^T D phi' along the source-free FEM
    (phi'' from the equation of motion), for random states; <= 0 for a passive wall."""
    fem = _fem({"ymin": 3 * Z0, "xmax": (2 + 1j) * Z0}, nx=7, ny=6)
    rng = np.random.default_rng(0)
    phi, v = rng.normal(size=(2, fem.ndof, 5))
    A = walls.fem_state_matrix(fem)
    acc = (A @ np.vstack([phi, v]))[fem.ndof:]
    dE = RHO * (np.sum(v * (fem.M @ acc), 0) + np.sum(v * (fem.K @ phi), 0))
    rate = walls.fem_energy_rate(fem, v)
    np.testing.assert_allclose(dE, rate, rtol=1e-9)
    assert np.all(rate < 0)


def test_fem_energy_balance_in_time():
    """Integrated FEM (84 states, CVODES): E non-increasing, and E(0) - E(T) equals the absorbed
    energy int rho phi'^T D phi' dt (trapezoid on 4001 samples) to 1e-4."""
    fem = _fem({"ymin": 2 * Z0}, nx=7, ny=6)
    n = fem.ndof
    A = walls.fem_state_matrix(fem)
    rng = np.random.default_rng(3)
    x0 = np.concatenate([np.zeros(n), rng.normal(size=n)])
    t = np.linspace(0.0, 0.05, 4001)
    X = simulate_linear(A, x0, t, method="adams-newton", reltol=1e-11)
    E = walls.fem_energy(fem, X[:n], X[n:])
    assert np.all(np.diff(E) <= 1e-9 * E[0])
    absorbed = np.trapezoid(-walls.fem_energy_rate(fem, X[n:]), t)
    assert E[-1] < 0.5 * E[0]
    assert np.isclose(E[0] - E[-1], absorbed, rtol=1e-4)


# ----------------------------------------------------------------------------- absorbing models
ABSORBING = {
    "real wall": ({"ymin": 5 * Z0}, None),
    "mass-like wall": ({"ymin": (5 + 3j) * Z0}, None),
    "spring-like wall": ({"xmax": (5 - 3j) * Z0}, None),
    "walls + zeta": ({"ymin": 8 * Z0, "xmin": (10 + 2j) * Z0}, 0.005),
    "lossless reactive wall + zeta": ({"ymin": 20j * Z0}, 0.01),
}


@pytest.mark.parametrize("name", list(ABSORBING))
def test_energy_decays_on_absorbing_models(name):
    """Reduced models with wall damping (full Xi, reactive correction): dE/dt = rho x^T A x <= 0
    for every state (A + A^T negative semidefinite) and the impulse response's E(t) falls
    monotonically (to the integration tolerance), by > 10 dB in 0.3 s."""
    w, zeta = ABSORBING[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = modal_model(_fem(w), 12, zeta=zeta)
    A = m.state_matrices()[0]
    assert np.linalg.eigvalsh(A + A.T).max() < 1e-9 * np.abs(A).max()
    assert np.linalg.eigvals(A).real.max() < 0
    ol = open_loop(modal_plant(m, disturbances="primary", sensors="mic"))
    r = impulse_energy(ol, duration_s=0.3, n_samples=601, reltol=1e-10)
    assert np.all(np.diff(r.energy) <= 1e-8 * r.energy[0])
    assert r.energy[-1] < 0.1 * r.energy[0]
