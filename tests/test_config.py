"""Model files: every model in models/ parses; bad keys, types and combinations are refused
with the file, the line and the key named."""

from pathlib import Path

import pytest

from acoustics_casadi.config.schema import ConfigError, load_model, parse_model

MODELS = Path(__file__).resolve().parents[1] / "models"
PAPER = (MODELS / "paper2d.toml").read_text()


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


@pytest.mark.parametrize("path", sorted(MODELS.glob("*.toml")), ids=lambda p: p.stem)
def test_every_model_file_parses(path):
    cfg = load_model(path)
    assert cfg.name
    assert cfg.primary_sources and cfg.control_sources and cfg.sensor_names
    assert cfg.nominal.n_modes <= cfg.truth.n_modes


def test_paper_case_values():
    """The paper's section 4.1: 24 x 20 structured mesh (960 triangles, 525 nodes), c = 340 m/s,
    modal damping 0.01, 7 nominal modes, W_a 3rd-order Chebyshev 380 Hz 0.5 dB, W_s 2nd-order
    Butterworth 500 Hz, truth with 51 modes."""
    cfg = load_model(MODELS / "paper2d.toml")
    g = cfg.geometry
    assert (g.kind, g.nx, g.ny) == ("rectangle", 24, 20)
    assert (g.nx + 1) * (g.ny + 1) == 525 and 2 * g.nx * g.ny == 960
    assert cfg.medium.c == 340.0 and cfg.damping.modal_ratio == 0.01
    assert cfg.nominal.n_modes == 7 and cfg.truth.n_modes == 51
    wa, ws = cfg.weights.actuator, cfg.weights.performance
    assert (wa.kind, wa.order, wa.cutoff_hz, wa.ripple_db) == ("chebyshev1_highpass", 3, 380.0, 0.5)
    assert (ws.kind, ws.order, ws.cutoff_hz) == ("butterworth_lowpass", 2, 500.0)
    assert cfg.truth.modal_ratio == 0.01  # inherited from [damping]


def test_unknown_key_names_key_and_line():
    text = PAPER.replace("nx = 24", "nx = 24\nnxx = 3")
    with pytest.raises(ConfigError) as err:
        parse_model(text, "m.toml")
    msg = str(err.value)
    assert "'nxx'" in msg and "[geometry]" in msg
    assert f"line {_line_of(text, 'nxx = 3')}" in msg


def test_wrong_type_names_key_and_line():
    text = PAPER.replace("rho = 1.21", 'rho = "heavy"')
    with pytest.raises(ConfigError) as err:
        parse_model(text, "m.toml")
    assert "'rho'" in str(err.value) and f"line {_line_of(text, 'heavy')}" in str(err.value)


def test_boolean_is_not_a_number_and_integer_order_required():
    with pytest.raises(ConfigError, match="'c'"):
        parse_model(PAPER.replace("c = 340.0", "c = true"))
    with pytest.raises(ConfigError, match="'order'.*integer"):
        parse_model(PAPER.replace("order = 3", "order = 3.5"))


def test_unknown_table_and_weight():
    with pytest.raises(ConfigError, match="'controller'"):
        parse_model(PAPER + "\n[controller]\nx = 1\n")
    with pytest.raises(ConfigError, match=r"weights\.sensor"):
        parse_model(PAPER + "\n[weights.sensor]\nkind = 'x'\norder = 1\ncutoff_hz = 1.0\n")


@pytest.mark.parametrize("old,new,match", [
    ("c = 340.0", "c = -340.0", "c must be > 0"),
    ("lx = 1.40", "lx = 0.0", "lx must be > 0"),
    ("nx = 24", "nx = 0", "nx must be >= 1"),
    ('role = "control"', 'role = "speaker"', "role must be"),
    ("alphas = [0.1, 0.25, 0.5]", "alphas = [0.1, -1.0]", "alpha must be a number > 0"),
    ("n_modes = 51", "n_modes = 3", "at least the nominal"),
    ('kind = "rectangle"', 'kind = "sphere"', "unknown geometry kind"),
])
def test_bad_values(old, new, match):
    assert old in PAPER
    with pytest.raises(ConfigError, match=match):
        parse_model(PAPER.replace(old, new, 1))


