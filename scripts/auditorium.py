"""The auditorium on paper: predicted time and memory of a 7·10^6-DOF modal extraction on R ranks.

Extrapolates measured figures of the package on this machine (``scripts/bench_scale.py`` at
~10^6 nodes, ``scripts/bench_slepc.py`` for the 1 -> 2 rank scaling) with the scaling laws of
nested-dissection Cholesky on 3-D meshes (``docs/scale.md``, section 4):

* factor non-zeros ``nnz(L) ~ N^(4/3)``, factorisation flops ``~ N^2``, one solve ``~ N^(4/3)``;
* shift-invert Lanczos needs about ``solves_per_mode`` solves per wanted mode (measured);
* strong scaling over R ranks with the same efficiency lost at every doubling as measured from
  1 to 2 ranks: speed-up ``S(R) = R * e^(log2 R)``;
* memory per rank: the factor (``8 nnz(L)`` bytes times ``overhead``) and the Lanczos basis
  (``2 n`` vectors) split over the ranks, the matrices (``3 x 15 N`` non-zeros, 12 bytes each),
  plus a fixed per-rank cost.

and Weyl's law with the surface and edge corrections for a rigid-walled room (Kuttruff, *Room
Acoustics*, 5th ed., Eq. 3.23) for the modes below ``f``:
``N(f) = 4 pi V f^3 / (3 c^3) + pi S f^2 / (4 c^2) + L f / (8 c)``.

Prints a markdown table. Every measured input is an option (defaults: the figures in
``docs/scale.md``).

    .venv/bin/python scripts/auditorium.py
    .venv/bin/python scripts/auditorium.py --json /tmp/scale_1m.json --efficiency 0.8
"""

from __future__ import annotations

import argparse
import json
import math


def weyl(f, V, S, L, c=343.0):
    """Number of rigid-wall room modes below ``f`` Hz (Weyl with surface and edge terms)."""
    return 4 * math.pi * V * f ** 3 / (3 * c ** 3) + math.pi * S * f ** 2 / (4 * c ** 2) \
        + L * f / (8 * c)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dof", type=float, default=7.0e6, help="target degrees of freedom")
    ap.add_argument("--nodes-ref", type=float, default=1_031_940, help="measured model size")
    ap.add_argument("--nnz-l-ref", type=float, default=1.11e9,
                    help="nnz of the factor at --nodes-ref (measured, PARDISO)")
    ap.add_argument("--factor-s", type=float, required=False, default=246.0,
                    help="measured factorisation time at --nodes-ref, s")
    ap.add_argument("--solve-s", type=float, default=1.1, help="measured time of one solve, s")
    ap.add_argument("--solves-per-mode", type=float, default=3.3)
    ap.add_argument("--efficiency", type=float, default=0.8,
                    help="parallel efficiency kept at each doubling of the ranks")
    ap.add_argument("--overhead", type=float, default=1.3,
                    help="factorisation memory / 8 nnz(L) (MUMPS work space)")
    ap.add_argument("--modes", type=int, default=100, help="modes computed")
    ap.add_argument("--json", default=None, help="bench_scale.py --json output to read")
    ap.add_argument("--ranks", default="1,16,64,256,1024")
    # a 12,000 m^3 hall: 40 m x 25 m x 12 m
    ap.add_argument("--hall", default="40,25,12", help="hall sides, m (for S and L in Weyl)")
    ap.add_argument("--f-max", type=float, default=500.0)
    args = ap.parse_args(argv)

    if args.json:
        with open(args.json) as fh:
            data = json.load(fh)
        args.nodes_ref = data["nodes"]
    N0, N = args.nodes_ref, args.dof
    nnz0 = args.nnz_l_ref
    nnz = nnz0 * (N / N0) ** (4 / 3)
    t_fac = args.factor_s * (N / N0) ** 2
    t_solve = args.solve_s * (N / N0) ** (4 / 3)
    lx, ly, lz = (float(v) for v in args.hall.split(","))
    V, S, L = lx * ly * lz, 2 * (lx * ly + lx * lz + ly * lz), 4 * (lx + ly + lz)
    n500 = weyl(args.f_max, V, S, L)
    h = (V / N) ** (1 / 3)
    print(f"hall {lx} x {ly} x {lz} m = {V:,.0f} m^3, S = {S:,.0f} m^2; {N:,.0f} DOF: node spacing "
          f"{h:.3f} m, {343.0 / args.f_max / h:.1f} nodes per wavelength at {args.f_max:g} Hz")
    print(f"modes below {args.f_max:g} Hz (Weyl): {n500:,.0f}; their eigenvectors would take "
          f"{n500 * N * 8 / 1e12:,.1f} TB (keep only the source and sensor rows)")
    print(f"factor: nnz(L) = {nnz:.2e} ({8 * nnz / 1e9:,.0f} GB); one-rank factorisation "
          f"{t_fac / 3600:,.1f} h, one solve {t_solve:,.0f} s")
    print()
    print(f"| ranks | factorisation | {args.modes} modes (Lanczos) | memory per rank | "
          f"memory total |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for R in (int(r) for r in args.ranks.split(",")):
        sp = R * args.efficiency ** math.log2(R)
        fac = t_fac / sp
        lan = args.solves_per_mode * (args.modes + 1) * t_solve / sp
        mem_rank = (args.overhead * 8 * nnz + 2 * args.modes * N * 8 + 3 * 15 * N * 12) / R \
            / 1e9 + 0.15
        print(f"| {R} | {_t(fac)} | {_t(lan)} | {mem_rank:,.1f} GB | {mem_rank * R:,.0f} GB |")
    return 0


def _t(s):
    return f"{s / 3600:.1f} h" if s >= 3600 else (f"{s / 60:.0f} min" if s >= 60 else f"{s:.0f} s")


if __name__ == "__main__":
    main()
