"""The CasADi CVODES call (analysis.cvodes): an interrupt during the call ends it as itself."""

import os
import signal
import threading
import time

import numpy as np
import pytest
import scipy.sparse as sp

from acoustics_casadi.analysis import cvodes
from acoustics_casadi.core import signals


def _long_integration():
    """200 undamped oscillators up to 1 kHz over 200 s at reltol 1e-10: well over a minute of
    CVODES steps, so a signal after 0.3 s lands inside the one call."""
    w = 2 * np.pi * np.linspace(10.0, 1000.0, 200)
    n = w.size
    M = sp.bmat([[None, sp.diags(w)], [sp.diags(-w), None]], format="csc")
    z0 = np.ones(2 * n)
    t = np.linspace(0.0, 200.0, 201)
    return M, z0, t, cvodes.options("adams", 1e-10, 1e-12)


@pytest.mark.parametrize("signum, raised", [(signal.SIGTERM, signals.Terminated),
                                            (signal.SIGINT, KeyboardInterrupt)])
def test_an_interrupt_inside_the_integrator_is_raised_as_itself(signum, raised):
    """SIGTERM (turned into Terminated by the command line's handler) aborts CVODES at CasADi's
    next interrupt check like Ctrl-C, and surfaces as Terminated, so the command line says
    "terminated" and exits 143; before, it became a plain KeyboardInterrupt ("interrupted",
    130). Ctrl-C stays a KeyboardInterrupt that is not Terminated."""
    old = signal.getsignal(signal.SIGTERM)
    signals.handle_sigterm()
    timer, got = threading.Timer(0.3, os.kill, (os.getpid(), signum)), None
    try:
        t0 = time.perf_counter()
        timer.start()
        try:
            cvodes.integrate(*_long_integration())
        except KeyboardInterrupt as exc:      # caught whatever it is: pytest would stop on it
            got = exc
        took = time.perf_counter() - t0
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, old)
    assert type(got) is raised, repr(got)
    assert took < 20.0, f"the call ran on for {took:.1f} s after the signal"
