"""The cost of a run estimated from the model file alone (config.cost), the refusal of what would
not fit, ``run --dry-run``; the warnings for suspicious settings (config.sanity) and their place in
the run's warnings (run.warn)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from acoustics_casadi.cli.main import main
from acoustics_casadi.config import cost as cost_mod, load_model, parse_model
from acoustics_casadi.config.cost import check_cost, estimate
from acoustics_casadi.config.errors import ConfigError
from acoustics_casadi.config.sanity import decay_time_estimate_s, first_mode_hz, model_warnings
from helpers import build_fem, load

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))
SHIPPED = MODELS + sorted((ROOT / "examples").glob("*/*.toml"))
PAPER = (ROOT / "models" / "paper2d.toml").read_text()
BIG = PAPER.replace("n_modes = 51 ", "n_modes = 100000 ")


def _swap(old, new, text=PAPER):
    assert text.count(old) == 1, old
    return text.replace(old, new)


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("name", ["paper2d", "studio3d", "cabin2d"])
def test_node_counts_against_the_built_mesh(name):
    """Structured grids exactly, gmsh outlines within 25 % of the mesh gmsh makes."""
    cfg = load(name)
    est = estimate(cfg)
    n = build_fem(cfg).ndof
    if cfg.geometry.kind in ("rectangle", "box"):
        assert est.nodes_nominal == n
    else:
        assert abs(est.nodes_nominal - n) <= 0.25 * n, (est.nodes_nominal, n)


def test_a_mesh_file_node_count_is_read_from_its_header():
    import meshio

    cfg = load_model(ROOT / "examples" / "room" / "room.toml")
    assert estimate(cfg).nodes_nominal == len(meshio.read(ROOT / "examples" / "room" /
                                                          "room.msh").points)


def test_the_estimate_is_cheap_and_imports_no_solver():
    code = ("import sys, time; from acoustics_casadi.config import load_model; "
            "from acoustics_casadi.config.cost import check_cost; "
            "cfg = load_model('models/cabin3d.toml'); t = time.perf_counter(); check_cost(cfg); "
            "dt = time.perf_counter() - t; "
            "print(dt, [m for m in ('casadi', 'control', 'scipy.sparse.linalg', 'gmsh', 'slycot')"
            " if m in sys.modules])")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env=env, timeout=60, check=True).stdout.split(maxsplit=1)
    assert float(out[0]) < 0.05 and out[1].strip() == "[]"


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_model_fits_and_has_no_warning(path):
    cfg = load_model(path)
    est = check_cost(cfg)
    assert est.fits and est.peak_bytes < 2 * 1024 ** 3
    assert model_warnings(cfg) == []


# ----------------------------------------------------------------------------- refusal
def test_100000_truth_modes_are_refused_by_memory_with_the_fix():
    with pytest.raises(ConfigError) as err:
        check_cost(parse_model(BIG, "m.toml"))
    msg = str(err.value)
    line = next(i for i, s in enumerate(BIG.splitlines(), 1) if s.startswith("n_modes = 100000"))
    assert msg.startswith(f"m.toml, line {line}: truth.n_modes: the run needs about ")
    assert "TiB" in msg or "GiB" in msg
    total = cost_mod.machine_memory()
    assert f"this machine has {cost_mod.format_bytes(total)}" in msg
    assert "lower [truth] n_modes (to about " in msg
    assert isinstance(err.value, ConfigError)
    # the count it suggests does fit
    suggested = int(msg.split("(to about ")[1].split(")")[0].replace(",", ""))
    assert 200 <= suggested < 100000
    check_cost(parse_model(_swap("n_modes = 51 ", f"n_modes = {suggested} ")))


def test_the_refusal_follows_the_machine(monkeypatch):
    cfg = load("paper2d")
    monkeypatch.setattr(cost_mod, "machine_memory", lambda: 0.25 * 1024 ** 3)
    with pytest.raises(ConfigError, match="this machine has 256 MiB"):
        check_cost(cfg)
    monkeypatch.setattr(cost_mod, "machine_memory", lambda: None)       # unknown: not refused
    assert check_cost(cfg).fits


def test_machine_memory_reads_the_total():
    total = cost_mod.machine_memory()
    assert total is not None and total > 1024 ** 3
    pages = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert total == pytest.approx(pages, rel=0.05)


def test_run_refuses_before_any_work(tmp_path, capsys):
    p = tmp_path / "big.toml"
    p.write_text(BIG)
    out = tmp_path / "out"
    assert main(["run", str(p), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truth.n_modes" in err[0] and "lower [truth] n_modes" in err[0]
    assert not out.exists()


# ----------------------------------------------------------------------------- --dry-run
def test_dry_run_prints_the_estimate_and_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(ROOT / "models" / "paper2d.toml"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "FEM nodes (DOF), nominal: 525" in out          # 25 x 21 nodes of the 24 x 20 grid
    assert "modes: 7 nominal, 51 truth" in out and "peak memory about" in out
    assert list(tmp_path.iterdir()) == []


def test_dry_run_of_a_long_or_too_large_model(tmp_path, capsys):
    p = tmp_path / "long.toml"
    p.write_text(_swap("n_modes = 51 ", "n_modes = 5000 "))
    assert main(["run", str(p), "--dry-run"]) == 0
    assert "a long run: about" in capsys.readouterr().out
    p.write_text(BIG)
    assert main(["run", str(p), "--dry-run"]) == 2
    captured = capsys.readouterr()
    assert "peak memory about" in captured.out and "lower [truth] n_modes" in captured.err


def test_the_run_parser_stays_light():
    code = ("import sys; from acoustics_casadi.cli.main import build_parser; build_parser(); "
            "print([m for m in ('acoustics_casadi.config.cost', 'casadi', 'control') "
            "if m in sys.modules])")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env=env, timeout=60, check=True).stdout.strip()
    assert "acoustics_casadi.config.cost" not in out


# ----------------------------------------------------------------------------- warnings
def _categories(text):
    return [c for c, _ in model_warnings(parse_model(text))]


def test_a_cutoff_in_khz_typed_as_hz_warns():
    warns = model_warnings(parse_model(_swap("cutoff_hz = 380.0", "cutoff_hz = 0.38")))
    assert [c for c, _ in warns] == ["weight_cutoff"]
    assert "[weights.actuator] cutoff_hz = 0.38 Hz" in warns[0][1] and "kHz" in warns[0][1]
    assert _categories(_swap("cutoff_hz = 500.0", "cutoff_hz = 20000.0")) == ["weight_cutoff"]


def test_room_size_warnings():
    text = _swap("lx = 1.40 ", "lx = 140.0 ")
    text = text.replace("position = [1.3417, 1.1115]", "position = [1.0, 1.1115]")
    text = text.replace("box = [[1.2833, 1.40], [1.053, 1.17]]",
                        "box = [[0.9, 1.0], [1.053, 1.17]]")
    warns = model_warnings(parse_model(text))
    assert any(c == "room_size" and "lx = 140 m is over 100 m" in m for c, m in warns), warns


def test_a_missing_medium_names_the_defaults_used():
    text = _swap("[medium]\nc = 340.0                   # speed of sound, m/s\n"
                 "rho = 1.21                  # density, kg/m^3\n", "")
    cfg = parse_model(text)
    (cat, msg), = [w for w in model_warnings(cfg) if w[0] == "physics_defaults"]
    assert f"c = {cfg.medium.c:g} m/s" in msg and f"rho = {cfg.medium.rho:g} kg/m^3" in msg


def test_an_undamped_room_warns():
    text = _swap("modal_ratio = 0.01          # modal damping ratio of every mode (paper: 0.01)",
                 "modal_ratio = 0.0")
    text = _swap("modal_ratio = 0.01\n", "modal_ratio = 0.0\n", text)
    assert "physics_defaults" in _categories(text)


def test_humidity_outside_cramers_range(monkeypatch):
    from acoustics_casadi.config import sanity

    text = PAPER + "\n[robustness]\nhumidity_pct = [0.0, 80.0]\n"
    assert _categories(text) == []                      # swept at the design's 20 degC
    monkeypatch.setattr(sanity, "T_DESIGN_DEGC", 35.0)
    warns = model_warnings(parse_model(text))
    assert [c for c, _ in warns] == ["humidity_range"] and "35" in warns[0][1]


def test_the_decay_estimate_bounds_the_measured_open_room_decay():
    """T60 ~ 3 ln 10 / (zeta omega_1) of the slowest (first) mode, or 3 ln 10 tau of the 0 Hz mode
    when it is slower: an upper bound of the open room's measured 60 dB decay (the other modes
    decay faster, the 0 Hz mode's energy starts below the peak), within a factor 2."""
    from acoustics_casadi.analysis.loops import open_loop
    from acoustics_casadi.plant.modal import modal_plant
    from acoustics_casadi.analysis.timeresponse import impulse_energy
    from helpers import model_truth

    cfg = load("paper2d")
    assert first_mode_hz(cfg) == pytest.approx(340.0 / 2.8)
    truth = model_truth("paper2d")
    for room, t_end in ((truth, 12.0), (truth.without_compliance(), 3.0)):
        r = impulse_energy(open_loop(modal_plant(room, "primary", sensors="mic")),
                           duration_s=t_end, n_samples=3000)
        measured = r.decay_time_60db_s
        t60 = decay_time_estimate_s(cfg if room.compliance else
                                    cfg.replace(truth={"compliance_mode": False}))
        assert measured <= t60 <= 2 * measured


