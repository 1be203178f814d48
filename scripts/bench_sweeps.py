"""Benchmark: a Monte Carlo sweep of the paper case's alpha = 0.5 design on 1 and on 2 Dask
worker processes (LocalCluster on the loopback interface, one BLAS thread per worker).

The design and the samples (T +-10 degC, positions within 5 cm, damping x 0.7-1.4, seeded) are
made once; each engine evaluates the same samples without a cache, after a short warm-up of its
workers (imports, the scattered evaluator). Prints the wall-clock time per engine, the speed-up
(issue 10 target: >= 1.7x with 2 workers), whether the results are identical to the first run,
and the load average (``os.getloadavg``) before and after.

Usage::

    PYTHONPATH=. .venv/bin/python scripts/bench_sweeps.py [--samples 200] [--workers 1 2]
"""

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from paper_case import C, LX, LY, RHO, SENSORS, SOURCES, paper_nominal  # noqa: E402

from acoustics_casadi.analysis import robustness as rb  # noqa: E402
from acoustics_casadi.analysis.sweep_engine import SampleRunner  # noqa: E402
from acoustics_casadi.core.threads import blas_threads  # noqa: E402
from acoustics_casadi.plant import modal_plant  # noqa: E402
from acoustics_casadi.synthesis import hinf, weights  # noqa: E402
from acoustics_casadi.synthesis.generalized import generalized_plant  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--n-points", type=int, default=1000, help="uniform spectrum points per sample")
    args = ap.parse_args()
    with blas_threads(1):
        nominal = modal_plant(paper_nominal(), "primary", "control", "mic")
        gp = generalized_plant(nominal, (weights.chebyshev1_highpass(3, 380.0, 0.5),
                                         weights.butterworth_lowpass(2, 500.0)), 0.5)
        K = hinf.hinf_synthesis(gp).controller
    truth = rb.CuboidTruth((LX, LY), C, RHO, 51, 0.01, {k: {"box": v} for k, v in SOURCES.items()},
                           SENSORS)
    ev = rb.LoopEvaluator.for_design(K, truth, n_points=args.n_points,
                                     n_controlled=nominal.n_modes)
    samples = rb.monte_carlo_perturbations(args.samples, 1, temperature_degC=(10.0, 30.0),
                                           damping_factor=(0.7, 1.4), position_radius_m=0.05,
                                           moved=("control", "mic"))
    print(f"{args.samples} samples, load average before: {os.getloadavg()}")
    times, ref = {}, None
    for k in args.workers:
        with SampleRunner(ev, n_workers=k) as run:
            run(samples[:2 * k])                           # warm-up: start the workers
            t = time.perf_counter()
            res = run(samples)
            times[k] = time.perf_counter() - t
        same = "reference" if ref is None else ("identical" if res == ref else "DIFFERENT")
        ref = ref or res
        print(f"{k} worker(s): {times[k]:7.2f} s ({times[k] / len(samples) * 1e3:.0f} ms/sample), "
              f"results {same}")
    if 1 in times and len(times) > 1:
        for k, t in times.items():
            if k != 1:
                print(f"speed-up {k} vs 1 worker: {times[1] / t:.2f}x (target >= 1.7x for 2)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
