"""Generalized plant of Eq. 20 built in CasADi, and the standard H-infinity assumptions."""

import functools

import control
import numpy as np
import pytest

from acoustics_casadi.synthesis import generalized as plant

from acoustics_casadi.synthesis import weights
from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.plant.errors import SignalError
from acoustics_casadi.synthesis.assumptions import _axis_candidates, check_assumptions
from acoustics_casadi.synthesis.generalized import GeneralizedPlant
from acoustics_casadi.synthesis.errors import AssumptionError
from acoustics_casadi.synthesis.errors import SynthesisError

from paper_case import C, RHO, SOURCES, paper_fem  # noqa: F401
from acoustics_casadi.modal.modes import modal_model
WA = weights.chebyshev1_highpass(3, 380.0, 0.5)
WS = weights.butterworth_lowpass(2, 500.0)


def _fem():
    """The paper's FEM with a second microphone in the middle of the room."""
    return paper_fem(extra_sensors=(("mic2", (0.7, 0.6)),))


@functools.lru_cache(maxsize=None)
def _paper_nominal():
    return modal_model(_fem(), 7, zeta=0.01)


def _gp(model, controls, sensors, W_a, W_s, alpha, **kw):
    """The generalized plant of Eq. 20 of ``model`` with ``controls`` and ``sensors``."""
    return plant.generalized_plant(modal_plant(model, controls=controls, sensors=sensors),
                                   (W_a, W_s), alpha, **kw)


def test_paper_plant_order_and_partition():
    """Paper case: 3 (W_a) + 2 * 14 (W_s on each of the 14 energy channels) + 14 = 45 states."""
    gp = _gp(_paper_nominal(), "control", "mic", WA, WS, alpha=0.5)
    assert (gp.nx, gp.nw, gp.nu, gp.nz, gp.ny) == (45, 15, 1, 15, 1)
    assert gp.sys.nstates == 45
    assert gp.sys.input_labels[0] == "w1_mic" and gp.sys.input_labels[-1] == "control"
    assert gp.sys.output_labels[0] == "z1_control" and gp.sys.output_labels[-1] == "mic"
    assert gp.D12[0, 0] == pytest.approx(1.0) and not np.any(gp.D12[1:])
    np.testing.assert_array_equal(gp.D21, np.eye(1, 15))
    assert not np.any(gp.D11) and not np.any(gp.D22)
    assert check_assumptions(gp)


def test_jacobian_blocks_equal_hand_assembled_eq20():
    """A..D from casadi.jacobian equal the block matrices of Eq. 20 assembled by hand."""
    m = _paper_nominal()
    alpha = 0.37
    gp = _gp(m, "control", "mic", WA, WS, alpha=alpha)
    Ap, B, Cp, Ce = m.state_matrices()
    Bp = B[:, [1]]
    Cp = Cp[[0]]
    ne = Ce.shape[0]
    Aa, Ba, Ca, Da = WA.A, WA.B, WA.C, WA.D
    As = np.kron(np.eye(ne), WS.A)
    Bs = np.kron(np.eye(ne), WS.B)
    Cs = np.kron(np.eye(ne), WS.C)
    na, ns, n = 3, As.shape[0], 14
    Z = np.zeros
    A = np.block([[Aa, Z((na, ns)), Z((na, n))],
                  [Z((ns, na)), As, Bs @ Ce],
                  [Z((n, na)), Z((n, ns)), Ap]])
    B1 = np.block([[Z((na, 1)), Z((na, n))], [Z((ns, 1)), Z((ns, n))], [Z((n, 1)), np.eye(n)]])
    B2 = np.vstack([Ba, Z((ns, 1)), Bp])
    C1 = np.block([[Ca, Z((1, ns)), Z((1, n))], [Z((ne, na)), alpha * Cs, Z((ne, n))]])
    D12 = np.vstack([Da, Z((ne, 1))])
    C2 = np.hstack([Z((1, na)), Z((1, ns)), Cp])
    D21 = np.hstack([np.ones((1, 1)), Z((1, n))])
    for got, ref in ((gp.A, A), (gp.B1, B1), (gp.B2, B2), (gp.C1, C1), (gp.D12, D12),
                     (gp.C2, C2), (gp.D21, D21)):
        np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14 * max(1, np.abs(ref).max()))
    np.testing.assert_array_equal(gp.D11, 0)
    np.testing.assert_array_equal(gp.D22, 0)


def test_mimo_two_sensors_two_controls():
    m = _paper_nominal()
    gp = _gp(m, ["control", "primary"], ["mic", "mic2"], WA, WS, alpha=1.0)
    assert (gp.nx, gp.nu, gp.ny, gp.nw, gp.nz) == (2 * 3 + 28 + 14, 2, 2, 16, 16)
    assert check_assumptions(gp)


def test_from_statespace_round_trip():
    gp = _gp(_paper_nominal(), "control", "mic", WA, WS, alpha=0.5)
    gp2 = GeneralizedPlant.from_statespace(gp.sys, nmeas=1, ncon=1)
    for k in ("A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22"):
        np.testing.assert_array_equal(getattr(gp2, k), getattr(gp, k))


