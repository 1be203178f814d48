"""Issue 10's "must show" for paper2d's alpha = 0.5 design (analytic 51-mode truth).

* the temperature margin either side of the design's 20 degC and the position margin (the
  loudspeaker and the microphone each moved by a radius, 8 random directions, the worst counts),
  each found by bisection, then checked by a run just inside (stable) and just outside (unstable);
* the worst mode-1 reduction and largest increase versus the position offset;
* a Monte Carlo of N samples (T 20 +- 10 degC, positions within 5 cm, damping x 0.7-1.4,
  seeded): the share of unstable loops, the median and 5th percentile of the mode-1 reduction.

Usage::

    PYTHONPATH=. .venv/bin/python scripts/robustness_paper2d.py [--samples 200] [--workers 2]
"""

import argparse
import os
import time
from pathlib import Path

from acoustics_casadi.analysis import robustness as rb
from acoustics_casadi.analysis.sweep_engine import SampleRunner
from acoustics_casadi.config.schema import load_model
from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.studies.robustness import design, truth_factory

ROOT = Path(__file__).resolve().parents[1]


def _check(run, make, side, unit, scale=1.0):
    r_in = run(make(side["inside"]))
    r_out = run(make(side["outside"])) if side["outside"] is not None else None
    ok_in = all(r["stable"] for r in r_in)
    ok_out = None if r_out is None else all(r["stable"] for r in r_out)
    red = min(r["reduction_db_at_mode1"] for r in r_in) if ok_in else None
    out = "n/a (bounded by the range)" if side["outside"] is None else \
        f"{side['outside'] * scale:.4g} {unit}: stable {ok_out}"
    return (f"just inside {side['inside'] * scale:.4g} {unit}: stable {ok_in} (mode-1 reduction "
            f"{red:.2f} dB); just outside {out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    cfg = load_model(ROOT / "models" / "paper2d.toml")
    with blas_threads(1):
        nominal, d, _ = design(cfg, 0.5)
    truth = truth_factory(cfg)
    ev = rb.LoopEvaluator.for_design(d.controller, truth, f_max_hz=1000.0, n_points=1000,
                                     n_controlled=nominal.n_modes)
    print(f"paper2d, alpha = 0.5: gamma = {d.gamma:.4g}, order {d.order}; load {os.getloadavg()}")
    with SampleRunner(ev, n_workers=0) as run:
        nom = run([{}])[0]
        print(f"design point: stable {nom['stable']}, mode-1 reduction "
              f"{nom['reduction_db_at_mode1']:.2f} dB, largest increase {nom['max_increase_db']:+.2f} dB "
              f"at {nom['max_increase_hz']:.1f} Hz")
        temp = lambda v: [{"temperature_degC": v}]
        m = rb.stability_margin(run, temp, 20.0, -10.0, 40.0, tol=0.25)
        print(f"temperature -10 ... +40 degC: stable throughout "
              f"{m['below']['bounded_by_range'] and m['above']['bounded_by_range']}")
        m = rb.stability_margin(run, temp, 20.0, -250.0, 250.0, tol=0.25)
        for side in ("below", "above"):
            s = m[side]
            print(f"temperature margin {side} 20 degC: {s['margin']:.2f} degC"
                  + (" (bounded by the search range -250 ... +250 degC)" if s["bounded_by_range"] else
                     f" (T = {s['inside']:.2f} degC)"))
            print("    " + _check(run, temp, s, "degC"))
        pos = lambda r: [{"offsets": o} for o in rb.direction_offsets(["control", "mic"], r, 2, 8, 1)]
        m = rb.stability_margin(run, pos, 0.0, 0.0, 1.5, tol=0.002)["above"]
        print(f"position margin (loudspeaker and microphone, 8 directions): {100 * m['margin']:.1f} cm"
              + (" (bounded by 150 cm)" if m["bounded_by_range"] else ""))
        print("    " + _check(run, pos, m, "cm", 100.0))
        print("performance versus position offset (worst of the 8 directions):")
        for row in rb.sweep(run, pos, [0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7]):
            print(f"    {100 * row['value']:5.1f} cm: stable {row['stable']}, mode-1 reduction "
                  f"{row['reduction_db_at_mode1']:6.2f} dB, largest increase "
                  f"{row['max_increase_db']:+6.2f} dB at {row['max_increase_hz']:.0f} Hz")
    samples = rb.monte_carlo_perturbations(args.samples, 20240611, temperature_degC=(10.0, 30.0),
                                           damping_factor=(0.7, 1.4), position_radius_m=0.05,
                                           moved=("control", "mic"))
    t = time.perf_counter()
    with SampleRunner(ev, n_workers=args.workers) as run:
        res = run(samples)
    dt = time.perf_counter() - t
    s = rb.monte_carlo_statistics(res)
    r1, inc = s["reduction_db_at_mode1"], s["max_increase_db"]
    print(f"Monte Carlo {s['n']} samples (T 10-30 degC, positions <= 5 cm, damping x 0.7-1.4), "
          f"{args.workers} worker(s), {dt:.1f} s:")
    print(f"    unstable: {s['n_unstable']} ({100 * s['share_unstable']:.1f} %)")
    print(f"    mode-1 reduction: median {r1['median']:.2f} dB, 5th percentile {r1['p5']:.2f} dB "
          f"(min {r1['min']:.2f}, max {r1['max']:.2f})")
    print(f"    largest increase anywhere: median {inc['median']:+.2f} dB, 95th percentile "
          f"{inc['p95']:+.2f} dB")


if __name__ == "__main__":
    main()
