"""Issue 4 "what it must show", checked on a full run of models/paper2d.toml (about 10 s)."""

import csv
import json

import numpy as np
import pytest

from acoustics_casadi.analysis.loops import close_loop
from acoustics_casadi.config.schema import load_model
from acoustics_casadi.run.pipeline import run_model
from acoustics_casadi.run.files import load_system
from acoustics_casadi.analysis.spectra import energy_spectrum, to_db
from acoustics_casadi.run.build import build_truth

MODEL = "models/paper2d.toml"


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "paper2d"
    res = run_model(load_model(MODEL), out, quiet=True)
    return out, res


def test_results_json_matches_return(paper_run):
    out, res = paper_run
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["controllers"] == json.loads(json.dumps(res["controllers"]))
    for key in ("open", "controllers", "nominal_frequencies_hz", "truth_frequencies_hz", "timings_s"):
        assert key in on_disk
    for stage in ("assembly", "modes", "synthesis", "simulation", "spectra", "figures",
                  "synthesis_per_controller"):
        assert on_disk["timings_s"][stage] is not None and on_disk["timings_s"][stage] >= 0
    assert len(on_disk["truth_frequencies_hz"]) == 51 and len(on_disk["nominal_frequencies_hz"]) == 7


def test_paper_targets(paper_run):
    """Paper section 4.2: stable H-inf loops, faster decay with alpha, ~13 dB at mode 1, unchanged
    above mode 8; LQG on the same nominal model raises the residual modes (Fig. 14)."""
    _, res = paper_run
    hinf = sorted([c for c in res["controllers"] if c["kind"] == "hinf"], key=lambda c: c["alpha"])
    lqg = [c for c in res["controllers"] if c["kind"] == "lqg"][0]
    assert len(hinf) >= 2
    assert all(c["stable_with_truth"] for c in hinf)
    decay = [res["open"]["decay_time_60db_s"]] + [c["decay_time_60db_s"] for c in hinf]
    assert all(a > b for a, b in zip(decay, decay[1:])), decay
    assert hinf[-1]["reduction_db_at_mode1"] >= 13.0
    assert all(c["max_increase_db_above_mode8"] <= 1.0 for c in hinf)
    assert lqg["stable_with_truth"]
    assert lqg["reduction_db_at_mode1"] >= hinf[-1]["reduction_db_at_mode1"]
    assert lqg["max_increase_db_above_mode8"] > 1.5
    assert lqg["max_increase_db_above_mode8"] >= 3 * hinf[-1]["max_increase_db_above_mode8"]


def test_systems_reproduce_the_results(paper_run):
    """The saved truth plant and controller alone (no package code beyond reading) give the same
    closed loop: same poles, and the same mode-1 level as spectra.csv."""
    out, res = paper_run
    names = sorted(p.stem for p in (out / "systems").iterdir())
    ctrl_names = [c["name"] for c in res["controllers"]]
    for n in ctrl_names + ["nominal_plant", "truth_plant"] + [f"generalized_plant_{c}" for c in ctrl_names if c != "lqg"]:
        assert n in names
    d = np.load(out / "systems" / "truth_plant.npz")
    assert list(d["input_names"]) == ["primary", "control"]
    assert list(d["output_names"][:2]) == ["mic", "e0"] and d["C"].shape[0] == 1 + 102
    truth = build_truth(load_model(MODEL))
    A, B, Cp, Ce = truth.state_matrices()
    np.testing.assert_allclose(d["A"], A)
    np.testing.assert_allclose(d["C"][1:], Ce)
    name = [c["name"] for c in res["controllers"] if c["kind"] == "hinf"][-1]
    K = np.load(out / "systems" / f"{name}.npz")
    assert list(K["input_names"]) == ["mic"] and K["B"].shape[1] == 1 and K["C"].shape[0] == 1
    # closed loop by hand, u = K y:  A_cl = [[A + Bu Dk Cy, Bu Ck], [Bk Cy, Ak]]
    Bu, Cy = d["B"][:, [1]], d["C"][[0]]
    Acl = np.block([[d["A"] + Bu @ K["D"] @ Cy, Bu @ K["C"]], [K["B"] @ Cy, K["A"]]])
    assert np.max(np.linalg.eigvals(Acl).real) < 0
    loop = close_loop(truth, load_system(out / "systems" / f"{name}.npz"))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Acl)), np.sort_complex(loop.poles()),
                               rtol=1e-9, atol=1e-9)
    rows = list(csv.reader(open(out / "spectra.csv")))
    header = rows[0]
    assert header[0] == "frequency_hz" and f"{name}_db" in header and "open_db" in header
    data = np.array(rows[1:], dtype=float)
    k = np.argmin(np.abs(data[:, 0] - 200.0))
    level = to_db(energy_spectrum(loop, [data[k, 0]]))[0]
    assert level == pytest.approx(data[k, header.index(f"{name}_db")], abs=1e-9)


def test_files_and_report(paper_run):
    out, res = paper_run
    files = {p.name for p in out.iterdir()}
    assert {"results.json", "spectra.csv", "impulse.csv", "report.md", "systems"} <= files
    pngs = [f for f in files if f.endswith(".png")]
    assert "impulse_hinf.png" in pngs and "spectrum_lqg.png" in pngs
    assert all(f"spectrum_{c['name']}.png" in pngs for c in res["controllers"])
    for f in pngs:
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    assert all(f"]({f})" in report for f in pngs)
    head = (out / "impulse.csv").read_text().splitlines()[0].split(",")
    assert head[:2] == ["time_s", "E_open"]


def test_interrupted_run_leaves_nothing(tmp_path):
    def boom(gp, cfg):
        raise KeyboardInterrupt
    out = tmp_path / "x"
    with pytest.raises(KeyboardInterrupt):
        run_model(load_model(MODEL), out, hinf_design=boom)
    assert list(tmp_path.iterdir()) == []


def test_failure_while_writing_leaves_nothing(tmp_path, monkeypatch):
    import acoustics_casadi.run.report as report

    def broken(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(report, "write_report", broken)
    cfg = load_model(MODEL)
    with pytest.raises(OSError, match="disk full"):
        run_model(cfg, tmp_path / "x", figures=False, lqg_design=False,
                  hinf_design=lambda gp, c: _static(), )
    assert list(tmp_path.iterdir()) == []


def _static():
    import control
    from types import SimpleNamespace
    return SimpleNamespace(controller=control.ss([[-1000.0]], [[1.0]], [[-1e-3]], [[0.0]]), gamma=1.0)
