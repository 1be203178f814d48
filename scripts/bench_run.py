"""Benchmark: the whole ``acoustics-casadi run`` as a user starts it (whole-process wall time).

Starts ``acoustics-casadi run MODEL --out TMP --force --quiet [--no-figures]`` as a subprocess
(interpreter start, imports, parsing, every stage and the files included), ``--repeat`` times
with figures and ``--repeat`` times without, alternating, and prints:

* the wall and CPU time of every run, their best and median, against the targets (4 s with
  figures, 2.5 s without, on a 2-core machine);
* the stage times of ``results.json["timings_s"]`` (median over the runs) and what lies outside
  the stages (start, imports, parsing, writing); the ``figures`` stage (the wall time of the
  figures after the last compute stage) of every run against its target (1.2 s);
* the imports of one more run under ``python -X importtime``: their total and the top-level
  modules that cost the most (cumulative time);
* the load average (``uptime``) before and after, since the machine may be shared.

    python scripts/bench_run.py [models/paper2d.toml] [--repeat 5] [--top 12]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_S = {"figures": 4.0, "no figures": 2.5}
FIGURES_TARGET_S = 1.2          # the figures stage: wall time after the last compute stage
IMPORT_TARGET_S = 1.2
STAGES = ("assembly", "modes", "imports", "synthesis", "simulation", "spectra", "leaks",
          "comparison", "verification", "implementation", "figures", "writing")
LINE = re.compile(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)")


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def _command(model: str, out: Path, figures: bool, importtime: bool = False) -> list:
    cmd = [sys.executable] + (["-X", "importtime"] if importtime else [])
    cmd += ["-c", "import sys; from acoustics_casadi.cli.main import main; sys.exit(main())",
            "run", model, "--out", str(out), "--quiet", "--force"]
    return cmd + ([] if figures else ["--no-figures"])


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _one(model: str, figures: bool) -> tuple:
    """``(wall s, CPU s, timings_s)`` of one run in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run(_command(model, out, figures), check=True, env=_env())
        wall = time.perf_counter() - t
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
        return wall, cpu, json.loads((out / "results.json").read_text())["timings_s"]


def imports(model: str, figures: bool = True) -> tuple:
    """``(total s, [(cumulative s, module), ...])`` of the top-level imports of one run (every
    process that writes ``-X importtime`` lines to the run's stderr)."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(_command(model, Path(tmp) / "out", figures, importtime=True),
                              check=True, env=_env(), capture_output=True, text=True)
    rows = [(int(m[1]), int(m[2]), len(m[3]), m[4])
            for m in map(LINE.match, proc.stderr.splitlines()) if m]
    total = sum(self_us for self_us, _, _, _ in rows) / 1e6
    top = sorted(((cum / 1e6, name) for _, cum, ind, name in rows if ind == 1), reverse=True)
    return total, top


def _stats(xs) -> str:
    return f"best {min(xs):.2f} s, median {statistics.median(xs):.2f} s"


def _report_runs(runs: dict, repeat: int):
    for label, rs in runs.items():
        walls, cpus = [r[0] for r in rs], [r[1] for r in rs]
        print(f"{label:>10}: wall " + ", ".join(f"{w:.2f}" for w in walls) + " s; CPU "
              + ", ".join(f"{c:.2f}" for c in cpus) + " s")
    print()
    for label, rs in runs.items():
        walls = [r[0] for r in rs]
        target = TARGETS_S[label]
        print(f"{label:>10}: wall {_stats(walls)} (of {repeat}); CPU median "
              f"{statistics.median(r[1] for r in rs):.2f} s; target {target:g} s (best): "
              f"{'meets' if min(walls) <= target else 'MISSES'} it")


def _report_stages(runs: dict):
    print(f"\n{'stage (median s)':>18} " + " ".join(f"{label:>11}" for label in runs))
    for s in STAGES:
        vals = [[r[2].get(s) for r in rs] for rs in runs.values()]
        if all(v is None for col in vals for v in col):
            continue
        print(f"{s:>18} " + " ".join(
            f"{statistics.median(v or 0.0 for v in col):11.3f}" for col in vals))
    for label, rs in runs.items():
        other = statistics.median(r[0] - sum(r[2].get(s) or 0.0 for s in STAGES) for r in rs)
        print(f"{label:>10}: outside the stages (start, the command line's imports, parsing) "
              f"{other:.2f} s")
    figs = [r[2]["figures"] for r in runs["figures"] if r[2].get("figures") is not None]
    if figs:
        print(f"   figures: the figures stage (after the last compute stage, the set-up figures "
              f"drawn earlier) {', '.join(f'{x:.2f}' for x in figs)} s, {_stats(figs)}; target "
              f"{FIGURES_TARGET_S:g} s (median): "
              f"{'meets' if statistics.median(figs) <= FIGURES_TARGET_S else 'MISSES'} it")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=str(ROOT / "models" / "paper2d.toml"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--top", type=int, default=12, help="top-level imports listed")
    args = ap.parse_args(argv)
    print(f"load before: {_uptime()}")
    runs = {"figures": [], "no figures": []}
    for _ in range(args.repeat):                     # alternating: both see the same load
        for label in runs:
            runs[label].append(_one(args.model, label == "figures"))
    print(f"load after:  {_uptime()}\n")
    _report_runs(runs, args.repeat)
    _report_stages(runs)
    total, top = imports(args.model)
    print(f"\nimports of one run with figures (-X importtime, every process): {total:.2f} s, "
          f"target {IMPORT_TARGET_S:g} s: {'meets' if total <= IMPORT_TARGET_S else 'MISSES'} it")
    for cum, name in top[:args.top]:
        print(f"  {cum:7.3f} s  {name}")
    print(f"load at the end: {_uptime()}")


if __name__ == "__main__":
    main()
