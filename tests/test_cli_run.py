"""Tests of ``acoustics-casadi run``: outputs, refusal of an existing folder, bad model files."""

import json
import signal
from pathlib import Path

import pytest


from acoustics_casadi.cli.main import main
from acoustics_casadi.persistence.files import MARKER

PAPER = (Path(__file__).resolve().parents[1] / "models" / "paper2d.toml").read_text()


def _small(tmp_path, text=None):
    """The paper model with a shorter horizon, a coarser spectrum and a single alpha (fast)."""
    text = (text or PAPER).replace("alphas = [0.1, 0.25, 0.5]", "alphas = [0.5]")
    text = text.replace("duration_s = 7.0", "duration_s = 0.4").replace("n_samples = 7000", "n_samples = 400")
    text = text.replace("n_points = 4000", "n_points = 400")
    p = tmp_path / "small.toml"
    p.write_text(text)
    return p


def test_run_writes_folder_and_refuses_to_overwrite(tmp_path, capsys):
    model = _small(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "--quiet", "--no-figures"]) == 0
    cap = capsys.readouterr()
    assert all(" WARNING (" in line for line in cap.err.splitlines())   # --quiet: warnings only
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


def _edited(text, *pairs):
    """``text`` with each ``(old, new)`` replaced; fails if ``old`` is not in it."""
    for old, new in pairs:
        assert old in text, f"{old!r} not in the model file"
        text = text.replace(old, new)
    return text


def _listing(folder):
    return sorted((str(p.relative_to(folder)), p.stat().st_mtime_ns) for p in folder.rglob("*"))


def test_force_on_the_current_folder_is_refused(tmp_path, monkeypatch, capsys):
    """``--out . --force`` once deleted the folder's other files, the model file included."""
    (tmp_path / "paper2d.toml").write_text(PAPER)
    (tmp_path / "notes.txt").write_text("mine")
    before = _listing(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "paper2d.toml", "--out", ".", "--force", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "refusing to replace" in err and "model file" in err and len(err.strip().splitlines()) == 1
    assert _listing(tmp_path) == before


def test_force_on_the_models_folder_is_refused(tmp_path, monkeypatch, capsys):
    models = tmp_path / "models"
    models.mkdir()
    (models / "paper2d.toml").write_text(PAPER)
    (models / MARKER).write_text("acoustics-casadi 0")       # even a marker does not help
    before = _listing(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "models/paper2d.toml", "--out", "models", "--force", "--quiet"]) == 2
    assert "model file" in capsys.readouterr().err
    assert _listing(tmp_path) == before


