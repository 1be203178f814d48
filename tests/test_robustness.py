"""Robustness sweeps: perturbed truths, honest increase metrics, margins by bisection, Monte Carlo,
the small-gain check of the paper's Eqs. 5-6, and the sample engine (serial, Dask, cache)."""

import functools

import numpy as np
import pytest

from acoustics_casadi.analysis import robustness as rb
from acoustics_casadi.analysis.metrics import increase_metrics, largest_increase
from acoustics_casadi.core.errors import InputError
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant

from paper_case import C, LX, LY, RHO, SENSORS, SOURCES, paper_nominal, paper_truth

BOXES = {k: {"box": v} for k, v in SOURCES.items()}


@functools.cache
def nominal_plant():
    return modal_plant(paper_nominal(), "primary", "control", "mic")


@functools.cache
def truth_plant():
    return modal_plant(paper_truth(), "primary", "control", "mic")


@functools.cache
def paper_design(alpha=0.5):
    from acoustics_casadi.synthesis import hinf, weights
    from acoustics_casadi.synthesis.generalized import generalized_plant

    gp = generalized_plant(nominal_plant(), (weights.chebyshev1_highpass(3, 380.0, 0.5),
                                             weights.butterworth_lowpass(2, 500.0)), alpha)
    return hinf.hinf_synthesis(gp).controller


@functools.cache
def paper_evaluator(n_points=1000):
    truth = rb.CuboidTruth((LX, LY), C, RHO, 51, 0.01, BOXES, SENSORS)
    return rb.LoopEvaluator.for_design(paper_design(), truth, n_points=n_points)


def serial(ev):
    return lambda samples: [ev(s) for s in samples]


# ----------------------------------------------------------------------------- perturbed truths
def test_speed_of_sound_of_air():
    """c = 331.3 m/s at 0 degC and 343.2 m/s at 20 degC (Kinsler et al., Fundamentals of
    Acoustics, Eq. 5.6.9 with gamma R / M for dry air)."""
    assert rb.speed_of_sound(0.0) == pytest.approx(331.3, abs=1e-9)
    assert rb.speed_of_sound(20.0) == pytest.approx(343.2, abs=0.05)
    with pytest.raises(InputError, match="temperature"):
        rb.speed_of_sound(-300.0)


def test_temperature_scales_every_mode_as_the_square_root_of_absolute_temperature():
    """f_n = c n_i pi / L ... is proportional to c, and c to sqrt(T_K): at 40 degC every truth
    mode lies sqrt(313.15 / 293.15) above its 20 degC value; mode shapes are unchanged."""
    truth = rb.CuboidTruth((LX, LY), C, RHO, 20, 0.01, BOXES, SENSORS)
    base, hot = truth({}), truth({"temperature_degC": 40.0})
    np.testing.assert_allclose(base.frequencies_hz, rectangle_modal_model(
        LX, LY, C, RHO, 20, 0.01, BOXES, SENSORS).frequencies_hz, rtol=1e-14)
    np.testing.assert_allclose(hot.omega / base.omega, np.sqrt(313.15 / 293.15), rtol=1e-12)
    assert base.frequencies_hz[0] == pytest.approx(C / (2 * LX), rel=1e-12)


def test_humidity_scales_every_mode_by_the_humid_air_speed_ratio():
    """At the design temperature, 100 % RH raises c by Cramer's humid/dry ratio (J. Acoust. Soc.
    Am. 93, 2510 (1993): 344.61 / 343.36 m/s at 20 degC, +0.36 %), so every truth mode moves up
    by that factor; 0 % is the design itself; the effect at 20 degC is that of warming by about
    2.1 degC (c ~ sqrt(T_K): 1.0036^2 x 293.15 K)."""
    truth = rb.CuboidTruth((LX, LY), C, RHO, 20, 0.01, BOXES, SENSORS)
    base = truth({})
    np.testing.assert_array_equal(truth({"relative_humidity_pct": 0.0}).omega, base.omega)
    wet = truth({"relative_humidity_pct": 100.0})
    np.testing.assert_allclose(wet.omega / base.omega, 344.613 / 343.359, rtol=2e-5)
    warm = 293.15 * (344.613 / 343.359) ** 2 - 273.15
    np.testing.assert_allclose(truth({"temperature_degC": warm}).omega, wet.omega, rtol=1e-4)
    with pytest.raises(InputError, match="humidity"):
        truth({"relative_humidity_pct": 120.0})


