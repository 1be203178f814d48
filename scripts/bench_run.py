"""Benchmark: the whole ``run`` on the paper model (target: under 20 s on a 2-core machine).

Runs :func:`acoustics_casadi.run.pipeline.run_model` (FEM, modes, all H-infinity designs and LQG,
truth-model closed loops, CVODES impulse responses, spectra, figures, files) into a temporary
folder, ``--repeat`` times, and prints the time of each stage, its share of the total and the
ratio of the total to the 20 s target (the best repetition counts: the machine is shared).

    python scripts/bench_run.py [models/paper2d.toml] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from acoustics_casadi.config.schema import load_model
from acoustics_casadi.run.pipeline import run_model

TARGET_S = 20.0
STAGES = ("assembly", "modes", "synthesis", "simulation", "spectra", "figures", "writing")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default="models/paper2d.toml")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    best = None
    for k in range(args.repeat):
        cfg = load_model(args.model)          # parsing is part of the run
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            res = run_model(cfg, Path(tmp) / "out", quiet=True)
            wall = time.perf_counter() - t
        print(f"run {k + 1}/{args.repeat}: {wall:.2f} s wall")
        if best is None or wall < best[0]:
            best = (wall, res)
    wall, res = best
    tim = res["timings_s"]
    print(f"\n{args.model}: whole run {wall:.2f} s (best of {args.repeat}); "
          f"target {TARGET_S:.0f} s; ratio {wall / TARGET_S:.2f} ({'meets' if wall < TARGET_S else 'MISSES'} the target)")
    print(f"{'stage':>12} {'s':>8} {'share':>7}")
    for s in STAGES:
        v = tim.get(s, 0.0) or 0.0
        print(f"{s:>12} {v:8.2f} {100 * v / wall:6.1f} %")
    other = wall - sum((tim.get(s) or 0.0) for s in STAGES)
    print(f"{'other':>12} {other:8.2f} {100 * other / wall:6.1f} %   (imports, parsing, overhead)")
    print(f"synthesis per H-infinity controller (mean): {tim['synthesis_per_controller']:.3f} s")
    for c in res["controllers"]:
        print(f"  {c['name']:>16}: stable {c['stable_with_truth']}, mode 1 {c['reduction_db_at_mode1']:.2f} dB, "
              f"above mode 8 {c['max_increase_db_above_mode8']:+.2f} dB, T60 {c['decay_time_60db_s']:.3f} s")


if __name__ == "__main__":
    main()
