"""The ``"lobpcg"`` eigensolver: LOBPCG preconditioned by a smoothed-aggregation AMG V-cycle.

No factorisation, low memory; slower to reach tight tolerances. Pure pip (``pyamg``,
:data:`HAVE_PYAMG`). Called by :func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`
(``method="lobpcg"``), whose module doc gives the stopping test.
"""

from __future__ import annotations

import importlib.util
import time
import warnings

import numpy as np
import scipy.sparse.linalg as sla

from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.modal.residuals import converged, residual_norms, rigid_residual

HAVE_PYAMG = importlib.util.find_spec("pyamg") is not None  # imported where used (heavy)

__all__ = ["lobpcg_amg", "HAVE_PYAMG"]


def lobpcg_amg(K, M, n, tol, info, sigma, maxiter=300, block=None, seed=0):
    """LOBPCG with a smoothed-aggregation AMG preconditioner; restarted from its own iterate
    until the relative residual test of the module doc passes (SciPy's stopping test is on the
    absolute residual, so it is set from the current eigenvalue estimates)."""
    if not HAVE_PYAMG:
        raise ModalError("method 'lobpcg' needs pyamg (pip install pyamg)")
    N = K.shape[0]
    p = min(block or n + max(8, n // 2), N // 3)
    if p < n:
        raise ModalError(f"lobpcg needs ndof >= 3 n (got ndof={N}, n={n}); use 'eigsh'")
    s = -1e3 * sigma
    import pyamg  # deferred: heavy (pyamg, ~0.1 s), only for method 'lobpcg'
    ml = pyamg.smoothed_aggregation_solver((K + s * M).tocsr(), symmetry="symmetric")
    P = ml.aspreconditioner(cycle="V")
    info["_t_setup"] = time.perf_counter()
    X = np.random.default_rng(seed).standard_normal((N, p))
    tol_abs, iters = 1e-30, 0
    for attempt in range(6):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theta, X, hist = sla.lobpcg(K, X, B=M, M=P, largest=False, tol=tol_abs,
                                        maxiter=maxiter if attempt else 25,
                                        retResidualNormsHistory=True)
        iters += len(hist)
        o = np.argsort(theta)
        theta, X = theta[o], X[:, o]
        rel, back = residual_norms(K, M, theta[:n], X[:, :n])
        if np.all(converged(rel, back, tol) | (rigid_residual(K, M, theta[:n], X[:, :n]) <= tol)):
            break
        # absolute target for the next run: tol * ||K v|| of the smallest non-rigid wanted pair
        kv = np.linalg.norm(K @ X[:, :n], axis=0)
        tol_abs = 0.3 * tol * float(np.min(kv[kv > 1e-8 * kv.max()]))
    else:
        raise ModalError(
            f"lobpcg did not reach the relative residual {tol:.1e} (worst "
            f"{np.max(np.minimum(rel, rigid_residual(K, M, theta[:n], X[:, :n]))):.2e}); use "
            f"method='cholmod' or 'splu'")
    info.update(iterations=iters, amg_shift=s, block=p)
    return theta[:n], X[:, :n]
