"""The room's 0 Hz (compliance) mode and its leak: analytic low-frequency pressure, energy, plants.

Below the first room mode the pressure in a closed room is uniform and set by the net volume
displaced: ``p = rho c^2 Q / (j omega V)`` for a sealed room, ``rho c^2 Q / (V (j omega + 1/tau))``
with a leak of time constant ``tau`` (Kinsler et al., *Fundamentals of Acoustics*, 4th ed.,
sec. 10.8, the Helmholtz/compliance limit; Kuttruff, *Room Acoustics*, sec. 3.1, the uniform
mode ``n = 0``). The mean pressure stores ``V p^2 / (2 rho c^2)``.
"""

import math

import numpy as np
import pytest

import acoustics_casadi as ac
from acoustics_casadi.analysis.leaks import (LEAK_SWEEP_S, conserved_modes, dc_loop_gain,
                                             leak_stability)
from acoustics_casadi.analysis.spectra import transfer_response
from acoustics_casadi.modal.compliance import Compliance, fem_compliance
from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.plant.errors import PlantError

C, RHO = 340.0, 1.21
LX, LY, LZ = 1.40, 1.17, 1.0
BOX2 = [[0.0, 0.1167], [0.0, 0.117]]
BOX3 = [[0.0, 0.2], [0.0, 0.2], [0.0, 0.2]]
MIC2, MIC3 = [1.3417, 1.1115], [1.3, 1.1, 0.9]


def _pressure_1hz(model, source=0, sensor=0, f=1.0):
    A, B, Cp, _ = model.state_matrices()
    return transfer_response(A, B[:, [source]], Cp[[sensor]], np.zeros((1, 1)), [f])[0, 0, 0]


def _reference(V, Q, tau, f=1.0):
    return RHO * C ** 2 * Q / (V * (2j * np.pi * f + 1.0 / tau))


def _db(a, b):
    return 20 * np.log10(abs(a) / abs(b))


@pytest.mark.parametrize("tau", [math.inf, 1.0, 0.1])
def test_rectangle_and_box_pressure_below_mode1(tau):
    """Analytic 2-D and 3-D modal models: |p| at 1 Hz within 0.1 dB of rho c^2 Q / (V (jw + 1/tau))."""
    rect = ac.rectangle_modal_model(LX, LY, C, RHO, 51, 0.01, {"s": {"box": BOX2}}, {"m": MIC2},
                                    leak_time_s=tau)
    Q2 = 0.1167 * 0.117
    assert abs(_db(_pressure_1hz(rect), _reference(LX * LY, Q2, tau))) < 0.1
    box = ac.box_modal_model(LX, LY, LZ, C, RHO, 60, 0.01, {"s": {"box": BOX3}}, {"m": MIC3},
                             leak_time_s=tau)
    assert abs(_db(_pressure_1hz(box), _reference(LX * LY * LZ, 0.2 ** 3, tau))) < 0.1
    # without the mode the low-frequency pressure is the stiffness-controlled residue: far below
    assert _db(_pressure_1hz(rect.without_compliance()), _reference(LX * LY, Q2, tau)) < -40


@pytest.mark.parametrize("tau", [math.inf, 1.0])
def test_fem_pressure_below_mode1_2d_and_3d(tau):
    """FEM modal models (P1 triangles and tetrahedra): the same limit to 0.1 dB, with the source
    region's measured area (volume) as Q per unit strength."""
    fem2 = ac.AcousticFEM(ac.Mesh.rectangle(LX, LY, 24, 20), c=C, rho=RHO, sources={"s": {"box": BOX2}},
                          sensors={"m": MIC2})
    m2 = ac.modal_model(fem2, 7, 0.01, leak_time_s=tau)
    Q2 = float(np.ones(fem2.ndof) @ fem2.F[:, 0])
    assert abs(_db(_pressure_1hz(m2), _reference(LX * LY, Q2, tau))) < 0.1
    fem3 = ac.AcousticFEM(ac.Mesh.box(LX, LY, LZ, 7, 6, 5), c=C, rho=RHO,
                          sources={"s": {"box": [[0.0, 0.4], [0.0, 0.4], [0.0, 0.4]]}},
                          sensors={"m": MIC3})
    m3 = ac.modal_model(fem3, 3, 0.01, leak_time_s=tau)
    Q3 = float(np.ones(fem3.ndof) @ fem3.F[:, 0])
    assert Q3 > 0
    assert abs(_db(_pressure_1hz(m3), _reference(LX * LY * LZ, Q3, tau))) < 0.1