def test_a_short_or_coarse_response_warns():
    text = _swap("duration_s = 7.0 ", "duration_s = 0.3 ")
    assert "short_response" in _categories(text)
    text = _swap("n_samples = 7000 ", "n_samples = 50 ")
    warns = [m for c, m in model_warnings(parse_model(text)) if c == "short_response"]
    assert len(warns) == 1 and "n_samples = 50" in warns[0]


def test_missing_metrics_of_a_stable_loop_are_named():
    from acoustics_casadi.persistence.results import ControllerResult, OpenRoomResult, RunResult
    from acoustics_casadi.run.warn import config_warnings, run_warnings

    c = ControllerResult(name="k", kind="lqg", alpha=None, gamma=None, order=2, n_controls=1,
                         n_sensors=1, stable_with_truth=True, reduction_db_at_mode1=1.0,
                         max_increase_db_residual=None, max_reduction_db_controlled=1.0,
                         decay_time_60db_s=math.nan, least_damped_hz=30.0,
                         least_damped_zeta=0.005, max_real_pole=-1.0,
                         nominal_closed_loop_stable=True, synthesis_s=0.0,
                         max_increase_db_any=0.5, max_increase_hz_any=40.0,
                         max_increase_db_below_mode1=0.1)
    o = OpenRoomResult(decay_time_60db_s=1.0, peak_energy=1.0, least_damped_hz=30.0,
                       least_damped_zeta=0.01, mode1_peak_hz=30.0)
    res = RunResult(model="m", description="", acoustics_casadi_version="0", model_file=None,
                    signals=None, open=o, controllers=[c], nominal_frequencies_hz=[30.0],
                    truth_frequencies_hz=[30.0], nominal=None, truth=None, units=None)
    assert run_warnings(res, 3.0) == []                    # without the model file: as before
    cfg = parse_model(_swap("cutoff_hz = 380.0", "cutoff_hz = 0.38"))
    warns = run_warnings(res, 3.0, config_warnings(cfg))
    assert [w.category for w in warns] == ["weight_cutoff", "missing_metric", "missing_metric"]
    assert warns[0].controller == ""
    named = {w.message.split(": ")[1].split(" is null")[0] for w in warns[1:]}
    assert named == {"decay_time_60db_s", "max_increase_db_residual"}
    assert "duration_s" in warns[1].message or "duration_s" in warns[2].message


