"""``[transducers]`` in a run: the loudspeaker and the microphone in the nominal plant and in the
truth model, so the controllers map volts to volts (issue 10; the paper's section 3.1 leaves the
transducers out, its reference [17] couples the loudspeaker's equation of motion with the FEM).

Checked against independent constructions: the coupled truth plant built here from the model's
truth and its own parameters, the closed loop formed by hand from the saved controller, LQG's
separation principle, and the physics of the idle loudspeaker (its short-circuited voice coil
absorbs sound, so the open room decays faster than without it).
"""

import warnings

import numpy as np
import pytest

from acoustics_casadi.config.errors import ConfigError
from acoustics_casadi.plant import transducers as td

from helpers import compute, load, load_edited, model_data, model_truth, parse, toml_text

MODEL = "paper2d_transducers"
CONTROL_AREA = (1.40 - 1.2833) * (1.17 - 1.053)       # the control piston's box, m^2


def _cfg():
    return load_edited(MODEL, set={"simulation.duration_s": 0.5, "simulation.n_samples": 500})


@pytest.fixture(scope="module")
def run():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return compute(_cfg(), truth=model_truth(MODEL))


# ----------------------------------------------------------------------------- the model file
def test_table_defaults_are_the_documented_driver_and_microphone():
    """``[transducers]`` alone gives DEFAULT_WOOFER and DEFAULT_MICROPHONE (the config module
    repeats their values below the synthesis layer: they must agree)."""
    from acoustics_casadi.run.plants import build_transducers

    data = model_data(MODEL)
    data["transducers"] = {}
    kw = build_transducers(parse(toml_text(data)))
    spk, mic = kw["speaker"], kw["microphone"]
    for key in ("Re", "Le", "Bl", "Mms", "Cms", "Rms", "Sd"):
        assert getattr(spk, key) == getattr(td.DEFAULT_WOOFER, key)
    assert spk.name == td.DEFAULT_WOOFER.name
    assert (mic.sensitivity, mic.cutoff_hz, mic.order) == (
        td.DEFAULT_MICROPHONE.sensitivity, td.DEFAULT_MICROPHONE.cutoff_hz, td.DEFAULT_MICROPHONE.order)
    assert kw["depth"] == 1.0 and kw["source_volume"] == pytest.approx(CONTROL_AREA, rel=1e-12)


def test_shipped_model_uses_the_default_driver():
    spk = load(MODEL).transducers.loudspeaker
    assert all(getattr(spk, k) == getattr(td.DEFAULT_WOOFER, k)
               for k in ("Re", "Le", "Bl", "Mms", "Cms", "Rms", "Sd"))


@pytest.mark.parametrize("change, match", [
    (dict(set={"transducers.loudspeaker.Re": -1.0}), "transducers.loudspeaker.Re"),
    (dict(add={"transducers.loudspeaker.Rez": 1.0}), "unknown key 'Rez'"),
    (dict(set={"transducers.microphone.order": 3}), "transducers.microphone.order"),
    (dict(add={"transducers.depth_m": 1.0}), "unknown key 'depth_m'"),
])
def test_bad_transducer_tables_are_refused_naming_the_key(change, match):
    with pytest.raises(ConfigError, match=match):
        load_edited(MODEL, **change)


def test_two_microphones_with_one_transducer_table_are_refused():
    data = model_data(MODEL)
    data["sensors"].append({"name": "mic2", "position": [0.5, 0.5]})
    with pytest.raises(ConfigError, match="one loudspeaker and one microphone"):
        parse(toml_text(data))


def test_depth_is_refused_in_a_3d_room():
    data = model_data("studio3d")
    data["transducers"] = {"depth": 0.5}
    with pytest.raises(ConfigError, match="transducers.depth.*3-D"):
        parse(toml_text(data), path="studio3d.toml")


# ----------------------------------------------------------------------------- the run
def test_controllers_map_volts_to_volts_and_results_say_so(run):
    res = run.results
    assert "V" in res.units.controller and "Pa" not in res.units.controller
    t = res.transducers
    assert t["loudspeaker"]["fs_hz"] == pytest.approx(td.DEFAULT_WOOFER.fs_hz, rel=1e-12)
    assert t["source_volume"] == pytest.approx(CONTROL_AREA, rel=1e-12)
    for d in run.designs:
        assert d.controller.ninputs == 1 and d.controller.noutputs == 1
    gp = next(d for d in run.designs if d.kind.name == "hinf").generalized_plant
    assert gp.controls == ["voltage"] and gp.sensors == ["mic_V"]
    # w1 is 1 Pa at the microphone: D21 = the sensitivity (V/Pa)
    assert gp.D21[0, 0] == pytest.approx(load(MODEL).transducers.microphone.sensitivity)


