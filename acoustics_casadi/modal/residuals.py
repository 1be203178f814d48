"""How good approximate eigenpairs of ``K v = lam M v`` are: the residual measures of
:mod:`acoustics_casadi.modal.eigensolvers` (its "Accuracy" section says what they mean).

Plain functions of the stiffness ``K``, the mass ``M`` (sparse), eigenvalues ``lam``
(rad^2/s^2) and eigenvectors ``vecs`` (one per column).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as sla

__all__ = ["residual_norms", "rigid_residual", "converged"]

_EPS = np.finfo(float).eps


def residual_norms(K, M, lam, vecs):
    """Residual measures of approximate eigenpairs of ``K v = lam M v``.

    Parameters
    ----------
    K, M : sparse (ndof, ndof)
    lam : (n,) array_like
        Eigenvalues (rad^2/s^2).
    vecs : (ndof, n) ndarray
        Eigenvectors, one per column.

    Returns
    -------
    relative : (n,) ndarray
        ``||K v - lam M v|| / max(||K v||, |lam| ||M v||)`` (2-norms). About 1 for the rigid mode
        (its ``K v`` is pure round-off), so use ``backward`` there.
    backward : (n,) ndarray
        Normwise backward error ``||K v - lam M v|| / ((||K||_1 + |lam| ||M||_1) ||v||)``:
        the relative size of the smallest perturbation of ``K`` and
        ``M`` for which the pair is exact. Round-off level (~1e-16) means as good as possible.
    """
    lam = np.asarray(lam, dtype=float)
    KV = K @ vecs
    MV = M @ vecs
    R = KV - MV * lam
    r = np.linalg.norm(R, axis=0)
    kv = np.linalg.norm(KV, axis=0)
    mv = np.linalg.norm(MV, axis=0)
    rel = r / np.maximum(np.maximum(kv, np.abs(lam) * mv), np.finfo(float).tiny)
    k1 = sla.norm(K, 1)
    m1 = sla.norm(M, 1)
    back = r / ((k1 + np.abs(lam) * m1) * np.linalg.norm(vecs, axis=0))
    return rel, back


def rigid_residual(K, M, lam, vecs):
    """Residual relative to the scale of the first non-zero wanted eigenvalue,
    ``||K v - lam M v|| / (lam_1 ||M v||)``: the measure for the rigid mode (``lam ~ 0``)."""
    a = np.abs(lam)
    big = a > 1e-8 * a.max()
    scale = a[big].min() if np.any(big) else 1.0
    MV = M @ vecs
    return np.linalg.norm(K @ vecs - MV * lam, axis=0) / (scale * np.linalg.norm(MV, axis=0))


def converged(rel, back, tol):
    """Pairs with ``relative <= tol`` or a backward error at round-off level (``100 eps``)."""
    return (rel <= tol) | (back <= 100.0 * _EPS)

