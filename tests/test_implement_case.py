"""Shared paper-case objects for the tests of acoustics_casadi.implement (no tests here).

The paper's weights (section 4.1): W_a a 3rd-order Chebyshev high-pass at 380 Hz with 0.5 dB
ripple, W_s a 2nd-order Butterworth low-pass at 500 Hz; alpha = 0.5 (this project's scaling of
the paper's largest alpha, see models/paper2d.toml).
"""

import functools

from paper_case import paper_nominal, paper_truth

from acoustics_casadi.synthesis import generalized, hinf, weights

ALPHA = 0.5
FS = 4000.0


@functools.lru_cache(maxsize=None)
def paper_gp(alpha=ALPHA):
    W_a = weights.chebyshev1_highpass(3, 380.0, 0.5)
    W_s = weights.butterworth_lowpass(2, 500.0)
    return generalized.generalized_plant(paper_nominal(), "control", "mic", W_a, W_s, alpha)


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

    return implement_controller(paper_gp(), paper_truth(), fs, latency, order=order)
