"""AcousticFEM: room modes against analytic values, convergence, damping, sources, bad input.

Analytic frequencies of a rigid-walled rectangle/box: f = (c/2) sqrt((nx/lx)^2 + (ny/ly)^2
(+ (nz/lz)^2)) (Kuttruff, Room Acoustics, 5th ed., Eq. 3.16; the paper's Eq. A.5), with shapes
psi = cos(nx pi x/lx) cos(ny pi y/ly) ... (Eq. A.2).
"""

from pathlib import Path

import numpy as np
import pytest

from acoustics_casadi.fem.errors import FEMError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model, room_modes

ROOT = Path(__file__).resolve().parents[1]
C, RHO, LX, LY = 340.0, 1.21, 1.40, 1.17


def analytic(lengths, c, n, with_index=False):
    rng = range(12)
    grids = np.meshgrid(*[rng] * len(lengths), indexing="ij")
    idx = np.column_stack([g.ravel() for g in grids])
    f = c / 2 * np.sqrt(((idx / np.asarray(lengths)) ** 2).sum(axis=1))
    order = np.argsort(f, kind="stable")[1:n + 1]  # drop (0, 0): the rigid mode
    return (f[order], idx[order]) if with_index else f[order]


def test_paper_mesh_first_seven_within_one_percent():
    """Paper sec. 4.1: 1.40 x 1.17 m, 24 x 20 mesh, 7th mode about 316 Hz; P1 within 1 %."""
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 24, 20), c=C, rho=RHO)
    modes = room_modes(fem, 7)
    fa = analytic((LX, LY), C, 7)
    rel = modes.frequencies_hz / fa - 1
    assert np.all(np.abs(rel) < 0.01), rel
    assert np.all(rel > 0)  # consistent-mass P1 overestimates eigenvalues (Rayleigh-Ritz bound)
    assert modes.rigid_mode and 310 < modes.frequencies_hz[-1] < 320


def _errors(fem, lengths, n):
    return np.abs(room_modes(fem, n).frequencies_hz / analytic(lengths, fem.c, n) - 1)


def test_second_order_convergence_2d():
    """Eigenvalue error of P1 is O(h^2) (Strang & Fix, An Analysis of the FEM, ch. 6)."""
    L = (LX, LY)
    e = [_errors(AcousticFEM(Mesh.rectangle(*L, 6 * k, 5 * k), c=C), L, 4) for k in (2, 4, 8)]
    r1, r2 = e[0] / e[1], e[1] / e[2]
    assert np.all(r1 >= 3.5) and np.all(r2 >= 3.5), (r1, r2)


@pytest.mark.filterwarnings("ignore::acoustics_casadi.modal.modes.UnderResolvedModesWarning")
def test_second_order_convergence_3d():
    """Same in 3-D on structured tetrahedra (the coarsest 5 x 4 x 3 mesh is under-resolved on
    purpose: the ratio must hold from there on)."""
    L = (1.0, 0.8, 0.6)
    e = [_errors(AcousticFEM(Mesh.box(*L, 5 * k, 4 * k, 3 * k), c=C), L, 3) for k in (1, 2, 4)]
    r1, r2 = e[0] / e[1], e[1] / e[2]
    assert np.all(r1 >= 3.5) and np.all(r2 >= 3.5), (r1, r2)


def test_modes_are_mass_normalised_and_stiffness_orthogonal():
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 12, 10), c=C)
    m = room_modes(fem, 6)
    P = m.shapes
    np.testing.assert_allclose(P.T @ fem.M @ P, np.eye(6), atol=1e-10)
    np.testing.assert_allclose(P.T @ fem.K @ P, np.diag(m.omega ** 2), atol=1e-8 * m.omega[-1] ** 2)
    # rigid mode: constant, (1/c^2) int psi^2 = 1 -> psi = c / sqrt(area)
    np.testing.assert_allclose(np.abs(m.rigid_shape), C / np.sqrt(LX * LY), rtol=1e-8)


