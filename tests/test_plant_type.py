"""The one plant type (:class:`acoustics_casadi.plant.plant.Plant`): its mathematics.

``freqresp`` against a dense solve ``C (j w I - A)^-1 B + D`` (bare and transducer-coupled
room), ``to_statespace`` against the modal model's own matrices, ``with_controls``, the
generalized plant of Eq. 20 of a coupled plant assembled by hand (``D21`` = the microphone's
sensitivity, ``z3`` = the excursion weight times the cone displacement), and the errors of
unknown channels and roles (:class:`SignalError` naming what there is).
"""

import functools

import control
import numpy as np
import pytest

from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant.errors import PlantError, SignalError
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.plant.signals import Signal
from acoustics_casadi.plant.transducers import DEFAULT_WOOFER, Microphone, transducer_plant
from acoustics_casadi.synthesis import weights
from acoustics_casadi.synthesis.generalized import generalized_plant

RHO, C = 1.21, 340.0
SOURCES = {"primary": {"box": [[0.0, 0.1], [0.0, 0.1]]},
           "control": {"box": [[1.3, 1.4], [1.07, 1.17]]},
           "control2": {"box": [[0.0, 0.1], [1.07, 1.17]]}}
SENSORS = {"mic": [1.34, 1.11], "mic2": [0.7, 0.6]}
AREA = 0.1 * 0.1                                   # the control box, m^2
F_HZ = np.array([0.0, 17.0, 121.4, 146.0, 250.0, 333.3, 900.0])
WA = weights.chebyshev1_highpass(3, 380.0, 0.5)
WS = weights.butterworth_lowpass(2, 500.0)
MIC = Microphone(sensitivity=0.031, cutoff_hz=12.0, order=2)
EXCURSION_WEIGHT = 250.0                           # 1/m


@functools.lru_cache(maxsize=None)
def _room():
    return rectangle_modal_model(1.40, 1.17, C, RHO, 6, 0.01, SOURCES, SENSORS)


def _bare():
    return modal_plant(_room(), "primary", ["control", "control2"], ["mic", "mic2"])


def _coupled():
    return transducer_plant(_room(), "primary", "control", "mic", AREA, DEFAULT_WOOFER, MIC,
                            depth=0.5, excursion_weight=EXCURSION_WEIGHT)


def _direct(A, B, C_, D, f_hz):
    """``C (j 2 pi f I - A)^-1 B + D`` by one dense solve per frequency, ``(p, m, k)``."""
    eye = np.eye(A.shape[0])
    return np.stack([C_ @ np.linalg.solve(2j * np.pi * f * eye - A, B) + D for f in f_hz], axis=-1)


def _modal_sum(room, source, mic, f_hz):
    """p / q = rho j w sum_n Psi_n(r) G_n / (w_n^2 - w^2 + 2 j zeta w_n w) (modal expansion)."""
    w = 2 * np.pi * np.asarray(f_hz)
    g = room.source_coupling[:, room.source_names.index(source)]
    psi = room.sensor_shapes[room.sensor_names.index(mic)]
    zeta = np.diag(room.damping) / (2 * room.omega)
    den = room.omega[:, None] ** 2 - w ** 2 + 2j * (zeta * room.omega)[:, None] * w
    return room.rho * 1j * w * np.sum((psi * g)[:, None] / den, axis=0)


