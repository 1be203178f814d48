"""Discrete time: ZOH against the matrix exponential, Tustin's prewarping, the bilinear map's
inverse, the loop delay as z^-d states, and route (b)'s optimality on the sampled problem."""

import control
import numpy as np
import pytest

from test_implement_case import FS, paper_continuous, paper_gp, paper_route_a, paper_route_b

from acoustics_casadi.implement import discretise as dis
from acoustics_casadi.implement.errors import ImplementError


def _oscillator(f0=120.0, zeta=0.02):
    w = 2 * np.pi * f0
    A = np.array([[0.0, w], [-w, -2 * zeta * w]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.3]])
    return A, B, C, np.array([[0.2]])


def test_zoh_is_the_exact_sampled_oscillator():
    # x(T) of x' = A x + B u, u = 1 held: closed form of the damped oscillator
    f0, zeta = 120.0, 0.02
    A, B, _, _ = _oscillator(f0, zeta)
    T = 1 / 4000
    Phi, Gam = dis.zoh(A, B, T)
    w = 2 * np.pi * f0
    a, wd = zeta * w, w * np.sqrt(1 - zeta ** 2)
    # A = [[0, w], [-w, -2 a]]: e^{At} = e^{-a t} [cos(wd t) I + sin(wd t)/wd (A + a I)]
    E = np.exp(-a * T) * (np.cos(wd * T) * np.eye(2) + np.sin(wd * T) / wd * (A + a * np.eye(2)))
    np.testing.assert_allclose(Phi, E, rtol=0, atol=1e-14)
    # A invertible: Gamma = A^-1 (e^{AT} - I) B
    np.testing.assert_allclose(Gam, np.linalg.solve(A, (E - np.eye(2)) @ B), rtol=1e-10, atol=0)


def test_tustin_prewarp_is_exact_at_the_prewarp_frequency():
    A, B, C, D = _oscillator()
    T = 1 / 2000
    for fp in (120.0, 400.0):
        Kd = dis.c2d_tustin(control.ss(A, B, C, D), T, prewarp_hz=fp)
        Hd = Kd.response([fp])[0, 0, 0]
        Hc = (C @ np.linalg.solve(2j * np.pi * fp * np.eye(2) - A, B) + D)[0, 0]
        assert abs(Hd - Hc) <= 1e-12 * abs(Hc)
    # without prewarping, the discrete response at f is the continuous one at the warped
    # frequency (2/T) tan(w T / 2)
    Kd = dis.c2d_tustin(control.ss(A, B, C, D), T)
    f = 300.0
    ww = 2 / T * np.tan(np.pi * f * T)
    Hc = (C @ np.linalg.solve(1j * ww * np.eye(2) - A, B) + D)[0, 0]
    assert abs(Kd.response([f])[0, 0, 0] - Hc) <= 1e-12 * abs(Hc)


def test_bilinear_inverse_round_trip():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5)) - 4 * np.eye(5)
    B, C, D = rng.standard_normal((5, 2)), rng.standard_normal((3, 5)), rng.standard_normal((3, 2))
    T = 1e-3
    Kd = dis.c2d_tustin(control.ss(A, B, C, D), T)
    back = dis.d2c_tustin(Kd.A, Kd.B, Kd.C, Kd.D, 2 / T)
    for M, Mb in zip((A, B, C, D), back):
        np.testing.assert_allclose(Mb, M, rtol=1e-9, atol=1e-9)


def _impulse(A, B, C, D, n):
    x, out = B.copy(), [D]
    for _ in range(n - 1):
        out.append(C @ x)
        x = A @ x
    return np.array(out)


