"""A million nodes end to end: the 3-D studio room on a ~10^6-node mesh, its 100 lowest modes.

Issue 11: "A 3-D room with ~10^6 nodes, its lowest 100 modes, end to end (mesh, assembly, modes,
reduction, synthesis, truth, loops, report) in at most 15 min on 2 cores and at most 16 GiB,
with progress through the long stages. Memory measured per stage."

The room is ``models/studio3d.toml``'s 4 m x 3 m x 2.5 m box (c = 343 m/s, rho = 1.21 kg/m^3,
noise source and subwoofer in opposite 0.25 m corner cubes, microphone at the subwoofer), meshed
by ``Mesh.box`` with ``--nodes`` nodes (default 10^6: 128 x 96 x 80 bricks, 1,013,553 nodes,
5.9 million tetrahedra). Stages, all with the package's public functions:

mesh       ``fem.mesh.Mesh.box``
assembly   ``fem.model.AcousticFEM`` (CasADi P1 kernels, M, K, source loads, sensor rows)
modes      ``modal.modes.room_modes(fem, 100)``: shift-invert Lanczos on the default
           factorisation (MKL PARDISO when installed), progress lines while it iterates
reduction  ``modal.modes.modal_model``: the 7-mode nominal model and the 100-mode FEM model
synthesis  ``synthesis.weights`` (the studio's W_a, W_s), ``plant.modal_plant`` of the nominal
           model, ``synthesis.generalized.generalized_plant`` (Eq. 20),
           ``synthesis.hinf.hinf_synthesis`` at alpha = 0.5
truth      ``modal.truth.box_modal_model``: the analytic room with 200 modes
loops      ``analysis.loops.open_loop`` / ``close_loop`` of the controller with both truths
           (each as a ``plant.modal_plant``)
report     ``analysis.spectra.energy_spectrum``: energy reduction at the first mode, the worst
           increase above it, FEM vs analytic frequencies of the 100 modes

For every stage the wall time, the CPU time of the process (all threads; less sensitive to other
jobs on the machine than the wall time), the resident memory after it and the peak resident memory
during it (``VmHWM``, reset before each stage where the kernel allows) are printed, and at the
end one table; ``--json FILE`` also writes the figures (input to ``docs/scale.md``'s model).

Run::

    .venv/bin/python scripts/bench_scale.py                    # 10^6 nodes (minutes)
    .venv/bin/python scripts/bench_scale.py --nodes 2e5 --modes 50
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time

import numpy as np

from memory import reset_peak, status_kb  # scripts/memory.py

ROOM = (4.0, 3.0, 2.5)
C, RHO = 343.0, 1.21
SOURCES = {"primary": {"box": [[0.0, 0.25], [0.0, 0.25], [0.0, 0.25]]},
           "control": {"box": [[3.75, 4.0], [2.75, 3.0], [2.25, 2.5]]}}
SENSORS = {"mic": [3.875, 2.875, 2.375]}
ZETA = 0.01
N_NOMINAL = 7


class Stages:
    """Wall time and memory per stage, printed as it goes."""

    def __init__(self):
        self.rows = []
        self.t0 = time.perf_counter()

    def run(self, name, what, fn):
        reset_peak()
        print(f"[{time.perf_counter() - self.t0:7.1f} s] {name}: {what} ...", flush=True)
        t, c = time.perf_counter(), _cpu()
        out = fn()
        dt, cpu = time.perf_counter() - t, _cpu() - c
        rss = (status_kb("VmRSS") or 0) / 2**20
        peak = (status_kb("VmHWM") or 0) / 2**20
        self.rows.append(dict(stage=name, seconds=dt, cpu_s=cpu, rss_gib=rss, peak_gib=peak))
        print(f"          {name} done in {dt:.1f} s (CPU {cpu:.1f} s), RSS {rss:.2f} GiB, peak "
              f"{peak:.2f} GiB", flush=True)
        return out


def _cpu():
    """User + system CPU seconds of this process (all threads) so far."""
    t = os.times()
    return t.user + t.system


def grid_for(nodes):
    """Bricks (nx, ny, nz) of the room, close to cubic, with about ``nodes`` nodes."""
    h = (np.prod(ROOM) / nodes) ** (1 / 3)
    return tuple(max(2, int(round(L / h))) for L in ROOM)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nodes", type=float, default=1.0e6, help="target number of nodes")
    ap.add_argument("--modes", type=int, default=100, help="room modes computed")
    ap.add_argument("--method", default=None, help="eigensolver (default: the package's)")
    ap.add_argument("--alpha", type=float, default=0.5)
    ap.add_argument("--json", default=None, help="write the stage figures to this file")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="          %(message)s")

    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.analysis.spectra import energy_spectrum, frequency_grid, to_db
    from acoustics_casadi.fem.mesh import Mesh
    from acoustics_casadi.fem.model import AcousticFEM
    from acoustics_casadi.modal.modes import modal_model, room_modes
    from acoustics_casadi.modal.truth import box_modal_model, cuboid_modes
    from acoustics_casadi.plant import modal_plant
    from acoustics_casadi.synthesis.generalized import generalized_plant
    from acoustics_casadi.synthesis.hinf import hinf_synthesis
    from acoustics_casadi.synthesis.weights import butterworth_lowpass, chebyshev1_highpass

    nx, ny, nz = grid_for(args.nodes)
    n_nodes = (nx + 1) * (ny + 1) * (nz + 1)
    print(f"studio room {ROOM} m, {nx} x {ny} x {nz} bricks -> {n_nodes:,} nodes, "
          f"{6 * nx * ny * nz:,} tetrahedra; {args.modes} modes; {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f} (other processes share the cores)", flush=True)
    st = Stages()
    mesh = st.run("mesh", "Mesh.box", lambda: Mesh.box(*ROOM, nx, ny, nz))
    h_max = float(np.sqrt(sum((L / k) ** 2 for L, k in zip(ROOM, (nx, ny, nz)))))  # brick diagonal
    print(f"          points {mesh.points.dtype}, cells {mesh.cells.dtype}, "
          f"h_max {h_max:.4f} m -> 6 nodes per wavelength up to "
          f"{C / (6 * h_max):.0f} Hz", flush=True)
    fem = st.run("assembly", "AcousticFEM (M, K, sources, sensor)",
                 lambda: AcousticFEM(mesh, c=C, rho=RHO, sources=SOURCES, sensors=SENSORS))
    print(f"          nnz(K) = {fem.K.nnz:,}, index dtype {fem.K.indices.dtype}", flush=True)
    modes = st.run("modes", f"room_modes(fem, {args.modes})",
                   lambda: room_modes(fem, args.modes, method=args.method))

    def reduce():
        return (modal_model(fem, N_NOMINAL, zeta=ZETA, modes=modes),
                modal_model(fem, args.modes, zeta=ZETA, modes=modes))

    nominal, fem_full = st.run("reduction", f"modal_model ({N_NOMINAL} and {args.modes} modes)",
                               reduce)

    def synth():
        W_a = chebyshev1_highpass(3, 100.0, 0.5)
        W_s = butterworth_lowpass(2, 130.0)
        gp = generalized_plant(modal_plant(nominal, "primary", "control", "mic"), (W_a, W_s),
                               args.alpha)
        return hinf_synthesis(gp)

    design = st.run("synthesis", f"H-infinity, alpha = {args.alpha}", synth)
    print(f"          gamma = {design.gamma:.4g}, controller order "
          f"{design.controller.nstates}", flush=True)
    truth = st.run("truth", "analytic box, 200 modes",
                   lambda: box_modal_model(*ROOM, C, RHO, 200, ZETA, SOURCES, SENSORS))

    def loops():
        out = {}
        for name, model in (("analytic", truth), ("fem", fem_full)):
            plant = modal_plant(model, "primary", "control", "mic")
            out[name] = (open_loop(plant), close_loop(plant, design.controller))
        return out

    lp = st.run("loops", "open and closed loops with both truths", loops)

    def report():
        f_modes = modes.frequencies_hz
        ref = cuboid_modes(ROOM, C, args.modes)[0] / (2 * np.pi)
        f_top = min(2.0 * f_modes[N_NOMINAL], f_modes[-1])
        f = np.unique(np.concatenate([frequency_grid(f_top, 600), f_modes[f_modes < f_top]]))
        rows = {}
        for name, (ol, cl) in lp.items():
            o, c = to_db(energy_spectrum(ol, f)), to_db(energy_spectrum(cl, f))
            near1 = np.abs(f - f_modes[0]) <= 0.02 * f_modes[0]
            above = f > 0.5 * (f_modes[N_NOMINAL - 1] + f_modes[N_NOMINAL])
            rows[name] = dict(stable=bool(cl.summary().stable),
                              reduction_mode1_db=float(np.max(o[near1]) - np.max(c[near1])),
                              max_increase_above_db=float(np.max(c[above] - o[above])))
        return dict(f_hz=f_modes, analytic_hz=ref, loops=rows)

    rep = st.run("report", "energy spectra and metrics", report)
    total = time.perf_counter() - st.t0

    print()
    rel = rep["f_hz"] / rep["analytic_hz"] - 1
    print(f"modes: {modes.n} from {rep['f_hz'][0]:.2f} to {rep['f_hz'][-1]:.2f} Hz; FEM vs "
          f"analytic: max {np.max(np.abs(rel)):.2e} relative (P1 dispersion)")
    for name, r in rep["loops"].items():
        print(f"closed loop with the {name} truth: stable {r['stable']}, mode 1 "
              f"{r['reduction_mode1_db']:.2f} dB lower, at most {r['max_increase_above_db']:+.2f} "
              f"dB above the nominal band")
    print()
    print(f"{'stage':<10} {'time s':>8} {'CPU s':>8} {'RSS GiB':>8} {'peak GiB':>9}")
    for r in st.rows:
        print(f"{r['stage']:<10} {r['seconds']:8.1f} {r['cpu_s']:8.1f} {r['rss_gib']:8.2f} "
              f"{r['peak_gib']:9.2f}")
    peak = max(r["peak_gib"] for r in st.rows)
    cpu = sum(r["cpu_s"] for r in st.rows)
    print(f"{'total':<10} {total:8.1f} {cpu:8.1f} {'':>8} {peak:9.2f}   (targets: 900 s, 16 GiB)")
    print("(CPU s: this process's user + system time, all threads; on an idle 2-core machine the "
          "wall time is between CPU / 2 and CPU)")
    print(f"load average now {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print("TARGET (<= 15 min, <= 16 GiB):", "MET" if total <= 900 and peak <= 16 else "NOT MET")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(nodes=n_nodes, modes=modes.n, nnz=int(fem.K.nnz), stages=st.rows,
                           total_s=total, load=os.getloadavg()[0]), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