# ----------------------------------------------------------------------------- freqresp
@pytest.mark.parametrize("make", [_bare, _coupled], ids=["bare", "coupled"])
def test_freqresp_equals_a_direct_solve(make):
    """Every channel, every frequency (0 Hz, on and between the modes): ``freqresp`` equals the
    dense solve of the whole system to 1e-10, and a role selects the rows/columns of its
    channels."""
    p = make()
    ref = _direct(p.A, p.B, p.C, p.D, F_HZ)
    got = p.freqresp(F_HZ, inputs=[s.name for s in p.inputs], outputs=[s.name for s in p.outputs])
    assert got.shape == (len(p.outputs), len(p.inputs), F_HZ.size)
    scale = np.abs(ref).max(axis=(0, 1), keepdims=True)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12 * scale.max())
    for i_role, o_role in (("control", "sensor"), ("disturbance", "sensor"),
                           ("disturbance", "pressure"), ("control", "energy")):
        iu, iy = p.input_index(i_role), p.output_index(o_role)
        sub = p.freqresp(F_HZ, i_role, o_role)
        np.testing.assert_allclose(sub, ref[np.ix_(iy, iu)], rtol=1e-10,
                                   atol=1e-12 * np.abs(ref[np.ix_(iy, iu)]).max())
    # default: controls to sensors
    np.testing.assert_array_equal(p.freqresp(F_HZ), p.freqresp(F_HZ, "control", "sensor"))


def test_bare_freqresp_is_the_modal_sum():
    """The bare room's pressure response to each source is the modal expansion of the damped
    wave equation (Nelson & Elliott, Active Control of Sound, sec. 10.2), independent of A."""
    room, p = _room(), _bare()
    G = p.freqresp(F_HZ, inputs=["primary", "control2"], outputs=["mic2", "mic"])
    for i, src in enumerate(("primary", "control2")):
        for j, mic in enumerate(("mic2", "mic")):
            ref = _modal_sum(room, src, mic, F_HZ)
            np.testing.assert_allclose(G[j, i], ref, rtol=1e-10, atol=1e-14 * np.abs(ref).max())


def test_coupled_sensor_is_the_microphone_times_the_pressure():
    """Microphone voltage = H_mic(j w) x pressure at its position, for the disturbance and for
    the loudspeaker voltage (the microphone does not act back on the room)."""
    p = _coupled()
    f = F_HZ[1:]
    H = MIC.response(f)
    for src in ("primary", "voltage"):
        v = p.freqresp(f, [src], ["mic_V"])[0, 0]
        pa = p.freqresp(f, [src], ["mic"])[0, 0]
        np.testing.assert_allclose(v, H * pa, rtol=1e-9, atol=1e-14 * np.abs(v).max())


def test_coupled_penalty_is_the_cone_displacement():
    """The penalty output is x_d, the driver's first state: j w X(j w) equals the cone
    velocity (the second loudspeaker state) at every frequency, and the row is that unit row."""
    p = _coupled()
    ls = p.parts["loudspeaker"]
    e_x, e_v = np.zeros(p.n_states), np.zeros(p.n_states)
    e_x[ls.start], e_v[ls.start + 1] = 1.0, 1.0
    np.testing.assert_array_equal(p.rows("penalty"), e_x[None, :])
    f = F_HZ[1:]
    X = p.freqresp(f, "control", "penalty")[0, 0]
    V = _direct(p.A, p.columns("control"), e_v[None, :], np.zeros((1, 1)), f)[0, 0]
    np.testing.assert_allclose(2j * np.pi * f * X, V, rtol=1e-9, atol=1e-14 * np.abs(V).max())


