"""3-D end to end at scale: a FEM truth model of about 200k nodes through the whole method.

Issue 5: "A 3-D model of about 200k nodes runs end to end (modes, synthesis, truth closed loop,
spectra) in under 5 minutes and under 8 GiB on a 2-core machine, printed by a benchmark script with
peak memory."

The model is ``models/cabin3d.toml`` (an extruded car-cabin section) with its FEM truth re-meshed
finer: ``[truth] refine = 4`` of a nominal element size chosen so that the truth mesh has about
``--nodes`` nodes (gmsh's HXT mesher, CHOLMOD shift-invert Lanczos for the modes). The whole
run goes through :func:`acoustics_casadi.run.pipeline.run_model` (results folder, figures and all)
into a temporary folder. Printed: the stage times of the run, the truth model's own break-down
(mesh, assembly, eigen-solve, reduction), the peak resident memory (``getrusage`` ``ru_maxrss``
of this process, which includes gmsh and CHOLMOD) and the H-infinity results with the truth
model.

Usage::

    .venv/bin/python scripts/bench_3d.py [--nodes 200000] [--model models/cabin3d.toml]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# nodes of a gmsh tetrahedral mesh per m^3 at mean edge h: about NODE_DENSITY / h^3 (measured on
# the cabin with gmsh's HXT mesher: 165026 nodes at h = 0.02648 m for 2.00 m^3)
NODE_DENSITY = 1.53


def _peak_rss_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20   # kB -> GiB (Linux)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "models" / "cabin3d.toml"))
    ap.add_argument("--nodes", type=float, default=2.0e5, help="target truth mesh nodes")
    ap.add_argument("--refine", type=int, default=4)
    ap.add_argument("--mesher", default="hxt", choices=("hxt", "delaunay"))
    args = ap.parse_args()

    from acoustics_casadi.fem import geometry
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.run.pipeline import blas_threads, compute_run, write_outputs
    from acoustics_casadi.core.progress import Progress

    cfg = load_model(args.model)
    g = cfg.geometry
    if g.kind != "extruded_polygon":
        raise SystemExit("bench_3d.py sizes the truth mesh of an extruded polygon room")
    volume = abs(geometry.polygon_area(g.vertices)) * g.height
    h_truth = (NODE_DENSITY * volume / args.nodes) ** (1 / 3)
    cfg = cfg.replace(geometry={"h": h_truth * args.refine},
                      truth={"refine": args.refine, "mesher": args.mesher, "eigensolver": "auto"})
    print(f"model {cfg.name}: volume {volume:.3f} m^3; nominal h = {cfg.geometry.h:.4f} m; truth: "
          f"h / {args.refine} = {h_truth:.4f} m ({args.mesher}), {cfg.truth.n_modes} modes; "
          f"{os.cpu_count()} cores")
    progress = Progress(quiet=True)
    t0 = time.perf_counter()
    # what run_model (the ``run`` command) does: one BLAS thread, compute, write the folder
    with tempfile.TemporaryDirectory() as tmp, blas_threads(1):
        run = compute_run(cfg, progress)
        res = write_outputs(run, Path(tmp) / "out", progress=progress)
    total = time.perf_counter() - t0
    peak = _peak_rss_gib()

    truth = run.truth
    print(f"nominal: {run.nominal.label}")
    print(f"truth:   {truth.label}")
    print(f"         {truth.extra['n_nodes']} nodes, {truth.extra['n_cells']} tetrahedra, highest "
          f"mode {truth.extra['f_top_hz']:.1f} Hz")
    print("stage times (s):")
    for k, v in progress.timings.items():
        print(f"  {k:<12} {v:8.2f}")
        if k == "modes":
            for kk, vv in truth.extra["timings_s"].items():
                print(f"    truth {kk:<10} {vv:8.2f}")
    print(f"  {'total':<12} {total:8.2f}   (target < 300 s)")
    print(f"peak resident memory: {peak:.2f} GiB   (target < 8 GiB)")
    for c in res.controllers:
        red, inc = c.reduction_db_at_mode1, c.max_increase_db_residual
        print(f"  {c.name:<16} stable with truth {c.stable_with_truth!s:<5}  mode 1 "
              f"{red if red is None else round(red, 2)} dB"
              f"  residual band {inc if inc is None else round(inc, 2)} dB")
    return res


if __name__ == "__main__":
    main()