def test_mean_pressure_energy_is_v_p2_over_2_rho_c2():
    """E of the 0 Hz state alone equals V p0^2 / (2 rho c^2), through the CasADi energy weight."""
    room = ac.rectangle_modal_model(LX, LY, C, RHO, 5, 0.01, {"s": {"box": BOX2}}, {"m": MIC2},
                                    leak_time_s=1.0)
    x = room.state_from_potential(np.zeros(5), np.zeros(5), xi0_dot=0.37)
    _, _, Cp, _ = room.state_matrices()
    Ce = ac.modal_plant(room, "s").C[1:]                     # e0 .. (the energy rows)
    p0 = float(Cp[0] @ x)
    assert float(np.sum((Ce @ x) ** 2)) == pytest.approx(LX * LY * p0 ** 2 / (2 * RHO * C ** 2),
                                                         rel=1e-12)


def test_fem_compliance_matches_the_analytic_one_and_the_walls_leak():
    """The FEM's M-normalised constant vector is c/sqrt(V); an absorbing wall adds
    rho c^2 / V * oint Re(1/z) dS to the leak rate (dp0/dt = -(rho c^2 / V) oint p0 / z dS)."""
    mesh = ac.Mesh.rectangle(LX, LY, 12, 10)
    rigid = fem_compliance(ac.AcousticFEM(mesh, c=C, rho=RHO, sensors={"m": MIC2}), 1.0)
    assert rigid.shapes[0] == pytest.approx(C / math.sqrt(LX * LY), rel=1e-12)
    assert rigid.volume == pytest.approx(LX * LY, rel=1e-12)
    assert rigid.wall_rate == 0.0
    z = 2000.0
    fem = ac.AcousticFEM(mesh, c=C, rho=RHO, walls={"xmax": z}, sensors={"m": MIC2})
    mode = fem_compliance(fem, math.inf)
    assert mode.wall_rate == pytest.approx(RHO * C ** 2 / (LX * LY) * LY / z, rel=1e-10)
    assert mode.rate == mode.wall_rate and not mode.sealed


def test_plant_with_leak_equals_the_rebuilt_plant():
    """Plant.with_leak changes one entry of A and equals the plant built at that leak, for the
    bare room and for the room with transducers."""
    srcs = {"primary": {"box": BOX2}, "control": {"box": [[1.2833, 1.40], [1.053, 1.17]]}}
    room = ac.rectangle_modal_model(LX, LY, C, RHO, 9, 0.01, srcs, {"mic": MIC2}, leak_time_s=1.0)
    other = ac.rectangle_modal_model(LX, LY, C, RHO, 9, 0.01, srcs, {"mic": MIC2}, leak_time_s=0.2)
    bare = ac.modal_plant(room, "primary", "control", "mic")
    np.testing.assert_array_equal(bare.with_leak(0.2).A, ac.modal_plant(other, "primary", "control",
                                                                        "mic").A)
    vol = 0.1167 * 0.117
    coupled = ac.transducer_plant(room, "primary", "control", "mic", vol)
    rebuilt = ac.transducer_plant(other, "primary", "control", "mic", vol)
    np.testing.assert_array_equal(coupled.with_leak(0.2).A, rebuilt.A)
    assert np.count_nonzero(coupled.with_leak(0.2).A != coupled.A) == 1
    with pytest.raises(PlantError, match="no 0 Hz"):
        ac.modal_plant(room.without_compliance(), "primary").with_leak(1.0)


