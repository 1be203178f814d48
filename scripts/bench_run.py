"""Benchmark: the whole ``acoustics-casadi run`` as a user starts it (whole-process wall time).

Starts ``acoustics-casadi run MODEL --out TMP --force [--quiet] [--no-figures]`` as a subprocess
(imports, parsing, every stage and the files included), ``--repeat`` times with figures and
``--repeat`` times without, and prints the best wall time of each (and its CPU time) against the targets (6 s with
figures, 4 s without, on a 2-core machine), the stage times of ``results.json["timings_s"]`` of
the best run with figures, the part outside the stages (interpreter start, imports, parsing,
writing), and the load average (``uptime``) before and after, since the machine may be shared.

    python scripts/bench_run.py [models/paper2d.toml] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_S = {"figures": 6.0, "no figures": 4.0}
STAGES = ("assembly", "modes", "synthesis", "simulation", "spectra", "comparison", "figures")


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def _one(model: str, figures: bool) -> tuple:
    """``(wall s, results.json)`` of one run in a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        cmd = [sys.executable, "-c", "import sys; from acoustics_casadi.cli.main import main; "
               "sys.exit(main())", "run", model, "--out", str(out), "--quiet"]
        cmd += [] if figures else ["--no-figures"]
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        wall = time.perf_counter() - t
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        return wall, cpu, json.loads((out / "results.json").read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=str(ROOT / "models" / "paper2d.toml"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"load before: {_uptime()}")
    best = {}
    for label, figures in (("figures", True), ("no figures", False)):
        runs = [_one(args.model, figures) for _ in range(args.repeat)]
        print(f"{label:>10}: wall " + ", ".join(f"{w:.2f}" for w, _, _ in runs) + " s; CPU "
              + ", ".join(f"{c:.2f}" for _, c, _ in runs) + " s")
        best[label] = min(runs, key=lambda r: r[0])
    print(f"load after:  {_uptime()}\n")
    for label, (wall, cpu, _) in best.items():
        target = TARGETS_S[label]
        print(f"{Path(args.model).name}, {label}: {wall:.2f} s wall, {cpu:.2f} s CPU (best of "
              f"{args.repeat}), target {target:.0f} s: {'meets' if wall <= target else 'MISSES'} it")
    wall, _, res = best["figures"]
    tim = res["timings_s"]
    print(f"\nstages of the best run with figures ({wall:.2f} s):")
    print(f"{'stage':>12} {'s':>7} {'share':>7}")
    for s in STAGES:
        if tim.get(s) is not None:
            print(f"{s:>12} {tim[s]:7.2f} {100 * tim[s] / wall:6.1f} %")
    other = wall - sum(tim.get(s) or 0.0 for s in STAGES)
    print(f"{'other':>12} {other:7.2f} {100 * other / wall:6.1f} %   (start, imports, parsing, writing)")
    if tim.get("synthesis_per_controller") is not None:
        print(f"synthesis per H-infinity controller (mean): {tim['synthesis_per_controller']:.3f} s")


if __name__ == "__main__":
    main()
