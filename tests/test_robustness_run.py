"""The robustness study of a model file: files written completely or not at all, keys naming the
sweep and the unit, a resumable sample cache, and the command line's error paths."""

import json

import numpy as np
import pytest

from acoustics_casadi.core.errors import InputError
from acoustics_casadi.studies import robustness as rr

from helpers import load, model_path

QUICK = rr.RobustnessOptions(n_values=3, n_points=300, temperature_search_degC=(-10.0, 40.0),
                             temperature_tol_degC=5.0, damping_search=(0.5, 2.0), damping_tol=0.2,
                             dimension_search=(0.98, 1.02), dimension_tol=0.01,
                             position_search_m=0.05, position_tol_m=0.02, n_directions=2,
                             samples=4, mc_temperature_degC=(10.0, 30.0))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("rob") / "paper2d"
    data = rr.run_robustness(load("paper2d"), out, QUICK)
    return out, data


def test_files_and_keys(study):
    out, data = study
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["robustness.json", "samples.csv", "report.md", ".acoustics-casadi-run"]
        + data["files"]["figures"])
    res = json.loads((out / "robustness.json").read_text())
    assert set(res["sweeps"]) == {"temperature", "damping", "dimensions", "position", "leak"}
    leak = res["sweeps"]["leak"]          # the 0 Hz mode's leak: 0.05 s ... the sealed room (null)
    assert leak["values"][0] == 0.05 and leak["values"][-1] is None and all(leak["stable"])
    assert res["margins"]["leak"]["always_stable"] and res["margins"]["leak"]["inside_above"] is None
    t = res["sweeps"]["temperature"]
    assert t["parameter"] == "temperature_degC" and t["unit"] == "degC"
    assert t["values"] == pytest.approx([-10.0, 15.0, 40.0]) and all(t["stable"])
    m = res["margins"]["temperature"]
    # stable over the whole search range: the margins are the range ends, and flagged
    assert m["margin_below_degC"] == pytest.approx(30.0) and m["margin_above_degC"] == pytest.approx(20.0)
    assert m["bounded_by_range_below"] and m["bounded_by_range_above"] and m["bounded_by_range"]
    assert "margin_above_m" in res["margins"]["position"]
    assert res["monte_carlo"]["n"] == 4 and res["monte_carlo"]["share_unstable"] == 0.0
    rows = np.genfromtxt(out / "samples.csv", delimiter=",", names=True)
    assert rows.size == 4 and np.all((rows["temperature_degC"] >= 10) & (rows["temperature_degC"] <= 30))
    assert np.all(rows["stable"] == 1)
    med = np.median(rows["reduction_db_at_mode1"])
    assert res["monte_carlo"]["reduction_db_at_mode1"]["median"] == pytest.approx(med, rel=1e-12)
    assert "Robust-stability margins" in (out / "report.md").read_text()
    assert not (out.parent / ".paper2d.robustness-cache").exists()      # removed on success


def test_interrupted_study_leaves_no_folder_and_resumes(tmp_path, monkeypatch):
    from acoustics_casadi.presentation import robustness_figures

    out = tmp_path / "r"
    opts = QUICK.replace(samples=3)

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(robustness_figures, "write_figures", boom)
    with pytest.raises(KeyboardInterrupt):
        rr.run_robustness(load("paper2d"), out, opts)
    assert not out.exists()
    cache = tmp_path / ".r.robustness-cache"
    n_files = len(list(cache.glob("*.json")))
    assert n_files > 3
    monkeypatch.undo()
    data = rr.run_robustness(load("paper2d"), out, opts)
    assert data["engine"]["computed"] == 0 and data["engine"]["cached"] >= n_files


def test_options_and_models_that_cannot_be_studied():
    with pytest.raises(InputError, match="unknown key"):
        rr.RobustnessOptions.from_mapping({"samplez": 3})
    assert rr.RobustnessOptions.from_mapping({"temperature_degC": [0, 30]}).temperature_degC == (0, 30)
    fem = rr.truth_factory(load("absorbing2d"))            # [truth] kind = "fem", one wall
    assert fem.describe()["kind"] == "fem" and set(fem.walls) == {"ymax"}
    assert fem.mesh.n_cells == 2 * 48 * 40                 # the nominal 24 x 20 grid refined x 2