def test_loudspeaker_volume_velocity_has_no_dc():
    """A closed-box driver's cone returns to rest: with the transducers the volts-to-pressure
    response of a sealed room stays finite at DC (the driver's zero at s = 0 cancels the
    compliance integrator), while the bare room's source-strength response grows as 1/omega."""
    srcs = {"primary": {"box": BOX2}, "control": {"box": [[1.2833, 1.40], [1.053, 1.17]]}}
    room = ac.rectangle_modal_model(LX, LY, C, RHO, 9, 0.01, srcs, {"mic": MIC2},
                                    leak_time_s=math.inf)
    coupled = ac.transducer_plant(room, "primary", "control", "mic", 0.1167 * 0.117)
    g = np.abs(coupled.freqresp([0.01, 0.1]))[0, 0]
    bare = np.abs(ac.modal_plant(room, "primary", "control", "mic").freqresp([0.01, 0.1]))[0, 0]
    assert bare[0] / bare[1] == pytest.approx(10.0, rel=1e-3)        # 1 / omega
    assert g[0] < g[1]                                               # rises with frequency
    # so the sealed room's pole at s = 0 is out of the loudspeaker's reach (the air volume is
    # conserved), while a source strength moves it
    assert conserved_modes(coupled) == 1
    assert conserved_modes(ac.modal_plant(room, "primary", "control", "mic")) == 0
    assert conserved_modes(coupled.with_leak(1.0)) == 0


def test_compliance_validation():
    with pytest.raises(ModalError, match="leak_time_s"):
        Compliance(0.0, np.ones(1), np.ones(1), 1.0)
    with pytest.raises(ModalError, match="leak_time_s"):
        Compliance(float("nan"), np.ones(1), np.ones(1), 1.0)
    room = ac.rectangle_modal_model(LX, LY, C, RHO, 3, 0.01, {"s": {"point": [0, 0]}}, {"m": MIC2})
    with pytest.raises(ModalError, match="no 0 Hz mode"):
        room.with_leak(1.0)
    with pytest.raises(ModalError, match="one coupling per source"):
        ac.ModalModel(room.omega, room.damping, room.source_coupling, room.source_names,
                      room.sensor_shapes, room.sensor_names, RHO, C,
                      compliance=Compliance(1.0, np.ones(2), np.ones(1), 1.0))


@pytest.fixture(scope="module")
def paper_runs():
    """The paper's case designed without (the paper's model) and with the 0 Hz mode."""
    from acoustics_casadi.run.pipeline import compute_run
    cfg = ac.load_model("models/paper2d.toml").replace(simulation={"duration_s": 0.05,
                                                                   "n_samples": 20})
    return {has: compute_run(cfg.replace(nominal={"compliance_mode": has})) for has in (False, True)}


def test_paper_design_without_the_mode_is_unstable_in_a_tight_room(paper_runs):
    """The issue's finding, recomputed: the alpha = 0.5 design on the paper's model (no 0 Hz mode)
    has positive feedback at DC, and is unstable with the truth for tau >= 0.2 s, stable at 0.1 s."""
    run = paper_runs[False]
    K = run.designs[[d.name for d in run.designs].index("hinf_alpha0.5")].controller
    study = leak_stability(run.plants[1], {"k": K}, (0.1, 0.2, 1.0, math.inf))
    assert study.stable["k"] == (True, False, False, False)
    assert study.max_real["k"][1] > 1.0 and study.max_real["k"][2] > 5.0   # +5.7 and +11 1/s
    assert dc_loop_gain(run.plants[1], K) > 1.0
    leak = run.results.leak
    assert not next(c for c in leak.controllers if c.name == "hinf_alpha0.5").always_stable
    assert any(w.category == "leak" and w.controller == "hinf_alpha0.5" for w in run.results.warnings)


def test_designs_with_the_mode_are_stable_for_every_leak(paper_runs):
    """With the 0 Hz mode in the design model every design has negative feedback at DC and is
    stable with the truth from tau = 0.05 s to the sealed room; the headline design keeps 13 dB."""
    run = paper_runs[True]
    leak = run.results.leak
    assert leak.sweep_s[-1] is None and leak.sweep_s[0] == 0.05 and len(leak.sweep_s) == len(LEAK_SWEEP_S)
    for row in leak.controllers:
        assert row.always_stable, row
        assert row.dc_loop_gain < 0, row
        assert row.stable_range_s == [0.05, None]
    assert not [w for w in run.results.warnings if w.category == "leak"]
    assert run.results.controller("hinf_alpha0.5").reduction_db_at_mode1 >= 13.0