def test_analytic_truth_needs_rectangle_or_box():
    text = PAPER.replace('kind = "rectangle"', 'kind = "polygon"\nvertices = [[0,0],[1,0],[0,1]]')
    with pytest.raises(ConfigError, match="analytic truth model exists only"):
        parse_model(text)
    cfg = parse_model(text.replace('kind = "analytic"', 'kind = "fem"'))
    assert cfg.truth.kind == "fem"


def test_source_needs_exactly_one_placement_and_unique_names():
    with pytest.raises(ConfigError, match="exactly one of box, point, region"):
        parse_model(PAPER.replace('box = [[0.0, 0.1167], [0.0, 0.117]]',
                                  'box = [[0.0, 0.1167], [0.0, 0.117]]\npoint = [0.1, 0.1]'))
    with pytest.raises(ConfigError, match="used twice"):
        parse_model(PAPER.replace('name = "mic"', 'name = "control"'))


def test_wall_impedances_real_and_complex():
    text = PAPER.replace("modal_ratio = 0.01", "modal_ratio = 0.01\nwalls = { xmax = 415.0, ymax = [300.0, -50.0] }", 1)
    with pytest.raises(ConfigError, match="analytic truth model has rigid walls"):
        parse_model(text)
    text = text.replace('kind = "analytic"', 'kind = "fem"')
    cfg = parse_model(text)
    assert cfg.damping.walls == {"xmax": 415.0 + 0j, "ymax": 300.0 - 50.0j}
    with pytest.raises(ConfigError, match="impedance"):
        parse_model(text.replace("415.0", '"soft"'))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_model(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[geometry\nkind = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_model(bad)


def test_fem_truth_needs_twice_the_resolution_and_many_more_modes():
    """Issue 5: "a finer FEM (at least twice the resolution and many more modes than the nominal
    model) plays the real room": refine >= 2 and n_modes >= 2 x nominal, both refused by line."""
    fem = PAPER.replace('kind = "analytic"', 'kind = "fem"')
    cfg = parse_model(fem)
    assert (cfg.truth.refine, cfg.truth.mesher, cfg.truth.eigensolver) == (2, "delaunay", "auto")
    with pytest.raises(ConfigError, match="refine must be >= 2") as err:
        parse_model(fem.replace("n_modes = 51", "n_modes = 51\nrefine = 1"))
    assert f"line {_line_of(fem, 'n_modes = 51') + 1}" in str(err.value)
    with pytest.raises(ConfigError, match=r"n_modes must be >= 2 x 7"):
        parse_model(fem.replace("n_modes = 51", "n_modes = 13"))
    with pytest.raises(ConfigError, match="unknown 3-D mesher"):
        parse_model(fem.replace("n_modes = 51", "n_modes = 51\nmesher = 'netgen'"))
    with pytest.raises(ConfigError, match="unknown eigensolver"):
        parse_model(fem.replace("n_modes = 51", "n_modes = 51\neigensolver = 'magic'"))
    mesh = fem.replace('kind = "rectangle"', 'kind = "mesh"\nfile = "room.msh"')
    with pytest.raises(ConfigError, match="mesh_file"):
        parse_model(mesh)
    ok = parse_model(mesh.replace("n_modes = 51", 'n_modes = 51\nmesh_file = "fine.msh"'))
    assert ok.truth.mesh_file == "fine.msh"


def test_default_alpha_is_largest_or_one_of_alphas():
    assert load_model(MODELS / "paper2d.toml").hinf.default_alpha == 0.5
    cfg = parse_model(PAPER.replace("suboptimal = 1.05", "suboptimal = 1.05\ndefault_alpha = 0.25"))
    assert cfg.hinf.default_alpha == 0.25
    with pytest.raises(ConfigError, match="not one of alphas"):
        parse_model(PAPER.replace("suboptimal = 1.05", "suboptimal = 1.05\ndefault_alpha = 0.3"))
