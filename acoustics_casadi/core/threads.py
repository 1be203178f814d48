"""BLAS/LAPACK thread limits for the small dense algebra of the control layer."""

from __future__ import annotations

import importlib
from contextlib import contextmanager

__all__ = ["blas_threads"]


@contextmanager
def blas_threads(n: int | None = 1):
    """Limit the BLAS/LAPACK thread pool to ``n`` threads (``None``: leave it alone).

    Every dense matrix of the control layer is small (hundreds of rows); on a busy 2-core machine
    OpenBLAS's thread pool made a 147 x 147 eigendecomposition about a hundred times slower than
    one thread. Uses ``threadpoolctl`` when it is installed and does nothing otherwise. Nesting is
    allowed (the innermost limit holds until it exits).

    Parameters
    ----------
    n : int or None
        Threads allowed inside the block; ``None`` leaves the pools as they are.
    """
    if n is None:
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        yield
        return
    # threadpoolctl limits the libraries loaded now: load numpy's, scipy's and slycot's BLAS first
    for mod in ("scipy.linalg", "slycot", "casadi"):
        try:
            importlib.import_module(mod)
        except ImportError:  # pragma: no cover
            pass
    with threadpool_limits(limits=n, user_api="blas"):
        yield
