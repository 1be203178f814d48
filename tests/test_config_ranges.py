"""Every number of a model file has a physical range (refused outside with the bound in the
message), every field a description; bytes that are not UTF-8 and deep nesting are refused by
line, a UTF-8 byte-order mark is accepted; what a library fails on is a NumericalError."""

from __future__ import annotations

import gzip
import math
import tomllib
import typing
from pathlib import Path

import pytest
from pydantic import BaseModel

from acoustics_casadi.config import load_model, parse_model, schema
from acoustics_casadi.config.errors import ConfigError
from acoustics_casadi.config.reference import reference_markdown, reference_rows
from acoustics_casadi.core.errors import NumericalError

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted((ROOT / "models").glob("*.toml"))
SHIPPED = MODELS + sorted((ROOT / "examples").glob("*/*.toml"))
PAPER = (ROOT / "models" / "paper2d.toml").read_text()


def _refused(text: str) -> str:
    with pytest.raises(ConfigError) as err:
        parse_model(text, "m.toml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("m.toml")
    return msg


def _swap(old: str, new: str, text: str = PAPER) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def _line_of(text: str, snippet: str) -> int:
    return next(i for i, s in enumerate(text.splitlines(), 1) if snippet in s)


# ----------------------------------------------------------------------------- the tables
def _tables():
    """Every table class reachable from ModelConfig (each geometry kind, each weight kind)."""
    seen, todo = [], [schema.ModelConfig]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for f in cls.model_fields.values():
            todo += [a for a in _classes(f.annotation) if a not in seen]
    return seen


def _classes(annotation):
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [c for a in typing.get_args(annotation) for c in _classes(a)]


def _is_number(annotation) -> bool:
    """A field holding numbers (int, float, complex, or arrays / tables of them)."""
    if annotation in (int, float, complex):
        return True
    if annotation in (bool, str, type(None)) or isinstance(annotation, type) and issubclass(
            annotation, BaseModel):
        return False
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return False
    args = typing.get_args(annotation)
    if origin is dict:
        return _is_number(args[1])
    return any(_is_number(a) for a in args if a is not Ellipsis)


def test_every_table_is_found():
    names = {c.__name__ for c in _tables()}
    assert {"RectangleGeometry", "MeshGeometry", "FilterConfig", "MeasuredWeightConfig",
            "LoudspeakerConfig", "RobustnessConfig", "SimulationConfig"} <= names


@pytest.mark.parametrize("cls", _tables(), ids=lambda c: c.__name__)
def test_every_field_has_a_description_and_every_number_a_range(cls):
    for key, field in cls.model_fields.items():
        assert (field.description or "").strip(), f"{cls.__name__}.{key} has no description"
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        if _is_number(field.annotation):
            lo, hi = extra.get("range", (None, None))
            assert lo is not None and math.isfinite(lo) and math.isfinite(hi) and lo < hi, \
                f"{cls.__name__}.{key} has no finite range"
            default = field.default
            if isinstance(default, (int, float)) and not isinstance(default, bool):
                assert lo <= default <= hi, f"{cls.__name__}.{key}: default outside its range"
            if isinstance(default, tuple) and default and isinstance(default[0], (int, float)):
                assert all(lo <= x <= hi for x in default), f"{cls.__name__}.{key}: default"


def test_a_field_without_description_fails_the_check(monkeypatch):
    """The description check is real: blank one field and the test's assertion fires."""
    field = schema.MediumConfig.model_fields["c"]
    monkeypatch.setattr(field, "description", "")
    with pytest.raises(AssertionError, match="MediumConfig.c has no description"):
        test_every_field_has_a_description_and_every_number_a_range(schema.MediumConfig)
    rows = {(r[0], r[1]): r[6] for r in reference_rows()}
    assert rows[("[medium]", "c")] == ""


def test_the_reference_shows_the_ranges():
    md = reference_markdown()
    assert "| [medium] | c | number | m/s | 343 | > 0; 50 ... 5000 | speed of sound |" in md
    assert "0.01 ... 3" in next(r for r in md.splitlines() if "| ripple_db |" in r)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_shipped_model_lies_inside_the_ranges(path):
    load_model(path)


# ----------------------------------------------------------------------------- the known failures
@pytest.mark.parametrize("old,new,expect", [
    ("nx = 24 ", "nx = 123456789012345678901234567890 ",
     "geometry.nx: nx = 1.23457e+29 is outside 1 ... 20000"),
    ("c = 340.0 ", "c = 1e300 ", "medium.c: c = 1e+300 m/s is outside 50 ... 5000 m/s"),
    ("c = 340.0 ", "c = 1e-300 ", "medium.c: c = 1e-300 m/s is outside 50 ... 5000 m/s"),
    ("c = 340.0 ", "c = 1" + "0" * 400 + " ", "medium.c: c = 1.00e+400 m/s is outside 50"),
    ("rho = 1.21 ", "rho = 1e9 ", "medium.rho: rho = 1e+09 kg/m^3 is outside 0.01 ... 5000"),
    ("ripple_db = 0.5", "ripple_db = 1e-300", "ripple_db = 1e-300 dB is outside 0.01 ... 3 dB"),
    ("control_weight = 2e-3 ", "control_weight = 1e-300 ",
     "lqg.control_weight: control_weight = 1e-300 is outside 1e-10 ... 1e+10"),
    ("n_samples = 7000 ", "n_samples = 1000000000000000000000000000000 ",
     "simulation.n_samples: n_samples = 1e+30 is outside 10 ... 1e+07"),
    ("n_samples = 7000 ", "n_samples = 2 ", "n_samples = 2 is outside 10 ... 1e+07"),
    ("duration_s = 7.0 ", "duration_s = 1e-300 ", "duration_s = 1e-300 s is outside 0.001"),
    ("f_max_hz = 1000.0", "f_max_hz = 1e-300", "f_max_hz = 1e-300 Hz is outside 1 ... 100000"),
    ("f_max_hz = 1000.0", "f_max_hz = 100.0", "spectra.f_max_hz: f_max_hz = 100 Hz is not above "
                                              "the room's first mode (about 121.4 Hz)"),
    ("order = 3", "order = 40", "weights.actuator.order: order = 40 is outside 1 ... 12"),
    ("alphas = [0.1, 0.25, 0.5]", "alphas = [0.1, 1e300]", "hinf.alphas[1]: alphas[1] = 1e+300"),
    ("position = [1.3417, 1.1115]", "position = [1e300, 1.1115]",
     "sensors[0].position[0]: position[0] = 1e+300 m is outside -1000 ... 1000 m"),
])
def test_values_outside_their_range_are_one_line_with_the_bound(old, new, expect):
    text = _swap(old, new)
    msg = _refused(text)
    assert msg.startswith(f"m.toml, line {_line_of(text, new.strip())}: "), msg
    assert expect in msg, msg
    assert "give" in msg or "use" in msg                        # and the fix


def test_a_room_in_millimetres_gets_no_hint_about_source_boxes():
    msg = _refused(_swap("lx = 1.40 ", "lx = 1400 "))
    assert "lx = 1400 m is outside 0.01 ... 1000 m" in msg and "1400 mm is 1.4 m" in msg
    assert "box" not in msg and "source" not in msg


def test_the_sign_checks_come_first():
    assert "medium.c: must be > 0, got -340.0" in _refused(_swap("c = 340.0 ", "c = -340.0 "))


def test_truth_modes_in_range_but_a_cheap_load():
    """100000 truth modes are within the schema's range (the cost check refuses them, see
    test_config_cost) and the load itself allocates nothing of that size."""
    cfg = parse_model(_swap("n_modes = 51 ", "n_modes = 100000 "))
    assert cfg.truth.n_modes == 100000


def test_rigid_mode_frequencies_of_a_long_box_are_cheap():
    """The nominal-mode bound of [implementation] for 500 modes of a 1000 m x 1 cm x 1 cm box
    (the old enumeration built (n+2)^3 index triples) against a brute count along x."""
    from acoustics_casadi.config.checks import rigid_mode_hz

    class Geo:
        kind, lx, ly, lz = "box", 1000.0, 0.01, 0.01
    # below the first cross mode (c / 0.02 = 17150 Hz) the modes are i c / (2 lx), i = 1, 2, ...
    assert rigid_mode_hz(Geo, 343.0, 500) == pytest.approx(500 * 343.0 / 2000.0)


# ----------------------------------------------------------------------------- files
def _load_bytes(tmp_path, data: bytes):
    p = tmp_path / "m.toml"
    p.write_bytes(data)
    with pytest.raises(ConfigError) as err:
        load_model(p)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(p))
    return msg


