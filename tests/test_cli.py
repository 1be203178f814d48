"""The command-line dispatcher: subcommands, one-line errors instead of tracebacks."""

import pytest

from acoustics_casadi import __version__
from acoustics_casadi.cli.main import main


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and __version__ in capsys.readouterr().out


def test_errors_are_one_line_with_exit_code_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acoustics-casadi: error:") and "not found" in err
    assert "Traceback" not in err and not (tmp_path / "out").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text('[model]\nname = "x"\n[geometry]\nkind = "rectangle"\nlx = 1.0\nly = 1.0\n'
                   'nx = 4\nny = 4\ncolour = "blue"\n')
    assert main(["modes", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "line 9" in err and "'colour'" in err


def test_a_subcommand_is_required(capsys):
    with pytest.raises(SystemExit) as exit_:
        main([])
    assert exit_.value.code == 2


def _patch_modes(monkeypatch, exc):
    """Make the ``modes`` subcommand raise ``exc`` (the parser looks ``run`` up when built)."""
    from acoustics_casadi.cli import modes as cli_modes

    def boom(args):
        raise exc
    monkeypatch.setattr(cli_modes, "run", boom)


def test_an_acoustics_error_is_one_line_rc_2(monkeypatch, capsys):
    from acoustics_casadi.core.errors import NumericalError
    _patch_modes(monkeypatch, NumericalError("the solver failed\nsecond line: try method='eigsh'"))
    assert main(["modes", "x.toml"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert lines == ["acoustics-casadi: error: the solver failed; second line: try method='eigsh'"]
    assert captured.out == ""


def test_keyboard_interrupt_is_one_line_rc_130(monkeypatch, capsys):
    _patch_modes(monkeypatch, KeyboardInterrupt())
    assert main(["modes", "x.toml"]) == 130
    assert capsys.readouterr().err.splitlines() == ["interrupted"]


def test_a_plain_value_error_is_not_swallowed(monkeypatch, capsys):
    """A ValueError that is not an AcousticsError is a bug: it propagates (no one-line message)."""
    _patch_modes(monkeypatch, ValueError("internal"))
    with pytest.raises(ValueError, match="internal"):
        main(["modes", "x.toml"])
    assert "acoustics-casadi: error" not in capsys.readouterr().err


def test_debug_prints_the_traceback_of_an_acoustics_error(monkeypatch, capsys):
    from acoustics_casadi.core.errors import InputError
    _patch_modes(monkeypatch, InputError("bad input"))
    assert main(["--debug", "modes", "x.toml"]) == 2
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "InputError: bad input" in err
    assert err.rstrip().splitlines()[-1] == "acoustics-casadi: error: bad input"


_BOOM = """
import sys
from acoustics_casadi.cli import modes
def boom(args):
    raise ZeroDivisionError("an internal bug")
modes.run = boom
from acoustics_casadi.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def test_an_unexpected_exception_shows_its_traceback_rc_1(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path
    script = tmp_path / "boom.py"
    script.write_text(_BOOM)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, str(script), "modes", "x.toml"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert "Traceback (most recent call last)" in proc.stderr
    assert "ZeroDivisionError: an internal bug" in proc.stderr
    assert "acoustics-casadi: error" not in proc.stderr


def test_a_missing_mesh_file_is_one_line_rc_2(tmp_path, capsys):
    missing = tmp_path / "nope.msh"
    assert main(["modes", "--mesh", str(missing)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "nope.msh" in err[0] and "does not exist" in err[0]


def test_a_garbage_mesh_file_is_one_line_and_nothing_else(tmp_path, capfd):
    """Issue 8: a garbage .msh printed meshio's own lines and advised a format meshio knows,
    although the file is .msh. Now: one line naming the file and the format, stdout empty."""
    bad = tmp_path / "room.msh"
    bad.write_text("this is not a mesh\n")
    assert main(["modes", "--mesh", str(bad), "--json"]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("acoustics-casadi: error: mesh file")
    assert "room.msh" in lines[0] and "could not be parsed as .msh" in lines[0]
    assert "use a format meshio knows" not in lines[0]


def test_a_zero_speed_of_sound_is_refused_not_ignored(capsys):
    """`--c 0` used to fall back silently to the model's c (``args.c or fem.c``)."""
    from pathlib import Path
    model = Path(__file__).resolve().parents[1] / "models" / "paper2d.toml"
    assert main(["modes", str(model), "--c", "0"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "c (speed of sound) must be finite and > 0" in err[0]