def test_modal_model_against_analytic_shapes():
    """Mass-normalised analytic shape Psi_n = (c / sqrt(V)) eps_n cos(...) (Eq. A.2-A.3, eps = sqrt 2
    per nonzero index): the FEM sensor shape and source coupling of mode 1 (1, 0) agree to 2 %."""
    mic, box = [1.3417, 1.1115], [[0.0, 0.1167], [0.0, 0.117]]
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 24, 20), c=C, rho=RHO, sources={"p": box},
                      sensors={"mic": mic})
    mm = modal_model(fem, 7, zeta=0.01)
    V = LX * LY
    psi = lambda x, y: C / np.sqrt(V) * np.sqrt(2) * np.cos(np.pi * x / LX)
    s = np.sign(mm.sensor_shapes[0, 0] / psi(*mic))
    assert np.isclose(s * mm.sensor_shapes[0, 0], psi(*mic), rtol=0.02)
    # int over the piston area of the exact piston (2 x 2 cells): [0, 2 dx] x [0, 2 dy]
    x1, y1 = 2 * LX / 24, 2 * LY / 20
    g = C / np.sqrt(V) * np.sqrt(2) * LX / np.pi * np.sin(np.pi * x1 / LX) * y1
    assert np.isclose(s * mm.source_coupling[0, 0], g, rtol=0.02)
    np.testing.assert_allclose(mm.damping, np.diag(2 * 0.01 * mm.omega))
    assert mm.source_names == ("p",) and mm.sensor_names == ("mic",) and "FEM P1" in mm.label


def test_wall_damping_projection_and_decay():
    """D = rho oint N N / z is PSD; Psi^T D Psi is symmetric PSD; for a weakly absorbing floor the
    modal damping of mode (0, 1) matches the perturbation estimate 2 zeta omega = Psi^T D Psi =
    rho c^2 (2 / (V z)) * lx (Kuttruff ch. 3: absorption of a mode by one wall)."""
    z = 5000.0
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 28, 24), c=C, rho=RHO, walls={"ymin": z})
    mm = modal_model(fem, 3)
    assert np.allclose(mm.damping, mm.damping.T)
    assert np.linalg.eigvalsh(mm.damping).min() > -1e-12
    # mode 2 is (0, 1): Psi = (c/sqrt V) sqrt2 cos(pi y/ly); on y = 0 Psi^2 = 2 c^2 / V
    expect = RHO / z * 2 * C ** 2 / (LX * LY) * LX
    assert np.isclose(mm.damping[1, 1], expect, rtol=0.01)


def test_build_fem_paper_model():
    from acoustics_casadi.config import load_model
    from acoustics_casadi.run.build import build_fem
    fem = build_fem(load_model(ROOT / "models" / "paper2d.toml"))
    assert fem.ndof == 525 and fem.source_names == ("primary", "control")
    assert fem.F.shape == (525, 2) and fem.Cs.shape == (1, 525)
    np.testing.assert_allclose(fem.F.sum(axis=0), (2 * LX / 24) * (2 * LY / 20))


def test_underresolved_modes_warn():
    """51 modes (51st near 995 Hz, paper sec. 4.1) are not resolved by the 24 x 20 mesh."""
    from acoustics_casadi.modal.modes import UnderResolvedModesWarning
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 24, 20), c=C)
    with pytest.warns(UnderResolvedModesWarning, match="nodes per wavelength"):
        room_modes(fem, 51)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw", [{"c": 0}, {"c": -340}, {"rho": 0}, {"rho": float("nan")}, {"c": "fast"}])
def test_bad_medium(kw):
    with pytest.raises(FEMError, match="c|rho"):
        AcousticFEM(Mesh.rectangle(1, 1, 2, 2), **kw)


def test_bad_tags_regions_sources_sensors():
    m = Mesh.rectangle(1, 1, 4, 4)
    with pytest.raises(FEMError, match="unknown boundary tag 'ceiling'"):
        AcousticFEM(m, walls={"ceiling": 400.0})
    with pytest.raises(FEMError, match="> 0"):
        AcousticFEM(m, walls={"xmin": -1.0})
    with pytest.raises(FEMError, match="Dirichlet"):  # complex z is supported since issue 5
        AcousticFEM(m, walls={"xmin": 0.0})
    with pytest.raises(FEMError, match="unknown region 'piston'"):
        AcousticFEM(m, sources={"s": "piston"})
    with pytest.raises(FEMError, match="no cell centroid"):
        AcousticFEM(m, sources={"s": [[0, 0.01], [0, 0.01]]})
    with pytest.raises(FEMError, match="sensor 'mic'.*outside"):
        AcousticFEM(m, sensors={"ok": [0.5, 0.5], "mic": [1.5, 0.5]})
    with pytest.raises(FEMError, match="source 'pt'.*outside"):
        AcousticFEM(m, sources={"pt": {"point": [0.5, -0.1]}})


def test_source_box_outside_the_room_is_named_as_such():
    mesh = Mesh.rectangle(1.0, 0.8, 5, 4)
    with pytest.raises(FEMError, match="lies outside the room"):
        AcousticFEM(mesh, sources={"s": [[2.0, 2.2], [0.0, 0.1]]})
    with pytest.raises(FEMError, match="no cell centroid"):
        AcousticFEM(mesh, sources={"s": [[0.0, 0.01], [0.0, 0.01]]})
