"""The model variants in models/ (issue 5): each parses, builds its nominal FEM and its truth model,
has its transducers and weights placed as the method needs, and meets the run targets: "H-inf
closed loop stable with its truth model and at least 6 dB less energy at the first mode for its
default alpha".

Every model runs its default design here; the 3-D FEM-truth model (cabin3d, about 25 s on a quiet
machine) is marked ``slow``: ``pytest -m slow`` runs it (``.ci/run`` does). The nominal FEM, the
truth model and the run of each model are built once per session (``helpers.py``).
``scripts/check_models.py`` prints the table of figures.
"""

import re
import warnings

import numpy as np
import pytest

from helpers import (MODELS, compute, default_run, load, load_edited, model_fem, model_truth,
                     model_truth_warnings, run_controllers)
from acoustics_casadi.modal.modes import room_modes, modal_model

ALL = sorted(p.stem for p in MODELS.glob("*.toml"))
MINE = ["lshape2d", "cabin2d", "studio3d", "cabin3d", "absorbing2d"]


def _cfg(name):
    return load(name)


def _dim(cfg):
    return 3 if cfg.geometry.kind in ("box", "extruded_polygon") else 2


def _slow_3d_fem_truth(name):
    """``name`` as a parameter, marked ``slow`` when its truth is a 3-D FEM model."""
    cfg = _cfg(name)
    slow = cfg.truth.kind == "fem" and _dim(cfg) == 3
    return pytest.param(name, id=name, marks=[pytest.mark.slow] if slow else [])


@pytest.fixture(scope="module")
def nominal():
    """Nominal FEM and two more modes than the nominal model holds, per model."""
    out = {}
    for name in MINE:
        cfg = _cfg(name)
        fem = model_fem(name)
        out[name] = (cfg, fem, room_modes(fem, cfg.nominal.n_modes + 2))
    return out


def test_the_issue_lists_are_all_there():
    """Issue 5: the paper's rectangle, an L-shaped 2-D room, a 2-D car cabin section, a 3-D studio
    4 x 3 x 2.5 m (analytic truth), a 3-D cabin (extruded polygon, FEM truth), an absorbing wall."""
    names = set(ALL)
    assert {"paper2d", *MINE} <= names
    s = _cfg("studio3d").geometry
    assert (s.kind, s.lx, s.ly, s.lz) == ("box", 4.0, 3.0, 2.5) and _cfg("studio3d").truth.kind == "analytic"
    c3 = _cfg("cabin3d")
    assert c3.geometry.kind == "extruded_polygon" and c3.truth.kind == "fem"
    from acoustics_casadi.fem.geometry import polygon_area
    v = np.array(_cfg("cabin2d").geometry.vertices)
    span = v.max(0) - v.min(0)
    assert 1.3 <= span[0] <= 1.7 and 1.0 <= span[1] <= 1.4 and polygon_area(v) > 0.7 * span.prod()
    ab = _cfg("absorbing2d")
    assert len(ab.damping.walls) == 1 and ab.damping.modal_ratio is None
    z = next(iter(ab.damping.walls.values()))
    assert z.imag == 0 and 2 <= z.real / (ab.medium.rho * ab.medium.c) <= 10


@pytest.mark.parametrize("name", MINE)
def test_transducers_and_weights_fit_the_room(name, nominal):
    """Loudspeaker and microphone collocated (the mic inside the control piston), primary and control
    sources far apart (different corner regions); W_a's cut-off above the highest nominal mode and
    below the modes after the next (the paper's case: 316 Hz < 380 Hz < 379 Hz, its 9th, Sec. 4.1),
    W_s's cut-off above W_a's; the nominal mesh keeps >= 6 P1 nodes per wavelength at W_a's cut-off
    (Marburg 2002, the limit of modal.MIN_NODES_PER_WAVELENGTH)."""
    cfg, fem, modes = nominal[name]
    src = {s.name: np.array(s.box) for s in cfg.sources}
    mic = np.array(cfg.sensors[0].position)
    ctrl = src[cfg.control_sources[0]]
    prim = src[cfg.primary_sources[0]]
    assert np.all(ctrl[:, 0] <= mic) and np.all(mic <= ctrl[:, 1])
    size = fem.mesh.points.max(0) - fem.mesh.points.min(0)
    gap = np.linalg.norm(ctrl.mean(1) - prim.mean(1))
    assert gap > 0.7 * np.linalg.norm(size)
    f = modes.frequencies_hz
    n = cfg.nominal.n_modes
    wa, ws = cfg.weights.actuator.cutoff_hz, cfg.weights.performance.cutoff_hz
    assert f[n - 1] < wa < f[n + 1] * 1.02
    assert ws > wa
    assert fem.c / (wa * fem.mesh.h_max) >= 6.0
    # every source box holds cells of the nominal mesh (the box is resolved) and the modes couple
    assert np.all(np.abs(fem.F).sum(0) > 0)


