"""Tests of ``acoustics-casadi run``: outputs, refusal of an existing folder, bad model files."""

import json
from pathlib import Path


from acoustics_casadi.cli.main import main

PAPER = Path("models/paper2d.toml").read_text()


def _small(tmp_path, text=None):
    """The paper model with a shorter horizon, a coarser spectrum and a single alpha (fast)."""
    text = (text or PAPER).replace("alphas = [0.1, 0.25, 0.5]", "alphas = [0.5]")
    text = text.replace("duration_s = 1.5", "duration_s = 0.4").replace("n_samples = 3000", "n_samples = 400")
    text = text.replace("n_points = 4000", "n_points = 400")
    p = tmp_path / "small.toml"
    p.write_text(text)
    return p


def test_run_writes_folder_and_refuses_to_overwrite(tmp_path, capsys):
    model = _small(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "--quiet", "--no-figures"]) == 0
    cap = capsys.readouterr()
    assert cap.err == ""                                   # --quiet: no progress display
    res = json.loads((out / "results.json").read_text())
    assert [c["name"] for c in res["controllers"]] == ["hinf_alpha0.5", "lqg"]
    stamp = (out / "results.json").stat().st_mtime_ns
    assert main(["run", str(model), "--out", str(out), "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "results.json").stat().st_mtime_ns == stamp
    assert main(["run", str(model), "--out", str(out), "--force", "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert "synthesis" in err and "simulation" in err and "hinf_alpha0.5" in err   # progress lines


def test_unknown_key_names_key_and_line(tmp_path, capsys):
    text = PAPER.replace("[lqg]\n", "[lqg]\ncontrol_wieght = 1.0\n")
    model = _small(tmp_path, text)
    line = model.read_text().splitlines().index("control_wieght = 1.0") + 1
    assert main(["run", str(model), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "control_wieght" in err and f"line {line}" in err
    assert not (tmp_path / "o").exists()


def test_wrong_type_and_bad_truth(tmp_path, capsys):
    model = _small(tmp_path, PAPER.replace("n_modes = 51", 'n_modes = "many"'))
    assert main(["run", str(model), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "n_modes" in capsys.readouterr().err
    geometry = PAPER[PAPER.index("[geometry]"):PAPER.index("[medium]")]  # the rectangle's keys
    text = PAPER.replace(geometry, '[geometry]\nkind = "mesh"\nfile = "room.msh"\n\n')
    model = _small(tmp_path, text)
    assert main(["run", str(model), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "analytic truth model exists only for a rectangle or a box" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