# ----------------------------------------------------------------------------- to_statespace
def test_to_statespace_of_a_bare_room_is_the_modal_models_own():
    """``modal_plant(...).to_statespace()`` equals ``control.ss`` of the ModalModel's own
    ``state_matrices()`` (A, the source columns, the microphone rows and C_e = sqrt(rho/2) I),
    with the channels named."""
    room = _room()
    A, B, Cp, Ce = room.state_matrices()
    iw = [room.source_names.index(n) for n in ("primary", "control", "control2")]
    iy = [room.sensor_names.index(n) for n in ("mic", "mic2")]
    ref = control.ss(A, B[:, iw], np.vstack([Cp[iy], Ce]), 0)
    got = _bare().to_statespace()
    np.testing.assert_array_equal(got.A, ref.A)
    np.testing.assert_array_equal(got.B, ref.B)
    np.testing.assert_allclose(got.C, ref.C, rtol=1e-14, atol=1e-14 * np.abs(ref.C).max())
    np.testing.assert_array_equal(got.D, 0)
    assert got.input_labels == ["primary", "control", "control2"]
    assert got.output_labels == ["mic", "mic2"] + [f"e{k}" for k in range(12)]
    s = 2j * np.pi * F_HZ[1:]
    np.testing.assert_allclose(got(s), ref(s), rtol=1e-12)
    # and the roles asked for, in that order
    sub = _bare().to_statespace(inputs=("control",), outputs=("pressure",))
    assert sub.input_labels == ["control", "control2"] and sub.output_labels == ["mic", "mic2"]
    np.testing.assert_array_equal(sub.B, B[:, iw[1:]])


def test_energy_channels_square_to_the_energy():
    """|C_e x|^2 = E = rho/2 |x|^2 in the modal state, for the bare and the coupled plant (the
    coupled plant's C_e sees the room's states only)."""
    x = np.random.default_rng(4).normal(size=_coupled().n_states)
    bare, cpl = _bare(), _coupled()
    room = cpl.parts["room"]
    assert np.sum((bare.Ce @ x[room]) ** 2) == pytest.approx(RHO / 2 * np.sum(x[room] ** 2),
                                                             rel=1e-13)
    assert np.sum((cpl.Ce @ x) ** 2) == pytest.approx(RHO / 2 * np.sum(x[room] ** 2), rel=1e-13)


# ----------------------------------------------------------------------------- with_controls
def test_with_controls_keeps_the_other_channels():
    """Dropping a control input keeps the state, the disturbances, every output and their
    responses; the kept control's column and responses are unchanged."""
    p = _bare()
    q = p.with_controls("control2")
    assert q.controls == ("control2",) and q.disturbances == p.disturbances
    assert q.outputs == p.outputs and q.sensors == p.sensors and q.pressures == p.pressures
    np.testing.assert_array_equal(q.A, p.A)
    np.testing.assert_array_equal(q.C, p.C)
    np.testing.assert_array_equal(q.columns("disturbance"), p.columns("disturbance"))
    np.testing.assert_array_equal(q.columns("control"), p.columns("control", ["control2"]))
    np.testing.assert_array_equal(q.freqresp(F_HZ, "disturbance", "energy"),
                                  p.freqresp(F_HZ, "disturbance", "energy"))
    np.testing.assert_array_equal(q.freqresp(F_HZ, "control", "sensor"),
                                  p.freqresp(F_HZ, ["control2"], "sensor"))
    assert q.noise_states == p.noise_states and q.parts == p.parts
    # both controls, in the other order
    r = p.with_controls(["control2", "control"])
    assert set(r.controls) == {"control", "control2"} and r.disturbances == ("primary",)
    with pytest.raises(SignalError, match=r"unknown control 'speaker'.*\['control', 'control2'\]"):
        p.with_controls("speaker")