@pytest.mark.parametrize("name", ["lshape2d", "cabin2d", "absorbing2d"])
def test_fem_truth_builds_finer_with_more_modes(name, nominal):
    """The FEM truth: about refine^d x the nominal nodes, >= 2 x the nominal modes, every mode up to
    the spectra's f_max, and the nominal frequencies approached from above (Rayleigh-Ritz: the
    finer P1 space lowers every eigenvalue, Strang & Fix Sec. 6.3; 3 % covers the gmsh re-mesh,
    which is not nested)."""
    cfg, fem, modes = nominal[name]
    truth = model_truth(name)
    assert not [str(w.message) for w in model_truth_warnings(name)]
    r, d = cfg.truth.refine, _dim(cfg)
    assert 0.6 * r ** d < truth.extra["n_nodes"] / fem.ndof < 1.4 * r ** d
    assert truth.n_modes >= 2 * cfg.nominal.n_modes
    assert truth.frequencies_hz[-1] >= cfg.spectra.f_max_hz
    n = cfg.nominal.n_modes
    assert np.all(truth.frequencies_hz[:n] <= modes.frequencies_hz[:n] * 1.03)
    np.testing.assert_allclose(truth.frequencies_hz[:n], modes.frequencies_hz[:n], rtol=0.03)
    assert truth.source_names == fem.source_names and truth.sensor_names == fem.sensor_names


@pytest.mark.parametrize("name", [_slow_3d_fem_truth(n) for n in ALL])
def test_every_model_builds_nominal_and_truth(name):
    """Every model file builds its nominal FEM (sources and microphones inside the mesh) and its
    truth model."""
    cfg = _cfg(name)
    fem = model_fem(name)
    assert fem.F.shape[1] == len(cfg.sources) and fem.Cs.shape[0] == len(cfg.sensors)
    truth = model_truth(name)
    assert truth.n_modes == cfg.truth.n_modes
    assert truth.source_names == fem.source_names and truth.sensor_names == fem.sensor_names


def test_absorbing_room_damped_by_its_wall(nominal):
    """absorbing2d: no modal ratio, all damping from the wall (paper Eq. 12): Psi^T D Psi is full
    (not diagonal), positive definite on the modes, so every mode of the open room decays; the first
    mode's damping matches rho/z oint Psi_1^2 = c/(5 L_y) for a (1,0) mode and a wall z = 5 rho c on
    y = L_y (Psi of Eq. A.2 is sqrt(2) c/sqrt(V) cos(pi x/L_x) there)."""
    cfg, fem, modes = nominal["absorbing2d"]
    m = modal_model(fem, cfg.nominal.n_modes, None, modes=modes)
    off = m.damping - np.diag(np.diag(m.damping))
    assert np.abs(off).max() > 1e-3 * np.abs(np.diag(m.damping)).max()
    assert np.linalg.eigvalsh(m.damping).min() > 0
    np.testing.assert_allclose(m.damping[0, 0], cfg.medium.c / (5 * cfg.geometry.ly), rtol=0.02)
    A = m.state_matrices()[0]
    assert np.linalg.eigvals(A).real.max() < 0
    truth = model_truth("absorbing2d")
    assert np.linalg.eigvals(truth.state_matrices()[0]).real.max() < 0


def _default_run(name):
    """The pipeline on the default alpha only (no LQG, a short impulse response): its H-infinity
    controller (a model with more design kinds, e.g. paper2d_rate, has more controllers)."""
    (c,) = [c for c in run_controllers(default_run(name)) if c.kind == "hinf"]
    return c


def _check_targets(c):
    assert c.stable_with_truth, c
    assert c.reduction_db_at_mode1 >= 6.0, c
    assert c.max_increase_db_residual <= 1.0, c


@pytest.mark.parametrize("name", ["lshape2d", "cabin2d", "absorbing2d"])
def test_run_targets_2d(name):
    """Issue 5: stable with its truth model, >= 6 dB less energy at mode 1 for the default alpha,
    and (paper Sec. 4.1) the spectrum above the 8th mode not raised by more than 1 dB."""
    _check_targets(_default_run(name))


