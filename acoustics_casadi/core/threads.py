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

    Examples
    --------
    >>> import numpy as np
    >>> with blas_threads(1):
    ...     lam = np.linalg.eigvalsh(np.diag([1.0, 4.0, 9.0]))
    >>> lam.tolist()
    [1.0, 4.0, 9.0]
    """
    if n is None:
        yield
        return
    controller = _controller()
    if controller is None:  # pragma: no cover - threadpoolctl not installed
        yield
        return
    with controller.limit(limits=n, user_api="blas"):
        yield


_CONTROLLER = []


def _controller():
    """One ``threadpoolctl.ThreadpoolController`` for the process (finding the loaded BLAS
    libraries scans the process' memory map, which is far slower than setting a limit)."""
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController  # optional: threadpoolctl, imported only where used
        except ImportError:  # pragma: no cover - optional
            _CONTROLLER.append(None)
            return None
        # the controller knows the libraries loaded now: load numpy's, scipy's and slycot's first
        for mod in ("scipy.linalg", "slycot", "casadi"):
            try:
                importlib.import_module(mod)
            except ImportError:  # pragma: no cover
                pass
        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0]
