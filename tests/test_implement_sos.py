"""The SOS cascade: zeros and poles from the state space, the cascade equal to the state space,
float32 against float64, and the time-domain filter."""

import control
import numpy as np
import pytest
import scipy.signal as sig

from test_implement_case import FS, paper_order16_tustin, simulate_ss

from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.sos import check_sos, sos_filter, sos_response, ss_to_sos, zeros_poles



def _sorted_roots(r):
    """Roots in a rounding-proof order: by real part rounded to 1e-6, then imaginary part
    (``np.sort_complex`` orders a conjugate pair by real parts equal to the last digit)."""
    r = np.asarray(r, dtype=complex)
    return r[np.lexsort((r.imag, np.round(r.real, 6)))]


@pytest.mark.parametrize("rel_degree", [0, 1, 2])
def test_cascade_of_a_known_zpk(rel_degree):
    """A discrete system built from known zeros and poles (with ``rel_degree`` zeros at infinity):
    the cascade has exactly those zeros and poles and the same complex response (phase too)."""
    poles = np.array([0.95 * np.exp(1j * 0.2), 0.95 * np.exp(-1j * 0.2), 0.9 * np.exp(1j * 0.7),
                      0.9 * np.exp(-1j * 0.7), 0.5, -0.3])
    zeros = np.array([0.8 * np.exp(1j * 0.4), 0.8 * np.exp(-1j * 0.4), 0.2, -0.9, 0.6, 0.1])
    zeros = zeros[:6 - rel_degree]
    b, a = sig.zpk2tf(zeros, poles, 2.5)
    b = np.concatenate([np.zeros(rel_degree), b])        # H(z) = 2.5 prod(z - z_i) / prod(z - p_j)
    s = control.ss(control.tf(b, a, 1.0))
    K = DiscreteSystem(s.A, s.B, s.C, s.D, 1 / FS)
    z, p = zeros_poles(K)
    np.testing.assert_allclose(_sorted_roots(z), _sorted_roots(zeros), atol=1e-8)
    np.testing.assert_allclose(_sorted_roots(p), _sorted_roots(poles), atol=1e-10)
    sos = ss_to_sos(K)
    f = np.linspace(0, FS / 2, 301)
    H = np.polyval(b, np.exp(2j * np.pi * f / FS)) / np.polyval(a, np.exp(2j * np.pi * f / FS))
    np.testing.assert_allclose(sos_response(sos, f, FS), H, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sos[:, 3], 1.0)


def test_paper_controller_order16_cascade():
    K = paper_order16_tustin()
    sos = ss_to_sos(K)
    assert sos.shape == (8, 6)
    chk = check_sos(K, sos)
    # equal to the state space within 0.1 dB wherever the gain is within 60 dB of its peak
    assert chk.max_dev_ss_db < 0.1
    # float32 coefficients within 0.1 dB of float64 over 0 .. fs/2, poles still inside
    assert chk.max_dev_float32_db < 0.1
    assert chk.max_pole_radius_float32 < 1 and chk.stable_float32
    # the pole radii are the state space's
    np.testing.assert_allclose(chk.max_pole_radius_float64, np.abs(np.linalg.eigvals(K.A)).max(),
                               rtol=1e-10)


def test_polynomial_route_is_worse():
    """Going through the 16th-order polynomial coefficients (control.ss -> tf) and back loses
    accuracy that the state-space route keeps: the polynomial route's error is round-off amplified
    by the conditioning of a 16th-order polynomial, so its size follows the last digits of the
    design (measured between 0.08 and 1.1 dB in different runs), against < 1e-6 dB here."""
    K = paper_order16_tustin()
    tf = control.tf(control.ss(K.A, K.B, K.C, K.D, K.dt))
    sos_poly = sig.tf2sos(tf.num[0][0], tf.den[0][0])
    sos = ss_to_sos(K)
    f = np.linspace(1, FS / 2 - 1, 4000)
    H = np.abs(K.response(f)[0, 0])
    keep = H >= H.max() * 1e-3

    def dev(s):
        return np.max(np.abs(20 * np.log10(np.abs(sos_response(s, f, FS))[keep] / H[keep])))
    assert dev(sos) < 1e-6
    assert dev(sos_poly) > 0.01          # measured: 0.08 .. 1.1 dB
    assert dev(sos_poly) > 1e4 * max(dev(sos), 1e-9)


def test_filter_in_time_equals_state_space():
    K = paper_order16_tustin()
    sos = ss_to_sos(K)
    x = np.random.default_rng(0).standard_normal(3000)
    y = simulate_ss(K, x)
    scale = np.abs(y).max()
    assert np.abs(sos_filter(sos, x) - y).max() <= 1e-9 * scale
    y32 = sos_filter(sos, x, np.float32)
    assert y32.dtype == np.float32
    assert np.abs(y32 - y).max() <= 1e-4 * scale
