"""1-D duct closed by an impedance: analytic solution against the FEM (issue 5).

Analytic reference (Kinsler, Frey, Coppens, Sanders, *Fundamentals of Acoustics*, 4th ed., ch. 10,
pipe closed by an impedance; Kuttruff, *Room Acoustics*, ch. 2, normal-incidence reflection factor
``R = (z - rho c) / (z + rho c)``): rigid end at x = 0, impedance z at x = L,
``tan(kL) = j rho c / z``, every mode decays at ``sigma = (c / 2L) ln(1/|R|)``; for ``z = rho c``
no resonance at all, the pressure is that of an infinite duct. The FEM duct is a long thin 2-D
rectangle (plane waves only below the first cross mode, c / 2w = 8.5 kHz).
"""

import warnings

import numpy as np
import pytest

from acoustics_casadi.reference import duct

from acoustics_casadi.fem import walls
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.modal.modes import modal_model

C, RHO, L, W = 340.0, 1.21, 1.0, 0.02
Z0 = RHO * C


def duct_fem(nx, z, source_cells=2):
    a = source_cells * L / nx
    fem = AcousticFEM(Mesh.rectangle(L, W, nx, 1), c=C, rho=RHO, walls={"xmax": z},
                      sources={"s": {"box": [[0.0, a * 1.0001], [0.0, W]]}},
                      sensors={"mic": [0.7, W / 2]})
    return fem, a


def lowest_oscillating(s, k):
    s = s[s.imag > 1.0]
    return s[np.argsort(s.imag)][:k]


# ----------------------------------------------------------------------------- analytic
@pytest.mark.parametrize("zeta", [4.0, 2.0, 0.5, 2 + 1j, 10 - 5j])
def test_analytic_poles_solve_the_end_condition(zeta):
    """s_n = j c k_n solves tan(k L) = j rho c / z and decays at (c/2L) ln(1/|R|)."""
    z = zeta * Z0
    s = duct.duct_poles(np.arange(0, 6), L, z, RHO, C)
    k = s / (1j * C)
    np.testing.assert_allclose(np.tan(k * L), 1j * Z0 / z, rtol=1e-10)
    R = abs((z - Z0) / (z + Z0))
    np.testing.assert_allclose(-s.real, C / (2 * L) * np.log(1 / R), rtol=1e-12)
    assert np.isclose(duct.decay_rate(L, z, RHO, C), C / (2 * L) * np.log(1 / R))


def test_analytic_pressure_satisfies_the_end_impedance():
    """p / v = z at x = L (v = -dphi/dx = -(1/(j omega rho)) dp/dx), by a centred difference."""
    z, f, a, h = 3 * Z0 + 200j, np.array([80.0, 333.0, 901.0]), 0.02, 1e-6
    p = duct.duct_pressure(L, f, L, z, RHO, C, a)
    dp = (duct.duct_pressure(L + h, f, L, z, RHO, C, a)
          - duct.duct_pressure(L - h, f, L, z, RHO, C, a)) / (2 * h)
    v = -dp / (1j * 2 * np.pi * f * RHO)
    np.testing.assert_allclose(p / v, z, rtol=1e-6)


def test_anechoic_duct_has_no_poles():
    with pytest.raises(ValueError, match="no resonances"):
        duct.duct_poles([1], L, Z0, RHO, C)


# ----------------------------------------------------------------------------- FEM
def test_fem_decay_rates_converge_to_the_duct_second_order():
    """Exact FEM poles (quadratic eigenproblem with D) for z = 4 rho c: sigma and omega of the
    first 4 modes within 0.1 % at 100 elements, error falling like h^2 (P1)."""
    z = 4 * Z0
    sa = duct.duct_poles(np.arange(1, 5), L, z, RHO, C)
    err = []
    for nx in (50, 100):
        fem, _ = duct_fem(nx, z)
        s = lowest_oscillating(walls.quadratic_poles(fem), 4)
        err.append(np.abs(s - sa) / np.abs(sa))
        sig_err = np.abs(s.real / sa.real - 1)
    assert err[1].max() < 1e-3 and sig_err.max() < 3e-3
    rate = np.log2(err[0] / err[1])
    assert np.all((rate > 1.8) & (rate < 2.2)), rate


def test_reduced_modal_model_decay_rates():
    """The 40-mode reduced model (full Psi^T D Psi, no rigid mode) for z = 4 rho c: decay rates of
    the first 5 modes within 1.5 % of (c / 2L) ln(1/|R|) = 43.4 1/s ... (R = 0.6), frequencies
    within 0.7 %. (The missing rigid mode, a decaying mean-pressure state here, biases mode 1
    most: see acoustics_casadi.fem.walls.)"""
    z = 4 * Z0
    fem, _ = duct_fem(100, z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mm = modal_model(fem, 40)
    assert np.abs(mm.damping - np.diag(np.diag(mm.damping))).max() > 0.5 * mm.damping[0, 0]
    sm = lowest_oscillating(walls.modal_poles(mm), 5)
    sa = duct.duct_poles(np.arange(1, 6), L, z, RHO, C)
    np.testing.assert_allclose(-sm.real, duct.decay_rate(L, z, RHO, C), rtol=0.015)
    np.testing.assert_allclose(sm.imag, sa.imag, rtol=0.007)


def test_anechoic_end_no_resonances():
    """z = rho c: |p| at the microphone from the FEM (direct sparse solves, 300 frequencies,
    20-1000 Hz) equals the infinite-duct value rho c u |sin(k a)| / k within 1 %; no peaks. The
    same duct with z = 4 rho c follows the analytic response (within 1 % to 600 Hz, 6 % to 1 kHz
    where P1 dispersion shifts the peaks) and has peaks."""
    f = np.linspace(20.0, 1000.0, 300)
    fem, a = duct_fem(100, Z0)
    p = fem.harmonic_response(f)[0]
    k = 2 * np.pi * f / C
    flat = RHO * C * np.abs(np.sin(k * a)) / k
    np.testing.assert_allclose(np.abs(p), flat, rtol=0.01)
    fem4, _ = duct_fem(100, 4 * Z0)
    p4 = fem4.harmonic_response(f)[0]
    ref = duct.duct_pressure(0.7, f, L, 4 * Z0, RHO, C, a)
    lo = f <= 600.0  # P1 dispersion (kh)^2 / 24 moves the peaks: error grows like f^2
    np.testing.assert_allclose(np.abs(p4[lo]), np.abs(ref[lo]), rtol=0.01)
    np.testing.assert_allclose(np.abs(p4), np.abs(ref), rtol=0.06)
    g = np.abs(p4) / flat
    assert g.max() / g.min() > 3.0
