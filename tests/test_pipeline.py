"""A full run of models/paper2d.toml checked by independent recomputation.

Everything below is rebuilt from the files of the results folder with plain numpy/scipy (and
python-control for one cross-check): the closed loops from ``systems/*.npz`` (``u = K y``), the
energy and pressure spectra by direct solves ``C (j w I - A)^{-1} B``, ``E(t)`` by ``scipy.linalg.expm``,
the band metrics from ``spectra.csv`` and the decay times from ``impulse.csv``. None of it calls
the package's loop, spectrum or response code.
"""

import csv
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from acoustics_casadi.config.schema import load_model
from acoustics_casadi.persistence.files import MARKER
from acoustics_casadi.run.pipeline import run_model
from helpers import kinds_replacing, kinds_without

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "paper2d.toml"
C_AIR, LX = 340.0, 1.40


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "paper2d"
    res = run_model(load_model(MODEL), out, quiet=True)
    return out, res, json.loads((out / "results.json").read_text())


def _csv(path):
    rows = list(csv.reader(open(path)))
    return rows[0], np.array(rows[1:], dtype=float)


def _npz(out, name):
    return np.load(out / "systems" / f"{name}.npz")


def _closed_loop(out, name):
    """``(A_cl, B_w, C_e, C_mic)`` from the truth plant and controller files, ``u = K y``:
    ``A_cl = [[A + Bu Dk Cy, Bu Ck], [Bk Cy, Ak]]``."""
    P = _npz(out, "truth_plant")
    ins, outs = list(P["input_names"]), list(P["output_names"])
    A, B, C = P["A"], P["B"], P["C"]
    Bw, Bu = B[:, [ins.index("primary")]], B[:, [ins.index("control")]]
    Cy = C[[outs.index("mic")]]
    Ce = C[[k for k, o in enumerate(outs) if o.startswith("e")]]
    if name == "open":
        return A, Bw, Ce, Cy
    K = _npz(out, name)
    nk = K["A"].shape[0]
    Acl = np.block([[A + Bu @ K["D"] @ Cy, Bu @ K["C"]], [K["B"] @ Cy, K["A"]]])
    pad = np.zeros((1, nk))
    return (Acl, np.vstack([Bw, np.zeros((nk, 1))]), np.hstack([Ce, np.zeros((Ce.shape[0], nk))]),
            np.hstack([Cy, pad]))


def _direct_db(A, B, C, f_hz):
    """``10 log10 sum_rows |C (j 2 pi f I - A)^{-1} B|^2`` by one dense solve per frequency."""
    n = A.shape[0]
    return np.array([10 * np.log10(np.sum(np.abs(C @ np.linalg.solve(2j * np.pi * f * np.eye(n) - A, B)) ** 2))
                     for f in f_hz])


def test_results_json_is_the_returned_result(paper_run):
    out, res, on_disk = paper_run
    assert on_disk == json.loads(json.dumps(res.to_json()))
    for stage in ("assembly", "modes", "synthesis", "simulation", "spectra", "figures",
                  "synthesis_per_controller"):
        assert on_disk["timings_s"][stage] is not None and on_disk["timings_s"][stage] >= 0
    assert len(on_disk["truth_frequencies_hz"]) == 51 and len(on_disk["nominal_frequencies_hz"]) == 7
    assert on_disk["units"]["energy"].startswith("J/m")           # a 2-D room: energy per metre
    assert "per_primary" not in on_disk["open"]                    # one primary source


def test_each_design_records_what_defines_it(paper_run):
    """results.json names each design's point and its table's settings: LQG's r and noise
    intensities are the model file's (read here as plain TOML), H-infinity's alpha its point."""
    import tomllib

    _, _, res = paper_run
    table = tomllib.loads(MODEL.read_text())
    lqg = next(c for c in res["controllers"] if c["kind"] == "lqg")
    want = {"control_weight": 2e-3, "process_noise": 1.0, "sensor_noise": 1.0}
    want.update({k: v for k, v in table.get("lqg", {}).items() if k in want})
    assert lqg["settings"] == want and lqg["settings"]["control_weight"] == 2e-3
    assert lqg["parameters"] == {}
    for c in (c for c in res["controllers"] if c["kind"] == "hinf"):
        assert c["parameters"] == {"alpha": c["alpha"]} and c["settings"] == {}


