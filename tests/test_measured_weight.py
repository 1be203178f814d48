"""``[weights.actuator] kind = "measured"``: W_a fitted over the additive uncertainty of the run's
own nominal and truth models, as the paper's Eq. 6 asks (|Delta(jw)| <= |W_a(jw)|), and the
robust-stability condition of its Eq. 5 (small gain, |Delta T| < 1) checked on each design.

Delta is recomputed here from the state matrices by direct solves, not with the package's
frequency-response engine.
"""

import warnings

import numpy as np
import pytest

from acoustics_casadi.config.errors import ConfigError

from helpers import (compute, kinds_without, direct_siso_response, load, load_edited, model_data, model_truth,
                     parse, toml_text)

MODEL = "paper2d_robust"


def _siso(model, f_hz):
    """P(j w) control source -> microphone by direct solves of (jw I - A) x = B."""
    A, B, Cp, _ = model.state_matrices()
    return direct_siso_response(A, B[:, model.source_index("control")],
                                Cp[model.sensor_index("mic")], 0.0, f_hz)


def _tf(sys, f_hz):
    return direct_siso_response(sys.A, sys.B, sys.C, sys.D, f_hz)


@pytest.fixture(scope="module")
def run():
    cfg = load_edited(MODEL, set={"simulation.duration_s": 0.05, "simulation.n_samples": 50})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return compute(cfg, truth=model_truth(MODEL), design_kinds=kinds_without("lqg"))


@pytest.mark.parametrize("change, match", [
    (dict(add={"weights.actuator.cutoff_hz": 380.0}),
     "unknown key 'cutoff_hz' in \\[weights.actuator\\]"),
    (dict(set={"weights.actuator.kind": "butterworth_lowpass"}), "needs the key 'cutoff_hz'"),
    (dict(set={"weights.actuator.kind": "measurd"}),
     "must be 'chebyshev1_highpass', 'butterworth_lowpass' or 'measured', got 'measurd'"),
    (dict(set={"weights.actuator.floor": 1.0}), "weights.actuator.floor: must be < 1"),
    (dict(set={"weights.actuator.order": 0}), "weights.actuator.order: must be >= 1"),
    (dict(set={"weights.performance.kind": "measured"}), "weights.performance.kind"),
])
def test_bad_measured_weights_are_refused_naming_the_key(change, match):
    with pytest.raises(ConfigError, match=match):
        load_edited(MODEL, **change)


def test_measured_weight_needs_one_path():
    data = model_data(MODEL)
    data["sensors"].append({"name": "mic2", "position": [0.5, 0.5]})
    with pytest.raises(ConfigError, match="one control source and one microphone"):
        parse(toml_text(data))


def test_prototype_keys_stay_with_prototypes():
    with pytest.raises(ConfigError, match="unknown key 'margin'"):
        load_edited("paper2d", add={"weights.actuator.margin": 1.5})


def test_weight_covers_delta_between_the_fit_points(run):
    """Eq. 6: |W_a| >= margin |Delta| on the fit grid (recorded: cover ratio 1 at the worst
    point) and, on a grid 7x denser and offset from it, >= |Delta| (the margin 1.25 leaves room
    for the peaks between fit points). W_a is stable, minimum phase, biproper."""
    import control

    W_a = run.weights.W_a
    info = run.results.actuator_weight
    assert info["kind"] == "measured" and info["margin"] == 1.25
    assert info["cover_ratio"] >= 1.0 - 1e-9
    f = np.geomspace(1.0 * 1.0007, 1000.0 / 1.0003, 14000)
    delta = _siso(model_truth(MODEL), f) - _siso(run.nominal, f)
    assert np.all(np.abs(_tf(W_a, f)) >= np.abs(delta))
    assert np.all(np.real(control.poles(W_a)) < 0) and np.all(np.real(control.zeros(W_a)) < 0)
    assert abs(np.asarray(W_a.D)[0, 0]) > 0


def test_every_design_meets_the_small_gain_condition(run):
    """Eq. 5 on each H-infinity design: T = K / (1 - K P_nom) (sensor noise to control signal,
    u = K y), max |Delta T| < 1 on a dense grid, and the loop with the truth model stable, as the
    small-gain theorem promises for an uncertainty covered by W_a."""
    truth = model_truth(MODEL)
    f = np.geomspace(1.0, 1000.0, 6000)
    P0, P1 = _siso(run.nominal, f), _siso(truth, f)
    for d in (d for d in run.designs if d.kind == "hinf"):
        K = _tf(d.controller, f)
        T = K / (1.0 - K * P0)
        assert np.max(np.abs((P1 - P0) * T)) < 1.0, d.name
        assert run.results.controller(d.name).stable_with_truth


