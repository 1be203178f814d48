"""The tutorial (docs/tutorial.md) start to finish, on the example room of examples/room/.

1. Mesh ``examples/room/room.geo`` with gmsh: the nominal mesh (h = 0.05 m) and the truth mesh
   (h / 2), with the physical groups ``absorber``, ``walls`` (curves) and ``source``,
   ``speaker``, ``air`` (surfaces); compared with the shipped ``room.msh`` / ``room_fine.msh``.
2. The model file ``room.toml`` beside them.
3. ``acoustics-casadi modes room.toml --n 10 --vtu modes.vtu`` (the shapes for ParaView).
4. ``acoustics-casadi run room.toml --out results --force``, then ``report.html`` and the set-up
   figures (geometry, mode shapes, nominal vs truth frequencies, each H∞ controller against
   1/|W_a| with the sensitivity of its truth loop).
5. The α sweep: one H∞ design per α, each closed with the truth model: stable?, mode-1
   reduction, largest increase above the 8th mode.

Usage::

    python scripts/tutorial.py [--out out/tutorial] [--quick]

``--quick`` (the test suite): one α in the run and two in the sweep. Prints the tables the
tutorial shows.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "room"
SWEEP = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
SWEEP_QUICK = (0.5, 2.0)


def mesh_geo(geo, out, size_factor: float = 1.0, binary: bool = False) -> Path:
    """Mesh a gmsh ``.geo`` file in 2-D (``gmsh -2 geo -clscale size_factor -o out``).

    Parameters
    ----------
    geo : str or Path
        The geometry script.
    out : str or Path
        The ``.msh`` file to write.
    size_factor : float
        Multiplies every element size (0.5: twice as fine).
    binary : bool
        Write a binary ``.msh``.
    """
    import gmsh

    gmsh.initialize(["gmsh", "-v", "0"], interruptible=False)   # quiet; Ctrl-C stays Python's
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(geo))
        gmsh.option.setNumber("Mesh.MeshSizeFactor", float(size_factor))
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.Binary", int(bool(binary)))
        gmsh.write(str(out))
    finally:
        gmsh.finalize()
    return Path(out)


def make_meshes(work: Path) -> dict:
    """Step 1: the nominal and the truth mesh from room.geo (the shipped ones without gmsh)."""
    from acoustics_casadi.fem.mesh import Mesh

    made = {}
    for name, factor, binary in (("room.msh", 1.0, False), ("room_fine.msh", 0.5, True)):
        try:
            mesh_geo(EXAMPLE / "room.geo", work / name, factor, binary)
            made[name] = "meshed from room.geo"
        except ImportError:
            shutil.copy(EXAMPLE / name, work / name)
            made[name] = "copied (gmsh is not installed: pip install gmsh)"
        m, shipped = Mesh.read(work / name), Mesh.read(EXAMPLE / name)
        made[name] += (f": {m.n_nodes} nodes, {m.n_cells} triangles, walls {sorted(m.facets)}, regions "
                       f"{sorted(m.regions)} (shipped: {shipped.n_nodes} nodes)")
    return made


def write_model(work: Path, alphas=None) -> Path:
    """Step 2: the model file beside the meshes (``alphas`` replaces ``[hinf] alphas``)."""
    text = (EXAMPLE / "room.toml").read_text()
    if alphas is not None:
        text, n = re.subn(r"(?m)^alphas = \[.*\]$", f"alphas = [{', '.join(map(repr, alphas))}]", text)
        assert n == 1, "room.toml has no 'alphas = [...]' line"
    path = work / "room.toml"
    path.write_text(text)
    return path


def cli(*argv) -> None:
    """One ``acoustics-casadi`` command (in this process); a non-zero exit code is an error."""
    from acoustics_casadi.cli.main import main

    print(f"\n$ acoustics-casadi {' '.join(map(str, argv))}", flush=True)
    code = main([str(a) for a in argv])
    if code:
        raise SystemExit(f"acoustics-casadi {argv[0]} failed with exit code {code}")


def setup_figures(model: Path, results: Path, formats=("png",)) -> list:
    """Step 4b: geometry, mode shapes, nominal vs truth frequencies, each H∞ controller's Bode plot."""
    import control

    from acoustics_casadi.config import load_model
    from acoustics_casadi.modal.modes import room_modes
    from acoustics_casadi.plant.modal import modal_plant
    from acoustics_casadi.presentation import figures_extra as fx
    from acoustics_casadi.run.build import build_fem, build_truth, build_weights
    from acoustics_casadi.presentation.style import save_figure

    cfg = load_model(model)
    res = json.loads((results / "results.json").read_text())
    fem = build_fem(cfg)
    modes = room_modes(fem, cfg.nominal.n_modes)             # every nominal mode
    truth = modal_plant(build_truth(cfg), cfg.primary_sources, cfg.control_sources,
                        cfg.sensor_names)
    sources = {s.name: {"role": s.role} | s.spec() for s in cfg.sources}
    sensors = {s.name: s.position for s in cfg.sensors}
    written = []
    fig = fx.geometry_figure(fem.mesh, sources, sensors, walls=dict(cfg.damping.walls or {}))
    written += save_figure(fig, results / "geometry", formats, close=False)
    fig = fx.mode_shapes_figure(fem.mesh, modes.shapes, modes.frequencies_hz, fig=fig)
    written += save_figure(fig, results / "mode_shapes", formats, close=False)
    fig = fx.frequencies_figure(res["nominal_frequencies_hz"], res["truth_frequencies_hz"], fig=fig)
    written += save_figure(fig, results / "frequencies", formats, close=False)
    W_a, _ = build_weights(cfg)
    f = np.geomspace(10.0, cfg.spectra.f_max_hz, 2000)
    for c in res["controllers"]:
        if not (results / "systems" / f"generalized_plant_{c['name']}.npz").exists():
            continue                                  # the H∞ designs: weighed against 1/|W_a|
        d = np.load(results / "systems" / f"{c['name']}.npz")
        K = control.ss(d["A"], d["B"], d["C"], d["D"])
        r = fx.loop_responses(truth, K, W_a, f)
        fig = fx.controller_figure(r, c["alpha"], res["truth_frequencies_hz"], res["nominal_frequencies_hz"],
                                   fig=fig)
        written += save_figure(fig, results / f"controller_{c['name']}", formats, close=False)
    from acoustics_casadi.presentation.style import pyplot

    pyplot().close(fig)                                           # the one reused figure
    return written