def test_paper_targets(paper_run):
    """Paper section 4.2: stable H-inf loops, faster decay with alpha, ~13 dB at mode 1, unchanged
    above mode 8; LQG on the same nominal model raises the residual modes (Fig. 14)."""
    _, _, res = paper_run
    hinf = sorted([c for c in res["controllers"] if c["kind"] == "hinf"], key=lambda c: c["alpha"])
    lqg = [c for c in res["controllers"] if c["kind"] == "lqg"][0]
    assert len(hinf) >= 2
    assert all(c["stable_with_truth"] for c in hinf)
    decay = [res["open"]["decay_time_60db_s"]] + [c["decay_time_60db_s"] for c in hinf]
    assert all(a > b for a, b in zip(decay, decay[1:])), decay
    assert hinf[-1]["reduction_db_at_mode1"] >= 13.0
    assert all(c["max_increase_db_residual"] <= 1.0 for c in hinf)
    assert lqg["stable_with_truth"]
    assert lqg["reduction_db_at_mode1"] >= hinf[-1]["reduction_db_at_mode1"]
    assert lqg["max_increase_db_residual"] > 1.5
    assert lqg["max_increase_db_residual"] >= 3 * hinf[-1]["max_increase_db_residual"]


def test_truth_plant_file_is_the_analytic_rectangle(paper_run):
    """The saved truth plant's poles are the rectangle's modes c/2 sqrt((m/Lx)^2 + (n/Ly)^2) with
    zeta = 0.01 (Kuttruff, Room Acoustics, Eq. 3.21) and the 0 Hz mode's leak -1/tau (tau = 1 s),
    and |y_e|^2 = rho/2 |x|^2 over the 2 x 51 + 1 states."""
    out, _, res = paper_run
    P = _npz(out, "truth_plant")
    assert list(P["input_names"]) == ["primary", "control"] and P["C"].shape[0] == 1 + 103
    m, n = np.meshgrid(np.arange(40), np.arange(40))
    f = np.sort((C_AIR / 2 * np.hypot(m / LX, n / 1.17)).ravel())[1:52]
    p = np.linalg.eigvals(P["A"])
    fp = np.sort(np.abs(p[p.imag > 0]) / (2 * np.pi))
    np.testing.assert_allclose(fp, f, rtol=1e-10)
    oscillating = p[p.imag != 0]
    np.testing.assert_allclose(-oscillating.real / np.abs(oscillating), 0.01, rtol=1e-8)
    np.testing.assert_allclose(p[p.imag == 0], [-1.0], rtol=1e-12)      # x_0' = -x_0 / tau
    Ce = P["C"][1:]
    np.testing.assert_allclose(Ce.T @ Ce, 1.21 / 2 * np.eye(103), atol=1e-14)
    np.testing.assert_allclose(res["truth_frequencies_hz"], f, rtol=1e-10)


def test_closed_loops_from_the_system_files(paper_run):
    """Stability and the least-damped pole of every loop, rebuilt from the npz files; the same
    poles as python-control's positive feedback (u = K y)."""
    import control

    out, _, res = paper_run
    P = _npz(out, "truth_plant")
    plant = control.ss(P["A"], P["B"][:, [1]], P["C"][[0]], 0)
    for c in res["controllers"]:
        A = _closed_loop(out, c["name"])[0]
        p = np.linalg.eigvals(A)
        assert (p.real.max() < 0) == c["stable_with_truth"]
        zeta = -p.real / np.abs(p)
        k = np.argmin(zeta)
        assert c["max_real_pole"] == pytest.approx(p.real.max(), rel=1e-9)
        assert c["least_damped_zeta"] == pytest.approx(zeta[k], rel=1e-9)
        assert c["least_damped_hz"] == pytest.approx(abs(p[k].imag) / (2 * np.pi), rel=1e-9)
        K = _npz(out, c["name"])
        ref = control.feedback(plant, control.ss(K["A"], K["B"], K["C"], K["D"]), sign=+1).poles()
        np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(ref), rtol=1e-7, atol=1e-6)