def test_cli_refuses_an_existing_folder_and_bad_counts(tmp_path, capsys):
    from acoustics_casadi.cli.main import main

    (tmp_path / "exists").mkdir()
    (tmp_path / "exists" / "notes.txt").write_text("mine")   # an empty folder would be used
    assert main(["robustness", str(model_path("paper2d")), "--out", str(tmp_path / "exists"),
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "another --out" in err and "--force to" not in err   # --force would be refused too
    assert (tmp_path / "exists" / "notes.txt").read_text() == "mine"
    assert main(["robustness", str(model_path("paper2d")), "--out", str(tmp_path / "new"),
                 "--samples", "0", "--quiet"]) == 2
    assert "--samples" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_robustness_table_of_a_model_file_is_validated_and_used():
    """``[robustness]`` is part of the model file: checked on load (the key and its line named),
    the options object of the study, and the design point shared with the perturbation engine."""
    from acoustics_casadi.analysis import robustness as rb
    from acoustics_casadi.config import robustness as rc
    from acoustics_casadi.config.errors import ConfigError

    from helpers import load_edited

    cfg = load_edited("paper2d", add={"robustness": {"samples": 7, "temperature_degC": [0, 30]}})
    opts = rr.RobustnessOptions.from_mapping(cfg.robustness)
    assert opts.samples == 7 and opts.temperature_degC == (0.0, 30.0) and opts.n_values == 11
    assert opts.replace(samples=3).samples == 3 and opts.samples == 7
    assert rc.T_DESIGN_DEGC == rb.T_DESIGN_DEGC
    for bad, match in (({"samplez": 3}, "unknown key 'samplez'"),
                       ({"damping_search": [2.0, 3.0]}, "must hold the design point"),
                       ({"temperature_degC": [30, 10]}, "lo < hi")):
        with pytest.raises(ConfigError, match=match):
            load_edited("paper2d", add={"robustness": bad})
    with pytest.raises(ConfigError, match="samples"):
        opts.replace(samples=0)


def test_robustness_of_a_transducer_design_couples_every_truth():
    """With ``[transducers]`` the study designs volts to volts and couples each perturbed truth
    with the same loudspeaker and microphone: its unperturbed sample is the run's loop (the
    mode-1 reduction of the run's alpha = 5 design, 12.0 dB, to the grid's resolution)."""
    from helpers import compute, direct_siso_response, kinds_without, load, model_truth

    cfg = load("paper2d_transducers")
    study = rr.compute_robustness(cfg, QUICK.replace(alpha=5.0))
    res = study.data
    assert res["nominal_sample"]["stable"]
    # the small-gain check in V/V: max |Delta T| recomputed from the coupled plants
    from acoustics_casadi.plant.transducers import transducer_plant

    run_nominal = rr.design(cfg, 5.0)[0]
    assert run_nominal.transducers is not None and run_nominal.controls == ("voltage",)
    area = (1.40 - 1.2833) * (1.17 - 1.053)
    p0, p1 = (transducer_plant(m, "primary", "control", "mic", area)
              for m in (run_nominal.model, model_truth("paper2d_transducers")))
    sg = study.small_gain_curves
    f = sg["f_hz"][::50]
    P0 = direct_siso_response(p0.A, p0.columns("control"), p0.rows("sensor"), 0.0, f)
    P1 = direct_siso_response(p1.A, p1.columns("control"), p1.rows("sensor"), 0.0, f)
    np.testing.assert_allclose(sg["abs_delta"][::50], np.abs(P1 - P0), rtol=1e-6)
    assert sg["unit"] == "V/V"                      # small_gain.png's axis: volts per volt
    run = compute(cfg.replace(hinf={"alphas": [5.0]}, simulation={"duration_s": 0.05,
                                                                  "n_samples": 50}),
                  truth=model_truth("paper2d_transducers"), design_kinds=kinds_without("lqg"))
    red = run.results.controller("hinf_alpha5").reduction_db_at_mode1
    assert res["nominal_sample"]["reduction_db_at_mode1"] == pytest.approx(red, abs=0.05)
    assert res["monte_carlo"]["n"] == QUICK.samples


def test_humidity_sweep_is_opt_in_and_bounded_by_saturation():
    """humidity_pct set: a humidity sweep at the design temperature (dry design), its margin
    under "margin_above_percent", searched over the physical 0 ... 100 % and flagged as bounded
    by it for the paper design (100 % RH is worth about 2 degC); no side below dry air. Without
    the option the study is unchanged (test_files_and_keys)."""
    opts = QUICK.replace(humidity_pct=(0.0, 100.0), humidity_tol_pct=5.0, samples=2)
    res = rr.compute_robustness(load("paper2d"), opts).data
    h = res["sweeps"]["humidity"]
    assert h["parameter"] == "relative_humidity_pct" and h["unit"] == "percent"
    assert h["values"] == pytest.approx([0.0, 50.0, 100.0]) and all(h["stable"])
    m = res["margins"]["humidity"]
    assert m["margin_above_percent"] == 100.0 and m["bounded_by_range"]
    assert "margin_below_percent" not in m and m["search_range"] == [0.0, 100.0]
    from acoustics_casadi.config.errors import ConfigError

    with pytest.raises(ConfigError, match="humidity_pct"):       # refused before any design
        opts.replace(humidity_pct=(0.0, 150.0))


def test_mimo_study_completes_and_says_why_the_scalar_check_is_left_out(tmp_path):
    """mimo2d (2 loudspeakers, 2 microphones): the sweeps and the Monte Carlo run with the MIMO
    loop, the files are written, and the scalar small-gain check of Eq. 5 is reported as not
    computed, with the reason, instead of failing at the end of the study."""
    opts = QUICK.replace(samples=2, n_values=2)
    data = rr.run_robustness(load("mimo2d"), tmp_path / "m", opts)
    assert "skipped" in data["small_gain"] and "2x2" in data["small_gain"]["skipped"]
    assert data["nominal_sample"]["stable"]
    assert "not computed" in (tmp_path / "m" / "report.md").read_text()


def test_obstacles_are_validated_and_need_a_fem_truth():
    from acoustics_casadi.config.errors import ConfigError

    with pytest.raises(ConfigError, match="obstacle 1"):
        QUICK.replace(obstacles=[[[0.5, 0.4], [0.1, 0.2]]])
    with pytest.raises(rr.StudyError, match="obstacles need a FEM truth"):
        rr.compute_robustness(load("paper2d"), QUICK.replace(obstacles=[[[0.5, 0.7], [0.1, 0.3]]]))


def test_obstacle_study_puts_each_box_into_the_fem_truth():
    """absorbing2d (FEM truth): each box of furniture is one sample of the fixed design with the
    box's cells removed; its truth's first mode is the one of the FEM truth with that box built
    directly, and differs from the empty room's."""
    from acoustics_casadi.analysis import robustness as rb

    cfg = load("absorbing2d")
    truth = rr.truth_factory(cfg)
    alpha = cfg.hinf.default_alpha
    _, d, _ = rr.design(cfg, alpha)
    ev = rb.LoopEvaluator.for_design(d.controller, truth, n_points=300)
    boxes = [[[0.6, 0.8], [0.0, 0.3]], [[0.2, 0.4], [0.7, 0.9]]]
    out = rr.obstacle_study(lambda ps: [ev(p) for p in ps], boxes)
    assert [o["box"] for o in out] == boxes
    empty = truth({}).frequencies_hz[0]
    for o, box in zip(out, boxes):
        direct = truth({"obstacle": box}).frequencies_hz[0]
        assert o["truth_mode1_hz"] == pytest.approx(direct, rel=1e-12)
        assert abs(direct - empty) > 1e-3 * empty
        assert isinstance(o["stable"], bool)


def test_the_small_gain_figure_names_the_unit_of_its_plant():
    """|Delta| and |W_a| are in the plant's unit from loudspeaker to microphone: Pa per unit
    source strength (1/s), i.e. Pa·s, for the bare plant (V/V with transducers: above)."""
    assert rr.design(load("paper2d"), 0.5)[0].loop_unit == "Pa·s"
