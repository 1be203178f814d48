"""The largest increase in every band (analysis/metrics.py) on spectra whose answer is known."""

import numpy as np
import pytest

from acoustics_casadi.analysis.metrics import (DEPRECATED_ALIASES, frequency_bands, increase_metrics,
                                               largest_increase, with_deprecated_aliases)
from acoustics_casadi.analysis.spectra import band_metrics

F = np.linspace(0.0, 1000.0, 4001)                 # 0.25 Hz grid
TRUTH = np.array([100.0, 150, 200, 250, 300, 350, 400, 450, 500])   # modes 1..9, mode 8 at 450 Hz


def _bump(f0, height, width=5.0):
    """A Gaussian bump of ``height`` dB at ``f0`` Hz."""
    return height * np.exp(-0.5 * ((F - f0) / width) ** 2)


def test_three_bumps_each_band_finds_its_own():
    open_db = -40.0 + 0.01 * F                       # any open spectrum: only the difference counts
    closed = open_db + _bump(80.0, 2.0) + _bump(300.0, 5.0) + _bump(700.0, 1.0) - 3.0 * (
        (F > 110) & (F < 130))
    m = increase_metrics(F, open_db, closed, TRUTH)
    assert m.max_increase_db_any == pytest.approx(5.0, abs=1e-12)
    assert m.max_increase_hz_any == pytest.approx(300.0)
    assert m.max_increase_db_below_mode1 == pytest.approx(2.0, abs=1e-12)
    assert m.max_increase_hz_below_mode1 == pytest.approx(80.0)
    assert m.max_increase_hz_residual == pytest.approx(700.0)


def test_a_reduction_everywhere_gives_a_negative_largest_increase():
    open_db = np.zeros_like(F)
    closed = -10.0 + 0.004 * F                       # -10 dB at 0 Hz ... -6 dB at 1000 Hz
    m = increase_metrics(F, open_db, closed, TRUTH)
    assert m.max_increase_db_any == pytest.approx(-6.0)
    assert m.max_increase_hz_any == pytest.approx(1000.0)
    # below mode 1 (f < 100 Hz, 0 Hz left out): the largest value is at the last point below 100 Hz
    assert m.max_increase_db_below_mode1 == pytest.approx(-10.0 + 0.004 * 99.75)
    assert m.max_increase_hz_below_mode1 == pytest.approx(99.75)


def test_zero_hertz_is_left_out_and_f_max_bounds_the_bands():
    open_db = np.zeros_like(F)
    closed = _bump(0.0, 60.0, width=0.01) + _bump(900.0, 4.0) + _bump(600.0, 1.5)
    m = increase_metrics(F, open_db, closed, TRUTH, f_max_hz=800.0)
    assert m.max_increase_db_any == pytest.approx(1.5, abs=1e-9)     # the 900 Hz bump is outside
    assert m.max_increase_hz_any == pytest.approx(600.0)
    assert m.max_increase_hz_residual == pytest.approx(600.0)


def test_rows_of_a_2d_input_are_independent():
    open_db = np.zeros((2, F.size))
    closed = np.vstack([_bump(50.0, 7.0), _bump(460.0, 3.0)])
    rows = increase_metrics(F, open_db, closed, TRUTH)
    assert [r.max_increase_db_any for r in rows] == pytest.approx([7.0, 3.0])
    assert [r.max_increase_hz_any for r in rows] == pytest.approx([50.0, 460.0])
    assert rows[1].max_increase_hz_residual == pytest.approx(460.0)


def test_an_empty_band_is_none_and_a_short_truth_has_no_residual_band():
    f = np.linspace(120.0, 1000.0, 100)              # starts above mode 1
    m = increase_metrics(f, np.zeros(f.size), np.ones(f.size), TRUTH[:5])
    assert m.max_increase_db_below_mode1 is None and m.max_increase_hz_below_mode1 is None
    assert m.max_increase_hz_residual is None
    assert m.max_increase_db_any == pytest.approx(1.0)


def test_mismatched_grids_are_refused():
    with pytest.raises(ValueError, match="same grid"):
        largest_increase(F, np.zeros(10), np.zeros(10), np.ones(F.size, bool))