# ----------------------------------------------------------------------------- Eq. 20
def test_generalized_plant_of_a_coupled_plant_assembled_by_hand():
    """Eq. 20 of the room with the transducers, assembled here from the coupled plant's
    matrices: ``D21 = [S, 0]`` (w1 is 1 Pa of noise at the microphone: the sensitivity S in V/Pa),
    ``z3 = excursion_weight x_d`` (the cone displacement row times the weight, nothing else),
    ``B_w`` the identity on the room's states only."""
    p = _coupled()
    alpha = 0.7
    gp = generalized_plant(p, (WA, WS), alpha)
    n, ne = p.n_states, p.Ce.shape[0]
    room = p.parts["room"]
    nr = room.stop - room.start
    Bw = np.zeros((n, nr))
    Bw[room] = np.eye(nr)
    As, Bs, Cs, Ds = (np.kron(np.eye(ne), M) for M in (WS.A, WS.B, WS.C, WS.D))
    na, ns = WA.nstates, As.shape[0]
    Z = np.zeros
    Bu, Cy, Cx = p.columns("control"), p.rows("sensor"), p.rows("penalty")
    A = np.block([[WA.A, Z((na, ns)), Z((na, n))],
                  [Z((ns, na)), As, Bs @ p.Ce],
                  [Z((n, na)), Z((n, ns)), p.A]])
    B1 = np.vstack([Z((na + ns, 1 + nr)), np.hstack([Z((n, 1)), Bw])])
    B2 = np.vstack([WA.B, Z((ns, 1)), Bu])
    C1 = np.block([[WA.C, Z((1, ns)), Z((1, n))],
                   [Z((ne, na)), alpha * Cs, alpha * Ds @ p.Ce],
                   [Z((1, na)), Z((1, ns)), EXCURSION_WEIGHT * Cx]])
    D12 = np.vstack([WA.D, Z((ne + 1, 1))])
    C2 = np.hstack([Z((1, na + ns)), Cy])
    D21 = np.hstack([[[MIC.sensitivity]], Z((1, nr))])
    for name, got, ref in (("A", gp.A, A), ("B1", gp.B1, B1), ("B2", gp.B2, B2),
                           ("C1", gp.C1, C1), ("D12", gp.D12, D12), ("C2", gp.C2, C2),
                           ("D21", gp.D21, D21)):
        assert got.shape == ref.shape, name
        np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14 * max(1, np.abs(ref).max()),
                                   err_msg=name)
    np.testing.assert_array_equal(gp.D11, 0)
    np.testing.assert_array_equal(gp.D22, 0)
    np.testing.assert_array_equal(gp.Bw, Bw)
    # the partition says where they are
    part = gp.partition
    assert gp.D21[0, part.w1].tolist() == [MIC.sensitivity]
    np.testing.assert_array_equal(gp.D21[:, part.w2], 0)
    np.testing.assert_array_equal(gp.C1[part.z3, part.x_p], EXCURSION_WEIGHT * Cx)
    np.testing.assert_array_equal(gp.C1[part.z3, part.x_a], 0)
    np.testing.assert_array_equal(gp.C1[part.z3, part.x_s], 0)
    assert gp.sys.output_labels[part.z3][0] == "z3_excursion"
    assert gp.controls == ["voltage"] and gp.sensors == ["mic_V"]
    assert gp.sys.input_labels[0] == "w1_mic"


def test_excursion_weight_scales_z3_only():
    """Doubling the excursion weight doubles the z3 row and changes nothing else."""
    room = _room()
    g1 = generalized_plant(transducer_plant(room, "primary", "control", "mic", AREA,
                                            excursion_weight=3.0), (WA, WS), 0.5)
    g2 = generalized_plant(transducer_plant(room, "primary", "control", "mic", AREA,
                                            excursion_weight=6.0), (WA, WS), 0.5)
    z3 = g1.partition.z3
    np.testing.assert_array_equal(g2.C1[z3], 2 * g1.C1[z3])
    assert np.count_nonzero(g1.C1[z3]) == 1
    keep = np.ones(g1.nz, bool)
    keep[z3] = False
    np.testing.assert_array_equal(g2.C1[keep], g1.C1[keep])
    for k in ("A", "B1", "B2", "C2", "D11", "D12", "D21", "D22"):
        np.testing.assert_array_equal(getattr(g2, k), getattr(g1, k))


