"""State-space plants: modal (Eq. 21, project state) and full FEM (Eq. 13)."""


import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.plant.errors import SignalError
from acoustics_casadi.plant.full import full_plant
from acoustics_casadi.plant.modal import modal_plant

from paper_case import C, RHO, SENSORS, SOURCES, paper_nominal as _paper_nominal  # noqa: F401


def test_modal_plant_names_and_sizes():
    m = _paper_nominal()
    P = modal_plant(m, controls="control", sensors="mic").to_statespace()
    assert P.nstates == 14 and P.ninputs == 1 and P.noutputs == 1 + 14
    assert P.input_labels == ["control"]
    assert P.output_labels == ["mic"] + [f"e{k}" for k in range(14)]
    P2 = modal_plant(m, disturbances="primary", controls="control").to_statespace()
    assert P2.input_labels == ["primary", "control"]
    # no roles given: no inputs (an open room), every microphone of the model a sensor
    P3 = modal_plant(m)
    assert P3.inputs == () and P3.sensors == ("mic",)


def test_modal_plant_pressure_equals_modal_sum():
    """p(jw) / q = rho jw sum_n Psi_n(r) G_n / (omega_n^2 - w^2 + 2j zeta omega_n w)
    (modal expansion of the damped wave equation; Nelson & Elliott, Active Control of Sound,
    Sec. 10.2; the paper's Eq. A.6-A.7 with c_r = rho Psi)."""
    m = _paper_nominal()
    P = modal_plant(m, disturbances="primary", sensors="mic").to_statespace()
    w = 2 * np.pi * np.array([50.0, 121.0, 200.0, 313.0, 600.0])
    H = np.asarray(P(1j * w))[0, 0]
    om, zeta = m.omega, 0.01
    G = m.source_coupling[:, 0]
    psi = m.sensor_shapes[0]
    ref = (RHO * 1j * w[:, None] * psi * G
           / (om ** 2 - w[:, None] ** 2 + 2j * zeta * om * w[:, None])).sum(axis=1)
    np.testing.assert_allclose(H, ref, rtol=1e-10)


def test_energy_channels_square_to_energy():
    """|y_e|^2 = E(x) = rho/2 (xi^T Om^2 xi + xi'^T xi') for any state (Eq. 14-15)."""
    m = _paper_nominal()
    P = modal_plant(m, controls="control", sensors="mic").to_statespace()
    rng = np.random.default_rng(2)
    xi, xid = rng.standard_normal(7), rng.standard_normal(7)
    x = m.state_from_potential(xi, xid)
    ye = P.C[1:] @ x
    E = 0.5 * RHO * (np.sum(m.omega ** 2 * xi ** 2) + np.sum(xid ** 2))
    assert ye @ ye == pytest.approx(E, rel=1e-13)


@pytest.mark.parametrize("kw,match", [({"controls": "loudspeaker"}, "unknown source"),
                                      ({"disturbances": "loudspeaker"}, "unknown source"),
                                      ({"sensors": ["mic", "mic2"]}, "unknown sensor"),
                                      ({"controls": []}, "no source")])
def test_unknown_signal_names(kw, match):
    with pytest.raises(SignalError, match=match):
        modal_plant(_paper_nominal(), **kw)


def test_full_plant_matches_direct_harmonic_solve():
    """Eq. 13 against the harmonic FEM solve (-w^2 M + jw D + K) phi = F q, p = rho jw Cs phi,
    on a small mesh with an absorbing wall (z = 5 rho c on xmax)."""
    mesh = Mesh.rectangle(1.0, 0.8, 10, 8)
    fem = AcousticFEM(mesh, c=C, rho=RHO, walls={"xmax": 5 * RHO * C},
                      sources={"q": [[0.0, 0.2], [0.0, 0.2]]}, sensors={"mic": [0.83, 0.61]})
    full = full_plant(fem)
    P = full.to_statespace()
    for f in (40.0, 173.0, 260.0):
        w = 2 * np.pi * f
        Z = (-w ** 2 * fem.M + 1j * w * fem.D + fem.K).tocsc()
        phi = spla.spsolve(Z, fem.F[:, 0].astype(complex))
        p_ref = RHO * 1j * w * (fem.Cs @ phi)[0]
        p = np.asarray(P(1j * w))[0, 0]
        assert p == pytest.approx(p_ref, rel=1e-8)
    # energy output: C_e^T C_e = R = blkdiag(rho/2 K, rho/2 M), the FEM energy
    # E = rho/2 (phi^T K phi + phi'^T M phi') (Kinsler et al. sec. 5.8), built here from K and M
    R_ref = sp.block_diag([0.5 * RHO * fem.K, 0.5 * RHO * fem.M]).toarray()
    np.testing.assert_allclose(full.R.toarray(), R_ref, atol=1e-12 * np.abs(R_ref).max())
    CtC = (full.Ce.T @ full.Ce).toarray()
    np.testing.assert_allclose(CtC, R_ref, atol=1e-12 * np.abs(R_ref).max())
    # descriptor form: E A = A_d
    np.testing.assert_allclose((full.E_desc @ full.A).toarray(), full.A_desc.toarray(),
                               atol=1e-8 * abs(full.A_desc).max())
    assert full.output_names[0] == "mic" and full.input_names == ["q"]

