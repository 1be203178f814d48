"""The largest increase in every band (analysis/metrics.py) on spectra whose answer is known."""

import numpy as np
import pytest

from acoustics_casadi.analysis.metrics import increase_metrics, largest_increase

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
    assert m.max_increase_hz_above_mode8 == pytest.approx(700.0)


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
    assert m.max_increase_hz_above_mode8 == pytest.approx(600.0)


def test_rows_of_a_2d_input_are_independent():
    open_db = np.zeros((2, F.size))
    closed = np.vstack([_bump(50.0, 7.0), _bump(460.0, 3.0)])
    rows = increase_metrics(F, open_db, closed, TRUTH)
    assert [r.max_increase_db_any for r in rows] == pytest.approx([7.0, 3.0])
    assert [r.max_increase_hz_any for r in rows] == pytest.approx([50.0, 460.0])
    assert rows[1].max_increase_hz_above_mode8 == pytest.approx(460.0)


def test_an_empty_band_is_none_and_a_short_truth_has_no_mode8_band():
    f = np.linspace(120.0, 1000.0, 100)              # starts above mode 1
    m = increase_metrics(f, np.zeros(f.size), np.ones(f.size), TRUTH[:5])
    assert m.max_increase_db_below_mode1 is None and m.max_increase_hz_below_mode1 is None
    assert m.max_increase_hz_above_mode8 is None
    assert m.max_increase_db_any == pytest.approx(1.0)


def test_mismatched_grids_are_refused():
    with pytest.raises(ValueError, match="same grid"):
        largest_increase(F, np.zeros(10), np.zeros(10), np.ones(F.size, bool))
