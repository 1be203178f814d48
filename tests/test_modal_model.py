"""The shared modal state convention x = [Omega xi; xi'] (modal_model.py)."""

import numpy as np
import pytest
import scipy.linalg as sla

from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix


def _model(zeta=0.0, n=4, seed=0):
    rng = np.random.default_rng(seed)
    omega = np.sort(rng.uniform(100, 2000, n))
    return ModalModel(omega=omega, damping=modal_damping_matrix(omega, zeta),
                      source_coupling=rng.normal(size=(n, 2)), source_names=("p", "s"),
                      sensor_shapes=rng.normal(size=(1, n)), sensor_names=("mic",),
                      rho=1.21, c=340.0)


def test_undamped_energy_is_conserved_exactly():
    """With Xi = 0 the state matrix is skew-symmetric, so E = rho/2 |x|^2 is an invariant:
    exp(A t) is orthogonal."""
    m = _model(0.0)
    A, *_ = m.state_matrices()
    assert np.allclose(A, -A.T)
    Phi = sla.expm(A * 0.0137)
    assert np.allclose(Phi.T @ Phi, np.eye(m.n_states), atol=1e-12)


def test_state_space_reproduces_second_order_modal_equations():
    """x = [Omega xi; xi'] turns xi'' + Xi xi' + Omega^2 xi = G u into x' = A x + B u; the
    eigenvalues are -zeta w +- j w sqrt(1 - zeta^2) (e.g. Meirovitch, Fundamentals of Vibrations)."""
    zeta = 0.05
    m = _model(zeta)
    A, B, Cp, Ce = m.state_matrices()
    lam = np.linalg.eigvals(A)
    expected = np.concatenate([-zeta * m.omega + 1j * m.omega * np.sqrt(1 - zeta**2),
                               -zeta * m.omega - 1j * m.omega * np.sqrt(1 - zeta**2)])
    assert np.allclose(np.sort_complex(lam), np.sort_complex(expected), rtol=1e-10)
    # a random state: xi'' from the state equation equals the modal equation
    rng = np.random.default_rng(1)
    xi, xid, u = rng.normal(size=4), rng.normal(size=4), rng.normal(size=2)
    x = m.state_from_potential(xi, xid)
    dx = A @ x + B @ u
    assert np.allclose(dx[:4], m.omega * xid)
    assert np.allclose(dx[4:], -m.omega**2 * xi - m.damping @ xid + m.source_coupling @ u)
    # energy and pressure outputs
    E = 0.5 * m.rho * (np.sum(m.omega**2 * xi**2) + np.sum(xid**2))
    assert np.isclose(np.sum((Ce @ x) ** 2), E) and np.isclose(x @ m.energy_weight() @ x, E)
    assert np.allclose(Cp @ x, m.rho * m.sensor_shapes @ xid)


def test_truncation_and_names():
    m = _model(0.01, n=6)
    t = m.truncated(3)
    assert t.n_modes == 3 and np.allclose(t.omega, m.omega[:3])
    assert m.source_index("s") == 1
    with pytest.raises(KeyError, match="unknown source"):
        m.source_index("nope")
    with pytest.raises(ValueError):
        m.truncated(7)


@pytest.mark.parametrize("kw,match", [
    ({"omega": [0.0, 10.0]}, "> 0"),
    ({"omega": [20.0, 10.0]}, "ascending"),
    ({"damping": np.zeros((3, 3))}, "damping must be"),
    ({"rho": -1.0}, "rho"),
    ({"source_coupling": np.array([[np.nan], [1.0]])}, "NaN"),
])
def test_bad_models_are_refused(kw, match):
    base = dict(omega=[10.0, 20.0], damping=np.zeros((2, 2)), source_coupling=np.ones((2, 1)),
                source_names=("p",), sensor_shapes=np.ones((1, 2)), sensor_names=("m",),
                rho=1.2, c=340.0)
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        ModalModel(**base)


def test_truncation_slices_per_mode_extra():
    m = _model(0.01, n=5)
    m = type(m)(**{**m.__dict__, "extra": {"mode_indices": np.arange(10).reshape(5, 2), "note": "x"}})
    t = m.truncated(2)
    assert t.extra["mode_indices"].shape == (2, 2) and t.extra["note"] == "x"
