"""Honest metrics and warnings (issue 10): the known cases of the shipped models.

* paper2d, α = 0.5 (designed and judged with the room's 0 Hz mode, leak tau = 1 s): the energy
  rises about +4.55 dB near 82 Hz (below mode 1, 121.4 Hz) and the microphone pressure about
  +9.3 dB near 82 Hz, while the increase above mode 8 is +0.13 dB; with the default 3 dB
  threshold both give a warning.
* absorbing2d: the LQG loop decays slower than the open room.
* α = 1e6 destabilises the truth model: a warning, ``run --strict`` exits with 3, the figures say
  so.
"""

import json

import numpy as np
import pytest

from acoustics_casadi.analysis.metrics import increase_metrics
from acoustics_casadi.cli.main import main
from acoustics_casadi.persistence.results import ControllerResult, OpenRoomResult, RunResult
from acoustics_casadi.run.warn import STRICT_EXIT_CODE, run_warnings
from helpers import compute, default_run, edited, load, model_data, model_truth, write_model


def test_paper2d_alpha05_rises_below_mode1_energy_and_pressure():
    run = default_run("paper2d")
    c = run.results.controller("hinf_alpha0.5")
    f1 = run.results.truth_frequencies_hz[0]
    assert c.max_increase_db_residual == pytest.approx(0.13, abs=0.02)
    assert c.max_increase_db_below_mode1 == pytest.approx(4.55, abs=0.05)
    assert c.max_increase_hz_below_mode1 == pytest.approx(82.0, abs=1.0) and c.max_increase_hz_below_mode1 < f1
    assert c.max_increase_db_any == c.max_increase_db_below_mode1       # the worst place of the band
    mic = c.microphones["mic"]
    assert mic.max_increase_db_any == pytest.approx(9.3, abs=0.1)
    assert mic.max_increase_hz_any == pytest.approx(81.8, abs=1.0)
    # recomputed from the spectra of the run, independently of the run's metrics code path
    f, sp = run.spectra.f_hz, run.spectra
    d = sp.pressure_db["hinf_alpha0.5"][0] - sp.pressure_db["open"][0]
    band = (f > 0) & (f <= 1000.0)
    assert mic.max_increase_db_any == pytest.approx(np.max(d[band]), abs=1e-12)
    warns = [w for w in run.results.warnings if w.controller == "hinf_alpha0.5"]
    # the energy and the pressure; and the short 0.05 s horizon of the quick run leaves the
    # decay time undefined, which is named
    assert [w.category for w in warns] == ["increase", "increase", "missing_metric"]
    assert "the energy rises" in warns[0].message and "below mode 1" in warns[0].message
    assert "microphone mic" in warns[1].message and "below mode 1" in warns[1].message
    assert "decay_time_60db_s" in warns[2].message


def test_threshold_decides_and_results_json_lists_the_warnings():
    run = default_run("paper2d")
    res = run.results
    assert run_warnings(res, 10.0) == []                                 # 9.3 dB < 10 dB
    both = run_warnings(res, 1.0)                                        # energy 4.55 dB, too
    assert {w.message.split(": ")[1].split(" rises")[0] for w in both} == {
        "the energy", "the pressure at microphone mic"}
    data = res.to_json()
    assert data["warnings"] == [{"category": w.category, "controller": w.controller,
                                 "message": w.message} for w in res.warnings]
    # the former keys stay
    c = data["controllers"][0]
    for key in ("reduction_db_at_mode1", "max_increase_db_residual",
                "max_reduction_db_controlled", "decay_time_60db_s", "microphones"):
        assert key in c


