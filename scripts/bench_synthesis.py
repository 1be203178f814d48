"""Benchmark: own H-infinity synthesis against ``control.hinfsyn`` called as it is.

Two tables:

- default: the paper's plant with N retained modes; per N the plant order, our time and its
  parts (gamma search on Riccati tests, SB10FD, closing the loop and certifying its norm), the
  Riccati tests and SLICOT calls, hinfsyn's time, the ratio and both achieved closed-loop norms;
- ``--external``: the textbook problems and COMPleib-like plants of
  :mod:`acoustics_casadi.reference.textbook`; per plant our time, hinfsyn's, the ratio, our SLICOT
  calls and the gamma achieved by each (AB13DD on the closed loop), then the median speed-up.

Both run in this process, best of ``--repeat``, each inside the same BLAS thread limit (one
thread). Achieved norms are measured by SLICOT AB13DD on the closed loop; hinfsyn's own reported
gamma is shown too.

Usage::

    PYTHONPATH=. .venv/bin/python scripts/bench_synthesis.py --external [--repeat 3]
    PYTHONPATH=. .venv/bin/python scripts/bench_synthesis.py [--alpha 0.5] [--modes 7 15 30]
"""

import argparse
import os
import time
import warnings

import numpy as np
import slycot

from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.reference import textbook
from acoustics_casadi.reference.hinfsyn import hinfsyn_reference
from acoustics_casadi.synthesis import hinf

SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}


def _best(fn, repeat):
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = time.perf_counter() - t0
        if best is None or t < best[0]:
            best = (t, out)
    return best


def _achieved(gp, K):
    """AB13DD norm of the closed loop w -> z (inf when unstable), time-scaled by its spectral
    radius for conditioning."""
    cl = hinf.closed_loop(gp, K)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D))
    lam = np.linalg.eigvals(A)
    if lam.size and np.max(lam.real) >= 0:
        return np.inf
    w0 = max(float(np.max(np.abs(lam))), 1e-300) if lam.size else 1.0
    n = A.shape[0]
    return slycot.ab13dd("C", "I", "S", "D", n, B.shape[1], C.shape[0], A / w0, np.eye(n),
                         B / w0, C, D)[0]


def _reference(gp, repeat):
    try:
        t, (K, _, gam, _) = _best(lambda: hinfsyn_reference(gp), repeat)
    except Exception as exc:                   # hinfsyn's failures are part of the comparison
        return np.nan, np.nan, np.nan, type(exc).__name__
    return t, _achieved(gp, K), float(gam), ""


def external(repeat):
    print(f"{'plant':<15} {'n':>3} {'ours[ms]':>9} {'hinfsyn[ms]':>11} {'ratio':>7} "
          f"{'SLICOT':>6} {'Ric.tests':>9} {'gamma ours':>11} {'gamma hinfsyn':>13} "
          f"{'(reports)':>10}")
    ratios = []
    problems = textbook.all_problems()
    with blas_threads(1), warnings.catch_warnings():   # untimed warm-up of both (imports, caches)
        warnings.simplefilter("ignore")
        first = next(iter(problems.values()))
        hinf.hinf_synthesis(first)
        hinfsyn_reference(first)
    for name, gp in problems.items():
        with blas_threads(1), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_ours, d = _best(lambda: hinf.hinf_synthesis(gp), repeat)
            t_ref, g_ref, g_rep, err = _reference(gp, repeat)
        ratio = t_ref / t_ours if np.isfinite(t_ref) else np.nan
        if np.isfinite(ratio):
            ratios.append(ratio)
        print(f"{name:<15} {gp.nx:>3} {1e3 * t_ours:>9.2f} {1e3 * t_ref:>11.2f} {ratio:>6.1f}x "
              f"{d.n_slicot_calls:>6} {d.n_riccati_tests:>9} {d.gamma:>11.5g} {g_ref:>13.5g} "
              f"{g_rep:>10.5g} {err}", flush=True)
    print(f"median speed-up {np.median(ratios):.1f}x over {len(ratios)} plants "
          f"(min {np.min(ratios):.1f}x, max {np.max(ratios):.1f}x)")


def acoustic(alpha, modes, ref_max_modes, repeat):
    from acoustics_casadi.fem.mesh import Mesh
    from acoustics_casadi.fem.model import AcousticFEM
    from acoustics_casadi.modal.modes import modal_model
    from acoustics_casadi.plant import modal_plant
    from acoustics_casadi.synthesis import weights
    from acoustics_casadi.synthesis.generalized import generalized_plant

    fem = AcousticFEM(Mesh.rectangle(1.40, 1.17, 24, 20), c=340.0, rho=1.21, sources=SOURCES,
                      sensors=SENSORS)
    Wa = weights.chebyshev1_highpass(3, 380.0, 0.5)
    Ws = weights.butterworth_lowpass(2, 500.0)
    print(f"alpha = {alpha}; gamma = achieved closed-loop norm (AB13DD)")
    print(f"{'N':>3} {'states':>6} {'ours[s]':>8} {'search[s]':>9} {'SB10FD[s]':>9} "
          f"{'norm[s]':>7} {'tests':>5} {'SLICOT':>6} {'hinfsyn[s]':>10} {'ratio':>7} "
          f"{'gamma ours':>11} {'gamma ref':>11} {'ref reports':>11}")
    for n in modes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            nominal = modal_model(fem, n, zeta=0.01)
        gp = generalized_plant(modal_plant(nominal, "primary", "control", "mic"), (Wa, Ws), alpha)
        with blas_threads(1):
            t_ours, d = _best(lambda: hinf.hinf_synthesis(gp), repeat)
            tm = d.timings
            line = (f"{n:>3} {gp.nx:>6} {t_ours:>8.3f} {tm['search']:>9.3f} {tm['solver']:>9.3f} "
                    f"{tm['achieved_norm']:>7.3f} {d.n_riccati_tests:>5} {d.n_slicot_calls:>6}")
            if n <= ref_max_modes:
                t_ref, g_ref, g_rep, err = _reference(gp, 1)
                line += (f" {t_ref:>10.2f} {t_ref / t_ours:>6.1f}x {d.gamma:>11.5g} "
                         f"{g_ref:>11.5g} {g_rep:>11.5g} {err}")
            else:
                line += f" {'skipped':>10} {'':>7} {d.gamma:>11.5g}"
        print(line, flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--external", action="store_true",
                    help="textbook and COMPleib-like plants instead of the acoustic plant")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--modes", type=int, nargs="+", default=[7, 15, 30])
    ap.add_argument("--ref-max-modes", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3, help="repeats (best taken)")
    args = ap.parse_args()
    if args.external:
        external(args.repeat)
    else:
        acoustic(args.alpha, args.modes, args.ref_max_modes, args.repeat)
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
          f"on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
