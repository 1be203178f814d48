"""One frequency-response engine: ``G(jw) = C (jwI - A)^-1 B + D`` at many frequencies.

``A`` is diagonalised once (``A = V diag(lam) V^-1``: O(n^3) once, then O(n (m + p)) per
frequency, one large matrix product per chunk of frequencies). When ``V`` is ill-conditioned
(``A`` close to defective; LAPACK ``gecon`` estimate of ``1 / cond_1(V)`` below ``1e-8``) the
complex Schur form ``A = Z T Z^H`` is used instead: one triangular back-substitution over the
states, vectorised over all frequencies at once (for up to ``DENSE_MAX_STATES`` states, batched
dense solves, cheaper at that size).

Used by the synthesis (norms, bounds) and by the analysis (spectra): it lives in ``core`` so that
both layers share it. Frequencies are in rad/s.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla

from acoustics_casadi.core.errors import InputError, NumericalError

__all__ = ["FreqResp", "avoid_poles"]

#: Below this reciprocal condition number of the eigenvector matrix the Schur form is used.
EIG_RCOND_MIN = 1e-8
#: Up to this order a near-defective A is handled by batched dense solves instead.
DENSE_MAX_STATES = 32


def _solve_or_inf(M, B):
    try:
        return np.linalg.solve(M, B)
    except np.linalg.LinAlgError:
        return np.full(B.shape, np.inf, dtype=complex)


class FreqResp:
    """Frequency responses of one state-space system at many frequencies.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (continuous time).
    eig : (lam, V), optional
        Eigendecomposition of ``A`` if already known.
    method : {"auto", "eig", "schur"}
        ``"eig"``: the eigendecomposition (a :class:`NumericalError` if its eigenvectors are
        ill-conditioned); ``"schur"``: the complex Schur form; ``"auto"``: ``"eig"`` unless the
        eigenvectors are ill-conditioned.

    Attributes
    ----------
    mode : {"static", "eig", "dense", "schur"}
        The engine in use (``"dense"``: batched solves, for a small near-defective A).
    lam : ndarray
        Eigenvalues of ``A`` (rad/s).
    CV, VB : ndarray
        ``C V`` and ``V^-1 B`` in the ``"eig"`` mode (modal residue factors).

    Examples
    --------
    ``G(s) = 1 / (s + 1)``: ``|G(j 1)| = 1 / sqrt(2)`` at the corner frequency 1 rad/s:

    >>> import numpy as np
    >>> G = FreqResp([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> np.round(np.abs(G([0.0, 1.0])).ravel(), 4)
    array([1.    , 0.7071])
    """

    def __init__(self, A, B, C, D, eig=None, method="auto"):
        if method not in ("auto", "eig", "schur"):
            raise InputError(f"method must be 'auto', 'eig' or 'schur', got {method!r}")
        A = np.asarray(A, dtype=float)
        self.n = n = A.shape[0] if A.size else 0
        self.B = np.asarray(B, dtype=float).reshape(n, -1) if n else np.atleast_2d(B)
        self.C = np.asarray(C, dtype=float).reshape(-1, n) if n else np.atleast_2d(C)
        self.D = np.atleast_2d(np.asarray(D, dtype=float))
        self.mode = "static" if n == 0 else "eig"
        self.lam = np.zeros(0, complex)
        if n == 0:
            return
        lam, V = eig if eig is not None else (None, None)
        if method != "schur":
            if V is None:
                lam, V = np.linalg.eig(A)
            # one LU of V gives V^-1 B and (LAPACK gecon, O(n^2)) the 1-norm condition number;
            # an exactly singular V (a defective A, e.g. a delay chain's Jordan block) is no
            # warning: its rcond of 0 sends it to the fallback below
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sla.LinAlgWarning)
                lu, piv = sla.lu_factor(V, check_finite=False)
            gecon = sla.get_lapack_funcs("gecon", (lu,))
            rcond, _ = gecon(lu, np.linalg.norm(V, 1), norm="1")
            if rcond > EIG_RCOND_MIN and np.all(np.isfinite(lu)):
                self.lam = np.asarray(lam)
                self.CV = self.C @ V
                self.VB = sla.lu_solve((lu, piv), self.B.astype(V.dtype), check_finite=False)
                return
            if method == "eig":
                raise NumericalError(
                    "the eigenvectors of A are ill-conditioned (1/cond > 1e-8 fails): use "
                    "method='schur' or 'auto'")
        if method == "auto" and n <= DENSE_MAX_STATES:
            # small and near-defective: one batched dense solve per chunk of frequencies
            self.mode, self.A = "dense", A
            return
        self.mode = "schur"
        T, Z = sla.schur(A.astype(complex), output="complex")
        self.lam = np.diag(T).copy()
        self.T, self.Z = T, Z
        self.ZB = Z.conj().T @ self.B.astype(complex)
        self.CZ = self.C @ Z

    @property
    def shape(self):
        """``(p, m)``: outputs and inputs."""
        return self.D.shape

    def select(self, rows, cols, D=None) -> "FreqResp":
        """The response from inputs ``cols`` to outputs ``rows`` (index lists or slices), sharing
        this one's factorisation: no decomposition is repeated. ``D`` replaces the selection's
        feedthrough (default: those rows and columns of this one's).

        Examples
        --------
        >>> import numpy as np
        >>> G = FreqResp(np.diag([-1.0, -2.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
        >>> g = G.select([1], [1])
        >>> g.shape, np.round(g([0.0]).ravel().real, 3)
        ((1, 1), array([0.5]))
        """
        sub = object.__new__(FreqResp)
        sub.__dict__.update(self.__dict__)
        sub.B, sub.C = self.B[:, cols], self.C[rows]
        sub.D = self.D[rows][:, cols] if D is None else np.atleast_2d(np.asarray(D, dtype=float))
        if self.mode == "eig":
            sub.CV, sub.VB = self.CV[rows], self.VB[:, cols]
        elif self.mode == "schur":
            sub.CZ, sub.ZB = self.CZ[rows], self.ZB[:, cols]
        return sub

    def __call__(self, omegas):
        """``G(j w)`` for the real frequencies ``omegas`` (rad/s): ``(K, p, m)`` complex array.

        A frequency on a pole of the imaginary axis gives ``inf`` entries
        (see :func:`avoid_poles`).
        """
        w = np.atleast_1d(np.asarray(omegas, dtype=float)).ravel()
        p, m = self.D.shape
        if self.mode == "static":
            return np.broadcast_to(self.D, (w.size, p, m)).astype(complex)
        out = np.empty((w.size, p, m), dtype=complex)
        if self.mode == "eig":
            # chunks of ~32 MB of (f, p, n) intermediates; one batched matmul per chunk
            chunk = max(1, int(2e6 // max(1, min(p, m) * self.n)))
            with np.errstate(divide="ignore", invalid="ignore"):
                for i0 in range(0, w.size, chunk):
                    r = 1.0 / (1j * w[i0:i0 + chunk, None] - self.lam[None, :])      # (f, n)
                    f = r.shape[0]
                    # one large GEMM per chunk ((f p) x n times n x m), not f small ones
                    if p <= m:
                        X = (self.CV[None, :, :] * r[:, None, :]).reshape(f * p, self.n)
                        out[i0:i0 + f] = (X @ self.VB).reshape(f, p, m)
                    else:
                        X = (r[:, :, None] * self.VB[None, :, :]).transpose(1, 0, 2)  # (n, f, m)
                        out[i0:i0 + f] = (self.CV @ X.reshape(self.n, f * m)).reshape(
                            p, f, m).transpose(1, 0, 2)
        elif self.mode == "dense":
            eye = np.eye(self.n)
            chunk = max(1, int(2e6 // max(1, self.n * self.n)))
            with np.errstate(divide="ignore", invalid="ignore"):
                for i0 in range(0, w.size, chunk):
                    ww = w[i0:i0 + chunk]
                    M = 1j * ww[:, None, None] * eye - self.A
                    try:
                        X = np.linalg.solve(M, np.broadcast_to(self.B, (ww.size,) + self.B.shape))
                    except np.linalg.LinAlgError:    # a frequency exactly on a pole
                        X = np.stack([_solve_or_inf(Mk, self.B) for Mk in M])
                    out[i0:i0 + ww.size] = self.C @ X
        else:
            chunk = max(1, int(2e6 // max(1, self.n * m)))
            for i0 in range(0, w.size, chunk):
                Y = self._schur_solve(1j * w[i0:i0 + chunk])                        # (n, m, f)
                out[i0:i0 + chunk] = np.einsum("pn,nmf->fpm", self.CZ, Y)
        if np.any(self.D):
            out += self.D
        return out

    def _schur_solve(self, s):
        """``(s I - T)^-1 Z^H B`` for all ``s``: back-substitution over the states."""
        n, m = self.n, self.ZB.shape[1]
        T = self.T
        Y = np.empty((n, m, s.size), dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            for i in range(n - 1, -1, -1):
                acc = np.broadcast_to(self.ZB[i][:, None], (m, s.size)).astype(complex)
                if i < n - 1:
                    acc = acc + np.einsum("j,jmk->mk", T[i, i + 1:], Y[i + 1:])
                Y[i] = acc / (s[None, :] - T[i, i])
        return Y

    def sigma_max(self, omegas):
        """Largest singular value of ``G(j w)`` at each frequency (``inf`` on a pole)."""
        G = self(omegas)
        ok = np.all(np.isfinite(G), axis=(1, 2))
        out = np.full(G.shape[0], np.inf)
        if np.any(ok):
            Gk = G[ok]
            if not G.size:
                out[ok] = 0.0
            elif min(Gk.shape[1:]) == 1:          # a row or a column: its Euclidean norm
                out[ok] = np.sqrt(np.sum(Gk.real ** 2 + Gk.imag ** 2, axis=(1, 2)))
            else:
                out[ok] = np.linalg.svd(Gk, compute_uv=False)[:, 0]
        return out


def avoid_poles(omegas, lam, rel=1e-6):
    """Frequencies ``omegas`` (rad/s) moved off the poles ``lam`` on or near the imaginary axis.

    A frequency closer than ``rel * max(|w|, scale)`` to ``|Im lam|`` of a pole with
    ``|Re lam| <= rel * max(|lam|, scale)`` (``scale`` the largest ``|lam|``) is moved by that
    distance to the side away from it, so that a resolvent evaluated there is finite and a
    sampled bound stays a valid sample.

    Parameters
    ----------
    omegas : array_like
        Frequencies, rad/s (>= 0).
    lam : array_like
        Poles, rad/s.
    rel : float
        Relative distance kept from the poles.

    Returns
    -------
    ndarray
        The frequencies, moved where needed (same order).
    """
    w = np.array(omegas, dtype=float, copy=True).ravel()
    lam = np.asarray(lam, dtype=complex).ravel()
    if lam.size == 0 or w.size == 0:
        return w
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    axis = lam[np.abs(lam.real) <= rel * np.maximum(np.abs(lam), scale)]
    if axis.size == 0:
        return w
    wp = np.unique(np.abs(axis.imag))
    for _ in range(3):
        d = w[:, None] - wp[None, :]
        k = np.argmin(np.abs(d), axis=1)
        near = np.abs(d[np.arange(w.size), k]) < rel * np.maximum(np.abs(w), scale)
        if not np.any(near):
            break
        gap = 2 * rel * np.maximum(np.abs(w[near]), scale)
        w[near] = wp[k[near]] + np.where(d[near, k[near]] >= 0, gap, -gap)
        w = np.abs(w)
    return w
