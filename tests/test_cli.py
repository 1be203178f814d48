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
