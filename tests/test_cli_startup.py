"""Start-up of the command line: a parser without scientific imports, interrupts at any moment,
SIGTERM, and --quiet / --strict with warnings."""

import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def _command():
    """The ``acoustics-casadi`` console script of this interpreter, or ``python -m``."""
    script = Path(sys.executable).with_name("acoustics-casadi")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-m", "acoustics_casadi.cli.main"]


def test_parser_imports_no_scientific_library():
    code = ("import sys; from acoustics_casadi.cli.main import build_parser; build_parser(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'casadi', 'control', 'matplotlib') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_the_run_loads_python_control_only_for_its_designs():
    """Up to the models a run loads neither python-control nor scipy.signal nor matplotlib
    (about 1.3 s of imports; the room's figures are drawn beside them), the designs load it."""
    code = """
import sys
from acoustics_casadi.config import load_model
from acoustics_casadi.run import pipeline
HEAVY = ('control', 'scipy.signal', 'scipy.stats', 'matplotlib')
class Stop(Exception):
    pass
def models(*args):
    print(sorted(m for m in HEAVY if m in sys.modules))
def designed(ctx):
    print(sorted(m for m in HEAVY[:2] if m in sys.modules))
    raise Stop
try:
    pipeline._compute(load_model(sys.argv[1]), None, on_models=models, on_designed=designed)
except Stop:
    pass
"""
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "models" / "paper2d.toml")],
                         capture_output=True, text=True, env=ENV)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[]", "['control', 'scipy.signal']"]


def test_help_answers_fast():
    times = []
    for _ in range(3):
        t = time.perf_counter()
        r = subprocess.run([*_command(), "--help"], capture_output=True, text=True, env=ENV)
        times.append(time.perf_counter() - t)
        assert r.returncode == 0 and "run" in r.stdout
    assert sorted(times)[1] < 1.0          # 0.05 s on an idle machine; a loaded one is slower


def test_eigensolver_names_match_the_registry():
    from acoustics_casadi.cli.modes import METHODS
    from acoustics_casadi.modal import eigensolvers

    assert tuple(METHODS) == tuple(eigensolvers.METHODS)


def _progress(line: str) -> bool:
    """A progress line of the run (``[   0.0 s] stage: ...`` or a note under it)."""
    return bool(re.match(r"\[\s*\d+\.\d s\] |      \S", line))


@pytest.mark.parametrize("delay", [0.2, 0.5, 1.0])
def test_interrupt_at_any_moment_of_start_up(tmp_path, delay):
    """Ctrl-C at 0.2, 0.5 or 1 s: one line of its own, 130, nothing left. Start-up (the imports
    before the first stage) now ends before 1 s on an idle machine, so a late interrupt can
    follow the run's first progress lines: those are the run's, not the interrupt's."""
    out = tmp_path / "out"
    proc = subprocess.Popen([*_command(), "run", str(ROOT / "models" / "paper2d.toml"), "--out",
                             str(out)], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env=ENV, cwd=tmp_path)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = [line for line in err.strip().splitlines() if not _progress(line)]
    assert proc.returncode == 130, err
    assert lines[-1] == "interrupted" and len(lines) <= 2 and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []              # no folder, no partial, no lock


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupt_while_python_control_is_imported(tmp_path, sig, code):
    """Right after the models (the note naming them), the run imports python-control for its
    designs: an interrupt there ends it with one line and its code, no crash of the interpreter
    at exit (a KeyboardInterrupt inside an extension's import did: "Fatal Python error")."""
    proc = subprocess.Popen([*_command(), "run", str(ROOT / "models" / "paper2d.toml"), "--out",
                             str(tmp_path / "out")], stderr=subprocess.PIPE, text=True, env=ENV,
                            cwd=tmp_path)
    for line in proc.stderr:
        if "nominal:" in line:                         # the models are built
            break
    proc.send_signal(sig)
    rest = proc.stderr.read()
    assert proc.wait(timeout=120) == code, rest
    assert rest.strip().splitlines()[-1:] == ["interrupted" if code == 130 else "terminated"], rest
    assert "Traceback" not in rest and "Fatal" not in rest, rest
    assert list(tmp_path.iterdir()) == []


def test_sigterm_is_one_line_and_143(tmp_path):
    proc = subprocess.Popen([*_command(), "run", str(ROOT / "models" / "paper2d.toml"), "--out",
                             str(tmp_path / "out")], stderr=subprocess.PIPE, text=True, env=ENV,
                            cwd=tmp_path)
    for line in proc.stderr:
        if "assembly" in line:                         # past start-up, inside the run
            break
    proc.send_signal(signal.SIGTERM)
    rest = proc.stderr.read()
    assert proc.wait(timeout=120) == 143
    assert rest.strip().splitlines()[-1:] == ["terminated"] and "Traceback" not in rest, rest
    assert list(tmp_path.iterdir()) == []


def _small_model(tmp_path):
    text = (ROOT / "models" / "paper2d.toml").read_text()
    for a, b in (("alphas = [0.1, 0.25, 0.5]", "alphas = [0.5]"), ("duration_s = 7.0", "duration_s = 0.4"),
                 ("n_samples = 7000", "n_samples = 400"), ("n_points = 4000", "n_points = 400")):
        text = text.replace(a, b)
    p = tmp_path / "small.toml"
    p.write_text(text)
    return p


def test_quiet_strict_names_the_warnings_and_run_model_logs_them(tmp_path, capsys, caplog):
    """paper2d at alpha = 0.5 rises above the 3 dB threshold below mode 1 (one warning)."""
    from acoustics_casadi.cli.main import main

    model = _small_model(tmp_path)
    with caplog.at_level(logging.WARNING, logger="acoustics_casadi"):
        assert main(["run", str(model), "--out", str(tmp_path / "a"), "--no-figures", "--quiet",
                     "--strict"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "increase" in err[-1] and "--strict" in err[-1]
    assert any("WARNING (increase)" in line for line in err[:-1])      # --quiet shows it
    assert not any(line.lstrip().startswith("[") for line in err)       # but no progress
    records = [r for r in caplog.records if r.name == "acoustics_casadi"]
    # the model file's own warnings (its short horizon) come first, then those of the run
    assert "increase" in [r.category for r in records]
    shutil.rmtree(tmp_path / "a")


def _parser_running(func):
    import argparse

    p = argparse.ArgumentParser()
    p.set_defaults(func=func, debug=False)
    return lambda: p


class _Panic(BaseException):
    """What pyo3 raises when an interrupt breaks ``import datetime`` inside a Rust extension's
    import (pydantic_core): a BaseException whose chain no longer holds the KeyboardInterrupt."""


def test_an_interrupt_that_surfaces_as_a_panic_is_one_line_and_130(monkeypatch, capsys):
    from acoustics_casadi.cli import main as cli_main

    def func(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)          # the handler main() installed raises
            time.sleep(5)
        except KeyboardInterrupt:
            exc = _Panic("failed to import `datetime` C API")
        exc.__context__ = None                           # the Rust boundary loses the chain
        raise exc

    monkeypatch.setattr(cli_main, "build_parser", _parser_running(func))
    assert cli_main.main([]) == 130
    assert capsys.readouterr().err.strip() == "interrupted"


def test_a_base_exception_without_an_interrupt_is_a_bug_and_propagates(monkeypatch):
    from acoustics_casadi.cli import main as cli_main

    def func(args):
        raise _Panic("a real panic")

    monkeypatch.setattr(cli_main, "build_parser", _parser_running(func))
    with pytest.raises(_Panic):
        cli_main.main([])
