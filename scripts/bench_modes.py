"""Benchmark: modal extraction of a 3-D box, fast eigensolvers against SciPy's ``eigsh``.

Issue 5 asks for the 20 lowest room modes of a ~100k-node 3-D box at least 8x faster than
``scipy.sparse.linalg.eigsh`` in its default shift-invert use, with the same eigenvalues to
1e-8 relative; issue 11 tightens it to 1e-10 for the default (pip-installed) path. This script builds the studio room (4 m x 3 m x 2.5 m, c = 343 m/s) as a
structured P1 tetrahedral mesh (``Mesh.box`` + ``AcousticFEM``; ``--assembler skfem`` uses
scikit-fem instead), then runs in one process

* the fast method(s) of :mod:`acoustics_casadi.modal.eigensolvers` (default ``auto``: the
  default path, MKL PARDISO when ``pypardiso`` is installed, as it is by ``pip install .``), and
* the baseline ``eigsh(K, 21, M, sigma=sigma, which="LM")`` (SciPy's SuperLU, default ordering),

all with the same shift ``sigma`` (default -1.0 rad^2/s^2, "just below 0" as a user would put it)
and 21 eigenpairs (the rigid mode and the 20 lowest room modes). It prints wall time, peak
resident memory of each solve (``VmHWM``, reset before each solve where the kernel allows),
residuals, ``M``-orthonormality, the ratio of times and the largest relative difference of the
20 non-rigid eigenvalues, and the first modes against the analytic box frequencies
``f = c/2 sqrt((l/lx)^2 + (m/ly)^2 + (n/lz)^2)`` (the rigid-walled box, the paper's Eq. A.5).

Run::

    .venv/bin/python scripts/bench_modes.py                 # 46^3 = 97k nodes, takes minutes
    .venv/bin/python scripts/bench_modes.py --points 20     # quick check
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import sys
import time

import numpy as np

from acoustics_casadi.modal import eigensolvers as es
from memory import reset_peak, status_kb  # scripts/memory.py

ROOM = (4.0, 3.0, 2.5)
C = 343.0


def assemble(points, assembler):
    """K, M (CSR) of the room on a points^3 grid of nodes.

    Parameters
    ----------
    points : int
        Nodes per side.
    assembler : {"project", "skfem"}
        Who assembles the matrices.
    """
    if assembler == "project":
        from acoustics_casadi.fem.model import AcousticFEM
        from acoustics_casadi.fem.mesh import Mesh

        mesh = Mesh.box(*ROOM, points - 1, points - 1, points - 1)
        fem = AcousticFEM(mesh, c=C, rho=1.21)
        return fem.K.tocsr(), fem.M.tocsr()
    import skfem
    from skfem.helpers import dot, grad

    m = skfem.MeshTet.init_tensor(*(np.linspace(0.0, L, points) for L in ROOM))
    basis = skfem.Basis(m, skfem.ElementTetP1())
    K = skfem.BilinearForm(lambda u, v, w: dot(grad(u), grad(v))).assemble(basis)
    M = skfem.BilinearForm(lambda u, v, w: u * v).assemble(basis) / C ** 2
    return K.tocsr(), M.tocsr()


def analytic_hz(count):
    """Lowest ``count`` non-zero rigid-box frequencies (Hz)."""
    r = range(0, 12)
    f = sorted(C / 2 * np.sqrt((l / ROOM[0]) ** 2 + (m / ROOM[1]) ** 2 + (n / ROOM[2]) ** 2)
               for l, m, n in itertools.product(r, r, r) if (l, m, n) != (0, 0, 0))
    return np.array(f[:count])


def run(K, M, k, method, sigma):
    """One timed solve: eigenpairs, wall time, peak memory, residuals, M-orthonormality.

    Parameters
    ----------
    K, M : scipy.sparse matrix
        Stiffness and mass.
    k : int
        Eigenpairs (the rigid mode included).
    method : str
        Method of ``eigensolvers.lowest_eigenpairs``.
    sigma : float
        Shift, rad^2/s^2 (< 0).
    """
    reset_peak()
    rss0 = status_kb("VmRSS")
    t0 = time.perf_counter()
    lam, vecs, info = es.lowest_eigenpairs(K, M, k, method=method, sigma=sigma, return_info=True)
    wall = time.perf_counter() - t0
    peak = status_kb("VmHWM")
    orth = float(np.abs(vecs.T @ (M @ vecs) - np.eye(k)).max())
    label = method if info["method"] == method else f"{method}:{info['method']}"
    return dict(method=label, lam=lam, wall=wall, info=info, peak_mb=(peak or 0) / 1024,
                extra_mb=((peak or 0) - (rss0 or 0)) / 1024, orth=orth)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=46, help="nodes per side (46 -> 97,336 nodes)")
    ap.add_argument("--modes", type=int, default=20, help="non-rigid modes wanted")
    ap.add_argument("--sigma", type=float, default=-1.0, help="shift, rad^2/s^2 (< 0)")
    ap.add_argument("--methods", default="auto",
                    help="comma-separated fast methods (auto, pardiso, cholmod, splu, lobpcg)")
    ap.add_argument("--assembler", choices=("project", "skfem"), default="project")
    ap.add_argument("--no-baseline", action="store_true", help="skip the (slow) eigsh baseline")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="    %(message)s")  # which factorisation runs

    t0 = time.perf_counter()
    K, M = assemble(args.points, args.assembler)
    print(f"box {ROOM[0]} x {ROOM[1]} x {ROOM[2]} m, c = {C} m/s, {args.points}^3 = {K.shape[0]} "
          f"nodes, nnz(K) = {K.nnz}, assembled ({args.assembler}) in "
          f"{time.perf_counter() - t0:.1f} s")
    k = args.modes + 1
    print(f"{k} lowest eigenpairs (rigid + {args.modes}), sigma = {args.sigma} rad^2/s^2; "
          f"factorisations installed: {', '.join(es._fz.available_backends())}; "
          f"cores: {os.cpu_count()}")
    if not reset_peak():
        print("(peak memory cannot be reset here: figures are process peaks so far)")
    sys.stdout.flush()

    results = []
    for meth in [m.strip() for m in args.methods.split(",") if m.strip()]:
        results.append(run(K, M, k, meth, args.sigma))
        r = results[-1]
        print(f"  {meth:8s} {r['wall']:8.1f} s  (set-up {r['info']['seconds_setup']:.1f} s; "
              f"ran {r['info']['method']})")
        sys.stdout.flush()
    base = None
    if not args.no_baseline:
        print("  eigsh baseline running (minutes on ~100k nodes) ...")
        sys.stdout.flush()
        base = run(K, M, k, "eigsh", args.sigma)
        results.append(base)

    print()
    print(f"{'method':13s} {'time s':>8s} {'peak MB':>8s} {'+MB':>7s} {'max rel res':>12s} "
          f"{'rigid bwd':>10s} {'|VtMV-I|':>9s} {'max dlam/lam':>13s} {'speed-up':>9s}")
    for r in results:
        rel, back = r["info"]["relative"], r["info"]["backward"]
        if base is not None:
            d = float(np.max(np.abs(r["lam"][1:] / base["lam"][1:] - 1.0)))
            ratio = base["wall"] / r["wall"]
            dtxt, rtxt = f"{d:13.2e}", f"{ratio:8.1f}x"
            if r is not base:
                r["meets"] = d <= 1e-10 and ratio >= 8.0
        else:
            dtxt, rtxt = f"{'-':>13s}", f"{'-':>9s}"
        print(f"{r['method']:13s} {r['wall']:8.1f} {r['peak_mb']:8.0f} {r['extra_mb']:7.0f} "
              f"{rel[1:].max():12.2e} {back[0]:10.1e} {r['orth']:9.1e} {dtxt} {rtxt}")

    fem_hz = np.sqrt(np.abs(results[0]["lam"][1:])) / (2 * np.pi)
    ref = analytic_hz(args.modes)
    print()
    print("mode  FEM Hz    analytic Hz  rel. diff   (Eq. A.5; P1 error, not solver)")
    for i in range(min(10, args.modes)):
        print(f"{i + 1:4d} {fem_hz[i]:9.3f} {ref[i]:10.3f} {fem_hz[i] / ref[i] - 1:+10.2e}")
    print(f"rigid mode lam0 = {results[0]['lam'][0]:.2e} rad^2/s^2")
    if base is not None:
        met = [r["method"] for r in results if r.get("meets")]
        print("\nTARGET (>= 8x faster, eigenvalues within 1e-10 relative):",
              f"MET by {', '.join(met)}" if met else "NOT MET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
