"""Energy spectra with and without control for a model variant, through the Python API.

Designs the controllers of a model file (optionally other alphas or another LQG control weight),
closes them with the truth model and computes the spectrum of the total acoustic energy
(sum over y_e channels of |G(j 2 pi f)|^2, dB). Writes a CSV (frequency, open and every
controller) and a PNG with all curves, and prints the metrics of results.json.

    python scripts/energy_spectra.py models/paper2d.toml --alphas 0.25 0.5 --lqg-weight 2e-3 --out spectra
"""

from __future__ import annotations

import argparse

from acoustics_casadi.config.schema import load_model
from acoustics_casadi.run.pipeline import blas_threads, compute_run
from acoustics_casadi.core.progress import Progress
from acoustics_casadi.persistence.files import write_csv


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default="models/paper2d.toml")
    ap.add_argument("--alphas", type=float, nargs="+", help="override [hinf] alphas")
    ap.add_argument("--lqg-weight", type=float, help="override [lqg] control_weight")
    ap.add_argument("--out", default="spectra", help="output stem: STEM.csv and STEM.png")
    args = ap.parse_args(argv)

    cfg = load_model(args.model)
    if args.alphas:
        cfg = cfg.replace(hinf={"alphas": list(args.alphas), "default_alpha": None})  # the largest
    if args.lqg_weight:
        cfg = cfg.replace(lqg={"control_weight": args.lqg_weight})
    with blas_threads(1):
        run = compute_run(cfg, Progress())
    names = list(run.spectra_db)
    write_csv(f"{args.out}.csv", ["frequency_hz"] + [f"{n}_db" for n in names],
              [run.f_hz] + [run.spectra_db[n] for n in names])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(9, 5), dpi=110)
    for k, n in enumerate(names):
        ax.plot(run.f_hz, run.spectra_db[n], lw=1.3 if n == "open" else 0.9,
                color="k" if n == "open" else f"C{k}", label=n)
    fr = run.truth.frequencies_hz
    if fr.size > 7:
        ax.axvline(fr[7], color="0.5", ls="--", lw=0.8, label="8th truth mode")
    ax.set_xlabel("frequency f (Hz)")
    ax.set_ylabel("energy spectrum (dB re 1 SI unit)")
    ax.set_xlim(run.f_hz[0], run.f_hz[-1])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{cfg.name}: energy spectra with and without control")
    fig.tight_layout()
    fig.savefig(f"{args.out}.png")
    for c in run.results.controllers:
        if c.reduction_db_at_mode1 is None:
            print(f"{c.name:>16}: unstable with the truth model")
            continue
        print(f"{c.name:>16}: mode 1 {c.reduction_db_at_mode1:.2f} dB less, residual band "
              f"max {c.max_increase_db_residual:+.2f} dB, controlled band max "
              f"{c.max_reduction_db_controlled:.2f} dB less")
    print(f"wrote {args.out}.csv and {args.out}.png")


if __name__ == "__main__":
    main()
