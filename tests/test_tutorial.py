"""The tutorial (docs/tutorial.md) runs start to finish: scripts/tutorial.py --quick.

Checks what a user of the tutorial relies on: the shipped meshes are what examples/room/room.geo
makes (same nodes, the physical groups as wall tags and regions), `modes` writes every shape to
the VTU, the H-infinity design is stable with the (finer-mesh) truth model and reduces the energy
at mode 1 without raising it above the 8th mode by more than a fraction of a dB, and the
report.html and set-up figures exist.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

# the fast suite runs every command of docs/tutorial.md (test_docs_run_guides.py) and compares
# what each prints; this runs the tutorial's script end to end again (10-25 s): under slow
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory):
    pytest.importorskip("gmsh")
    spec = importlib.util.spec_from_file_location("tutorial_script", ROOT / "scripts" / "tutorial.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path_factory.mktemp("tutorial")
    return mod.main(["--out", str(out), "--quick"])


def test_meshes_are_those_of_the_geo(tutorial):
    from acoustics_casadi.fem.mesh import Mesh

    for name in ("room.msh", "room_fine.msh"):
        made = Mesh.read(tutorial["work"] / name)
        shipped = Mesh.read(ROOT / "examples" / "room" / name)
        assert made.n_nodes == shipped.n_nodes and made.n_cells == shipped.n_cells
        assert np.isclose(made.measure, shipped.measure, rtol=1e-12)
        assert sorted(made.facets) == ["absorber", "walls"]
        assert sorted(made.regions) == ["air", "source", "speaker"]
        # the room: 1.5 m x 1.2 m less the 0.4 m x 0.3 m triangle cut by the slanted wall
        assert made.measure == pytest.approx(1.5 * 1.2 - 0.5 * 0.4 * 0.3, rel=1e-12)
        # the slanted wall is 0.5 m long, the loudspeaker region 0.12 m x 0.12 m
        seg = made.points[made.facets["absorber"]]
        assert np.sum(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)) == pytest.approx(0.5, rel=1e-12)
        assert made.cell_measures[made.regions["speaker"]].sum() == pytest.approx(0.12 ** 2, rel=1e-12)


def test_modes_vtu(tutorial):
    import meshio

    m = meshio.read(tutorial["work"] / "modes.vtu")
    assert [f"mode_{k:02d}" in m.point_data for k in range(1, 11)] == [True] * 10
    res = tutorial["results"]
    assert len(res["nominal_frequencies_hz"]) == 7


def test_design_stable_with_truth_and_reduces_mode1(tutorial):
    res = tutorial["results"]
    hinf = [c for c in res["controllers"] if c["kind"] == "hinf"]
    assert hinf, "the tutorial run has no H-infinity design"
    for c in hinf:
        assert c["stable_with_truth"] is True
        assert c["reduction_db_at_mode1"] > 3.0
        assert c["max_increase_db_residual"] < 0.5
    assert all(r["stable"] and r["reduction_db_at_mode1"] > 0 for r in tutorial["sweep"])
    # a larger alpha buys more reduction at mode 1 (the sweep's message)
    red = [r["reduction_db_at_mode1"] for r in sorted(tutorial["sweep"], key=lambda r: r["alpha"])]
    assert red == sorted(red)


def test_outputs_a_person_opens(tutorial):
    results = tutorial["work"] / "results"
    assert (results / "report.html").stat().st_size > 100_000
    names = {p.name for p in tutorial["figures"]}
    assert {"geometry.png", "mode_shapes.png", "frequencies.png"} <= names
    assert any(n.startswith("controller_hinf_alpha") for n in names)