@pytest.mark.parametrize("alpha", [0.0, -1.0, float("nan"), float("inf"), "big"])
def test_bad_alpha(alpha):
    with pytest.raises(ValueError, match="alpha"):
        _gp(_paper_nominal(), "control", "mic", WA, WS, alpha=alpha)


def test_unknown_names():
    with pytest.raises(SignalError, match="unknown source 'speaker'"):
        _gp(_paper_nominal(), "speaker", "mic", WA, WS, 0.5)
    with pytest.raises(SignalError, match="unknown sensor"):
        _gp(_paper_nominal(), "control", "ear", WA, WS, 0.5)


def test_bad_weights():
    s = control.tf("s")
    with pytest.raises(SynthesisError, match="not proper"):
        _gp(_paper_nominal(), "control", "mic", s * s / (s + 1), WS, 0.5)
    with pytest.raises(SynthesisError, match="not stable"):
        _gp(_paper_nominal(), "control", "mic", WA, 1 / (s - 10), 0.5)


def test_weights_from_config_sections():
    cfg_a = {"kind": "chebyshev1_highpass", "order": 3, "cutoff_hz": 380.0, "ripple_db": 0.5}
    cfg_s = {"kind": "butterworth_lowpass", "order": 2, "cutoff_hz": 500.0}
    gp = _gp(_paper_nominal(), "control", "mic", cfg_a, cfg_s, 0.5)
    assert gp.nx == 45


def test_too_many_modes_warns():
    """More retained modes than the paper mesh resolves: the FEM warns (P1 needs ~6 nodes per
    wavelength)."""
    with pytest.warns(UserWarning, match="nodes per wavelength"):
        m = modal_model(_fem(), 60, zeta=0.01)
    gp = _gp(m, "control", "mic", WA, WS, 0.5)
    assert gp.nx == 3 + 2 * 120 + 120


# ------------------------------------------------------------------ assumption failures
def _toy(zeta=(0.01, 0.0), g=(1.0, 0.0), psi=(1.0, 1.0)):
    om = np.array([1000.0, 2000.0])
    return ModalModel(omega=om, damping=np.diag(2 * np.asarray(zeta) * om),
                      source_coupling=np.array(g)[:, None], source_names=("control",),
                      sensor_shapes=np.array(psi)[None, :], sensor_names=("mic",), rho=RHO, c=C)


def test_assumption_A1_not_stabilisable():
    gp = _gp(_toy(), "control", "mic", WA, WS, 0.5)
    with pytest.raises(AssumptionError, match=r"\(A1\) \(A, B2\) is not stabilisable"):
        check_assumptions(gp)


def test_assumption_A1_not_detectable():
    gp = _gp(_toy(g=(1.0, 1.0), psi=(1.0, 0.0)), "control", "mic", WA, WS,
                                 0.5)
    with pytest.raises(AssumptionError, match=r"\(A1\) \(C2, A\) is not detectable"):
        check_assumptions(gp)


def test_assumption_A2_strictly_proper_actuator_weight():
    s = control.tf("s")
    gp = _gp(_paper_nominal(), "control", "mic", 1 / (s / 2000 + 1), WS, 0.5)
    with pytest.raises(AssumptionError, match=r"\(A2\) D12"):
        check_assumptions(gp)


def test_assumption_A3_zero_on_axis():
    """W_a and W_s both vanish at s = 0: P12(0) = 0, a zero of P12 on the imaginary axis."""
    s = control.tf("s")
    gp = _gp(_paper_nominal(), "control", "mic", WA,
                                 s / (s + 3000.0), 0.5)
    with pytest.raises(AssumptionError, match=r"\(A3\)"):
        check_assumptions(gp)


def test_assumption_A4_undamped_mode_not_disturbed():
    """An undamped mode that w does not excite (B_w without that mode's states)."""
    m = _toy(g=(1.0, 1.0))
    Bw = np.eye(4)[:, [0, 2]]
    gp = _gp(m, "control", "mic", WA, WS, 0.5, Bw=Bw)
    with pytest.raises(AssumptionError, match=r"\(A4\)"):
        check_assumptions(gp)


def test_assumption_A1_with_given_eigenvalues_and_bad_count():
    """Precomputed eigenvalues of A (as hinf_synthesis passes them) give the same verdict; a
    wrong count is refused."""
    gp = _gp(_toy(), "control", "mic", WA, WS, 0.5)
    with pytest.raises(AssumptionError, match=r"\(A1\) \(A, B2\) is not stabilisable"):
        check_assumptions(gp, eigenvalues=np.linalg.eigvals(gp.A))
    with pytest.raises(ValueError, match="eigenvalues"):
        check_assumptions(gp, eigenvalues=np.zeros(3))


def test_axis_candidates_merge_conjugates_and_duplicates():
    """Candidates near the axis are projected onto it; the rank of a real pencil at -jw equals
    that at jw (complex conjugate), so a conjugate pair and a split double root at 0 give one
    test point each; well-damped eigenvalues give none."""
    ev = np.array([-1e-6 + 2.0j, -1e-6 - 2.0j, 3e-9, -3e-9, 1e-14, -0.5 + 1.0j])
    got = _axis_candidates(ev)
    assert got == [0j, 2.0j]