def test_paper_design_humidity_margin_is_bounded_by_saturation():
    """The alpha = 0.5 design (dry air) stays stable up to 100 % RH at 20 degC: the upper margin
    is the whole physical range, flagged as bounded by it (the temperature margin is far wider
    than the 2 degC that saturation is worth); there is no side below dry air."""
    ev = serial(paper_evaluator(300))
    m = rb.stability_margin(ev, lambda v: [{"relative_humidity_pct": v}], rb.RH_DESIGN_PCT,
                            0.0, 100.0, tol=1.0)
    assert m["below"] is None
    assert m["above"]["margin"] == 100.0 and m["above"]["bounded_by_range"]


def test_damping_dimensions_and_offsets():
    """Damping x2 doubles every 2 zeta omega; a room 2 % larger has every mode 1/1.02 lower; a
    microphone moved by (dx, dy) sees the mode shapes of the analytic model at the new point;
    a box pushed through a wall stops at the wall with its size kept."""
    truth = rb.CuboidTruth((LX, LY), C, RHO, 12, 0.01, BOXES, SENSORS)
    base = truth({})
    np.testing.assert_allclose(np.diag(truth({"damping_factor": 2.0}).damping),
                               2 * np.diag(base.damping), rtol=1e-14)
    np.testing.assert_allclose(truth({"dimension_factor": 1.02}).omega, base.omega / 1.02, rtol=1e-12)
    moved = truth({"offsets": {"mic": [-0.3, -0.2]}})
    mic = np.array(SENSORS["mic"]) + [-0.3, -0.2]
    ref = rectangle_modal_model(LX, LY, C, RHO, 12, 0.01, BOXES, {"mic": mic})
    np.testing.assert_allclose(moved.sensor_shapes, ref.sensor_shapes, rtol=1e-12)
    pushed = truth({"offsets": {"control": [0.5, 0.0]}})           # through the wall x = LX
    box = np.array(SOURCES["control"])
    at_wall = box + np.array([[LX - box[0, 1]] * 2, [0.0, 0.0]])
    ref = rectangle_modal_model(LX, LY, C, RHO, 12, 0.01, {"primary": BOXES["primary"],
                                                           "control": {"box": at_wall}}, SENSORS)
    np.testing.assert_allclose(pushed.source_coupling, ref.source_coupling, rtol=1e-12)
    with pytest.raises(InputError, match="unknown perturbation"):
        truth({"humidity": 0.5})
    with pytest.raises(InputError, match="rigid walls"):
        truth({"wall_factor": 1.5})


# ----------------------------------------------------------------------------- metrics
def test_increase_metrics_find_the_bumps_in_each_band():
    """Closed = open + a 3 dB bump at 50 Hz (below mode 1 at 100 Hz) + 1 dB at 900 Hz (above
    mode 8 at 800 Hz) - 10 dB at mode 1: largest anywhere 3 dB at 50 Hz, below mode 1 the same,
    above mode 8 1 dB at 900 Hz."""
    f = np.linspace(0.0, 1000.0, 2001)
    fr = np.arange(1, 11) * 100.0
    od = -20 * np.log10(1 + ((f - 100) / 20) ** 2)
    bump = lambda f0, h, w: h * np.exp(-0.5 * ((f - f0) / w) ** 2)
    cd = od + bump(50.0, 3.0, 5.0) + bump(900.0, 1.0, 10.0) - bump(100.0, 10.0, 5.0)
    m = increase_metrics(f, od, cd, fr)
    assert (m.max_increase_db_any, m.max_increase_hz_any) == (pytest.approx(3.0, abs=1e-9), 50.0)
    assert (m.max_increase_db_below_mode1, m.max_increase_hz_below_mode1) == (
        pytest.approx(3.0, abs=1e-9), 50.0)
    d8, f8 = largest_increase(f, od, cd, f >= fr[7])
    assert (float(d8), float(f8)) == (pytest.approx(1.0, abs=1e-9), 900.0)
    assert m.max_increase_hz_residual == 900.0
    assert increase_metrics(f, od, cd, fr[:5]).max_increase_hz_residual is None
    assert increase_metrics(f, od, cd, fr, f_max_hz=600.0).max_increase_hz_any == 50.0


