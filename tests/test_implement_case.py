"""Shared paper-case objects for the tests of acoustics_casadi.implement (no tests here).

The paper's weights (section 4.1): W_a a 3rd-order Chebyshev high-pass at 380 Hz with 0.5 dB
ripple, W_s a 2nd-order Butterworth low-pass at 500 Hz; alpha = 0.5 (this project's scaling of
the paper's largest alpha, see models/paper2d.toml).
"""

import functools

import numpy as np

from paper_case import paper_nominal, paper_truth

from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis import generalized, hinf, weights

ALPHA = 0.5
FS = 4000.0


@functools.lru_cache(maxsize=None)
def paper_nominal_plant():
    """The nominal model as the plant of the design: primary, control source and microphone."""
    return modal_plant(paper_nominal(), "primary", "control", "mic")


@functools.lru_cache(maxsize=None)
def paper_truth_plant():
    """The 51-mode truth model as the plant the controllers are verified with."""
    return modal_plant(paper_truth(), "primary", "control", "mic")


@functools.lru_cache(maxsize=None)
def paper_gp(alpha=ALPHA):
    W_a = weights.chebyshev1_highpass(3, 380.0, 0.5)
    W_s = weights.butterworth_lowpass(2, 500.0)
    return generalized.generalized_plant(paper_nominal_plant(), (W_a, W_s), alpha)


@functools.lru_cache(maxsize=None)
def paper_continuous(alpha=ALPHA):
    """The continuous design of the run (no delay)."""
    return hinf.hinf_synthesis(paper_gp(alpha))


@functools.lru_cache(maxsize=None)
def paper_route_a(latency=1, fs=FS, pade_order=3):
    from acoustics_casadi.implement import discretise as dis

    f1 = float(paper_truth().frequencies_hz[0])
    return dis.design_discretise(paper_gp(), fs, latency, pade_order, "tustin", f1)


@functools.lru_cache(maxsize=None)
def paper_route_b(latency=1, fs=FS):
    from acoustics_casadi.implement import discretise as dis

    return dis.design_discrete(paper_gp(), fs, latency, suboptimal=1.0)


@functools.lru_cache(maxsize=None)
def paper_implementation(order=16, latency=1, fs=FS):
    """The implemented controller of issue 9's target (route discretise)."""
    from acoustics_casadi.implement.design import implement_controller

    return implement_controller(paper_gp(), paper_truth_plant(), fs, latency, order=order)


@functools.lru_cache(maxsize=None)
def paper_order16_tustin():
    """The paper's route-a design (latency 1) reduced to order 16 and discretised by Tustin
    prewarped at mode 1: the discrete controller the SOS and C-code tests use."""
    from acoustics_casadi.implement import discretise as dis
    from acoustics_casadi.implement.reduce import balanced_truncation

    _, design = paper_route_a(1)
    red = balanced_truncation(design.controller, 16)
    return dis.c2d_tustin(red, 1 / FS, float(paper_truth().frequencies_hz[0]))


def simulate_ss(K, x):
    """The SISO discrete state space ``K`` run sample by sample on ``x`` (the reference of the
    filter and C-code tests: ``u[k] = C s[k] + D x[k]``, ``s[k+1] = A s[k] + B x[k]``)."""
    s, out = np.zeros(K.order), np.empty(len(x))
    for k, v in enumerate(x):
        out[k] = K.C[0] @ s + K.D[0, 0] * v
        s = K.A @ s + K.B[:, 0] * v
    return out