def test_loops_recomputed_from_the_truth_and_the_saved_controller(run):
    """The coupled truth plant built here from the truth model and the model file's transducer
    parameters, closed by hand with each controller: the same poles and the same stability as
    the run, and the metrics of results.json from spectra computed here."""
    from acoustics_casadi.analysis import spectra as sp
    from acoustics_casadi.analysis.loops import close_loop, open_loop

    truth = model_truth(MODEL)
    plant = td.transducer_plant(truth, "primary", "control", "mic", CONTROL_AREA)
    ol = open_loop(plant)
    Bu, Cy = plant.columns("control"), plant.rows("sensor")
    for d in run.designs:
        Ac, Bc, Cc, Dc = (np.asarray(M) for M in (d.controller.A, d.controller.B, d.controller.C,
                                                   d.controller.D))
        A = np.block([[plant.A + Bu @ Dc @ Cy, Bu @ Cc], [Bc @ Cy, Ac]])
        poles = np.linalg.eigvals(A)
        c = run.results.controller(d.name)
        assert c.stable_with_truth == bool(poles.real.max() < 0)
        assert c.max_real_pole == pytest.approx(poles.real.max(), rel=1e-6)
        cl = close_loop(plant, d.controller)
        f = sp.frequency_grid(1000.0, 4000, [ol.poles(), cl.poles()])
        m = sp.spectrum_metrics(f, sp.to_db(sp.energy_spectrum(ol, f)),
                                sp.to_db(sp.energy_spectrum(cl, f)), truth.frequencies_hz, ol, cl)
        assert m.reduction_db_at_mode1 == pytest.approx(c.reduction_db_at_mode1, abs=0.02)


def test_transducer_design_is_stable_on_the_truth_with_transducers(run):
    """Issue 10's minimum: the volts-to-volts H-infinity designs are stable with the truth model
    coupled with the same transducers, damp mode 1 and leave the residual modes alone; LQG at
    the same mode-1 reduction raises them more (the paper's comparison, with transducers)."""
    res = run.results
    hinf = [c for c in res.controllers if c.kind == "hinf"]
    assert all(c.stable_with_truth and c.nominal_closed_loop_stable for c in hinf)
    red = [c.reduction_db_at_mode1 for c in hinf]
    assert red == sorted(red) and red[-1] > 10.0          # more alpha, more reduction
    assert max(c.max_increase_db_residual for c in hinf) < 0.5
    lqg = res.controller("lqg")
    assert lqg.stable_with_truth and lqg.reduction_db_at_mode1 > 10.0
    assert lqg.max_increase_db_residual > 4 * max(c.max_increase_db_residual for c in hinf)


def test_idle_loudspeaker_absorbs_sound(run):
    """A loudspeaker shorted through its voice coil is a passive absorber (energy flows into
    Re i^2 and Rms v^2): with it, mode 1 is more damped than the bare room's zeta = 0.01 and the
    time integral of the energy after a primary impulse (a Lyapunov solution) is smaller."""
    import scipy.linalg as sla

    from acoustics_casadi.analysis.loops import open_loop
    from acoustics_casadi.plant.modal import modal_plant

    def mode1_zeta_and_energy_integral(ol):
        ev = np.linalg.eigvals(ol.A)
        ev = ev[ev.imag > 0]
        p1 = ev[np.argmin(np.abs(ev.imag / (2 * np.pi) - 121.4))]
        Ce = ol.C[ol.energy_rows]
        P = sla.solve_continuous_lyapunov(ol.A, -ol.B @ ol.B.T)
        return -p1.real / abs(p1), float(np.trace(Ce @ P @ Ce.T))

    bare = modal_plant(model_truth(MODEL), "primary", sensors="mic")
    z_bare, e_bare = mode1_zeta_and_energy_integral(open_loop(bare))
    z_cpl, e_cpl = mode1_zeta_and_energy_integral(run.simulation.open_loop)
    assert z_bare == pytest.approx(0.01, rel=1e-9)
    assert z_cpl > 1.05 * z_bare
    assert e_cpl < e_bare