def test_force_on_a_foreign_folder_is_refused(tmp_path, capsys):
    model = _small(tmp_path)
    out = tmp_path / "photos"
    out.mkdir()
    (out / "a.jpg").write_bytes(b"\xff\xd8")
    before = _listing(out)
    assert main(["run", str(model), "--out", str(out), "--force", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "not a results folder" in err and str(out) in err
    assert _listing(out) == before


def test_results_folder_repeats_the_run(tmp_path):
    """model.toml in the folder is the model file as given; it resolves to the same configuration
    (up to the path), and resolved.json is that configuration."""
    from acoustics_casadi.config.schema import load_model

    model = _small(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert (out / "model.toml").read_text() == model.read_text()
    again, first = load_model(out / "model.toml").resolved(), load_model(model).resolved()
    assert str(again.pop("path")) == str(out / "model.toml") and str(first.pop("path")) == str(model)
    assert again == first
    resolved = json.loads((out / "resolved.json").read_text())
    resolved.pop("path")
    assert resolved == json.loads(json.dumps(first))
    res = json.loads((out / "results.json").read_text())
    assert res["files"]["model"] == "model.toml" and res["files"]["resolved"] == "resolved.json"


def test_sigint_during_simulation(tmp_path):
    """Ctrl-C inside the CasADi CVODES integrator: rc 130, one line 'interrupted', no folder, no
    temporary folder, and no 'simulation done'."""
    import os
    import signal
    import subprocess
    import sys
    import time

    text = _edited(PAPER, ("alphas = [0.1, 0.25, 0.5]", "alphas = [0.5]"),
                   ("duration_s = 7.0", "duration_s = 60.0"), ("n_samples = 7000", "n_samples = 6000"),
                   ("n_modes = 51                # non-rigid modes, the 51st at about 995 Hz\n"
                    "modal_ratio = 0.01", "n_modes = 51\nmodal_ratio = 1e-5"))   # no mode decays
    model = tmp_path / "long.toml"
    model.write_text(text)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from acoustics_casadi.cli.main import "
                             "main; sys.exit(main())", "run", str(model),
                             "--out", str(out), "--no-figures"], stderr=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if "] simulation:" in line:
            break
    else:
        proc.wait()
        raise AssertionError("no simulation stage: " + "".join(lines))
    time.sleep(1.0)                       # inside an integrator call (60 s of E(t) take ~40 s)
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == 130
    assert rest.strip().splitlines() == ["interrupted"], rest
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


def test_mesh_files_go_along(tmp_path):
    """A mesh named by a relative path is copied, so model.toml in the folder loads alone."""
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.fem.mesh import Mesh
    from acoustics_casadi.run.outputs import write_model_files
    from acoustics_casadi.run.settings import ModelFiles

    (tmp_path / "meshes").mkdir()
    Mesh.rectangle(1.40, 1.17, 6, 5).write(tmp_path / "meshes" / "room.msh")
    Mesh.rectangle(1.40, 1.17, 12, 10).write(tmp_path / "meshes" / "fine.msh")
    text = _edited(PAPER, ('kind = "rectangle"', 'kind = "mesh"\nfile = "meshes/room.msh"'),
                   ("lx = 1.40 ", "# lx"), ("ly = 1.17 ", "# ly"), ("nx = 24 ", "# nx"),
                   ("ny = 20 ", "# ny"), ('kind = "analytic"', 'kind = "fem"\nmesh_file = "meshes/fine.msh"'))
    (tmp_path / "m.toml").write_text(text)
    cfg = load_model(tmp_path / "m.toml")
    out = tmp_path / "out"
    out.mkdir()
    write_model_files(ModelFiles.of(cfg), out)
    assert (out / "meshes" / "room.msh").read_bytes() == (tmp_path / "meshes" / "room.msh").read_bytes()
    assert (out / "meshes" / "fine.msh").is_file()
    again = load_model(out / "model.toml")
    assert Mesh.read(again.base_dir / again.geometry.file).n_nodes == 42


def test_strict_exit_code_follows_the_warning_threshold(tmp_path, capsys):
    """paper2d at α = 0.5 raises the microphone pressure by about 9.3 dB below mode 1: a warning
    with the default 3 dB threshold (``--strict``: exit 3), none with a 10 dB one (exit 0)."""
    strict = _small(tmp_path)
    assert main(["run", str(strict), "--out", str(tmp_path / "a"), "--no-figures", "--strict"]) == 3
    err = capsys.readouterr().err
    assert "warning (increase): hinf_alpha0.5: the pressure at microphone mic" in err
    # a horizon long enough for the open room's decay (a 0.4 s one is itself a warning): the 0 Hz
    # mode's 4.7 s
    lenient = _small(tmp_path, PAPER + "\n[report]\nmax_increase_db = 10.0\n")
    lenient.write_text(_edited(lenient.read_text(), ("duration_s = 0.4", "duration_s = 7.0"),
                               ("n_samples = 400", "n_samples = 2000")))
    assert main(["run", str(lenient), "--out", str(tmp_path / "b"), "--no-figures", "--strict",
                 "--quiet"]) == 0
    res = json.loads((tmp_path / "b" / "results.json").read_text())
    assert res["warnings"] == []
    assert "report.html" in {p.name for p in (tmp_path / "b").iterdir()}



def _swallow_during_assembly(monkeypatch, signum):
    """CasADi, converting its arguments, calls the Python property ``SX.shape`` and clears any
    error it raises: a signal whose handler runs there has its interrupt swallowed (seen with
    SIGTERM under load, inside the element kernels' ``ca.jacobian``). This makes the handler
    that main() installed run exactly there, once, right after the FEM assembly."""
    import casadi as ca

    from acoustics_casadi.run import pipeline

    shape, fem, calls = ca.SX.shape, pipeline._fem, []

    def interrupted_shape(self):
        if not calls:
            calls.append(signum)
            signal.getsignal(signum)(signum, None)   # what the interpreter runs on the signal
        return shape.fget(self)

    def fem_then_casadi(cfg):
        out = fem(cfg)
        monkeypatch.setattr(ca.SX, "shape", property(interrupted_shape))
        x = ca.SX.sym("x", 2)
        calls.append(ca.jacobian(x, x).shape)        # CasADi returns: the interrupt is lost
        monkeypatch.setattr(ca.SX, "shape", shape)
        return out

    monkeypatch.setattr(pipeline, "_fem", fem_then_casadi)
    return calls


@pytest.mark.parametrize("signum, code, word", [(signal.SIGTERM, 143, "terminated"),
                                                (signal.SIGINT, 130, "interrupted")])
def test_an_interrupt_casadi_swallowed_ends_the_run_at_the_end_of_the_stage(
        tmp_path, capsys, monkeypatch, signum, code, word):
    """Before, such a run went on to the end, wrote its folder and exited 0 (the CI saw
    test_sigterm_is_one_line_and_143 fail so): the end of the stage now raises it again."""
    calls = _swallow_during_assembly(monkeypatch, signum)
    out = tmp_path / "out"
    assert main(["run", str(_small(tmp_path)), "--out", str(out), "--no-figures"]) == code
    assert calls == [signum, (2, 2)]                 # the handler ran; CasADi swallowed it
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == word and "Traceback" not in err, err
    assert "assembly done" not in err and "] modes" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]