def test_a_latin1_byte_in_a_comment_is_refused_with_offset_and_line(tmp_path):
    data = PAPER.encode()
    at = data.index(b"[medium]")
    bad = data[:at] + b"# caf\xe9\n" + data[at:]
    msg = _load_bytes(tmp_path, bad)
    line = bad[:at].count(b"\n") + 1
    assert f"line {line}: byte 0xe9 at offset {at + 5} is not UTF-8" in msg
    assert "save the file as UTF-8" in msg


def test_a_stray_ff_byte_is_refused(tmp_path):
    data = PAPER.encode() + b"# \xff\n"
    msg = _load_bytes(tmp_path, data)
    lines = data.count(b"\n")
    assert f"line {lines}: byte 0xff at offset {len(data) - 2} is not UTF-8" in msg


def test_utf16_and_gzip_are_named(tmp_path):
    assert "UTF-16" in _load_bytes(tmp_path, PAPER.encode("utf-16"))
    assert "NUL byte" in _load_bytes(tmp_path, PAPER.encode("utf-16-le"))
    assert "gzip" in _load_bytes(tmp_path, gzip.compress(PAPER.encode()))


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + PAPER.encode())
    assert load_model(p).name == "paper2d"
    assert parse_model("\ufeff" + PAPER).name == "paper2d"


