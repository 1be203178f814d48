"""Benchmark: E(t) of a run's loops (the ``simulation`` stage's integrations), grouped or not.

Builds the run of a model file in memory (``compute_run``), then times, ``--repeat`` times each
and in turn (the machine may be shared):

* ``grouped, 2 processes``: every loop at once, the groups split over two processes (the run);
* ``grouped, 1 process``: the same in one process;
* ``one loop at a time``: each loop grouped on its own (no group shared between loops);
* ``one call per loop``: each loop's kept blocks in one CVODES call over the whole horizon
  (no groups, no early stop: the reference).

and prints the median and best of each, the ratio against the reference, the plan (each group's
fastest rate, states, horizon, modelled and measured time) and the largest difference of ``E``
between the ways (relative to the peak).

    python scripts/bench_time_responses.py [models/paper2d.toml] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _loops(model):
    from acoustics_casadi.config.loading import load_model
    from acoustics_casadi.run.pipeline import compute_run
    cfg = load_model(model)
    sim = compute_run(cfg).simulation
    loops = [sim.open_loop] + [cl for n, cl in sim.loops.items() if sim.stable(n)]
    return loops, cfg.simulation


def _one_call(loop, t):
    """All kept blocks of ``loop`` in one CVODES call from 0 to the end (the reference)."""
    from acoustics_casadi.analysis import modal_groups as mg
    from acoustics_casadi.analysis.cvodes import integrate
    from acoustics_casadi.analysis.timeresponse import modal_form
    job = mg.prepare(modal_form(loop.A, eig=loop.eigen), loop.B[:, 0], loop.Ce, t[-1])
    W = integrate(job.Ab, job.w0, t, mg.tolerances("adams-newton", 1e-10))
    y = job.out @ W
    return np.einsum("ij,ij->j", y, y)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=str(ROOT / "models" / "paper2d.toml"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    from acoustics_casadi.analysis import modal_groups as mg
    from acoustics_casadi.analysis.timeresponse import impulse_energies, modal_form
    from acoustics_casadi.core.threads import blas_threads

    os.environ.setdefault("ACOUSTICS_CASADI_PROCESSES", "2")
    print("load before:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    with blas_threads(1):
        loops, settings = _loops(args.model)
        T, n = settings.duration_s, settings.n_samples
        t = np.linspace(0.0, T, n)
        jobs = [(loop, 0) for loop in loops]
        ways = {
            "grouped, 2 processes": lambda: [r.energy for r in impulse_energies(jobs, T, n, processes=2)],
            "grouped, 1 process": lambda: [r.energy for r in impulse_energies(jobs, T, n, processes=1)],
            "one loop at a time": lambda: [impulse_energies([j], T, n)[0].energy for j in jobs],
            "one call per loop": lambda: [_one_call(loop, t) for loop in loops],
        }
        times, energies = {k: [] for k in ways}, {}
        for _ in range(args.repeat):
            for name, fn in ways.items():
                t0 = time.perf_counter()
                energies[name] = fn()
                times[name].append(time.perf_counter() - t0)
        print(f"\n{len(loops)} loops ({', '.join(str(l.A.shape[0]) for l in loops)} states), "
              f"{T:g} s, {n} samples; median and best of {args.repeat}:")
        ref = statistics.median(times["one call per loop"])
        for name, v in times.items():
            dE = max(float(np.max(np.abs(a - b)) / b.max())
                     for a, b in zip(energies[name], energies["one call per loop"]))
            print(f"  {name:22s} {statistics.median(v):6.3f} s (best {min(v):6.3f} s), "
                  f"{statistics.median(v) / ref:5.2f}x the reference; max |dE| / peak {dE:.1e}")
        prepared = [mg.prepare(modal_form(l.A, eig=l.eigen), l.B[:, 0], l.Ce, t[-1]) for l in loops]
        print("\nthe plan (one process):")
        opts = mg.tolerances("adams-newton", 1e-10)
        for g in mg.plan(prepared, t):
            t0 = time.perf_counter()
            mg.integrate_group(prepared, g, t, opts)
            dt = time.perf_counter() - t0
            model = mg.group_cost(g.rate, t[g.k], g.n_states, g.k) * 1e-6
            print(f"  fastest {g.rate / 2 / np.pi:7.1f} Hz  {g.n_states:4d} states of "
                  f"{len(g.members)} loops  to {t[g.k]:5.2f} s: modelled {model * 1e3:6.1f} ms, "
                  f"measured {dt * 1e3:6.1f} ms")
    print("\nload after:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