def test_evaluator_reproduces_the_run_metrics_of_the_paper_design():
    """The unperturbed sample is the paper case: the loop's mode-1 reduction equals the run's
    spectrum metric (independently recomputed here), and the honest metric sees the increase
    below mode 1 that 'above mode 8' misses (issue 10: +1.66 dB at 87.5 Hz)."""
    from acoustics_casadi.analysis import spectra as sp
    from acoustics_casadi.analysis.loops import close_loop, open_loop

    r = paper_evaluator(4000)({})
    tr = truth_plant()
    ol, cl = open_loop(tr), close_loop(tr, paper_design())
    f = sp.frequency_grid(1000.0, 4000, [ol.poles(), cl.poles()])
    m = sp.spectrum_metrics(f, sp.to_db(sp.energy_spectrum(ol, f)), sp.to_db(sp.energy_spectrum(cl, f)),
                            tr.modal_frequencies_hz, ol, cl)
    assert r["stable"]
    assert r["reduction_db_at_mode1"] == pytest.approx(m.reduction_db_at_mode1, abs=1e-9)
    assert r["max_increase_db_residual"] == pytest.approx(m.max_increase_db_residual, abs=1e-6)
    assert r["below_mode1_db"] == pytest.approx(1.66, abs=0.02)
    assert 80.0 < r["max_increase_hz"] < 95.0
    assert r["max_increase_db"] > r["max_increase_db_residual"] + 1.0


def test_evaluator_residual_band_starts_at_mode_n_plus_1():
    """With n_controlled = 12 the sample's residual metrics are taken from the 13th truth mode
    on: recomputed on the evaluator's grid with the package's spectra, plain numpy masks."""
    from dataclasses import replace

    from acoustics_casadi.analysis import spectra as sp
    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.plant.modal import modal_plant

    ev = replace(paper_evaluator(1000), n_controlled=12)
    assert ev.fingerprint() != paper_evaluator(1000).fingerprint()      # a different cache entry
    r = ev({})
    tr = modal_plant(paper_truth(), "primary", "control", "mic")
    ol, cl = open_loop(tr), close_loop(tr, paper_design())
    f = sp.frequency_grid(1000.0, 1000, [ol.poles(), cl.poles()])
    d = sp.to_db(sp.energy_spectrum(cl, f)) - sp.to_db(sp.energy_spectrum(ol, f))
    hi = (f >= tr.modal_frequencies_hz[12]) & (f <= 1000.0)
    assert r["max_increase_db_residual"] == pytest.approx(np.max(d[hi]), abs=1e-6)
    assert r["max_increase_hz_residual"] == pytest.approx(f[hi][np.argmax(d[hi])], abs=1e-9)


# ----------------------------------------------------------------------------- margins
def test_bisection_margin_on_a_known_stability_interval():
    """Stable iff -3.3 < v < 7.7: the margins are 3.3 below and 7.7 above (within tol), the
    final bracket is stable inside and unstable outside; a range inside the interval is flagged."""
    ev = serial(lambda p: {"stable": -3.3 < p["temperature_degC"] < 7.7})
    make = lambda v: [{"temperature_degC": v}]
    m = rb.stability_margin(ev, make, 0.0, -10.0, 20.0, tol=1e-3)
    assert m["below"]["margin"] == pytest.approx(3.3, abs=1e-3)
    assert m["above"]["margin"] == pytest.approx(7.7, abs=1e-3)
    for side in m.values():
        assert not side["bounded_by_range"]
        assert -3.3 < side["inside"] < 7.7 and not -3.3 < side["outside"] < 7.7
        assert abs(side["outside"] - side["inside"]) <= 1e-3
    m = rb.stability_margin(ev, make, 0.0, -2.0, 5.0, tol=1e-3)
    assert m["below"] == m["below"] | {"margin": 2.0, "bounded_by_range": True, "outside": None}
    assert m["above"]["margin"] == 5.0 and m["above"]["bounded_by_range"]


def test_paper_design_temperature_margin_checked_inside_and_outside():
    """The alpha = 0.5 design on the analytic truth: stable over -10 ... +40 degC (bounded by the
    range), and over a wide search the lower margin is a real one, the run just inside stable
    and just outside unstable."""
    ev = serial(paper_evaluator(300))
    make = lambda v: [{"temperature_degC": v}]
    narrow = rb.stability_margin(ev, make, 20.0, -10.0, 40.0, tol=0.5)
    assert narrow["below"]["bounded_by_range"] and narrow["above"]["bounded_by_range"]
    wide = rb.stability_margin(ev, make, 20.0, -250.0, 40.0, tol=0.5)
    b = wide["below"]
    assert not b["bounded_by_range"] and b["margin"] > 30.0
    assert ev(make(b["inside"]))[0]["stable"] and not ev(make(b["outside"]))[0]["stable"]


