"""Benchmark: the ``"slepc"`` eigensolver on 1 and 2 MPI ranks against the default path.

Builds the studio room (4 m x 3 m x 2.5 m, c = 343 m/s) as a structured P1 tetrahedral mesh
(``Mesh.box`` + ``AcousticFEM``, ``--points`` nodes per side: 40 -> 64,000 nodes), computes the
rigid mode and the ``--modes`` lowest room modes with the default path
(``lowest_eigenpairs(method="auto")``, MKL PARDISO when installed) and with SLEPc (Krylov-Schur,
shift-invert, MUMPS Cholesky) under ``mpiexec -n R`` for each R of ``--ranks``, and prints

* wall time of each (for SLEPc also its stages: load, set-up = factorisation, solve, gather),
* the peak resident memory of every MPI rank,
* the largest relative difference of the non-rigid eigenvalues from the default path
  (target: 1e-8), and the 1 -> 2 rank speed-up.

Run::

    .venv/bin/python scripts/bench_slepc.py                  # 64,000 nodes, ranks 1 and 2
    .venv/bin/python scripts/bench_slepc.py --points 20      # quick
    .venv/bin/python scripts/bench_slepc.py --hostfile hosts --ranks 8,16,32   # a cluster
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time

import numpy as np

from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal import eigensolvers as es
from acoustics_casadi.modal import slepc

ROOM = (4.0, 3.0, 2.5)
C = 343.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=40, help="nodes per side (40 -> 64,000)")
    ap.add_argument("--modes", type=int, default=20, help="non-rigid modes compared")
    ap.add_argument("--ranks", default="1,2", help="comma-separated MPI rank counts")
    ap.add_argument("--hostfile", default=None, help="MPI host file (mpiexec --hostfile)")
    ap.add_argument("--solver", default="mumps", choices=slepc.SOLVERS)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="    %(message)s")

    if not slepc.slepc_available():
        print("SLEPc not available (mpiexec or a Python with slepc4py missing): nothing to do")
        return 1
    t0 = time.perf_counter()
    fem = AcousticFEM(Mesh.box(*ROOM, *(3 * [args.points - 1])), c=C, rho=1.21)
    K, M = fem.K.tocsr(), fem.M.tocsr()
    N = K.shape[0]
    print(f"box {ROOM} m, {N:,} nodes, nnz(K) = {K.nnz:,}, built in "
          f"{time.perf_counter() - t0:.1f} s; load: {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores")
    k = args.modes + 1
    sigma = es.default_shift(K, M)
    t = time.perf_counter()
    ref, _, info = es.lowest_eigenpairs(K, M, k, sigma=sigma, return_info=True)
    t_ref = time.perf_counter() - t
    print(f"default path ({info['method']}): {t_ref:.1f} s")
    rows = []
    for r in [int(x) for x in args.ranks.split(",") if x.strip()]:
        t = time.perf_counter()
        lam, _, si = es.lowest_eigenpairs(K, M, k, method="slepc", sigma=sigma, mpi_ranks=r,
                                          hostfile=args.hostfile, solver=args.solver,
                                          return_info=True)
        wall = time.perf_counter() - t
        d = float(np.max(np.abs(lam[1:] / ref[1:] - 1.0)))
        rows.append((r, wall, si, d))
        print(f"slepc {r} rank(s): {wall:.1f} s, max |dlam/lam| = {d:.2e}")
        sys.stdout.flush()

    print()
    print(f"{'ranks':>5s} {'wall s':>7s} {'load':>6s} {'factor':>7s} {'solve':>6s} "
          f"{'gather':>7s} {'its':>4s} {'peak MiB per rank':>24s} {'max dlam/lam':>13s}")
    for r, wall, si, d in rows:
        tm = si["times"]
        peaks = ", ".join(f"{p / 1024:.0f}" for p in si["peak_kib"])
        print(f"{r:5d} {wall:7.1f} {tm['load']:6.1f} {tm['setup']:7.1f} {tm['solve']:6.1f} "
              f"{tm['gather']:7.1f} {si['iterations']:4d} {peaks:>24s} {d:13.2e}")
    print(f"default path ({info['method']}) {t_ref:.1f} s")
    if len(rows) >= 2:
        (r1, w1, s1, _), (r2, w2, s2, _) = rows[0], rows[1]
        f1 = s1["times"]["setup"] + s1["times"]["solve"]
        f2 = s2["times"]["setup"] + s2["times"]["solve"]
        print(f"{r1} -> {r2} ranks: wall {w1 / w2:.2f}x, factorisation + solve {f1 / f2:.2f}x")
    ok = all(d <= 1e-8 for *_, d in rows)
    print(f"\nTARGET (SLEPc eigenvalues = default path to 1e-8, {N:,} nodes):",
          "MET" if ok and N >= 50000 else ("MET (but < 50k nodes)" if ok else "NOT MET"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
