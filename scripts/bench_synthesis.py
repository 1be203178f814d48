"""Benchmark: own H-infinity synthesis (bisection over single-gamma SB10AD calls, scaled) against
``control.hinfsyn`` called as it is, on the paper's plant with N retained modes.

Prints, for each N: the plant order, our time, the time inside SB10AD, in our own feasibility
checks of the bisection (norm-based by default), in closing the loop of the final design and
measuring its norm, the whole share outside SB10AD ("non-SB10AD", issue 3 target <= 10 %), the
share outside SB10AD and outside those correctness checks ("excl.chk": assumption checks,
scaling, the gamma bracket, conversions),
the number of SB10AD calls, hinfsyn's time, the ratio, both achieved closed-loop norms (measured
independently by :func:`acoustics_casadi.synthesis.hinf.hinf_norm`) and hinfsyn's own reported gamma.

Usage::

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_synthesis.py [--alpha 0.5] [--modes 7 15 30 60]
        [--ref-max-modes 30] [--repeat 3]

``control.hinfsyn`` runs SLICOT's own search from gamma = 1e100; it is skipped above
``--ref-max-modes`` (it takes minutes there).
"""

import argparse
import time
import warnings

import numpy as np

from acoustics_casadi.synthesis import hinf

from acoustics_casadi.synthesis import generalized as plant

from acoustics_casadi.synthesis import weights
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.modal.modes import modal_model

SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--modes", type=int, nargs="+", default=[7, 15, 30, 60])
    ap.add_argument("--ref-max-modes", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3, help="repeats of our synthesis (best taken)")
    args = ap.parse_args()

    fem = AcousticFEM(Mesh.rectangle(1.40, 1.17, 24, 20), c=340.0, rho=1.21, sources=SOURCES,
                      sensors=SENSORS)
    Wa = weights.chebyshev1_highpass(3, 380.0, 0.5)
    Ws = weights.butterworth_lowpass(2, 500.0)
    head = (f"{'N':>3} {'states':>6} {'ours[s]':>8} {'SB10AD[s]':>9} {'Ric.chk[s]':>10} "
            f"{'norm[s]':>7} {'non-SB10AD':>10} {'excl.chk':>8} {'calls':>5} "
            f"{'hinfsyn[s]':>10} {'ratio':>7} {'gamma ours':>11} {'gamma ref':>11} "
            f"{'ref reports':>11} {'d gamma':>8}")
    print(f"alpha = {args.alpha}; gamma = achieved closed-loop norm (Hamiltonian bisection)")
    print(head)
    for n in args.modes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            nominal = modal_model(fem, n, zeta=0.01)
        gp = plant.generalized_plant(nominal, "control", "mic", Wa, Ws, args.alpha)
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            d = hinf.hinf_synthesis(gp)
            t = time.perf_counter() - t0
            if best is None or t < best[0]:
                best = (t, d)
        t_ours, d = best
        tm = d.timings
        other = t_ours - tm["solver"] - tm["riccati_check"] - tm["achieved_norm"]
        line = (f"{n:>3} {gp.nx:>6} {t_ours:>8.3f} {tm['solver']:>9.3f} "
                f"{tm['riccati_check']:>10.3f} {tm['achieved_norm']:>7.3f} "
                f"{100 * (t_ours - tm['solver']) / t_ours:>9.1f}% {100 * other / t_ours:>7.1f}% "
                f"{d.n_solver_calls:>5}")
        if n <= args.ref_max_modes:
            t0 = time.perf_counter()
            K, _, gam_ref, _ = hinf.hinfsyn_reference(gp)
            t_ref = time.perf_counter() - t0
            cl = hinf.closed_loop(gp, K)
            stable = np.max(np.linalg.eigvals(cl.A).real) < 0
            g_ref = (hinf.hinf_norm(cl.A / hinf.OMEGA0, cl.B / hinf.OMEGA0, cl.C, cl.D, rtol=1e-5)
                     if stable else np.inf)
            line += (f" {t_ref:>10.2f} {t_ref / t_ours:>6.1f}x {d.gamma:>11.5g} {g_ref:>11.5g} "
                     f"{gam_ref:>11.5g} {100 * (d.gamma / g_ref - 1):>+7.2f}%")
        else:
            line += f" {'skipped':>10} {'':>7} {d.gamma:>11.5g}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