def test_sweep_aggregates_directions_worst_case():
    ev = serial(paper_evaluator(300))
    make = lambda r: [{"offsets": o} for o in rb.direction_offsets(["control", "mic"], r, 2, 3, 7)]
    rows = rb.sweep(ev, make, [0.0, 0.05])
    assert [r["n_samples"] for r in rows] == [3, 3] and all(r["stable"] for r in rows)
    per = ev(make(0.05))
    assert rows[1]["reduction_db_at_mode1"] == min(p["reduction_db_at_mode1"] for p in per)
    assert rows[1]["max_increase_db"] == max(p["max_increase_db"] for p in per)


# ----------------------------------------------------------------------------- Monte Carlo
def test_monte_carlo_samples_are_seeded_per_sample_and_inside_their_ranges():
    kw = dict(temperature_degC=(10.0, 30.0), damping_factor=(0.7, 1.4), position_radius_m=0.05,
              moved=("control", "mic"), dim=2)
    a = rb.monte_carlo_perturbations(50, 3, **kw)
    b = rb.monte_carlo_perturbations(20, 3, **kw)
    assert a[:20] == b                                   # sample i does not depend on n
    assert a != rb.monte_carlo_perturbations(50, 4, **kw)
    T = np.array([p["temperature_degC"] for p in a])
    assert T.min() >= 10 and T.max() <= 30 and T.std() > 3
    r = np.array([np.hypot(*p["offsets"]["mic"]) for p in a])
    assert r.max() <= 0.05 + 1e-15


def test_monte_carlo_statistics_percentiles():
    """Reductions 1..100 dB (stable) and 25 unstable samples: share 0.2; median 50.5 and 5th
    percentile 1 + 0.05 x 99 = 5.95 (linear interpolation between order statistics)."""
    res = [{"stable": True, "reduction_db_at_mode1": float(k), "max_increase_db": 0.01 * k}
           for k in range(1, 101)] + [{"stable": False}] * 25
    s = rb.monte_carlo_statistics(res)
    assert s["share_unstable"] == pytest.approx(0.2)
    assert s["reduction_db_at_mode1"]["median"] == pytest.approx(50.5)
    assert s["reduction_db_at_mode1"]["p5"] == pytest.approx(5.95)
    assert s["max_increase_db"]["p95"] == pytest.approx(0.01 * 95.05)


# ----------------------------------------------------------------------------- small gain
def test_small_gain_check_of_the_paper_case():
    """Delta = 0 for the truth equal to the nominal; for the 51-mode truth, Delta at one frequency
    equals the difference of the two transfers solved directly; when |Delta T| < 1 holds, the
    small-gain theorem says the truth loop is stable (checked)."""
    from acoustics_casadi.analysis.loops import close_loop
    from acoustics_casadi.synthesis import weights

    W_a = weights.chebyshev1_highpass(3, 380.0, 0.5)
    K = paper_design()
    f = np.linspace(1.0, 1000.0, 500)
    same = rb.small_gain_check(nominal_plant(), nominal_plant(), K, W_a, f)
    assert same["covered"] and same["small_gain_peak"] == 0.0
    sg = rb.small_gain_check(nominal_plant(), truth_plant(), K, W_a, f)

    def direct(model, fk):
        A, B, Cp, _ = model.state_matrices()
        return (Cp[0] @ np.linalg.solve(2j * np.pi * fk * np.eye(A.shape[0]) - A, B[:, 1]))

    k = 137
    assert sg["abs_delta"][k] == pytest.approx(abs(direct(paper_truth(), f[k])
                                                   - direct(paper_nominal(), f[k])), rel=1e-8)
    if sg["small_gain_holds"]:
        assert close_loop(truth_plant(), K).summary().stable
    assert sg["worst_cover_hz"] > 0


# ----------------------------------------------------------------------------- engine
def test_sample_runner_serial_dask_and_resume(tmp_path):
    """Two Dask worker processes give exactly the serial results; a second run with the cache
    computes only the samples not yet on disk, a damaged cache file is recomputed."""
    pytest.importorskip("distributed")
    from acoustics_casadi.analysis.sweep_engine import SampleRunner

    ev = paper_evaluator(300)
    samples = rb.monte_carlo_perturbations(8, 11, temperature_degC=(0.0, 40.0),
                                           position_radius_m=0.05, moved=("control", "mic"))
    ref = SampleRunner(ev)(samples)
    with SampleRunner(ev, n_workers=2, cache_dir=tmp_path / "cache") as run:
        first = run(samples[:5])
        assert run.n_computed == 5
        files = sorted((tmp_path / "cache").glob("*.json"))
        assert len(files) == 5
        files[0].write_text("{not json")
        full = run(samples)
        assert run.n_computed == 5 + 3 + 1 and run.n_cached == 4
    assert first == ref[:5]
    assert full == ref


