"""The bands of the metrics follow ``[nominal] n_modes`` (issue 17): a 12-mode nominal model.

paper2d with 12 nominal modes (one alpha, a 24-mode analytic truth, a short impulse response, no
LQG, no figures): its controlled band ends at the 12th truth mode and its residual band starts at
the 13th. Everything is checked against the run's own files: the band edges against
``truth_frequencies_hz``, the band metrics against the spectra of ``spectra.csv`` recomputed with
plain numpy, the deprecated aliases of results.json against the band-named keys.
"""

import csv

import numpy as np
import pytest

from helpers import kinds_without, load_edited, run_folder

N_NOMINAL, F_MAX, ZETA = 12, 1000.0, 0.01
ALIASES = {"max_increase_db_residual": "max_increase_db_above_mode8",
           "max_increase_hz_residual": "max_increase_hz_above_mode8",
           "max_reduction_db_controlled": "max_reduction_db_below_mode7"}


@pytest.fixture(scope="module")
def run12(tmp_path_factory):
    cfg = load_edited("paper2d", set={"nominal.n_modes": N_NOMINAL, "hinf.alphas": [0.5],
                                      "truth.n_modes": 24, "simulation.duration_s": 0.05,
                                      "simulation.n_samples": 100, "spectra.n_points": 1000})
    return run_folder(cfg, tmp_path_factory.mktemp("bands") / "paper2d_n12", figures=False,
                      design_kinds=kinds_without("lqg"))


def _csv(path):
    rows = list(csv.reader(open(path)))
    return rows[0], np.array(rows[1:], dtype=float)


def _metric_rows(res):
    """``(column of spectra.csv, open column, metrics dict)`` of every stable controller: the
    energy and the pressure at each microphone."""
    out = []
    for c in res["controllers"]:
        if not c["stable_with_truth"]:
            continue
        out.append((f"{c['name']}_db", "open_db", c))
        out += [(f"{c['name']}_p_{mic}_db", f"open_p_{mic}_db", m)
                for mic, m in c["microphones"].items()]
    return out


def test_bands_entry_comes_first_and_has_the_nominal_models_edges(run12):
    res = run12.results
    fr = np.asarray(res["truth_frequencies_hz"])
    assert list(res)[0] == "bands"
    assert len(res["nominal_frequencies_hz"]) == N_NOMINAL == res["nominal"]["n_modes"]
    ctl, resid = res["bands"]["controlled"], res["bands"]["residual"]
    assert resid["first_mode"] == N_NOMINAL + 1
    assert resid["f_low_hz"] == fr[N_NOMINAL]                       # the 13th truth mode
    assert resid["f_high_hz"] == F_MAX
    assert ctl["n_modes"] == N_NOMINAL and ctl["f_low_hz"] == 0.0
    assert ctl["f_high_hz"] == pytest.approx(fr[N_NOMINAL - 1] * (1 + 3 * ZETA), rel=1e-12)
    assert fr[7] < resid["f_low_hz"]           # the paper's "mode 8" lies inside the controlled band


def test_residual_and_controlled_metrics_from_the_saved_spectra(run12):
    """The largest increase only over 13th truth mode <= f <= f_max, the largest reduction only
    over 0 <= f <= f_12 (1 + 3 zeta), both recomputed from spectra.csv."""
    res = run12.results
    fr = np.asarray(res["truth_frequencies_hz"])
    head, data = _csv(run12.out / "spectra.csv")
    f = data[:, 0]
    hi = (f >= fr[N_NOMINAL]) & (f <= F_MAX)
    lo = f <= fr[N_NOMINAL - 1] * (1 + 3 * ZETA)
    rows = _metric_rows(res)
    assert rows, "no stable controller: nothing to check"
    for col, open_col, m in rows:
        diff = data[:, head.index(col)] - data[:, head.index(open_col)]
        assert m["max_increase_db_residual"] == pytest.approx(np.max(diff[hi]), abs=1e-12)
        assert m["max_reduction_db_controlled"] == pytest.approx(np.max(-diff[lo]), abs=1e-12)
    c = res["controllers"][0]
    diff = data[:, head.index(f"{c['name']}_db")] - data[:, head.index("open_db")]
    assert c["max_increase_hz_residual"] == f[hi][np.argmax(diff[hi])]
    assert c["max_increase_hz_residual"] >= fr[N_NOMINAL]


def test_deprecated_aliases_equal_the_band_keys_in_results_json_only(run12):
    res = run12.results
    checked = 0
    for _, _, m in _metric_rows(res):
        for new, old in ALIASES.items():
            if new in m:
                assert m[old] == m[new], (old, new)
                checked += 1
    assert checked >= 5        # energy: all three, each microphone at least the two dB ones
    c = run12.returned.controllers[0]                 # the Python result: band names only
    assert c.max_increase_db_residual == res["controllers"][0]["max_increase_db_residual"]
    assert not any(hasattr(c, old) for old in ALIASES.values())


def test_band_lines_of_the_figures_mark_modes_n_and_n_plus_1(run12):
    from acoustics_casadi.presentation.figures import band_lines

    fr = run12.results["truth_frequencies_hz"]
    (f_end, end), (f_start, start) = band_lines(fr, N_NOMINAL)
    assert (f_end, f_start) == (fr[N_NOMINAL - 1], fr[N_NOMINAL])
    assert end == "controlled band ends (mode 12)" and start == "residual band starts (mode 13)"