def test_a_run_folder_names_every_null_metric(tmp_path):
    """End to end: a response too short to decay 60 dB gives null decay times, each named."""
    from acoustics_casadi.run.pipeline import compute_run
    from acoustics_casadi.run.warn import config_warnings, run_warnings

    cfg = load("paper2d").replace(hinf={"alphas": [0.25]}, simulation={"duration_s": 0.1,
                                                                       "n_samples": 200},
                                  spectra={"n_points": 300})
    res = compute_run(cfg).results
    data = res.to_json()
    warns = run_warnings(res, cfg.report.max_increase_db, config_warnings(cfg))
    messages = " ".join(w.message for w in warns)
    nulls = [(c["name"], k) for c in data["controllers"] if c["stable_with_truth"]
             for k, v in c.items() if k in ("decay_time_60db_s", "reduction_db_at_mode1",
                                            "max_increase_db_above_mode8") and v is None]
    assert nulls, json.dumps(data["controllers"])[:300]
    for name, key in nulls:
        assert f"{name}: {key} is null" in messages
    assert "short_response" in {w.category for w in warns}


def test_a_too_fine_mesh_names_the_key_that_sets_it():
    cabin = (ROOT / "models" / "cabin2d.toml").read_text()
    text = _swap("h = 0.05 ", "h = 0.0002 ", cabin)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.startswith("h = 0.0002"))
    with pytest.raises(ConfigError, match=rf"^c.toml, line {line}: geometry.h: .*a larger "
                                        rf"\[geometry\] h"):
        check_cost(parse_model(text, "c.toml"))
    grid = _swap("nx = 24 ", "nx = 20000 ", _swap("ny = 20 ", "ny = 20000 "))
    with pytest.raises(ConfigError, match=r"geometry.nx: .*nominal FEM \(400,040,001 DOF"):
        check_cost(parse_model(grid, "p.toml"))      # 20001^2 nodes of a 20000 x 20000 grid