def test_spectra_csv_by_direct_solves(paper_run):
    """Energy and pressure spectra at 25 frequencies of spectra.csv (every mode-1 peak included)."""
    out, _, res = paper_run
    head, data = _csv(out / "spectra.csv")
    f = data[:, 0]
    rows = list(range(1, f.size, f.size // 24)) + [int(np.argmin(np.abs(f - 121.43)))]
    for name in ["open"] + [c["name"] for c in res["controllers"]]:
        A, Bw, Ce, Cy = _closed_loop(out, name)
        np.testing.assert_allclose(data[rows, head.index(f"{name}_db")], _direct_db(A, Bw, Ce, f[rows]),
                                   atol=1e-7, rtol=0)
        np.testing.assert_allclose(data[rows, head.index(f"{name}_p_mic_db")],
                                   _direct_db(A, Bw, Cy, f[rows]), atol=1e-7, rtol=0)


def test_metrics_by_hand(paper_run):
    """The band metrics from the CSV columns, the mode-1 reduction by direct solves at the
    open-loop peak of mode 1, which is the (1, 0) mode c / (2 Lx) raised by damping a little."""
    out, _, res = paper_run
    head, data = _csv(out / "spectra.csv")
    f = data[:, 0]
    fr, zeta = np.array(res["truth_frequencies_hz"]), 0.01
    f1 = res["open"]["mode1_peak_hz"]
    assert f1 == pytest.approx(C_AIR / (2 * LX), rel=3e-4)
    A0, B0, Ce0, Cy0 = _closed_loop(out, "open")
    around = _direct_db(A0, B0, Ce0, f1 * np.array([0.999, 1.0, 1.001]))
    assert around[1] >= around.max() - 1e-6                       # f1 is the peak
    hi, lo = (f >= fr[7]) & (f <= 1000.0), f <= fr[6] * (1 + 3 * zeta)
    for c in res["controllers"]:
        A, Bw, Ce, Cy = _closed_loop(out, c["name"])
        for col, m, C, C0 in ((f"{c['name']}_db", c, Ce, Ce0),
                              (f"{c['name']}_p_mic_db", c["microphones"]["mic"], Cy, Cy0)):
            o = data[:, head.index("open_db" if C is Ce else "open_p_mic_db")]
            cl = data[:, head.index(col)]
            assert m["max_increase_db_residual"] == pytest.approx(np.max(cl[hi] - o[hi]), abs=1e-12)
            assert m["max_reduction_db_controlled"] == pytest.approx(np.max(o[lo] - cl[lo]), abs=1e-12)
            red1 = _direct_db(A0, B0, C0, [f1])[0] - _direct_db(A, Bw, C, [f1])[0]
            assert m["reduction_db_at_mode1"] == pytest.approx(red1, abs=1e-7)


def test_bands_and_the_deprecated_aliases_of_a_seven_mode_model(paper_run):
    """7 nominal modes: the residual band starts at the 8th truth mode (the paper's "above mode
    8"), the controlled band ends at the 7th times 1 + 3 zeta; the former keys are in
    results.json as copies of the band-named ones."""
    _, _, res = paper_run
    fr = np.array(res["truth_frequencies_hz"])
    b = res["bands"]
    assert b["controlled"]["n_modes"] == 7 and b["residual"]["first_mode"] == 8
    assert b["controlled"]["f_high_hz"] == pytest.approx(fr[6] * 1.03, rel=1e-12)
    assert b["residual"]["f_low_hz"] == fr[7] and b["residual"]["f_high_hz"] == 1000.0
    for c in res["controllers"]:
        for m in [c] + list(c["microphones"].values()):
            assert m["max_increase_db_above_mode8"] == m["max_increase_db_residual"]
            assert m["max_increase_hz_above_mode8"] == m["max_increase_hz_residual"]
            assert m["max_reduction_db_below_mode7"] == m["max_reduction_db_controlled"]


def test_impulse_csv_by_expm(paper_run):
    """E(t) = |C_e expm(A t) B_w|^2 to 1e-6 relative (down to 60 dB below the peak)."""
    out, _, res = paper_run
    head, data = _csv(out / "impulse.csv")
    t = data[:, 0]
    for name in ["open"] + [c["name"] for c in res["controllers"]]:
        A, Bw, Ce, _ = _closed_loop(out, name)
        Phi = expm(A * (t[1] - t[0]))
        X = np.empty((A.shape[0], t.size))
        X[:, 0] = Bw[:, 0]
        for k in range(1, t.size):
            X[:, k] = Phi @ X[:, k - 1]
        ref = np.sum((Ce @ X) ** 2, axis=0)
        E = data[:, head.index(f"E_{name}")]
        big = ref >= 1e-6 * ref.max()
        assert np.max(np.abs(E[big] - ref[big]) / ref[big]) <= 1e-6, name
        assert np.max(np.abs(E - ref)) <= 1e-6 * ref.max(), name


def test_decay_times_from_impulse_csv(paper_run):
    """T60 by hand: the last sample at or above peak - 60 dB, log-linear to the next sample."""
    out, _, res = paper_run
    head, data = _csv(out / "impulse.csv")
    t = data[:, 0]
    expected = {"open": res["open"]["decay_time_60db_s"]} | {
        c["name"]: c["decay_time_60db_s"] for c in res["controllers"]}
    for name, value in expected.items():
        E = data[:, head.index(f"E_{name}")]
        thr = E.max() * 1e-6
        i = np.nonzero(E >= thr)[0][-1]
        s = np.log(thr / E[i]) / np.log(E[i + 1] / E[i])
        assert value == pytest.approx(t[i] + s * (t[i + 1] - t[i]), abs=1e-12), name
    assert res["open"]["peak_energy"] == pytest.approx(data[:, head.index("E_open")].max(), rel=1e-15)


def test_files_report_and_modes(paper_run):
    out, _, res = paper_run
    files = {p.name for p in out.iterdir()}
    assert {"results.json", "spectra.csv", "impulse.csv", "report.md", "systems", "model.toml",
            "resolved.json", MARKER} <= files
    pngs = [f for f in files if f.endswith(".png")]
    assert sorted(pngs) == sorted(res["files"]["figures"])
    assert "impulse_hinf.png" in pngs and "spectrum_lqg.png" in pngs
    assert all(f"spectrum_{c['name']}.png" in pngs for c in res["controllers"])
    for f in pngs:
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    assert all(f"]({f})" in report for f in pngs)
    assert (out / "model.toml").read_text() == MODEL.read_text()
    assert json.loads((out / "resolved.json").read_text())["hinf"]["alphas"] == [0.1, 0.25, 0.5]
    mask = os.umask(0)
    os.umask(mask)
    for p in [out, out / "systems"]:                               # not mkdtemp's 0700
        assert stat.S_IMODE(p.stat().st_mode) == 0o777 & ~mask
    for p in [out / "results.json", out / "impulse_hinf.png", out / "systems" / "lqg.npz"]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask


def test_energy_unit_follows_the_room_dimension():
    """J in a 3-D room, J/m (per metre of depth) in a 2-D one, FEM truth or not."""
    from acoustics_casadi.persistence.results import energy_unit
    from acoustics_casadi.run.settings import room_dimension

    dims = {name: room_dimension(load_model(ROOT / "models" / f"{name}.toml"))
            for name in ("paper2d", "absorbing2d", "cabin2d", "lshape2d", "cabin3d", "studio3d")}
    assert dims == {"paper2d": 2, "absorbing2d": 2, "cabin2d": 2, "lshape2d": 2, "cabin3d": 3,
                    "studio3d": 3}
    assert energy_unit(2).startswith("J/m") and energy_unit(3) == "J"


def test_interrupted_run_leaves_nothing(tmp_path):
    def boom(plant, weights, table, value):
        raise KeyboardInterrupt
    out = tmp_path / "x"
    with pytest.raises(KeyboardInterrupt):
        run_model(load_model(MODEL), out, design_kinds=kinds_replacing("hinf", boom))
    assert list(tmp_path.iterdir()) == []


def test_failure_while_writing_leaves_nothing(tmp_path, monkeypatch):
    import acoustics_casadi.presentation.report as report

    def broken(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(report, "write_report", broken)
    with pytest.raises(OSError, match="disk full"):
        run_model(load_model(MODEL), tmp_path / "new" / "x", figures=False,
                  design_kinds=[k for k in kinds_replacing("hinf", lambda *a: _static())
                                if k.name != "lqg"])
    assert list(tmp_path.iterdir()) == []


def _static():
    """A design kind's synthesis output: a first-order controller, no generalized plant."""
    import control
    return control.ss([[-1000.0]], [[1.0]], [[-1e-3]], [[0.0]]), None, 1.0


# ----------------------------------------------------------------------------- [implementation]
@pytest.fixture(scope="module")
def dsp_run(tmp_path_factory):
    """models/paper2d_dsp.toml (paper2d plus [implementation]) with the default alpha only."""
    cfg = load_model(ROOT / "models" / "paper2d_dsp.toml")
    cfg = cfg.replace(hinf={"alphas": [0.5], "default_alpha": None})
    out = tmp_path_factory.mktemp("dsp") / "paper2d_dsp"
    run_model(cfg, out, quiet=True, figures=False, design_kinds=kinds_without("lqg"))
    return out, json.loads((out / "results.json").read_text())


def test_run_writes_the_dsp_export_of_the_default_design(dsp_run):
    out, res = dsp_run
    imp = res["implementation"]
    exp = json.loads((out / "implementation" / "export.json").read_text())
    assert imp["controller"] == exp["controller"] == "hinf_alpha0.5"
    assert (imp["fs_hz"], imp["latency_samples"], imp["order"]) == (4000.0, 1, 16)
    assert imp["metrics"] == exp["metrics"]
    assert {f"implementation/{f}" for f in exp["files"]} == set(imp["files"])
    for f in exp["files"]:
        assert (out / "implementation" / f).is_file()
    d = np.load(out / "implementation" / "controller_discrete.npz")
    assert float(d["dt"]) == pytest.approx(1 / 4000.0)
    assert d["A"].shape == (16, 16)
    m, ref = imp["metrics"], imp["continuous_reference"]
    assert m["stable_with_truth"] is True
    # issue 9: within 1 dB of the continuous design at mode 1, within +1 dB above mode 8
    assert abs(m["reduction_db_at_mode1"] - ref["reduction_db_at_mode1"]) <= 1.0
    assert m["max_increase_db_residual"] <= ref["max_increase_db_residual"] + 1.0
    assert "implementation/report.md" in (out / "report.md").read_text()


def test_a_sample_rate_below_twice_the_nominal_fem_modes_is_refused_before_the_synthesis():
    from types import SimpleNamespace

    from acoustics_casadi.run.errors import RunError
    from acoustics_casadi.run.implementation import check_implementation

    cfg = load_model(ROOT / "models" / "paper2d_dsp.toml")
    check_implementation(cfg, SimpleNamespace(frequencies_hz=np.array([100.0, 1999.0])))
    with pytest.raises(RunError, match="twice the highest nominal mode"):
        check_implementation(cfg, SimpleNamespace(frequencies_hz=np.array([100.0, 2001.0])))