def test_a_folder_is_not_a_model_file(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        load_model(tmp_path)


@pytest.mark.parametrize("opening,closing", [("[", "]"), ("{a = ", "}")])
def test_nesting_500_deep_is_a_config_error_not_a_recursion_error(opening, closing):
    text = PAPER + "\n[extra]\nx = " + opening * 500 + "1" * (opening == "{a = ") + \
        closing * 500 + "\n"
    msg = _refused(text)
    assert f"line {len(PAPER.splitlines()) + 3}: arrays or inline tables nested more" in msg


def test_brackets_in_strings_and_comments_do_not_count():
    text = _swap('description = "', 'description = "' + "[" * 40).replace(
        "[model]", "[model]  # " + "{" * 40, 1)
    assert tomllib.loads(text)["model"]["description"].startswith("[" * 40)
    assert parse_model(text).description.startswith("[" * 40)


def test_the_modes_command_refuses_a_binary_model_file_in_one_line(tmp_path, capsys):
    from acoustics_casadi.cli.main import main

    p = tmp_path / "m.toml"
    p.write_bytes(gzip.compress(PAPER.encode()))
    assert main(["modes", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gzip" in err[0]


# ----------------------------------------------------------------------------- library failures
def test_a_filter_design_failure_is_a_numerical_error():
    from acoustics_casadi.synthesis.weights import chebyshev1_highpass

    with pytest.raises(NumericalError, match="ripple_db within 0.01 ... 3 dB"):
        chebyshev1_highpass(3, 380.0, 1e-300)


@pytest.mark.parametrize("tau", [1e-300, 1e100])
def test_a_pade_failure_is_a_numerical_error(tau):
    from acoustics_casadi.implement.discretise import pade_system

    with pytest.raises(NumericalError, match=r"\[implementation\] fs_hz or latency_samples"):
        pade_system(tau, 3)


def test_the_fs_of_the_known_failure_is_refused_at_load_time():
    text = PAPER + "\n[implementation]\nfs_hz = 1e300\n"
    assert "implementation.fs_hz: fs_hz = 1e+300 Hz is outside 10 ... 1e+07 Hz" in _refused(text)
