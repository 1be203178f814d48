"""The CasADi CVODES call behind the time responses: ``z' = M z`` on an output grid.

:func:`integrate` builds one ``casadi.integrator`` (SUNDIALS CVODES, casadi >= 3.6 API) for a
linear ODE with a sparse matrix and runs it over the whole grid in one call, optionally returning
only ``|out z|^2`` formed inside CasADi; Ctrl-C during the call is a ``KeyboardInterrupt``, a
CVODES failure a :class:`~acoustics_casadi.core.errors.NumericalError`. :func:`options` maps the
method names of :mod:`acoustics_casadi.analysis.timeresponse` to CVODES options.
"""

from __future__ import annotations

import contextlib
import io
import signal
import sys
import threading

import casadi as ca
import numpy as np
import scipy.sparse as sp

from acoustics_casadi.core import signals
from acoustics_casadi.core.errors import NumericalError

__all__ = ["METHODS", "integrate", "options"]

#: The linear multistep methods: ``adams`` (functional iteration), ``adams-newton``, ``bdf``.
METHODS = ("auto", "adams", "adams-newton", "bdf")


def _sparse_dm(M):
    """A CasADi DM holding only the nonzeros of ``M`` (so SX products cost one op per nonzero)."""
    M = sp.csc_matrix(M, dtype=float) if sp.issparse(M) else \
        sp.csc_matrix(np.atleast_2d(np.asarray(M, dtype=float)))
    M.eliminate_zeros()
    return ca.DM(ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist()),
                 M.data.tolist())


def options(method: str, reltol: float, abstol) -> dict:
    """The CVODES options of ``method`` (see :data:`METHODS`) with these tolerances."""
    opts = {"reltol": float(reltol), "abstol": abstol,
            "linear_multistep_method": "bdf" if method == "bdf" else "adams",
            "max_num_steps": 10 ** 8}
    if method == "adams":
        opts["nonlinear_solver_iteration"] = "functional"
    return opts


def integrate(ode_matrix, z0, t, opts, out=None) -> np.ndarray:
    """``z' = M z`` from ``z(t[0]) = z0`` by one CVODES call over the grid; returns (n, k), or
    with an output matrix ``out`` only ``|out z|^2`` on the grid, (k,), formed inside CasADi
    (the states never leave it: no n x k array to convert).

    Ctrl-C during the call raises ``KeyboardInterrupt``: a SIGINT handler (main thread only)
    records the signal and makes CasADi abort at its next interrupt check (its "rhs failed"
    messages, written through ``sys.stderr``, are held back then). SIGTERM, which the command
    line's handler turns into :class:`~acoustics_casadi.core.signals.Terminated`, aborts it the
    same way and is raised as that. A failure of CVODES itself becomes a
    :class:`NumericalError`.
    """
    n = z0.size
    x = ca.SX.sym("x", n)
    F = ca.integrator("energy_impulse", "cvodes", {"x": x, "ode": ca.mtimes(_sparse_dm(ode_matrix), x)},
                      float(t[0]), [float(v) for v in t[1:]], opts)
    if out is not None:                  # E on the grid: one row out of CasADi, not n x k states
        xm = ca.MX.sym("x", n)
        y = ca.mtimes(ca.DM(np.asarray(out, dtype=float)), F(x0=xm)["xf"])
        F = ca.Function("energy_grid", [xm], [ca.sum1(y * y)], ["x0"], ["xf"])
    hit, said, since = [], io.StringIO(), signals.seen()

    def on_sigint(signum, frame):
        hit.append(signum)
        raise KeyboardInterrupt

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, on_sigint) if main else None
    try:
        with contextlib.redirect_stderr(said):      # CasADi's messages go through sys.stderr
            zf = F(x0=ca.DM(z0))["xf"]
    except RuntimeError as exc:
        if hit or "KeyboardInterrupt" in said.getvalue():   # SIGTERM's Terminated included
            hit.append(signal.SIGINT)
            raise (signals.arrived(since) or KeyboardInterrupt()) from exc
        raise NumericalError(f"CVODES failed on a {n}-state linear ODE ({said.getvalue().strip() or exc}); "
                             f"try method='bdf' or a looser reltol") from exc
    finally:
        if main:
            signal.signal(signal.SIGINT, old if old is not None else signal.default_int_handler)
        if said.getvalue() and not hit:
            sys.stderr.write(said.getvalue())       # a solver warning is passed on
    if hit:
        raise signals.arrived(since) or KeyboardInterrupt()
    if out is not None:
        y0 = np.asarray(out, dtype=float) @ z0
        return np.concatenate([[float(y0 @ y0)], zf.full().ravel()])
    return np.hstack([z0[:, None], zf.full().reshape(n, t.size - 1)])