@pytest.mark.parametrize("name", [_slow_3d_fem_truth(n) for n in ALL])
def test_run_targets_every_model(name):
    """The same targets for every model in models/, 3-D ones included."""
    cfg = _cfg(name)
    if len(cfg.control_sources) != 1 or len(cfg.sensors) != 1:
        pytest.skip("MIMO model: its targets are tested with the MIMO pipeline")
    _check_targets(_default_run(name))


def _readme_rows() -> dict:
    """The README's model-variants table: model name -> its cells."""
    text = (MODELS.parent / "README.md").read_text(encoding="utf-8")
    table = text[text.index("## Model variants"):].split("\n\n")[2]
    rows = {}
    for line in table.splitlines():
        m = re.match(r"\| `(\w+)` \|", line)
        if m:
            rows[m.group(1)] = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
    return rows


README_ROWS = _readme_rows()


#: How far a spectrum's maximum moves with where the grid's points fall: the pole frequencies of
#: a 48-state controller, equal designs up to round-off, move the peak of a lightly damped
#: closed-loop pole by about 0.002 dB (paper2d_transducers' +7.334 / +7.336 dB at 91.8 Hz).
GRID_DB = 0.005


def _shown(cell: str, value, k: int = 0, allowance: float = 0.0):
    """Whether the ``k``-th number written in ``cell`` is ``value`` to its printed digits (and
    ``allowance``)."""
    text = re.findall(r"[-+]?\d+(?:\.\d+)?", cell.replace("−", "-"))[k]
    digits = len(text.split(".")[1]) if "." in text else 0
    return value is not None and abs(float(text) - value) <= 0.5 * 10.0 ** -digits + allowance


@pytest.mark.parametrize("name", [_slow_3d_fem_truth(n) for n in ALL if n in README_ROWS])
def test_the_readme_table_is_what_each_model_gives(name):
    """The README's table of model variants (what scripts/check_models.py prints, copied by
    hand) against the default design's run: alpha, stability, the mode-1 reduction, the residual
    band, the energy increase below mode 1 and the largest pressure increase at a microphone,
    each with its frequency, to the digits shown, within the grid's own precision (GRID_DB; a
    grid step in Hz): a change of the code or of a model that moves one of them shows here."""
    cells, cfg = README_ROWS[name], _cfg(name)
    c = _default_run(name)
    df = cfg.spectra.f_max_hz / (cfg.spectra.n_points - 1)      # the uniform grid's step, Hz
    assert float(cells[3]) == c.alpha and cells[4] == ("yes" if c.stable_with_truth else "no")
    dB = {"allowance": GRID_DB}
    assert _shown(cells[5], c.reduction_db_at_mode1, **dB), (cells[5], c.reduction_db_at_mode1)
    assert _shown(cells[6], c.max_increase_db_residual, **dB), (cells[6],
                                                                c.max_increase_db_residual)
    below = (c.max_increase_db_below_mode1, c.max_increase_hz_below_mode1)
    assert _shown(cells[7], below[0], **dB) and _shown(cells[7], below[1], 1, df), (cells[7],
                                                                                  below)
    mic = max((m for m in c.microphones.values()), key=lambda m: m.max_increase_db_any)
    mic = (mic.max_increase_db_any, mic.max_increase_hz_any)
    assert _shown(cells[8], mic[0], **dB) and _shown(cells[8], mic[1], 1, df), (cells[8], mic)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_every_design_stable_for_every_leak(name):
    """Issue 19: every design of every shipped model (H-infinity at each alpha, LQG, direct
    feedback) stable with its truth model for the 0 Hz mode's leak tau = 0.05 s ... 10 s and the
    sealed room (tau = inf), and the results say so (results.json ``leak``, no ``leak`` warning)."""
    from acoustics_casadi.analysis.leaks import LEAK_SWEEP_S

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = compute(load_edited(name, set={"simulation.duration_s": 0.05,   # every alpha
                                             "simulation.n_samples": 100}), truth=model_truth(name))
    leak = run.results.leak
    assert leak is not None and leak.sweep_s[0] == 0.05 and leak.sweep_s[-1] is None
    assert len(leak.sweep_s) == len(LEAK_SWEEP_S) and 10.0 in leak.sweep_s
    assert {c.name for c in leak.controllers} == {c.name for c in run.results.controllers}
    for row in leak.controllers:
        assert row.always_stable, (name, row.name, row.max_real_pole)
    assert not [w for w in run.results.warnings if w.category == "leak"]
