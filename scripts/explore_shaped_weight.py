"""The paper case with W_a shaped from the measured additive uncertainty (Eqs. 5-6) against the
paper's Chebyshev high-pass.

Nominal: the paper's FEM (24 x 20 mesh, 7 modes, zeta = 0.01); truth: the 51-mode analytic
rectangle; ``Delta = P_truth - P_nom`` (control source -> microphone) on a log grid 1 ... 1000 Hz
(2000 points plus the natural frequencies of both models). For each W_a (the paper's 3rd-order
Chebyshev I 380 Hz 0.5 dB, and ``shaped_actuator_weight`` of the given orders, margin 1.25) and
each alpha: gamma, truth-loop stability, mode-1 reduction and largest increase above mode 8 (dB),
whether W_a covers Delta (Eq. 6) and the small-gain peak max |Delta T| (< 1: the truth loop is
stable by the small-gain theorem). With ``--figure PATH`` also |Delta| and the weights.

Usage::

    OMP_NUM_THREADS=1 .venv/bin/python scripts/explore_shaped_weight.py [--orders 2 4]
        [--alphas 0.5 5 50 200 500] [--figure shaped_weight.png]
"""

import argparse
import time

import numpy as np

from acoustics_casadi.analysis import spectra as sp
from acoustics_casadi.analysis.loops import close_loop, open_loop
from acoustics_casadi.analysis.small_gain import (
    measured_delta,
    shaped_actuator_weight,
    small_gain_check,
)
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant import modal_plant
from acoustics_casadi.synthesis import hinf, weights
from acoustics_casadi.synthesis.generalized import generalized_plant
from acoustics_casadi.synthesis.weight_fit import frequency_magnitude

LX, LY, C, RHO = 1.40, 1.17, 340.0, 1.21
SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--orders", type=int, nargs="+", default=[2, 4])
    ap.add_argument("--alphas", type=float, nargs="+", default=[0.5, 5.0, 50.0, 200.0, 500.0])
    ap.add_argument("--margin", type=float, default=1.25)
    ap.add_argument("--figure", default=None)
    args = ap.parse_args()

    fem = AcousticFEM(Mesh.rectangle(LX, LY, 24, 20), c=C, rho=RHO, sources=SOURCES,
                      sensors=SENSORS)
    nom = modal_plant(modal_model(fem, 7, zeta=0.01), "primary", "control", "mic")
    tr = modal_plant(rectangle_modal_model(LX, LY, C, RHO, 51, 0.01,
                                           {k: {"box": v} for k, v in SOURCES.items()}, SENSORS),
                     "primary", "control", "mic")
    f = np.geomspace(1.0, 1000.0, 2000)
    W_s = weights.butterworth_lowpass(2, 500.0)
    cands = {"chebyshev": weights.chebyshev1_highpass(3, 380.0, 0.5)}
    for n in args.orders:
        t = time.perf_counter()
        W, info = shaped_actuator_weight(nom, tr, f, order=n, margin=args.margin, full_output=True)
        print(f"shaped order {n}: fit {time.perf_counter() - t:.2f} s, over-bound median "
              f"{info['overbound_db_median']:.2f} dB, max {info['overbound_db_max']:.1f} dB, "
              f"gain factor {info['gain_factor']:.3f}, poles (Hz) "
              f"{np.round(info['poles_rad_s'] / (2 * np.pi), 1)}")
        cands[f"shaped{n}"] = W
    ol = open_loop(tr)
    print(f"{'W_a':>10} {'alpha':>7} {'gamma':>8} {'stable':>6} {'mode1 dB':>8} {'>m8 dB':>7} "
          f"{'covered':>7} {'|dT|max':>8}")
    for name, W in cands.items():
        for alpha in args.alphas:
            d = hinf.hinf_synthesis(generalized_plant(nom, (W, W_s), alpha))
            cl = close_loop(tr, d.controller)
            fg = sp.frequency_grid(1000.0, 4000, [ol.poles(), cl.poles()])
            m = sp.spectrum_metrics(fg, sp.to_db(sp.energy_spectrum(ol, fg)),
                                    sp.to_db(sp.energy_spectrum(cl, fg)),
                                    tr.modal_frequencies_hz, ol, cl,
                                    n_controlled=nom.n_modes)
            sg = small_gain_check(nom, tr, d.controller, W, f)
            print(f"{name:>10} {alpha:7.3g} {d.gamma:8.4g} {cl.summary().stable!s:>6} "
                  f"{m.reduction_db_at_mode1:8.2f} {m.max_increase_db_residual:7.2f} "
                  f"{sg['covered']!s:>7} {sg['small_gain_peak']:8.3g}")
    if args.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        ax.loglog(f, np.abs(measured_delta(nom, tr, f)), lw=0.8, label="|Delta| = |P_truth - P_nom| (Pa s)")
        for name, W in cands.items():
            ax.loglog(f, frequency_magnitude(W, f), label=f"|W_a| {name}")
        ax.set_xlabel("frequency (Hz)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.figure, dpi=110)
        print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
