"""Tests of the results files: atomic folder writing, system files, strict JSON."""

import json

import control
import numpy as np
import pytest

from acoustics_casadi.run.files import (OutputExistsError, atomic_output, json_clean, load_system,
                                      save_system, write_csv, write_json)


def _leftovers(parent):
    return [p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name]


def test_atomic_success_and_refusal(tmp_path):
    out = tmp_path / "res"
    with atomic_output(out) as tmp:
        (tmp / "a.txt").write_text("1")
        assert not out.exists()                       # nothing visible until complete
    assert (out / "a.txt").read_text() == "1"
    with pytest.raises(OutputExistsError, match="--force"):
        with atomic_output(out):
            pass
    with atomic_output(out, force=True) as tmp:
        (tmp / "b.txt").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == ["b.txt"]
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_atomic_failure_leaves_nothing(tmp_path, exc):
    out = tmp_path / "res"
    with pytest.raises(exc):
        with atomic_output(out) as tmp:
            (tmp / "half.txt").write_text("x")
            raise exc()
    assert not out.exists() and _leftovers(tmp_path) == []
    # with --force an old folder survives a failed replacement untouched
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(exc):
        with atomic_output(out, force=True) as tmp:
            raise exc()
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