# ----------------------------------------------------------------------------- FEM truths
def _fem_truth(walls=None, zeta=0.01):
    from acoustics_casadi.analysis.robustness_fem import FEMTruth
    from acoustics_casadi.fem.mesh import Mesh

    return FEMTruth(Mesh.rectangle(LX, LY, 24, 20), C, RHO, dict(walls or {}), 12, zeta, BOXES,
                    SENSORS)


def test_fem_truth_reproduces_the_paper_fem_and_scales_with_temperature():
    from paper_case import paper_fem
    from acoustics_casadi.modal.modes import modal_model

    t = _fem_truth()
    np.testing.assert_allclose(t({}).omega, modal_model(paper_fem(), 12, 0.01).omega, rtol=1e-9)
    np.testing.assert_allclose(t({"temperature_degC": -10.0}).omega / t({}).omega,
                               np.sqrt(263.15 / 293.15), rtol=1e-9)


def test_fem_wall_impedance_factor_scales_the_wall_damping_inversely():
    """A real impedance z enters as rho oint (1/z) N N: z x 2 halves every entry of the modal
    wall damping Psi^T D Psi (the undamped modes do not depend on z)."""
    t = _fem_truth({"ymax": 2057.0}, zeta=0.0)
    base, stiff = t({}), t({"wall_factor": 2.0})
    np.testing.assert_allclose(base.omega, stiff.omega, rtol=1e-10)
    assert np.abs(base.damping).max() > 0
    np.testing.assert_allclose(np.abs(stiff.damping), 0.5 * np.abs(base.damping),
                               atol=1e-9 * np.abs(base.damping).max())


def test_obstacle_removes_its_cells_and_keeps_the_walls_valid():
    """A 0.35 m x 0.351 m box of furniture on the grid (6 x 6 cells of 0.0583 m x 0.0585 m) on the
    floor: the room's area drops by exactly its area, the wall facets under it leave the wall
    tag, and the room's modes move (a smaller, non-rectangular room)."""
    from acoustics_casadi.analysis.robustness_fem import without_box
    from acoustics_casadi.fem.mesh import Mesh

    mesh = Mesh.rectangle(LX, LY, 24, 20)
    box = [[LX / 24 * 12 - 1e-9, LX / 24 * 18 + 1e-9], [-1e-9, LY / 20 * 6 + 1e-9]]
    m2 = without_box(mesh, box)
    assert m2.measure == pytest.approx(LX * LY - (LX / 24 * 6) * (LY / 20 * 6), rel=1e-12)
    assert m2.facets["ymin"].shape[0] == 24 - 6
    t = _fem_truth()
    moved = t({"obstacle": box}).frequencies_hz
    assert np.max(np.abs(moved - t({}).frequencies_hz)) > 1.0
    with pytest.raises(InputError, match="no cell"):
        without_box(mesh, [[2.0, 3.0], [2.0, 3.0]])


def test_a_swallowed_interrupt_ends_a_serial_study_after_its_sample(tmp_path):
    """Ctrl-C whose interrupt CasADi swallowed inside a sample (its argument conversion clears
    Python errors) is raised again once that sample is stored, while the command line watches
    (core.signals.watching): the next samples are not computed, the finished one is cached."""
    import signal

    import casadi as ca

    from acoustics_casadi.analysis.sweep_engine import SampleRunner
    from acoustics_casadi.core import signals

    shape, done = ca.SX.shape, []

    class Evaluator:
        def fingerprint(self):
            return "swallowed-interrupt"

        def __call__(self, sample):
            if not done:                   # the first sample: Ctrl-C lands inside CasADi
                def interrupted(self):
                    ca.SX.shape = shape
                    signals._raise_interrupt(signal.SIGINT, None)
                    return shape.fget(self)
                ca.SX.shape = property(interrupted)
                x = ca.SX.sym("x", 2)
                ca.jacobian(x, x)          # returns: the interrupt is lost here
                ca.SX.shape = shape
            done.append(sample)
            return {"sample": sample}

    evaluator = Evaluator()

    with pytest.raises(KeyboardInterrupt), signals.watching():
        SampleRunner(evaluator, cache_dir=tmp_path, quiet=True)([{"i": i} for i in range(4)])
    assert done == [{"i": 0}] and len(list(tmp_path.glob("*.json"))) == 1
    assert SampleRunner(evaluator, cache_dir=tmp_path, quiet=True)([{"i": 0}]) == [{"sample": {"i": 0}}]
