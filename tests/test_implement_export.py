"""The export folder and the ``export`` command: the files agree with each other and with the
sampled loop; bad input is refused with a clear message; the folder is written completely or not
at all."""

import json
from pathlib import Path

import numpy as np
import pytest

from paper_case import paper_truth
from test_implement_case import ALPHA, paper_continuous, paper_gp, paper_implementation

from acoustics_casadi.cli.main import main
from acoustics_casadi.implement import export as ex
from acoustics_casadi.implement import sampled as S
from acoustics_casadi.implement.discretise import DiscreteSystem
from acoustics_casadi.implement.sos import sos_response

MODEL = Path(__file__).resolve().parents[1] / "models" / "paper2d.toml"
NAME = f"hinf_alpha{ALPHA:g}"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run folder with what `export` reads (results.json, the generalized plant, the truth
    plant), written from the paper-case objects."""
    run = tmp_path_factory.mktemp("run")
    (run / "systems").mkdir()
    gp, tr = paper_gp(), paper_truth()
    np.savez(run / "systems" / f"generalized_plant_{NAME}.npz", A=gp.A, B=gp.B, C=gp.C, D=gp.D)
    A, B, Cp, Ce = tr.state_matrices()
    ins = ["primary", "control"]
    np.savez(run / "systems" / "truth_plant.npz", A=A,
             B=B[:, [tr.source_index(n) for n in ins]], C=np.vstack([Cp, Ce]),
             D=np.zeros((1 + Ce.shape[0], 2)), input_names=np.array(ins),
             output_names=np.array(["mic"] + [f"e{k}" for k in range(Ce.shape[0])]))
    results = {
        "model_file": str(MODEL),
        "signals": {"primary": "primary", "controls": ["control"], "sensors": ["mic"],
                    "primaries": ["primary"]},
        "nominal": {"n_modes": 7}, "nominal_frequencies_hz": list(gp.info["nominal"].frequencies_hz),
        "truth_frequencies_hz": list(tr.frequencies_hz),
        "controllers": [{"name": NAME, "kind": "hinf", "alpha": ALPHA, "order": 45,
                         "gamma": paper_continuous().gamma, "stable_with_truth": True,
                         "reduction_db_at_mode1": 14.1, "max_increase_db_residual": 0.21,
                         "decay_time_60db_s": 0.327},
                        {"name": "lqg", "kind": "lqg", "alpha": None}]}
    (run / "results.json").write_text(json.dumps(results))
    return run


def _export(run_dir, out, *extra):
    return main(["export", str(run_dir), "--controller", NAME, "--fs", "4000", "--latency", "1",
                 "--out", str(out), "--quiet", *extra])


def test_export_files_agree(run_dir, tmp_path):
    out = tmp_path / "dsp"
    assert _export(run_dir, out, "--order", "12") == 0
    info = json.loads((out / "export.json").read_text())
    assert sorted(p.name for p in out.iterdir()) == info["files"]
    for f in ("controller.c", "controller.h", "controller_discrete.npz", "sos.csv", "bode.png",
              "report.md"):
        assert f in info["files"]
    assert info["order"] == 12 and info["fs_hz"] == 4000 and info["latency_samples"] == 1
    assert set(info["c_functions"]) == {"controller_step", "controller_sos_double",
                                        "controller_sos_float"}
    # the saved state space, closed with the truth model again, gives the recorded metrics
    d = np.load(out / "controller_discrete.npz")
    K = DiscreteSystem(d["A"], d["B"], d["C"], d["D"], float(d["dt"]))
    assert K.order == 12 and np.isclose(K.dt, 2.5e-4)
    m = S.sampled_metrics(paper_truth(), S.sampled_loop(paper_truth(), K, 1))
    assert m.stable_with_truth == info["metrics"]["stable_with_truth"] is True
    assert abs(m.reduction_db_at_mode1 - info["metrics"]["reduction_db_at_mode1"]) < 1e-9
    assert abs(m.max_increase_db_residual - info["metrics"]["max_increase_db_residual"]) < 1e-9
    # export.json keeps the deprecated aliases of the band metrics, equal to the band keys
    for part in (info["metrics"], info["metrics_full_order"], info["continuous_reference"]):
        assert part["max_increase_db_above_mode8"] == part["max_increase_db_residual"]
        assert part["max_reduction_db_below_mode7"] == part["max_reduction_db_controlled"]
    assert info["metrics"]["max_increase_hz_above_mode8"] == info["metrics"]["max_increase_hz_residual"]
    # sos.csv: the header says where the gain is; its cascade is the state space's response
    head = (out / "sos.csv").read_text().splitlines()[0]
    assert "gain folded into the first section" in head
    sos = np.loadtxt(out / "sos.csv", delimiter=",")
    f = np.linspace(1, 1999, 3000)
    H = np.abs(K.response(f)[0, 0])
    keep = H >= 1e-3 * H.max()
    assert np.max(np.abs(20 * np.log10(np.abs(sos_response(sos, f, 4000.0))[keep] / H[keep]))) < 0.1
    # a rerun replaces an earlier export
    assert _export(run_dir, out, "--order", "10") == 0
    assert json.loads((out / "export.json").read_text())["order"] == 10


def test_refuses_a_foreign_folder(run_dir, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert _export(run_dir, out) == 2
    assert "not an earlier export" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "keep me" and len(list(out.iterdir())) == 1


def test_written_completely_or_not_at_all(run_dir, tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("disk full")
    monkeypatch.setattr(ex, "generate_c", boom)
    out = tmp_path / "x" / "dsp"
    with pytest.raises(RuntimeError, match="disk full"):
        ex.write_export(paper_implementation(16, 1), out)
    assert not out.exists() and not out.parent.exists()     # the parent it made is gone too
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, message", [
    (["--fs", "500"], "twice the highest nominal mode"),
    (["--fs", "900"], "twice W_s's cut-off"),
    (["--latency", "-1"], "latency must be >= 0"),
    (["--order", "0"], "order must be >= 1"),
    (["--order", "99"], "between 1 and the full order 48"),
    (["--controller", "nope"], "no controller named 'nope'"),
    (["--controller", "lqg"], "lqg controller"),
])
def test_bad_input(run_dir, tmp_path, capsys, args, message):
    base = {"--controller": NAME, "--fs": "4000", "--latency": "1"}
    base.update(dict(zip(args[::2], args[1::2])))
    argv = ["export", str(run_dir), "--out", str(tmp_path / "o"), "--quiet"]
    for k, v in base.items():
        argv += [k, v]
    argv += [a for a in args if a not in base and a not in base.values()]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert not (tmp_path / "o").exists()


def test_export_and_run_never_replace_each_others_folders(tmp_path):
    """One writer, two policies: an export is refused on a run's results folder (it has no
    export.json of this kind), and a run's --force on an export folder (it has no run marker);
    both leave the other's files as they were. An earlier export is replaced."""
    from acoustics_casadi.persistence.files import NotAResultsFolderError, atomic_output

    impl = paper_implementation(16, 1)
    run_out = tmp_path / "run"
    with atomic_output(run_out) as tmp:
        (tmp / "results.json").write_text("{}")
    before = sorted(p.name for p in run_out.iterdir())
    with pytest.raises(ex.ExportExistsError, match="not an earlier export"):
        ex.write_export(impl, run_out)
    assert sorted(p.name for p in run_out.iterdir()) == before

    exp_out = tmp_path / "dsp"
    first = ex.write_export(impl, exp_out)
    with pytest.raises(NotAResultsFolderError):
        with atomic_output(exp_out, force=True) as tmp:
            (tmp / "results.json").write_text("{}")
    assert sorted(p.name for p in exp_out.iterdir()) == first["files"]
    again = ex.write_export(impl, exp_out)                      # an earlier export: replaced
    assert sorted(p.name for p in exp_out.iterdir()) == again["files"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