def alpha_sweep(model: Path, alphas) -> list:
    """Step 5: one H∞ design per α on the nominal model, each closed with the truth model.

    Parameters
    ----------
    model : Path
        The model file.
    alphas : sequence of float
        The weighting factors to try.

    Returns
    -------
    list of dict
        ``alpha, gamma, stable, max_real_pole, reduction_db_at_mode1, max_increase_db_residual``.
    """
    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.analysis.spectra import energy_spectrum, frequency_grid, spectrum_metrics, to_db
    from acoustics_casadi.config import load_model
    from acoustics_casadi.plant.modal import modal_plant
    from acoustics_casadi.run.build import build_fem, build_nominal, build_truth, build_weights
    from acoustics_casadi.synthesis import hinf
    from acoustics_casadi.synthesis.generalized import generalized_plant

    cfg = load_model(model)
    roles = (cfg.primary_sources, cfg.control_sources, cfg.sensor_names)
    nominal = modal_plant(build_nominal(cfg, build_fem(cfg)), *roles)   # with the 0 Hz mode
    truth = modal_plant(build_truth(cfg), *roles)
    weights = build_weights(cfg)
    ol = open_loop(truth)
    f = frequency_grid(cfg.spectra.f_max_hz, cfg.spectra.n_points, [ol.poles()])
    open_db = to_db(energy_spectrum(ol, f, 0))
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else (cfg.damping.modal_ratio or 0.01)
    rows = []
    for alpha in alphas:
        gp = generalized_plant(nominal, weights, alpha)
        d = hinf.hinf_synthesis(gp, rtol=cfg.hinf.gamma_rtol, suboptimal=cfg.hinf.suboptimal)
        cl = close_loop(truth, d.controller)
        s = cl.summary()
        row = {"alpha": float(alpha), "gamma": float(d.gamma), "stable": bool(s.stable),
               "max_real_pole": float(s.max_real), "reduction_db_at_mode1": None,
               "max_increase_db_residual": None}
        if s.stable:
            m = spectrum_metrics(f, open_db, to_db(energy_spectrum(cl, f, 0)), truth.modal_frequencies_hz, ol, cl,
                                 zeta=zeta, f_max_hz=cfg.spectra.f_max_hz, n_controlled=nominal.n_modes)
            row["reduction_db_at_mode1"] = float(m.reduction_db_at_mode1)
            row["max_increase_db_residual"] = float(m.max_increase_db_residual)
        rows.append(row)
        print(_sweep_line(row), flush=True)
    return rows


def _sweep_line(r):
    # gamma to 3 digits: the bisection's tolerance ([hinf] gamma_rtol, 1e-3) leaves the 4th open
    if r["stable"]:
        return (f"  α = {r['alpha']:<6g} γ = {r['gamma']:<8.3g} stable   mode 1 {r['reduction_db_at_mode1']:5.1f} dB"
                f"   residual band {r['max_increase_db_residual']:+.2f} dB")
    return f"  α = {r['alpha']:<6g} γ = {r['gamma']:<8.3g} UNSTABLE with the truth model (max Re p = {r['max_real_pole']:.3g} 1/s)"


def main(argv=None) -> dict:
    """Run the tutorial; returns ``{"work", "results", "sweep", "meshes", "figures"}``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "tutorial"), help="working folder")
    ap.add_argument("--quick", action="store_true", help="one alpha in the run, two in the sweep")
    args = ap.parse_args(argv)
    work = Path(args.out)
    work.mkdir(parents=True, exist_ok=True)

    print("1. meshes from examples/room/room.geo")
    meshes = make_meshes(work)
    for name, what in meshes.items():
        print(f"   {name}: {what}")
    model = write_model(work, alphas=[1.0] if args.quick else None)
    print(f"2. model file {model}")

    cli("modes", model, "--n", 10, "--vtu", work / "modes.vtu")
    results = work / "results"
    cli("run", model, "--out", results, "--force", *(["--quiet"] if args.quick else []))

    from acoustics_casadi.presentation.html import write_html_report

    figures = setup_figures(model, results)
    page = write_html_report(results)
    print(f"\n4. {page} (open it in a browser) and {len(figures)} set-up figures in {results}")
    res = json.loads((results / "results.json").read_text())
    print(f"   open room: T60 {res['open']['decay_time_60db_s']:.3f} s")
    for c in res["controllers"]:
        red = c["reduction_db_at_mode1"]
        print(f"   {c['name']:>16}: stable with truth {c['stable_with_truth']}, mode 1 "
              f"{'n/a' if red is None else format(red, '.1f')} dB")

    print("\n5. the alpha sweep (H∞ on the nominal model, closed with the truth model)")
    sweep = alpha_sweep(model, SWEEP_QUICK if args.quick else SWEEP)
    return {"work": work, "results": res, "sweep": sweep, "meshes": meshes, "figures": figures}


if __name__ == "__main__":
    main(sys.argv[1:])