def test_lqg_with_transducers_obeys_the_separation_principle(run):
    """Poles of the nominal loop = eig(A - B K_lqr) and eig(A - L C) (the LQG design with the
    coupled nominal plant)."""
    from acoustics_casadi.analysis.loops import close_loop
    from acoustics_casadi.synthesis.lqg import lqg_design

    nominal = run.plants[0]
    assert nominal.transducers is not None and nominal.controls == ("voltage",)
    cfg = _cfg()                                         # the model file of the run
    d = lqg_design(nominal, cfg.lqg.control_weight, cfg.lqg.process_noise, cfg.lqg.sensor_noise)
    cl = close_loop(nominal, d.controller)
    got = np.sort_complex(np.linalg.eigvals(cl.A))
    want = np.sort_complex(d.closed_loop_poles)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    assert np.all(want.real < 0)


def test_systems_files_hold_the_coupled_plants(run, tmp_path):
    from acoustics_casadi.persistence.files import load_system
    from acoustics_casadi.run.outputs import write_systems

    write_systems(run, tmp_path)
    s = load_system(tmp_path / "systems" / "truth_plant.npz")
    assert s.input_labels[-1] == "voltage" and s.output_labels[0] == "mic_V"
    np.testing.assert_array_equal(s.A, run.plants[1].A)
    raw = np.load(tmp_path / "systems" / "hinf_alpha5.npz")
    assert "loudspeaker voltage (V)" in str(raw["description"])


def test_report_names_the_transducers(run):
    from acoustics_casadi.presentation.report import render_report

    text = render_report(run.results.to_json(), [])
    assert "generic 6.5-inch woofer" in text and "fs 41.1 Hz" in text
    assert "loudspeaker voltage (V) out" in text


def test_dsp_export_of_a_transducer_design_verified_as_a_sampled_loop(tmp_path):
    """``[implementation]`` with ``[transducers]``: the exported discrete controller maps volts
    to volts; its sampled loop with the coupled truth, formed here (exact ZOH of the coupled plant
    by scipy, one sample of latency as a register), has the spectral radius export.json reports
    (< 1), and the mode-1 reduction stays within 0.5 dB of the continuous design."""
    import json

    import scipy.signal as ss

    from helpers import run_folder

    cfg = load_edited(MODEL, add={"implementation": {"fs_hz": 4000.0, "latency_samples": 1,
                                                     "order": 16}},
                      set={"hinf.alphas": [5.0], "simulation.duration_s": 0.3,
                           "simulation.n_samples": 300})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rf = run_folder(cfg, tmp_path / "r", figures=False)
    imp = rf.results["implementation"]
    exp = json.loads((tmp_path / "r" / "implementation" / "export.json").read_text())
    assert exp["units"]["input"] == "microphone voltage, V"
    assert exp["units"]["output"] == "loudspeaker voltage, V"
    K = np.load(tmp_path / "r" / "implementation" / "controller_discrete.npz")
    plant = td.transducer_plant(model_truth(MODEL), "primary", "control", "mic", CONTROL_AREA)
    Ap, Bp, Cp, _, _ = ss.cont2discrete((plant.A, plant.columns("control"), plant.rows("sensor"),
                                         np.zeros((1, 1))),
                                        float(K["dt"]), method="zoh")
    Ac, Bc, Cc, Dc = K["A"], K["B"], K["C"], K["D"]
    n, nc = Ap.shape[0], Ac.shape[0]
    M = np.block([[Ap, np.zeros((n, nc)), Bp],
                  [Bc @ Cp, Ac, np.zeros((nc, 1))],
                  [Dc @ Cp, Cc, np.zeros((1, 1))]])
    rho = np.max(np.abs(np.linalg.eigvals(M)))
    assert rho < 1 and rho == pytest.approx(imp["metrics"]["spectral_radius"], abs=1e-6)
    cont = imp["continuous_reference"]["reduction_db_at_mode1"]
    assert imp["metrics"]["reduction_db_at_mode1"] == pytest.approx(cont, abs=0.5)
    # the export command from the run folder alone (its systems files) gives the same loop
    from acoustics_casadi.cli.main import main

    assert main(["export", str(tmp_path / "r"), "--controller", "hinf_alpha5", "--fs", "4000",
                 "--latency", "1", "--order", "16", "--out", str(tmp_path / "x"), "--quiet"]) == 0
    again = json.loads((tmp_path / "x" / "export.json").read_text())
    assert again["units"] == exp["units"]
    for key in ("spectral_radius", "reduction_db_at_mode1", "max_increase_db_any"):
        assert again["metrics"][key] == pytest.approx(imp["metrics"][key], rel=1e-6, abs=1e-9)