@pytest.mark.parametrize("d", [1, 3])
def test_latency_is_a_delay_of_d_samples(d):
    gp = paper_gp()
    A0, B0, C0, D0 = dis.discrete_generalized_plant(gp, FS, 0)
    Ad, Bd, Cd, Dd = dis.discrete_generalized_plant(gp, FS, d)
    assert Ad.shape[0] == A0.shape[0] + d
    ny, nu = gp.ny, gp.nu
    # the sound field's response to the controller output v (y <- v) is delayed by d samples
    h0 = _impulse(A0, B0[:, -nu:], C0[-ny:], D0[-ny:, -nu:], 60)
    hd = _impulse(Ad, Bd[:, -nu:], Cd[-ny:], Dd[-ny:, -nu:], 60)
    np.testing.assert_allclose(hd[:d], 0.0, atol=0)
    np.testing.assert_allclose(hd[d:], h0[:60 - d], rtol=1e-12, atol=1e-12 * np.abs(h0).max())
    # the actuator weight sees v undelayed
    nz1 = gp.partition.z1
    z0 = _impulse(A0, B0[:, -nu:], C0[nz1], D0[nz1, -nu:], 30)
    zd = _impulse(Ad, Bd[:, -nu:], Cd[nz1], Dd[nz1, -nu:], 30)
    np.testing.assert_allclose(zd, z0, rtol=1e-12, atol=1e-15)


def test_pade_delay_in_the_generalized_plant():
    gp = paper_gp()
    tau = 1.5 / FS
    gpd = dis.delayed_generalized_plant(gp, tau, pade_order=3)
    f = np.array([50.0, 120.0, 300.0])
    s = 2j * np.pi * f
    P = control.ss(gp.A, gp.B2, gp.C2, gp.D22)
    Pd = control.ss(gpd.A, gpd.B2, gpd.C2, gpd.D22)
    H, Hd = P(s).ravel(), Pd(s).ravel()
    # a 3rd-order Pade approximant of e^{-s tau} is accurate to ~(w tau)^7 / 10^5 here
    np.testing.assert_allclose(Hd, H * np.exp(-s * tau), rtol=1e-6)


def _discrete_cl_norm(A, B, C, D, K, nw, nz, n=6000):
    B1, B2 = B[:, :nw], B[:, nw:]
    C1, C2 = C[:nz], C[nz:]
    D11, D12, D21 = D[:nz, :nw], D[:nz, nw:], D[nz:, :nw]
    Acl = np.block([[A + B2 @ K.D @ C2, B2 @ K.C], [K.B @ C2, K.A]])
    Bcl = np.vstack([B1 + B2 @ K.D @ D21, K.B @ D21])
    Ccl = np.hstack([C1 + D12 @ K.D @ C2, D12 @ K.C])
    Dcl = D11 + D12 @ K.D @ D21
    lam, V = np.linalg.eig(Acl)
    assert np.max(np.abs(lam)) < 1
    CV, VB = Ccl @ V, np.linalg.solve(V, Bcl)
    th = np.concatenate([np.linspace(1e-4, np.pi, n), np.angle(lam[lam.imag > 0])])
    return max(np.linalg.norm(CV @ (VB / (np.exp(1j * t) - lam)[:, None]) + Dcl, 2) for t in th)


def test_design_discrete_is_optimal_for_the_sampled_plant():
    """Route (b) minimises the H-inf norm of the sampled loop with its delay: its norm is the
    design's gamma (the bilinear map keeps the norm), and below that of the delay-ignorant
    continuous design discretised by Tustin."""
    gp = paper_gp()
    A, B, C, D = dis.discrete_generalized_plant(gp, FS, 1)
    Kb, design = paper_route_b(1)
    nb = _discrete_cl_norm(A, B, C, D, Kb, gp.nw, gp.nz)
    assert abs(nb - design.gamma) <= 2e-3 * design.gamma
    naive = dis.c2d_tustin(paper_continuous().controller, 1 / FS, 121.0)
    assert _discrete_cl_norm(A, B, C, D, naive, gp.nw, gp.nz) > 1.03 * nb
    Ka, _ = paper_route_a(1)
    assert _discrete_cl_norm(A, B, C, D, Ka, gp.nw, gp.nz) >= nb * (1 - 2e-3)


def test_bad_latency_and_method():
    with pytest.raises(ImplementError, match="latency must be >= 0"):
        dis.check_latency(-1)
    with pytest.raises(ImplementError, match="whole number"):
        dis.check_latency(1.5)
    with pytest.raises(ImplementError, match="tustin"):
        dis.discretise_controller(control.ss(*_oscillator()), 1e-3, "euler")
    with pytest.raises(ImplementError, match="Nyquist"):
        dis.c2d_tustin(control.ss(*_oscillator()), 1e-3, prewarp_hz=600.0)
