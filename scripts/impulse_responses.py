"""Impulse responses of the total acoustic energy for a model variant, through the Python API.

A starting point for your own studies: load a model file, change what you like (here the
weighting factors alpha), design the controllers, close the loops with the truth model and
integrate E(t) with the CasADi CVODES integrator. Writes a CSV (time, E for the open room and
every controller) and a PNG.

    python scripts/impulse_responses.py models/paper2d.toml --alphas 0.2 0.5 --out impulse
"""

from __future__ import annotations

import argparse

from acoustics_casadi.config.schema import load_model
from acoustics_casadi.presentation.figures import impulse_figure
from acoustics_casadi.run.pipeline import blas_threads, compute_run
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.persistence.files import write_csv


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default="models/paper2d.toml")
    ap.add_argument("--alphas", type=float, nargs="+", help="override [hinf] alphas")
    ap.add_argument("--duration", type=float, help="override [simulation] duration_s (s)")
    ap.add_argument("--out", default="impulse", help="output stem: STEM.csv and STEM.png")
    args = ap.parse_args(argv)

    cfg = load_model(args.model)
    if args.alphas:
        cfg = cfg.replace(hinf={"alphas": list(args.alphas), "default_alpha": None})  # the largest
    if args.duration:
        cfg = cfg.replace(simulation={"duration_s": args.duration})
    with blas_threads(1):
        run = compute_run(cfg, Progress())
    names = list(run.impulse)
    t = run.impulse["open"].t
    write_csv(f"{args.out}.csv", ["time_s"] + [f"E_{n}" for n in names],
              [t] + [run.impulse[n].energy for n in names])
    impulse_figure(f"{args.out}.png", t, {n: run.impulse[n].energy for n in names},
                   title=f"{cfg.name}: energy after a unit impulse of the primary source",
                   unit=run.results.units.energy.split(" ")[0])
    for n in names:
        print(f"{n:>16}: decay time (60 dB) {run.impulse[n].decay_time_60db_s:.3f} s")
    print(f"wrote {args.out}.csv and {args.out}.png")


if __name__ == "__main__":
    main()