def test_measured_weight_beats_the_paper_weight_at_the_same_reduction(run):
    """At the same mode-1 reduction as paper2d's alpha = 0.5 design (14.1 dB, within 0.3 dB),
    the design with the measured W_a raises the energy less above mode 8 and at any frequency."""
    from helpers import default_run

    ours = run.results.controller("hinf_alpha215")
    paper = default_run("paper2d").results.controller("hinf_alpha0.5")
    assert ours.reduction_db_at_mode1 == pytest.approx(paper.reduction_db_at_mode1, abs=0.3)
    assert ours.max_increase_db_residual < paper.max_increase_db_residual
    assert ours.max_increase_db_any < paper.max_increase_db_any


def test_robustness_study_with_the_measured_weight_is_covered():
    """The robustness study designs with the same measured W_a: its small-gain check finds W_a
    covering Delta (the paper's Chebyshev weight does not, tests/test_robustness_run.py)."""
    from acoustics_casadi.studies import robustness as rr

    opts = rr.RobustnessOptions(n_values=2, n_points=300, temperature_search_degC=(10.0, 30.0),
                                temperature_tol_degC=10.0, damping_search=(0.5, 2.0),
                                damping_tol=0.5, dimension_search=(0.98, 1.02), dimension_tol=0.02,
                                position_search_m=0.02, position_tol_m=0.02, n_directions=1,
                                samples=2, alpha=200.0)
    res = rr.compute_robustness(load(MODEL), opts).data
    assert res["small_gain"]["covered"] and res["small_gain"]["small_gain_holds"]


def test_report_describes_the_fit(run):
    from acoustics_casadi.presentation.report import render_report

    text = render_report(run.results.to_json(), [])
    assert "W_a measured: order 4, |W_a| ≥ 1.25 |Δ| on 2000 points" in text


def test_measured_weight_with_transducers_covers_delta_in_volts():
    """With ``[transducers]`` W_a is fitted over Delta of the coupled plants (loudspeaker volts
    to microphone volts, computed here by direct solves): it covers it, and the alpha = 10 design
    is stable with the coupled truth, meets |Delta T| < 1 (Eq. 5) and damps mode 1 by > 10 dB."""
    from acoustics_casadi.plant.transducers import transducer_plant

    cfg = load_edited("paper2d_transducers",
                      set={"weights.actuator": {"kind": "measured", "order": 4},
                           "hinf.alphas": [10.0], "simulation.duration_s": 0.05,
                           "simulation.n_samples": 50})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = compute(cfg, truth=model_truth("paper2d_transducers"), design_kinds=kinds_without("lqg"))
    area = (1.40 - 1.2833) * (1.17 - 1.053)
    p0, p1 = (transducer_plant(m, "primary", "control", "mic", area)
              for m in (run.nominal, model_truth("paper2d_transducers")))

    def volts(p, f):
        return direct_siso_response(p.A, p.columns("control"), p.rows("sensor"), 0.0, f)

    f = np.geomspace(1.0 * 1.0007, 1000.0 / 1.0003, 7000)
    P0, P1 = volts(p0, f), volts(p1, f)
    W_a = run.weights.W_a
    assert np.all(np.abs(_tf(W_a, f)) >= np.abs(P1 - P0))
    d = run.designs[0]
    K = _tf(d.controller, f)
    assert np.max(np.abs((P1 - P0) * K / (1.0 - K * P0))) < 1.0
    c = run.results.controller("hinf_alpha10")
    assert c.stable_with_truth and c.reduction_db_at_mode1 > 10.0


def test_export_command_takes_a_measured_weight_run(tmp_path):
    """The export reads the generalized plant's state partition from the run's systems file (the
    measured W_a is not a prototype it could rebuild from the model file): the sampled loop at
    4 kHz, latency 1, order 16 is stable and within 0.5 dB of the continuous design at mode 1."""
    import json

    from acoustics_casadi.cli.main import main
    from helpers import kinds_without, run_folder

    cfg = load_edited(MODEL, set={"hinf.alphas": [200.0], "simulation.duration_s": 0.05,
                                  "simulation.n_samples": 50})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rf = run_folder(cfg, tmp_path / "r", figures=False, design_kinds=kinds_without("lqg"))
    names = np.load(tmp_path / "r" / "systems" / "generalized_plant_hinf_alpha200.npz")["state_names"]
    assert [str(n)[:3] for n in names[:4]] == ["x_a"] * 4            # W_a of order 4 first
    assert main(["export", str(tmp_path / "r"), "--controller", "hinf_alpha200", "--fs", "4000",
                 "--latency", "1", "--order", "16", "--out", str(tmp_path / "x"), "--quiet"]) == 0
    m = json.loads((tmp_path / "x" / "export.json").read_text())["metrics"]
    cont = rf.results["controllers"][0]["reduction_db_at_mode1"]
    assert m["stable_with_truth"] and m["reduction_db_at_mode1"] == pytest.approx(cont, abs=0.5)
