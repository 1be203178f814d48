"""The ``modes`` subcommand (JSON, table, --mesh, --vtu, errors)."""

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from acoustics_casadi.cli import modes as cli_modes
from acoustics_casadi.fem.mesh import Mesh

ROOT = Path(__file__).resolve().parents[1]


def _run(argv):
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli_modes.add_parser(sub)
    args = parser.parse_args(["modes", *argv])
    return args.func(args)


def test_model_json(capsys):
    """Paper model: 7 non-rigid modes, analytic (c/2) sqrt((i/lx)^2 + (j/ly)^2) within 1 % (Eq. A.5)."""
    assert _run([str(ROOT / "models" / "paper2d.toml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rigid_mode"] is True and out["dofs"] == 525 and len(out["frequencies_hz"]) == 7
    f = np.sort([340 / 2 * np.hypot(i / 1.4, j / 1.17) for i in range(8) for j in range(8)])[1:8]
    np.testing.assert_allclose(out["frequencies_hz"], f, rtol=0.01)


def test_mesh_table_and_vtu(tmp_path, capsys):
    mesh_file = tmp_path / "room.vtu"
    Mesh.rectangle(2.0, 1.0, 20, 10).write(mesh_file)
    vtu = tmp_path / "modes.vtu"
    assert _run(["--mesh", str(mesh_file), "--c", "343", "--n", "3", "--vtu", str(vtu)]) == 0
    text = capsys.readouterr().out
    assert "rigid (0 Hz) mode: found" in text
    rows = [line.split() for line in text.splitlines() if line.strip()[:1].isdigit()]
    f1 = float(rows[0][1])
    assert abs(f1 / (343 / (2 * 2.0)) - 1) < 0.005  # mode (1, 0): c / (2 lx) = 85.75 Hz
    import meshio
    m = meshio.read(vtu)
    assert {"mode_01", "mode_02", "mode_03", "mode_00_rigid"} <= set(m.point_data)


def test_needs_exactly_one_input():
    with pytest.raises(ValueError, match="either a model file"):
        _run([])
    with pytest.raises(ValueError, match="not both"):
        _run(["x.toml", "--mesh", "y.msh"])


def test_mesh_json_from_msh_is_clean_json(tmp_path, capsys):
    """`modes --mesh FILE.msh --json` prints nothing but the JSON (meshio's reader prints to
    stdout; that must not reach a pipe into a JSON parser). Box (4, 3, 2.5) m: first mode
    (1, 0, 0) at c / (2 lx) = 42.875 Hz (rigid-walled box modes, Kuttruff, Room Acoustics, ch. 3)."""
    mesh_file = tmp_path / "box.msh"
    Mesh.box(4.0, 3.0, 2.5, 12, 9, 8).write(mesh_file)
    assert _run(["--mesh", str(mesh_file), "--c", "343", "--n", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rigid_mode"] is True and abs(out["frequencies_hz"][0] / 42.875 - 1) < 0.01