# ----------------------------------------------------------------------------- errors
def test_unknown_channels_are_signal_errors_naming_the_known_ones():
    p = _bare()
    with pytest.raises(SignalError, match=r"unknown channel 'ear'.*'mic', 'mic2'"):
        p.freqresp(F_HZ, "control", ["ear"])
    with pytest.raises(SignalError, match=r"unknown channel 'speaker'.*\['primary', 'control', "
                                          r"'control2'\]"):
        p.freqresp(F_HZ, inputs=["speaker"])
    with pytest.raises(SignalError, match=r"unknown sensor 'mic9'.*\['mic', 'mic2'\]"):
        p.rows("sensor", ["mic9"])
    with pytest.raises(SignalError, match=r"no channel 'volts'.*'primary'.*'e11'"):
        p.unit("volts")
    with pytest.raises(SignalError, match=r"unknown source 'speaker'.*\['primary', 'control', "
                                          r"'control2'\]"):
        modal_plant(_room(), "primary", "speaker", "mic")
    with pytest.raises(SignalError, match=r"unknown sensor 'ear'.*\['mic', 'mic2'\]"):
        modal_plant(_room(), "primary", "control", "ear")
    with pytest.raises(SignalError, match="both a disturbance and a control"):
        modal_plant(_room(), "control", "control", "mic")
    with pytest.raises(SignalError, match=r"unknown role\(s\) \['speaker'\].*'disturbance', "
                                          r"'control'"):
        Signal("x", ("speaker",), "V")
    # a SignalError is a KeyError too, and its message is not quoted
    with pytest.raises(KeyError) as e:
        p.unit("volts")
    assert str(e.value).startswith("no channel 'volts'")


@pytest.mark.parametrize("call", [lambda p: p.rows("bogus"), lambda p: p.columns("bogus"),
                                  lambda p: p.columns("sensor"), lambda p: p.rows("control"),
                                  lambda p: p.to_statespace(inputs=("bogus",))],
                         ids=["rows-bogus", "columns-bogus", "columns-sensor", "rows-control",
                              "to_statespace-bogus"])
def test_unknown_roles_are_signal_errors(call):
    """An unknown role, or a role of the other side, is an error naming the roles (it used to
    select no channel silently); a known role with no channel stays empty."""
    with pytest.raises(SignalError, match="role"):
        call(_bare())
    assert _bare().rows("penalty").shape[0] == 0


def test_plant_refuses_matrices_that_do_not_fit():
    p = _bare()
    with pytest.raises(PlantError, match="B must be"):
        Plant(p.A, p.B[:, :2], p.C, p.D, p.inputs, p.outputs, p.modal_frequencies_hz,
              p.noise_states)
    with pytest.raises(PlantError, match="D must be"):
        Plant(p.A, p.B, p.C, p.D[:, :2], p.inputs, p.outputs, p.modal_frequencies_hz,
              p.noise_states)
    with pytest.raises(PlantError, match="names repeated"):
        Plant(p.A, p.B, p.C, p.D, p.inputs[:2] + p.inputs[:1], p.outputs,
              p.modal_frequencies_hz, p.noise_states)
    A = p.A.copy()
    A[0, 0] = np.nan
    with pytest.raises(PlantError, match="NaN"):
        Plant(A, p.B, p.C, p.D, p.inputs, p.outputs, p.modal_frequencies_hz, p.noise_states)


def test_noise_input_and_sensor_noise():
    """B_w is the identity on the room's states (zero on the transducers'), D21's sensor noise
    is 1 per pascal for a pressure sensor and S V/Pa for the microphone with electronics."""
    bare, cpl = _bare(), _coupled()
    np.testing.assert_array_equal(bare.noise_input(), np.eye(bare.n_states))
    room = cpl.parts["room"]
    Bw = cpl.noise_input()
    np.testing.assert_array_equal(Bw[room], np.eye(room.stop - room.start))
    np.testing.assert_array_equal(Bw[room.stop:], 0)
    np.testing.assert_array_equal(bare.sensor_noise(), np.eye(2))
    np.testing.assert_array_equal(cpl.sensor_noise(), [[MIC.sensitivity]])
    assert cpl.controller_units == "microphone voltage (V) in, loudspeaker voltage (V) out"
