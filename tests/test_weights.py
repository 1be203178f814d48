"""Weighting filters W_a (Chebyshev I high-pass) and W_s (Butterworth low-pass), Eqs. 18-19."""

import control
import numpy as np
import pytest

from acoustics_casadi.synthesis import weights
from acoustics_casadi.synthesis.errors import SynthesisError


def _gain(sys, f_hz):
    return np.abs(np.asarray(sys(2j * np.pi * np.asarray(f_hz, dtype=float)))).ravel()


def _cheb(n, x):
    """Chebyshev polynomial T_n(x) for |x| >= 1 or <= 1 (cosh / cos forms)."""
    x = np.asarray(x, dtype=float)
    return np.where(np.abs(x) <= 1, np.cos(n * np.arccos(np.clip(x, -1, 1))),
                    np.cosh(n * np.arccosh(np.maximum(np.abs(x), 1.0))))


@pytest.mark.parametrize("order,fc,rp", [(3, 380.0, 0.5), (4, 200.0, 1.0), (1, 50.0, 3.0)])
def test_chebyshev_highpass_matches_analytic_magnitude(order, fc, rp):
    """|H(jw)|^2 = 1 / (1 + eps^2 T_n^2(wc / w)), eps^2 = 10^(rp/10) - 1: the Chebyshev type-I
    low-pass magnitude (Williams & Taylor, Electronic Filter Design Handbook, Sec. 2.4) under the
    low-pass -> high-pass map w -> wc / w."""
    W = weights.chebyshev1_highpass(order, fc, rp)
    assert W.nstates == order
    f = np.concatenate([np.geomspace(fc / 20, fc * 20, 200), [fc]])
    eps2 = 10 ** (rp / 10) - 1
    expected = 1 / np.sqrt(1 + eps2 * _cheb(order, fc / f) ** 2)
    np.testing.assert_allclose(_gain(W, f), expected, rtol=1e-9)
    # pass-band edge: gain exactly 10^(-rp/20) at the cut-off
    assert _gain(W, [fc])[0] == pytest.approx(10 ** (-rp / 20), rel=1e-10)
    assert np.all(np.linalg.eigvals(W.A).real < 0)


def test_chebyshev_paper_weight_is_biproper_with_unit_feedthrough():
    """Odd-order Chebyshev I: |H| -> 1 at infinite frequency, so D_a = 1 (D12 full rank)."""
    W = weights.chebyshev1_highpass(3, 380, 0.5)
    assert abs(W.D[0, 0]) == pytest.approx(1.0, rel=1e-12)
    assert _gain(W, [0.0])[0] < 1e-12              # zeros at s = 0


@pytest.mark.parametrize("order,fc", [(2, 500.0), (5, 120.0)])
def test_butterworth_lowpass_matches_analytic_magnitude(order, fc):
    """|H(jw)|^2 = 1 / (1 + (w/wc)^(2n)) (Butterworth 1930; any filter text)."""
    W = weights.butterworth_lowpass(order, fc)
    f = np.geomspace(fc / 100, fc * 30, 300)
    np.testing.assert_allclose(_gain(W, f), 1 / np.sqrt(1 + (f / fc) ** (2 * order)), rtol=1e-9)
    assert W.nstates == order and np.all(W.D == 0)


def test_realisation_is_well_scaled():
    """Entries of A of the order of the cut-off, not wc^n as in a companion form."""
    W = weights.chebyshev1_highpass(3, 380, 0.5)
    assert np.max(np.abs(W.A)) < 10 * 2 * np.pi * 380


def test_from_config_dict_and_object():
    class Cfg:
        kind, order, cutoff_hz, ripple_db = "chebyshev1_highpass", 3, 380.0, 0.5
    a = weights.from_config(Cfg())
    b = weights.from_config({"kind": "butterworth_lowpass", "order": 2, "cutoff_hz": 500.0})
    assert a.nstates == 3 and b.nstates == 2
    with pytest.raises(SynthesisError, match="unknown filter kind"):
        weights.from_config({"kind": "elliptic", "order": 2, "cutoff_hz": 1.0})
    with pytest.raises(SynthesisError, match="ripple_db"):
        weights.from_config({"kind": "chebyshev1_highpass", "order": 3, "cutoff_hz": 380.0})


def test_user_transfer_function_is_accepted():
    s = control.tf("s")
    W = weights.check_weight(10 * (s + 1) / (s + 100), "W_a")
    assert isinstance(W, control.StateSpace)
    assert _gain(W, [1e6])[0] == pytest.approx(10, rel=1e-6)


@pytest.mark.parametrize("bad,match", [
    ("improper", "not proper"),
    ("unstable", "not stable"),
    ("integrator", "not stable"),
    ("nan", "NaN"),
    ("discrete", "discrete-time"),
    ("notasystem", "must be a control.StateSpace"),
])
def test_bad_weights_raise_clear_errors(bad, match):
    s = control.tf("s")
    sys = {
        "improper": (s + 1) ** 2 / (s + 2),
        "unstable": 1 / (s - 1),
        "integrator": 1 / s,
        "nan": control.ss([[np.nan]], [[1.0]], [[1.0]], [[0.0]]),
        "discrete": control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.1),
        "notasystem": np.eye(2),
    }[bad]
    with pytest.raises(SynthesisError, match=match):
        weights.check_weight(sys, "W_s")


@pytest.mark.parametrize("args", [(0, 380, 0.5), (2.5, 380, 0.5), (3, -1, 0.5), (3, 380, 0),
                                  (3, float("nan"), 0.5)])
def test_bad_filter_parameters(args):
    with pytest.raises(SynthesisError):
        weights.chebyshev1_highpass(*args)
