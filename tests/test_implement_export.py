"""The export folder and the ``export`` command: the files agree with each other and with the
sampled loop; bad input is refused with a clear message; the folder is written completely or not
at all."""

import json
from pathlib import Path

import numpy as np
import pytest

from test_implement_case import (ALPHA, paper_continuous, paper_gp, paper_implementation,
                                 paper_nominal_plant, paper_truth_plant)

from acoustics_casadi.cli.main import main
from acoustics_casadi.implement import export as ex, sampled as S
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.implement.sos import sos_response

MODEL = Path(__file__).resolve().parents[1] / "models" / "paper2d.toml"
NAME = f"hinf_alpha{ALPHA:g}"
RATE = "rate_feedback_gain0.01"


def _rate_controller():
    """Direct collocated feedback u = -g L(s) p at g = 0.01 (1/s)/Pa, L 2nd order at 1 kHz
    (models/paper2d_rate.toml): a design without a generalized plant."""
    from acoustics_casadi.synthesis.designs.rate_feedback import rate_feedback_controller

    return rate_feedback_controller(0.01, 1, 1000.0, 2, inputs=["mic"], outputs=["control"])


def _save_plant(path, plant):
    from acoustics_casadi.persistence.files import save_system

    sys = plant.to_statespace()
    save_system(path, sys.A, sys.B, sys.C, sys.D, list(sys.input_labels), list(sys.output_labels),
                description=plant.description)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run folder with what `export` reads (results.json, the generalized plant, the nominal
    and truth plants, the controller of a design without a generalized plant), written from the
    paper-case objects."""
    from acoustics_casadi.persistence.files import save_system

    run = tmp_path_factory.mktemp("run")
    (run / "systems").mkdir()
    gp, tr = paper_gp(), paper_truth_plant()
    np.savez(run / "systems" / f"generalized_plant_{NAME}.npz", A=gp.A, B=gp.B, C=gp.C, D=gp.D)
    _save_plant(run / "systems" / "truth_plant.npz", tr)
    _save_plant(run / "systems" / "nominal_plant.npz", paper_nominal_plant())
    K = _rate_controller()
    save_system(run / "systems" / f"{RATE}.npz", K.A, K.B, K.C, K.D, ["mic"], ["control"])
    results = {
        "model_file": str(MODEL),
        "signals": {"primary": "primary", "controls": ["control"], "sensors": ["mic"],
                    "primaries": ["primary"]},
        "nominal": {"n_modes": 7},
        "nominal_frequencies_hz": list(gp.plant.modal_frequencies_hz),
        "truth_frequencies_hz": list(tr.modal_frequencies_hz),
        "controllers": [{"name": NAME, "kind": "hinf", "alpha": ALPHA, "order": 45,
                         "gamma": paper_continuous().gamma, "stable_with_truth": True,
                         "reduction_db_at_mode1": 14.1, "max_increase_db_residual": 0.21,
                         "decay_time_60db_s": 0.327},
                        {"name": "lqg", "kind": "lqg", "alpha": None},
                        {"name": RATE, "kind": "rate_feedback", "alpha": None, "order": 2,
                         "gamma": None, "stable_with_truth": True,
                         "reduction_db_at_mode1": 7.4, "max_increase_db_above_mode8": 2.5}]}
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
    m = S.sampled_metrics(paper_truth_plant(), S.sampled_loop(paper_truth_plant(), K, 1))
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
    (["--controller", "lqg"], "lqg.npz' is missing"),            # exportable, but not written
    (["--controller", RATE, "--route", "design-discrete"], "a design without one takes route"),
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


def test_refuses_a_kind_the_registry_says_is_not_exportable(run_dir, tmp_path, capsys,
                                                            monkeypatch):
    """Which designs the export takes is the design registry's word (DesignKind.exportable)."""
    import dataclasses

    from acoustics_casadi.synthesis import designs

    monkeypatch.setitem(designs._KINDS, "lqg",
                        dataclasses.replace(designs.kind("lqg"), exportable=False))
    out = tmp_path / "o"
    assert main(["export", str(run_dir), "--controller", "lqg", "--fs", "4000", "--latency", "1",
                 "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "lqg controller" in err and "cannot put on a DSP" in err and NAME in err
    assert not out.exists()


def test_export_of_a_design_without_a_generalized_plant(run_dir, tmp_path):
    """Direct collocated feedback (no generalized plant): the run's controller reduced by
    balanced truncation and discretised (Tustin at the truth's mode 1), its SOS and C code, and
    the sampled loop with the truth plant as recorded."""
    from acoustics_casadi.implement import discretise as dis

    out = tmp_path / "rate"
    assert main(["export", str(run_dir), "--controller", RATE, "--fs", "4000", "--latency", "1",
                 "--out", str(out), "--quiet"]) == 0
    info = json.loads((out / "export.json").read_text())
    assert sorted(p.name for p in out.iterdir()) == info["files"]
    assert info["route"] == "discretise" and info["gamma_design"] is None
    assert info["pade_order"] is None and info["order"] == info["full_order"] == 2
    assert info["units"]["input"] == "microphone pressure, Pa"
    d = np.load(out / "controller_discrete.npz")
    K = DiscreteSystem(d["A"], d["B"], d["C"], d["D"], float(d["dt"]))
    f1 = float(paper_truth_plant().modal_frequencies_hz[0])
    ref = dis.c2d_tustin(_rate_controller(), 1 / 4000.0, f1)
    f = np.linspace(1, 1999, 500)
    np.testing.assert_allclose(K.response(f), ref.response(f), rtol=1e-10)
    m = S.sampled_metrics(paper_truth_plant(), S.sampled_loop(paper_truth_plant(), K, 1))
    assert m.stable_with_truth == info["metrics"]["stable_with_truth"] is True
    assert abs(m.reduction_db_at_mode1 - info["metrics"]["reduction_db_at_mode1"]) < 1e-9
    assert m.reduction_db_at_mode1 > 6.0
    assert main(["export", str(run_dir), "--controller", RATE, "--fs", "4000", "--latency", "1",
                 "--order", "1", "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "export.json").read_text())["order"] == 1


def test_export_and_run_never_replace_each_others_folders(tmp_path):
    """One writer, two policies: an export is refused on a run's results folder (it has no
    export.json of this kind), and a run's --force on an export folder (it has no run marker);
    both leave the other's files as they were. An earlier export is replaced."""
    from acoustics_casadi.persistence.files import OutputExistsError, atomic_output

    impl = paper_implementation(16, 1)
    run_out = tmp_path / "run"
    with atomic_output(run_out) as tmp:
        (tmp / "results.json").write_text("{}")
    before = sorted(p.name for p in run_out.iterdir())
    with pytest.raises(ImplementError, match="not an earlier export"):
        ex.write_export(impl, run_out)
    assert sorted(p.name for p in run_out.iterdir()) == before

    exp_out = tmp_path / "dsp"
    first = ex.write_export(impl, exp_out)
    with pytest.raises(OutputExistsError):
        with atomic_output(exp_out, force=True) as tmp:
            (tmp / "results.json").write_text("{}")
    assert tuple(sorted(p.name for p in exp_out.iterdir())) == first.files
    again = ex.write_export(impl, exp_out)                      # an earlier export: replaced
    assert tuple(sorted(p.name for p in exp_out.iterdir())) == again.files
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_implement_controller_takes_a_generalized_plant_or_a_controller():
    """Either the generalized plant (designed again for the sample rate) or the controller of a
    design without one (with the nominal plant, or its modes), never both or neither; route
    design-discrete needs the generalized plant."""
    from acoustics_casadi.core.errors import InputError
    from acoustics_casadi.implement.design import implement_controller

    K, tr, nom = _rate_controller(), paper_truth_plant(), paper_nominal_plant()
    with pytest.raises(InputError, match="or the controller"):
        implement_controller(None, tr, 4000.0, 1)
    with pytest.raises(InputError, match="not both"):
        implement_controller(paper_gp(), tr, 4000.0, 1, controller=K)
    with pytest.raises(InputError, match="takes route 'discretise'"):
        implement_controller(None, tr, 4000.0, 1, controller=K, nominal=nom,
                             route="design-discrete")
    with pytest.raises(InputError, match="nominal modes"):
        implement_controller(None, tr, 4000.0, 1, controller=K)
    with pytest.raises(InputError, match="twice the highest nominal mode"):
        implement_controller(None, tr, 500.0, 1, controller=K, nominal=nom)
    impl = implement_controller(None, tr, 4000.0, 0, controller=K, nominal=nom, ws_cutoff=1e4)
    assert impl.gamma is None and impl.full_continuous.nstates == 2          # W_s: no part here
    assert impl.inputs == ("mic",) and impl.outputs == ("control",)


def test_a_sampled_loop_the_controller_destabilises_says_what_to_change():
    """An LQG controller too aggressive for 4 kHz and one sample of latency (r = 1e-3 on the
    paper's case; r = 2e-3 is stable there): the error names the sample rate, the latency and,
    as the design has no generalized plant, LQG's control_weight, not an alpha it does not
    have; a larger r (less gain) is stable."""
    from acoustics_casadi.implement.design import implement_controller
    from acoustics_casadi.synthesis import lqg

    nom, tr = paper_nominal_plant(), paper_truth_plant()
    K = lqg.lqg_design(nom, 1e-3, 1.0, 1.0).controller
    with pytest.raises(ImplementError, match="destabilises the truth model") as info:
        implement_controller(None, tr, 4000.0, 1, controller=K, nominal=nom)
    assert "raise fs, lower the latency" in str(info.value) and "control_weight" in str(info.value)
    assert "alpha" not in str(info.value)
    impl = implement_controller(None, tr, 4000.0, 1, controller=lqg.lqg_design(nom, 4e-3, 1.0,
                                                                              1.0).controller,
                                nominal=nom)
    assert impl.metrics.stable_with_truth
