"""Tests of the results files: atomic folder writing, system files, strict JSON."""

import json
import os
import stat

import control
import numpy as np
import pytest

from acoustics_casadi.persistence.files import (MARKER, OutputExistsError, OutputExistsError,
                                        atomic_output, check_output, is_results_folder, json_clean,
                                        load_system, save_system, write_csv, write_json)


def _leftovers(parent):
    return [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_atomic_success_and_refusal(tmp_path):
    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "a.txt").write_text("1")
        assert not out.exists()                       # nothing visible until complete
    assert (out / "a.txt").read_text() == "1" and is_results_folder(out)
    assert (out / MARKER).read_text().startswith("acoustics-casadi ")
    with pytest.raises(OutputExistsError, match="--force"):
        with atomic_output(out):
            pass
    with atomic_output(out, force=True) as tmp:      # an older results folder is replaced
        (tmp / "b.txt").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "b.txt"])
    assert _leftovers(tmp_path) == []


def test_empty_folder_is_used(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    inode = out.stat().st_ino
    with atomic_output(out) as tmp:                   # no --force needed: nothing to lose
        (tmp / "a.txt").write_text("1")
    assert (out / "a.txt").read_text() == "1" and out.stat().st_ino == inode
    assert _leftovers(tmp_path) == []


def test_force_refuses_a_folder_that_is_not_a_results_folder(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    before = sorted(p.name for p in out.iterdir())
    with pytest.raises(OutputExistsError, match="not a results folder") as err:
        with atomic_output(out, force=True):
            raise AssertionError("must not get here")
    assert str(out) in str(err.value) and "--out" in str(err.value)
    assert sorted(p.name for p in out.iterdir()) == before and (out / "thesis.tex").read_text() == "precious"
    assert _leftovers(tmp_path) == []


def test_force_refuses_the_folder_holding_the_model(tmp_path):
    """Even a results folder (marker inside) is not replaced when the model being run is in it."""
    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "model.toml").write_text("[model]")
    with pytest.raises(OutputExistsError, match="model file"):
        check_output(out, force=True, protect=[out / "model.toml"])
    with pytest.raises(OutputExistsError, match="model file"):   # at any depth
        check_output(tmp_path, force=True, protect=[out / "model.toml"])
    assert (out / "model.toml").read_text() == "[model]"


def test_modes_follow_the_umask(tmp_path):
    """mkdtemp makes 0700 folders; a results folder is 0755 and its files 0644 (umask 022)."""
    old = os.umask(0o022)
    try:
        with atomic_output(tmp_path / "res") as tmp:
            (tmp / "sub").mkdir()
            write_json(tmp / "r.json", {"a": 1})
    finally:
        os.umask(old)
    out = tmp_path / "res"
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "sub").stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "r.json").stat().st_mode) == 0o644
    assert stat.S_IMODE((out / MARKER).stat().st_mode) == 0o644


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_atomic_failure_leaves_nothing(tmp_path, exc):
    out = tmp_path / "new" / "deeper" / "res"         # parents made by the call are removed too
    with pytest.raises(exc):
        with atomic_output(out) as tmp:
            (tmp / "half.txt").write_text("x")
            raise exc()
    assert list(tmp_path.iterdir()) == []
    # with --force an old results folder survives a failed replacement untouched
    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "old.txt").write_text("old")
    with pytest.raises(exc):
        with atomic_output(out, force=True) as tmp:
            (tmp / "new.txt").write_text("new")
            raise exc()
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "old.txt"])
    assert _leftovers(tmp_path) == []


def test_failed_swap_moves_the_old_entries_back(tmp_path, monkeypatch):
    """A failure while the new entries are moved in restores the old folder exactly."""
    import acoustics_casadi.core.atomic as files      # the writer behind atomic_output

    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "old.txt").write_text("old")
    real, calls = os.replace, []

    def flaky(a, b):
        calls.append(a)
        if len(calls) == 3:                           # after the old entries moved out
            raise OSError("disk full")
        real(a, b)
    monkeypatch.setattr(files.os, "replace", flaky)
    with pytest.raises(OSError, match="disk full"):
        with atomic_output(out, force=True) as tmp:
            (tmp / "new.txt").write_text("new")
    monkeypatch.undo()
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "old.txt"])
    assert (out / "old.txt").read_text() == "old" and _leftovers(tmp_path) == []


def test_system_round_trip(tmp_path):
    sys = control.rss(5, 3, 2)  # 5 states, 3 outputs, 2 inputs
    save_system(tmp_path / "s.npz", sys.A, sys.B, sys.C, sys.D, ["w", "u"], ["p", "e0", "e1"], "test")
    back = load_system(tmp_path / "s.npz")
    s = 1j * np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(back(s), sys(s), rtol=1e-14)
    assert back.input_labels == ["w", "u"] and back.output_labels == ["p", "e0", "e1"]
    d = np.load(tmp_path / "s.npz")
    assert str(d["description"]) == "test"
    with pytest.raises(ValueError, match="do not match"):
        save_system(tmp_path / "t.npz", sys.A, sys.B, sys.C, sys.D, ["w"], ["p", "e0", "e1"])
    # a static gain (no states)
    save_system(tmp_path / "k.npz", np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-2.0]], ["p"], ["u"])
    assert load_system(tmp_path / "k.npz").D[0, 0] == -2.0


def test_json_strict_and_csv(tmp_path):
    write_json(tmp_path / "r.json", {"a": np.float64("nan"), "b": np.arange(3), "c": np.bool_(True),
                                     "d": float("inf")})
    text = (tmp_path / "r.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"a": None, "b": [0, 1, 2], "c": True, "d": None}
    assert json_clean((1, np.int64(2))) == [1, 2]
    write_csv(tmp_path / "x.csv", ["t", "e"], [[0.0, 0.5], [1.0, 1 / 3]])
    rows = (tmp_path / "x.csv").read_text().splitlines()
    assert rows[0] == "t,e" and float(rows[2].split(",")[1]) == 1 / 3


def test_ctrl_c_during_the_swap_is_held_back(tmp_path, monkeypatch):
    """SIGINT while the new entries are moved in: the swap completes, then KeyboardInterrupt."""
    import signal

    # the writer behind atomic_output, as the function imported above sees it: other tests drop
    # acoustics_casadi modules from sys.modules and import them again, so `import ...atomic`
    # here may give a newer module object than the one atomic_output calls into
    import inspect

    writer = inspect.unwrap(inspect.unwrap(atomic_output).__globals__["atomic_folder"]).__globals__

    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "old.txt").write_text("old")
    real = writer["_move_all"]

    def interrupted(src, dst, moved):
        signal.raise_signal(signal.SIGINT)            # arrives in the middle of the swap
        real(src, dst, moved)
    monkeypatch.setitem(writer, "_move_all", interrupted)
    # the user's process: Ctrl-C raises KeyboardInterrupt. A suite started in the background by
    # a non-interactive shell (CI, `cmd &`) inherits SIGINT ignored, and Python keeps it so: the
    # held-back signal then goes, rightly, to SIG_IGN. The handler is put back afterwards.
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with atomic_output(out, force=True) as tmp:
                (tmp / "new.txt").write_text("new")
    finally:
        signal.signal(signal.SIGINT, before if before is not None else signal.SIG_DFL)
    assert sorted(p.name for p in out.iterdir()) == sorted([MARKER, "new.txt"])
    assert _leftovers(tmp_path) == []
