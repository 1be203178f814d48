#!/usr/bin/env python
"""Benchmark: assembly of the P1 mass and stiffness matrices, ours against scikit-fem.

For 2-D meshes of about 1e4, 1e5, 1e6 triangles and 3-D meshes of about 1e4, 1e5, 1e6
tetrahedra (structured: ``Mesh.rectangle`` / ``Mesh.box``, the same points and cells handed to
scikit-fem), it times

* ours: ``assemble_mass_stiffness`` = CSR pattern built from the cells + the mapped CasADi
  mass/stiffness kernel + the scatter of M and K (everything from points and cells to two CSR
  matrices; the breakdown is printed);
* scikit-fem: ``Basis(mesh, P1)`` + ``BilinearForm(u*v).assemble`` + ``BilinearForm(grad.grad)``;

each in its own subprocess (so peak memory is that of one method; the peak is the high-water mark
of the resident set during assembly, measured after resetting it via ``/proc/self/clear_refs``,
so mesh construction is not counted), best of ``--repeat`` runs, and prints times, the ratio
ours / scikit-fem and the peak memory. The target of issue 2 is ratio <= 0.5 on the largest meshes.
A correctness check compares both matrices on the smaller meshes.

Usage::

    python scripts/bench_assembly.py                # all sizes (a few minutes)
    python scripts/bench_assembly.py --max 1e5      # quick
    python scripts/bench_assembly.py --parallel thread
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from memory import reset_peak, status_kb  # scripts/memory.py

SIZES = (1e4, 1e5, 1e6)


def _mesh(dim, target):
    from acoustics_casadi.fem.mesh import Mesh
    if dim == 2:
        n = max(2, int(round(np.sqrt(target / 2))))
        return Mesh.rectangle(1.0, 1.0, n, n)
    n = max(2, int(round((target / 6) ** (1 / 3))))
    return Mesh.box(1.0, 1.0, 1.0, n, n, n)


def _ours(mesh, parallel):
    from acoustics_casadi.fem.assembly import SparsityPattern, element_coordinates, evaluate_mapped
    from acoustics_casadi.fem.elements import mass_stiffness_kernel
    t0 = time.perf_counter()
    p = SparsityPattern(mesh.cells, mesh.n_nodes)
    t1 = time.perf_counter()
    X = element_coordinates(mesh.points, mesh.cells)
    t2 = time.perf_counter()
    Me, Ke, _ = evaluate_mapped(mass_stiffness_kernel(mesh.dim), X, parallel)
    t3 = time.perf_counter()
    M = p.assemble(Me, mesh.cells)
    K = p.assemble(Ke, mesh.cells)
    t4 = time.perf_counter()
    return (M, K), {"pattern": t1 - t0, "coords": t2 - t1, "kernel": t3 - t2, "scatter": t4 - t3,
                    "total": t4 - t0}


def _skfem_objects(mesh):
    import skfem
    from skfem.helpers import dot, grad
    cls, el = (skfem.MeshTri, skfem.ElementTriP1) if mesh.dim == 2 else (skfem.MeshTet, skfem.ElementTetP1)
    m = cls(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.cells.T))
    mass = skfem.BilinearForm(lambda u, v, w: u * v)
    lap = skfem.BilinearForm(lambda u, v, w: dot(grad(u), grad(v)))
    return skfem, m, el, mass, lap


def _skfem(objs):
    skfem, m, el, mass, lap = objs
    t0 = time.perf_counter()
    basis = skfem.Basis(m, el())
    t1 = time.perf_counter()
    M = mass.assemble(basis)
    t2 = time.perf_counter()
    K = lap.assemble(basis)
    t3 = time.perf_counter()
    return (M, K), {"basis": t1 - t0, "mass": t2 - t1, "stiffness": t3 - t2, "total": t3 - t0}


def worker(method, dim, target, repeat, parallel):
    """Best of ``repeat`` timed assemblies of one mesh (run in a fresh process per size).

    Parameters
    ----------
    method : {"ours", "skfem"}
        Who assembles.
    dim : int
        2 or 3.
    target : int
        Approximate number of cells.
    repeat : int
        Timed repetitions.
    parallel : {"serial", "thread"}
        How our mapped kernels run.
    """
    import acoustics_casadi.fem.elements as el
    el.mass_stiffness_kernel(dim)  # build the CasADi kernel outside the timing (once per session)
    mesh = _mesh(dim, target)
    objs = _skfem_objects(mesh) if method == "skfem" else None
    best = None
    peak = None
    first = None
    for _ in range(repeat):
        base = status_kb("VmRSS") * 1024
        ok = reset_peak()
        mats, t = _ours(mesh, parallel) if method == "ours" else _skfem(objs)
        p = (status_kb("VmHWM") * 1024 - base) if ok else None
        del mats
        first = t["total"] if first is None else first
        if best is None or t["total"] < best["total"]:
            best = t
        peak = p if peak is None or (p is not None and p > peak) else peak
    return {"method": method, "dim": dim, "cells": mesh.n_cells, "nodes": mesh.n_nodes,
            "times": best, "first": first, "peak_bytes": peak}


def check(dim, target):
    """Max relative difference of M and K between ours and scikit-fem.

    Parameters
    ----------
    dim : int
        2 or 3.
    target : int
        Approximate number of cells.
    """
    mesh = _mesh(dim, target)
    (M, K), _ = _ours(mesh, "serial")
    (Ms, Ks), _ = _skfem(_skfem_objects(mesh))
    return max(abs(M - Ms).max() / abs(Ms).max(), abs(K - Ks).max() / abs(Ks).max())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--max", type=float, default=1e6, help="largest mesh size (cells)")
    ap.add_argument("--repeat", type=int, default=0, help="runs per case (default 3 small, 2 large)")
    ap.add_argument("--parallel", default="serial", choices=["serial", "thread"])
    ap.add_argument("--dims", default="2,3")
    ap.add_argument("--worker", nargs=3, metavar=("METHOD", "DIM", "CELLS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        method, dim, target = args.worker
        print(json.dumps(worker(method, int(dim), float(target), max(args.repeat, 1), args.parallel)))
        return 0

    import casadi
    import skfem
    print(f"P1 mass + stiffness assembly, ours (CasADi {casadi.__version__} mapped kernels, "
          f"map '{args.parallel}') vs scikit-fem {skfem.__version__}; {os.cpu_count()} cpus")
    print("times: best of repeats, seconds ('1st run' includes loading the compiled kernel and\n"
          "creating its chunk map, once per process); peak: resident-set high-water mark during\n"
          "assembly")
    hdr = (f"{'dim':>3} {'cells':>9} {'nodes':>8} | {'ours':>7} {'pattern':>7} {'kernel':>7} "
           f"{'scatter':>7} {'1st run':>7} {'peak MB':>8} | {'skfem':>7} {'peak MB':>8} | {'ratio':>6}")
    print(hdr)
    print("-" * len(hdr))
    rows = []
    for dim in [int(d) for d in args.dims.split(",")]:
        for target in [s for s in SIZES if s <= args.max]:
            rep = args.repeat or (3 if target < 5e5 else 2)
            res = {}
            for method in ("ours", "skfem"):
                cmd = [sys.executable, __file__, "--worker", method, str(dim), str(target),
                       "--repeat", str(rep), "--parallel", args.parallel]
                out = subprocess.run(cmd, capture_output=True, text=True)
                if out.returncode != 0:
                    print(out.stderr, file=sys.stderr)
                    raise SystemExit(f"worker {method} {dim}-D {target:g} failed")
                res[method] = json.loads(out.stdout.strip().splitlines()[-1])
            o, s = res["ours"], res["skfem"]
            ratio = o["times"]["total"] / s["times"]["total"]
            mb = lambda b: "n/a" if b is None else f"{b / 2**20:8.0f}"
            print(f"{dim:>3} {o['cells']:>9} {o['nodes']:>8} | {o['times']['total']:7.3f} "
                  f"{o['times']['pattern']:7.3f} {o['times']['kernel']:7.3f} "
                  f"{o['times']['scatter']:7.3f} {o['first']:7.3f} {mb(o['peak_bytes']):>8} | "
                  f"{s['times']['total']:7.3f} {mb(s['peak_bytes']):>8} | {ratio:6.2f}", flush=True)
            rows.append((dim, o, s, ratio))
    print()
    for dim in sorted({r[0] for r in rows}):
        big = [r for r in rows if r[0] == dim][-1]
        print(f"{dim}-D largest ({big[1]['cells']} cells): ratio ours/scikit-fem = {big[3]:.2f} "
              f"(target <= 0.5: {'met' if big[3] <= 0.5 else 'NOT met'})")
        per = [(r[1]["peak_bytes"] or 0) / r[1]["cells"] for r in rows if r[0] == dim]
        print(f"{dim}-D peak memory per cell, ours: " + ", ".join(f"{p:.0f} B" for p in per))
    for dim in sorted({r[0] for r in rows}):
        print(f"{dim}-D check at 1e4 cells: max relative difference ours vs scikit-fem = "
              f"{check(dim, 1e4):.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
