"""Which alpha gives designs, gamma(alpha), and what they do on a 51-mode analytic truth model.

For each alpha: H-infinity design on the paper's nominal model (FEM, 24 x 20 mesh, 7 modes,
zeta = 0.01, W_a 3rd-order Chebyshev I 380 Hz 0.5 dB, W_s 2nd-order Butterworth 500 Hz);
then the closed loop with the analytic rectangle model of 51 modes (paper appendix) driven by the
primary source; energy spectrum |G_{y_e, primary}(j 2 pi f)|^2 summed over the energy channels.
Prints gamma_opt, the achieved gamma, truth-loop stability, the mode-1 reduction (dB, peak in
+-5 % around the 1st resonance, open minus closed) and the largest increase above the 8th mode
(dB, closed minus open, 0..1000 Hz grid of 20000 points plus 2001 points around every truth
resonance).

Usage::

    OMP_NUM_THREADS=1 .venv/bin/python scripts/explore_alpha.py [--alphas 0.01 0.1 0.5 ...]
"""

import argparse
import warnings

import numpy as np

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model
from acoustics_casadi.modal.truth import rectangle_modal_model
from acoustics_casadi.plant import modal_plant
from acoustics_casadi.synthesis import hinf, lqg, weights
from acoustics_casadi.synthesis.errors import HinfInfeasibleError
from acoustics_casadi.synthesis.generalized import generalized_plant
from acoustics_casadi.synthesis.hinf import _FreqResp

LX, LY, C, RHO = 1.40, 1.17, 340.0, 1.21
SOURCES = {"primary": [[0.0, 0.1167], [0.0, 0.117]], "control": [[1.2833, 1.40], [1.053, 1.17]]}
SENSORS = {"mic": [1.3417, 1.1115]}


def truth_loop(truth, K=None):
    """(A, B_primary, C_e) of the truth model closed with u = K y (open room if K is None).

    Parameters
    ----------
    truth : ModalModel
        The truth model (sources "primary", "control", sensor "mic").
    K : control.StateSpace, optional
        The controller.
    """
    A, B, Cp, Ce = truth.state_matrices()
    ip, ic = truth.source_index("primary"), truth.source_index("control")
    Bp, Bc, Cm = B[:, [ip]], B[:, [ic]], Cp[[truth.sensor_index("mic")]]
    if K is None:
        return A, Bp, Ce
    Ak, Bk, Ck, Dk = (np.atleast_2d(m) for m in (K.A, K.B, K.C, K.D))
    nk = Ak.shape[0]
    Acl = np.block([[A + Bc @ Dk @ Cm, Bc @ Ck], [Bk @ Cm, Ak]])
    return Acl, np.vstack([Bp, np.zeros((nk, 1))]), np.hstack([Ce, np.zeros((Ce.shape[0], nk))])


def spectrum_db(A, B, Ce, f):
    """``10 log10 |C_e (j w - A)^-1 B|^2`` (dB) at the frequencies ``f`` (Hz).

    Parameters
    ----------
    A, B, Ce : ndarray
        The loop's state matrix, primary input and energy output.
    f : (k,) ndarray
        Frequencies, Hz.
    """
    fr = _FreqResp(A, B, Ce, np.zeros((Ce.shape[0], 1)))
    G = fr(2 * np.pi * f)[:, :, 0]
    return 10 * np.log10(np.sum(np.abs(G) ** 2, axis=1))


def metrics(truth, K, f, f_modes):
    """Stability and the mode-1 / above-mode-8 energy changes of ``K`` on the truth model.

    Parameters
    ----------
    truth : ModalModel
        The truth model.
    K : control.StateSpace
        The controller.
    f : (k,) ndarray
        Frequency grid, Hz.
    f_modes : (m,) ndarray
        The truth model's natural frequencies, Hz.
    """
    A0, B0, C0 = truth_loop(truth)
    A1, B1, C1 = truth_loop(truth, K)
    stable = bool(np.max(np.linalg.eigvals(A1).real) < 0)
    s0, s1 = spectrum_db(A0, B0, C0, f), spectrum_db(A1, B1, C1, f)
    band = np.abs(f - f_modes[0]) <= 0.05 * f_modes[0]
    red1 = s0[band].max() - s1[band].max()
    above = (f >= f_modes[7]) & (f <= 1000.0)
    inc8 = np.max(s1[above] - s0[above])
    return stable, red1, inc8


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alphas", type=float, nargs="+",
                    default=[0.001, 0.005, 0.025, 0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 20.0, 100.0])
    ap.add_argument("--lqg-weights", type=float, nargs="*", default=[1e-2, 1e-3, 1e-4, 1e-5])
    args = ap.parse_args()
    fem = AcousticFEM(Mesh.rectangle(LX, LY, 24, 20), c=C, rho=RHO, sources=SOURCES,
                      sensors=SENSORS)
    nominal = modal_plant(modal_model(fem, 7, zeta=0.01), "primary", "control", "mic")
    truth = rectangle_modal_model(LX, LY, C, RHO, 51, 0.01,
                                  {k: {"box": v} for k, v in SOURCES.items()}, SENSORS)
    fm = truth.frequencies_hz
    f = np.unique(np.concatenate([np.linspace(1.0, 1000.0, 20000),
                                  (fm[:, None] * (1 + np.linspace(-0.02, 0.02, 2001))).ravel()]))
    f = f[f <= 1000.0]
    Wa = weights.chebyshev1_highpass(3, 380.0, 0.5)
    Ws = weights.butterworth_lowpass(2, 500.0)
    print(f"truth: 51 modes, 1st {fm[0]:.1f} Hz, 8th {fm[7]:.1f} Hz, 51st {fm[50]:.1f} Hz")
    print(f"{'alpha':>8} {'gamma_opt':>10} {'gamma':>10} {'stable':>6} {'mode-1 red. dB':>14} "
          f"{'max incr. > mode 8 dB':>21}")
    for a in args.alphas:
        gp = generalized_plant(nominal, (Wa, Ws), a)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                d = hinf.hinf_synthesis(gp)
        except (HinfInfeasibleError, NumericalError) as e:
            print(f"{a:>8g} failed: {e}")
            continue
        st, r1, i8 = metrics(truth, d.controller, f, fm)
        print(f"{a:>8g} {d.gamma_opt:>10.4g} {d.gamma:>10.4g} {str(st):>6} {r1:>14.2f} "
              f"{i8:>21.2f}", flush=True)
    print("LQG (Q = energy weight, process noise 1 on every state, sensor noise 1):")
    print(f"{'r':>8} {'stable':>6} {'mode-1 red. dB':>14} {'max incr. > mode 8 dB':>21}")
    for r in args.lqg_weights:
        d = lqg.lqg_design(nominal, r, 1.0, 1.0)
        st, r1, i8 = metrics(truth, d.controller, f, fm)
        print(f"{r:>8g} {str(st):>6} {r1:>14.2f} {i8:>21.2f}", flush=True)


if __name__ == "__main__":
    main()
