"""Direct collocated feedback on the paper's room: mode-1 damping and stability against the gain.

``u = -g L(s) p`` (Clark et al., the paper's ref. [5]; ``L`` a Butterworth low-pass at
``[rate_feedback] cutoff_hz``) closed with the 51-mode analytic truth of
``models/paper2d_rate.toml``: for each gain the damping ratio of the mode-1 pole, the largest
real part of the loop's poles, the mode-1 energy reduction and the largest increase in the
residual band; then the gain where the loop loses stability (bisection in log g).

    python scripts/rate_feedback_sweep.py [--model models/paper2d_rate.toml]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.spectra import (energy_spectrum, frequency_grid, spectrum_metrics,
                                               to_db)
from acoustics_casadi.config import load_model
from acoustics_casadi.run.build import build_truth
from acoustics_casadi.run.plants import build_plant
from acoustics_casadi.synthesis.designs.rate_feedback import rate_feedback_controller

ROOT = Path(__file__).resolve().parents[1]


def _mode1(poles, f1_hz):
    k = np.argmin(np.abs(poles - 2j * np.pi * f1_hz))
    return float(-poles[k].real / abs(poles[k]))


def critical_gain(stable, lo=1e-3, hi=1.0, rtol=1e-3) -> float:
    """The gain where ``stable(g)`` turns False, by bisection in log g."""
    while hi / lo > 1 + rtol:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(np.sqrt(lo * hi))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(ROOT / "models" / "paper2d_rate.toml"))
    args = ap.parse_args(argv)
    cfg = load_model(args.model)
    t = cfg.rate_feedback
    truth = build_plant(cfg, build_truth(cfg), None)
    f1 = truth.modal_frequencies_hz[0]
    ol = open_loop(truth)
    f = frequency_grid(cfg.spectra.f_max_hz, cfg.spectra.n_points, [ol.poles()])
    od = to_db(energy_spectrum(ol, f))

    def loop(g):
        return close_loop(truth, rate_feedback_controller(g, 1, t.cutoff_hz, t.order))

    print(f"{cfg.name}: u = -g L(s) p, L an order-{t.order} low-pass at {t.cutoff_hz:g} Hz, truth "
          f"{truth.label}")
    print(f"{'g (1/s)/Pa':>11} {'zeta mode 1':>12} {'max Re p':>10} {'mode 1 dB':>10} "
          f"{'residual dB':>12}")
    print(f"{'open':>11} {_mode1(ol.poles(), f1):12.4f} {ol.poles().real.max():10.3g}")
    for g in (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 3e-2, 5e-2):
        cl = loop(g)
        p = cl.poles()
        row = f"{g:11.3g} {_mode1(p, f1):12.4f} {p.real.max():10.3g}"
        if cl.summary().stable:
            m = spectrum_metrics(f, od, to_db(energy_spectrum(cl, f)), truth.modal_frequencies_hz,
                                 ol, cl, zeta=cfg.damping.modal_ratio,
                                 f_max_hz=cfg.spectra.f_max_hz, n_controlled=cfg.nominal.n_modes)
            row += f" {m.reduction_db_at_mode1:10.2f} {m.max_increase_db_residual:+12.2f}"
        else:
            row += f" {'unstable':>10}"
        print(row)
    g_c = critical_gain(lambda g: loop(g).summary().stable)
    print(f"the loop with the truth model loses stability at g = {g_c:.4g} (1/s)/Pa")


if __name__ == "__main__":
    main()