def _result(open_t, ctrl_t, stable=True, max_real=-1.0):
    c = ControllerResult(name="k", kind="lqg", alpha=None, gamma=None, order=2, n_controls=1,
                         n_sensors=1, stable_with_truth=stable, reduction_db_at_mode1=1.0,
                         max_increase_db_residual=0.0, max_reduction_db_controlled=1.0,
                         decay_time_60db_s=ctrl_t, least_damped_hz=30.0, least_damped_zeta=0.005,
                         max_real_pole=max_real, nominal_closed_loop_stable=True, synthesis_s=0.0,
                         max_increase_db_any=0.5, max_increase_hz_any=40.0)
    o = OpenRoomResult(decay_time_60db_s=open_t, peak_energy=1.0, least_damped_hz=30.0,
                       least_damped_zeta=0.01, mode1_peak_hz=30.0)
    return RunResult(model="m", description="", acoustics_casadi_version="0", model_file=None,
                     signals=None, open=o, controllers=[c], nominal_frequencies_hz=[30.0],
                     truth_frequencies_hz=[30.0], nominal=None, truth=None, units=None)


def test_slow_decay_and_unstable_rules():
    assert [w.category for w in run_warnings(_result(1.56, 2.92), 3.0)] == ["slow_decay"]
    assert run_warnings(_result(1.56, 1.0), 3.0) == []
    w = run_warnings(_result(1.56, None, stable=False, max_real=2.5), 3.0)
    assert [x.category for x in w] == ["unstable_with_truth"] and "2.5" in w[0].message


def test_absorbing2d_lqg_decays_slower_than_the_open_room():
    cfg = load("absorbing2d")
    cfg = cfg.replace(hinf={"alphas": [cfg.hinf.default_alpha], "default_alpha": None})
    run = compute(cfg, truth=model_truth("absorbing2d"))
    lqg = run.results.controller("lqg")
    assert lqg.stable_with_truth
    assert lqg.decay_time_60db_s > run.results.open.decay_time_60db_s
    assert "slow_decay" in {w.category for w in run.results.warnings if w.controller == "lqg"}


def test_increase_metric_on_the_runs_energy_agrees_with_the_module():
    run = default_run("paper2d")
    sp, fr = run.spectra, run.results.truth_frequencies_hz
    p = run.transducers.primary
    m = increase_metrics(sp.f_hz, sp.energy_db[p]["open"], sp.energy_db[p]["hinf_alpha0.5"], fr,
                         1000.0)
    c = run.results.controller("hinf_alpha0.5")
    assert c.max_increase_hz_residual == m.max_increase_hz_residual
    assert c.max_increase_hz_residual >= fr[7]


@pytest.fixture(scope="module")
def unstable_model(tmp_path_factory):
    """paper2d with α = 1e6 (the loop with the truth model is unstable), no LQG comparison needed,
    a short impulse response, figures also as SVG (their text can be read back)."""
    data = edited(model_data("paper2d"),
                  set={"hinf.alphas": [1e6], "simulation.duration_s": 0.05,
                       "simulation.n_samples": 100},
                  add={"report": {"formats": ["png", "svg"], "figures": "paper"}})
    return write_model(tmp_path_factory.mktemp("unstable") / "unstable.toml", data)


def test_a_destabilising_design_warns_and_strict_exits_3(unstable_model, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(unstable_model), "--out", str(out), "--strict"]) == STRICT_EXIT_CODE
    err = capsys.readouterr().err
    assert "unstable_with_truth" in err and "hinf_alpha1e+06" in err
    res = json.loads((out / "results.json").read_text())
    c = next(c for c in res["controllers"] if c["name"] == "hinf_alpha1e+06")
    assert c["stable_with_truth"] is False and c["max_increase_db_any"] is None
    assert any(w["category"] == "unstable_with_truth" and w["controller"] == c["name"]
               for w in res["warnings"])
    assert "unstable_with_truth" in (out / "report.md").read_text()
    assert "unstable_with_truth" in (out / "report.html").read_text()
    # the figure says the design was dropped, instead of silently showing the open room only
    svg = (out / "spectrum_hinf_alpha1e+06.svg").read_text()
    assert "UNSTABLE with the truth model" in svg
    assert "UNSTABLE with the truth model" in (out / "impulse_hinf.svg").read_text()
    assert {"spectrum_hinf_alpha1e+06.png", "spectrum_hinf_alpha1e+06.svg"} <= set(res["files"]["figures"])
    # without --strict the same run succeeds
    assert main(["run", str(unstable_model), "--out", str(out), "--force", "--quiet",
                 "--no-figures"]) == 0