# ----------------------------------------------------------------------------- the bands
def test_band_edges_follow_the_nominal_mode_count():
    """Controlled band: 0 Hz to mode n times (1 + 3 zeta); residual band: mode n + 1 to f_max."""
    b4 = frequency_bands(TRUTH, 4, zeta=0.01, f_max_hz=800.0)
    assert (b4.controlled_f_high_hz, b4.residual_f_low_hz) == (pytest.approx(250.0 * 1.03), 300.0)
    b7 = frequency_bands(TRUTH, 7, zeta=0.02)
    assert (b7.controlled_f_high_hz, b7.residual_f_low_hz) == (pytest.approx(400.0 * 1.06), 450.0)
    # the masks on the 0.25 Hz grid: the first and last points of each band
    res = F[b4.residual(F)]
    assert (res[0], res[-1]) == (300.0, 800.0)
    ctl = F[b4.controlled(F)]
    assert (ctl[0], ctl[-1]) == (0.0, 257.5)
    # a truth without mode n + 1 has an empty residual band; without mode n no controlled band
    assert frequency_bands(TRUTH[:4], 4).residual_f_low_hz is None
    assert not frequency_bands(TRUTH[:4], 4).residual(F).any()
    assert frequency_bands(TRUTH[:3], 4).controlled_f_high_hz is None


def _band_case():
    """Open 0 dB; closed: +6 dB at 290 Hz (between modes 4 and 5), +2 dB at 320 Hz, +1 dB at
    700 Hz, -9 dB at 255 Hz (inside mode 4's allowance, 257.5 Hz) and -12 dB at 262 Hz."""
    open_db = np.zeros_like(F)
    closed = (_bump(290.0, 6.0, 2.0) + _bump(320.0, 2.0, 2.0) + _bump(700.0, 1.0, 2.0)
              - _bump(255.0, 9.0, 1.0) - _bump(262.0, 12.0, 1.0))
    return open_db, closed


def test_band_metrics_of_a_four_mode_and_a_seven_mode_nominal_model():
    """The same spectra judged with n = 4 and n = 7 nominal modes (answers by construction)."""
    open_db, closed = _band_case()
    inc4, red4 = band_metrics(F, open_db, closed, TRUTH, 0.01, 1000.0, n_controlled=4)
    assert inc4 == pytest.approx(2.0, abs=1e-6)        # 320 Hz; the 290 Hz bump is below mode 5
    assert red4 == pytest.approx(9.0, abs=1e-6)        # 255 Hz; 262 Hz is above 257.5 Hz
    assert increase_metrics(F, open_db, closed, TRUTH, n_controlled=4).max_increase_hz_residual \
        == pytest.approx(320.0)
    inc7, red7 = band_metrics(F, open_db, closed, TRUTH, 0.01, 1000.0, n_controlled=7)
    assert inc7 == pytest.approx(1.0, abs=1e-6)        # only the 700 Hz bump is above mode 8
    assert red7 == pytest.approx(12.0, abs=1e-6)       # 262 Hz is below mode 7 (412 Hz)
    assert increase_metrics(F, open_db, closed, TRUTH).max_increase_hz_residual \
        == pytest.approx(700.0)
    with pytest.raises(ValueError, match="mode 9"):
        band_metrics(F, open_db, closed, TRUTH[:8], n_controlled=8)


def test_the_deprecated_aliases_copy_the_band_keys_at_every_depth():
    data = {"a": 1, "max_increase_db_residual": 0.5, "controllers": [
        {"max_reduction_db_controlled": 3.0, "max_increase_hz_residual": None,
         "microphones": {"mic": {"max_increase_db_residual": -1.0}}}]}
    out = with_deprecated_aliases(data)
    assert out["max_increase_db_above_mode8"] == 0.5
    c = out["controllers"][0]
    assert c["max_reduction_db_below_mode7"] == 3.0 and c["max_increase_hz_above_mode8"] is None
    assert c["microphones"]["mic"]["max_increase_db_above_mode8"] == -1.0
    assert list(c)[:2] == ["max_reduction_db_controlled", "max_reduction_db_below_mode7"]
    assert "max_increase_db_above_mode8" not in data                 # the input is unchanged
    assert set(DEPRECATED_ALIASES) == {"max_increase_db_residual", "max_increase_hz_residual",
                                       "max_reduction_db_controlled"}
