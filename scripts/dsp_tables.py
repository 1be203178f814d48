"""The engineer's tables for paper2d: mode-1 reduction and largest increase of the sampled loop
with the 51-mode truth model versus latency, controller order and sample rate, for both routes.

Issue 9: "for paper2d, the mode-1 reduction and largest increase versus latency (0-8 samples at
fs = 4 kHz), versus controller order, versus fs (2, 4, 8, 16 kHz), for both routes; the largest
latency that still gives 10 dB at mode 1."

Every entry: the default design (alpha of the model file), designed for that fs and latency by
the route (``discretise``: continuous with a 3rd-order Pade delay, Tustin prewarped at mode 1;
``design-discrete``: the sampled plant with the exact delay, bilinear transform), balanced
truncation to the order (16 unless the table varies it), the sampled loop with the truth model.
"increase > m8" is the largest closed-minus-open level from the 8th truth mode to 1 kHz; "any f"
over 0 .. fs/2. Prints plain-text tables and ``uptime``.

Usage::

    .venv/bin/python scripts/dsp_tables.py [--order 16] [--max-latency 128]
        [--max-latency-discrete 24]
"""

from __future__ import annotations

import argparse
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROUTES = ("discretise", "design-discrete")


def paper2d(model=ROOT / "models" / "paper2d.toml"):
    """``(cfg, gp, truth)`` of the model's default H-infinity design, built as a run builds them
    (FEM, nominal modes, the nominal and truth plants of
    :func:`~acoustics_casadi.run.plants.build_plants`, the generalized plant of ``default_alpha``
    or the largest alpha); ``truth`` is the truth :class:`~acoustics_casadi.plant.plant.Plant`.
    Also used by ``bench_export.py``."""
    from acoustics_casadi.config import load_model
    from acoustics_casadi.run.build import build_fem, build_nominal, build_truth, build_weights
    from acoustics_casadi.run.plants import build_plants
    from acoustics_casadi.synthesis.generalized import generalized_plant

    cfg = load_model(model)
    fem = build_fem(cfg)
    nominal = build_nominal(cfg, fem)                    # as the run: with the 0 Hz mode
    nominal_plant, truth_plant = build_plants(cfg, nominal, build_truth(cfg), fem)
    alpha = getattr(cfg.hinf, "default_alpha", None) or max(cfg.hinf.alphas)
    gp = generalized_plant(nominal_plant, build_weights(cfg), alpha)
    return cfg, gp, truth_plant


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--order", type=int, default=16)
    ap.add_argument("--max-latency", type=int, default=128,
                    help="latency search limit for route discretise, samples")
    ap.add_argument("--max-latency-discrete", type=int, default=24,
                    help="the same for route design-discrete (its plant grows by one state per "
                         "sample of delay)")
    args = ap.parse_args()
    from acoustics_casadi.implement import discretise as dis
    from acoustics_casadi.implement.reduce import (balanced_truncation, loop_weight,
                                                   weighted_truncation)
    from acoustics_casadi.implement.sampled import (sampled_loop, sampled_metrics,
                                                    sampled_open_loop)
    from acoustics_casadi.analysis.loops import close_loop, open_loop
    from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid,
                                                   spectrum_metrics, to_db)

    t_start = time.perf_counter()
    cfg, gp, truth = paper2d()
    n_nom = gp.plant.n_modes                    # the bands: controlled to mode n, residual above
    f1 = float(truth.modal_frequencies_hz[0])
    hk = {"rtol": cfg.hinf.gamma_rtol}
    opens = {}

    def design(route, fs, d):
        if route == "discretise":
            Kd, des = dis.design_discretise(gp, fs, d, 3, "tustin", f1,
                                            suboptimal=cfg.hinf.suboptimal, **hk)
            base = des.controller
            return base, (lambda red: dis.c2d_tustin(red, 1 / fs, f1)), Kd
        Kd, des = dis.design_discrete(gp, fs, d, **hk)
        return Kd, (lambda red: red.discrete()), Kd

    def metrics(Kd, fs, d):
        ol = opens.setdefault(fs, sampled_open_loop(truth, fs))
        return sampled_metrics(truth, sampled_loop(truth, Kd, d), ol,
                               f_max_hz=cfg.spectra.f_max_hz, n_controlled=n_nom)

    def entry(route, fs, d, order):
        base, to_d, Kd_full = design(route, fs, d)
        n = base.nstates if hasattr(base, "nstates") else base.order
        Kd = Kd_full if order >= n else to_d(balanced_truncation(base, order))
        return metrics(Kd, fs, d)

    def fmt(m):
        if not m.stable_with_truth:
            return f"{'unstable':>8} {'':>7} {'':>7}"
        return (f"{m.reduction_db_at_mode1:8.2f} {m.max_increase_db_residual:+7.2f} "
                f"{m.max_increase_db_any:+7.2f}")

    head = "".join(f" | {r:^24}" for r in ROUTES)
    sub = "".join(f" | {'mode 1':>8} {'>m8':>7} {'any f':>7}" for _ in ROUTES)

    ol_c = open_loop(truth)
    from acoustics_casadi.synthesis.hinf import hinf_synthesis
    cl_c = close_loop(truth, hinf_synthesis(gp, rtol=cfg.hinf.gamma_rtol,
                                            suboptimal=cfg.hinf.suboptimal).controller)
    f = frequency_grid(cfg.spectra.f_max_hz, cfg.spectra.n_points, [ol_c.poles(), cl_c.poles()])
    mc = spectrum_metrics(f, to_db(energy_spectrum(ol_c, f)), to_db(energy_spectrum(cl_c, f)),
                          truth.modal_frequencies_hz, ol_c, cl_c, n_controlled=n_nom)
    print(f"paper2d, alpha = {gp.alpha:g}; continuous design (no delay, order {gp.nx}): mode 1 "
          f"{mc.reduction_db_at_mode1:.2f} dB, increase above mode 8 "
          f"{mc.max_increase_db_residual:+.2f} dB")
    print("columns: mode-1 reduction (dB), largest increase above mode 8 to 1 kHz (dB), largest "
          "increase 0..fs/2 (dB)\n")
    where = {}

    print(f"Versus latency (fs = 4 kHz, order {args.order}):")
    print(f"{'latency':>12}{head}\n{'samples (ms)':>12}{sub}")
    lat = {r: {} for r in ROUTES}
    for d in range(0, 9):
        row = []
        for r in ROUTES:
            lat[r][d] = entry(r, 4000.0, d, args.order)
            row.append(fmt(lat[r][d]))
            where.setdefault(r, []).append(lat[r][d].max_increase_hz_any)
        print(f"{d:>4} ({d / 4:5.2f})" + "".join(f" | {x}" for x in row), flush=True)
    for r in ROUTES:
        hz = [h for h in where[r] if h is not None]
        print(f"  {r}: the 'any f' maximum lies at {min(hz):.0f} .. {max(hz):.0f} Hz")

    print(f"\nLargest latency still giving 10 dB at mode 1 (fs = 4 kHz, order {args.order}):")
    for r in ROUTES:
        def ok(d):
            m = lat[r].get(d) or entry(r, 4000.0, d, args.order)
            lat[r][d] = m
            return m.stable_with_truth and m.reduction_db_at_mode1 >= 10.0
        if not ok(0):
            print(f"  {r:>16}: none (below 10 dB at latency 0)")
            continue
        good, bad = 0, None
        limit = args.max_latency if r == "discretise" else args.max_latency_discrete
        for d in (1, 2, 4, 8, 12, 16, 24, 32, 48, 64, 96, 128):
            if d > limit:
                break
            if ok(d):
                good = d
            else:
                bad = d
                break
        while bad is not None and bad - good > 1:      # mode-1 reduction falls with the delay
            mid = (good + bad) // 2
            good, bad = (mid, bad) if ok(mid) else (good, mid)
        m = lat[r][good]
        print(f"  {r:>16}: {good} samples ({good / 4:.2f} ms), {m.reduction_db_at_mode1:.2f} dB"
              + (f" (search limit {limit} reached)" if bad is None else
                 f"; at {bad} samples: " + (f"{lat[r][bad].reduction_db_at_mode1:.2f} dB"
                                             if lat[r][bad].stable_with_truth else "unstable")))

    print("\nVersus controller order (fs = 4 kHz, latency 1); balanced truncation, and for route "
          "discretise also the closed-loop weighted (Enns) truncation:")
    print(f"{'order':>12}{head} | {'discretise, weighted':^24}\n{'':>12}{sub}"
          + sub.split(" | ")[0] + " | " + sub.split(" | ")[1])
    des = {r: design(r, 4000.0, 1) for r in ROUTES}
    gpd = dis.delayed_generalized_plant(gp, 1.5 / 4000.0, 3)
    W = loop_weight(gpd, des["discretise"][0])
    for order in (2, 3, 4, 5, 6, 8, 10, 12, 14, 16, 20, 30):
        row = []
        for r in ROUTES + ("weighted",):
            base, to_d, _ = des["discretise" if r == "weighted" else r]
            try:
                red = (weighted_truncation(base, order, W) if r == "weighted"
                       else balanced_truncation(base, order))
                row.append(fmt(metrics(to_d(red), 4000.0, 1)))
            except ValueError as exc:
                row.append(f"{str(exc)[:24]:>24}")
        print(f"{order:>12}" + "".join(f" | {x}" for x in row), flush=True)
    row = [fmt(metrics(des[r][2], 4000.0, 1)) for r in ROUTES]
    print(f"{'full':>12}" + "".join(f" | {x}" for x in row))

    print(f"\nVersus sample rate (latency 1 sample, order {args.order}):")
    print(f"{'fs (Hz)':>12}{head}\n{'':>12}{sub}")
    for fs in (2000.0, 4000.0, 8000.0, 16000.0):
        row = [fmt(entry(r, fs, 1, args.order)) for r in ROUTES]
        print(f"{fs:>12.0f}" + "".join(f" | {x}" for x in row), flush=True)
    print(f"\nController discretisation, route discretise (fs = 4 kHz, latency 1, order "
          f"{args.order}):")
    base = des["discretise"][0]
    red = balanced_truncation(base, args.order)
    for label, Kd in (("Tustin prewarped at mode 1", dis.c2d_tustin(red, 1 / 4000.0, f1)),
                      ("Tustin, no prewarp", dis.c2d_tustin(red, 1 / 4000.0)),
                      ("ZOH", dis.c2d_zoh(red, 1 / 4000.0))):
        print(f"  {label:>28}: " + fmt(metrics(Kd, 4000.0, 1)))
    print(f"\n({time.perf_counter() - t_start:.0f} s) uptime:",
          subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
