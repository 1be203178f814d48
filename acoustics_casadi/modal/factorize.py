"""Sparse symmetric positive definite factorisations behind one ``solve`` interface.

The shift-invert eigensolvers of :mod:`acoustics_casadi.modal.eigensolvers` factorise
``A = K - sigma M`` (symmetric positive definite for ``sigma`` below the lowest eigenvalue) once
and then solve ``A x = b`` for every Lanczos step. Which library does the factorisation decides
most of the run time on a 3-D mesh, where the fill of the factor depends on the ordering and the
speed on dense kernels for the fronts. :func:`factorize` returns a :class:`Factor` for any of

``"pardiso"``
    Intel MKL PARDISO (pip: ``pypardiso``, which brings the ``mkl`` wheel), matrix type 2 (real
    SPD, Cholesky), METIS nested dissection, multithreaded supernodal factorisation.
``"cholmod"``
    CHOLMOD through scikit-sparse (needs the system's SuiteSparse), METIS ordering.
``"splu"``
    SciPy's SuperLU with the symmetric minimum-degree ordering (MMD on ``A^T + A``) and no
    pivoting; always available.

:func:`available_backends` lists what imports on this machine; :func:`default_backend` picks the
first of :data:`PREFERENCE` that is available (measured fastest first, see
``scripts/bench_modes.py``).
"""

from __future__ import annotations

import ctypes
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.modal.errors import ModalError

__all__ = ["Factor", "factorize", "shift_invert_operator", "available_backends",
           "default_backend", "BACKENDS",
           "PREFERENCE"]

#: Every backend name :func:`factorize` knows.
BACKENDS = ("pardiso", "cholmod", "splu")

#: Order in which :func:`default_backend` picks an installed backend.
PREFERENCE = ("pardiso", "cholmod", "splu")

_INSTALL = {
    "pardiso": "pip install pypardiso",
    "cholmod": "apt-get install libsuitesparse-dev, then pip install 'scikit-sparse==0.4.16'",
    "splu": "(part of SciPy)",
}


_NOT_SPD = ("K - sigma M is not positive definite: sigma must lie below the lowest eigenvalue "
            "(use sigma < 0 for a positive semidefinite K), and K must be positive semidefinite")


class Factor:
    """A factorised SPD matrix: :meth:`solve` gives ``A^{-1} b``.

    Attributes
    ----------
    backend : str
        The library that factorised (one of :data:`BACKENDS`).
    n : int
        Order of the matrix.
    seconds : float
        Wall time of the factorisation, s.
    factor_nnz : int or None
        Non-zeros of the factor where the backend reports it.
    """

    def __init__(self, backend, n, solve, seconds, factor_nnz=None, release=None):
        self.backend = backend
        self.n = int(n)
        self._solve = solve
        self.seconds = float(seconds)
        self.factor_nnz = None if factor_nnz is None else int(factor_nnz)
        self._release = release

    def solve(self, b):
        """``A^{-1} b`` for a vector ``(n,)`` or a block ``(n, k)`` of right-hand sides."""
        b = np.asarray(b, dtype=float)
        return self._solve(b)

    def describe(self) -> str:
        """One line: backend, order, factor size, factorisation time."""
        fill = "" if self.factor_nnz is None else f", nnz(L) = {self.factor_nnz:,}"
        return f"{self.backend} factorisation of {self.n:,} unknowns{fill} in {self.seconds:.2f} s"

    def __del__(self):
        if self._release is not None:
            try:
                self._release()
            except Exception:  # pragma: no cover - interpreter shutdown
                pass


# --------------------------------------------------------------------------- availability
def _have(backend):
    try:
        if backend == "pardiso":
            import pypardiso  # noqa: F401  # optional: pypardiso, imported only where used

            _mkl_library()
        elif backend == "cholmod":
            import sksparse.cholmod  # noqa: F401  # optional: scikit-sparse, imported only where used
        return True
    except (ImportError, OSError):
        return False


def available_backends() -> tuple:
    """The backends of :data:`BACKENDS` that import on this machine."""
    return tuple(b for b in BACKENDS if _have(b))


def default_backend() -> str:
    """The first available backend of :data:`PREFERENCE` (``"splu"`` at worst)."""
    for b in PREFERENCE:
        if _have(b):
            return b
    return "splu"  # pragma: no cover - splu is always there


# --------------------------------------------------------------------------- backends
_MKL = None


def _mkl_library():
    """The ``mkl_rt`` shared library, located the way pypardiso locates it."""
    global _MKL
    if _MKL is None:
        from pypardiso import PyPardisoSolver  # optional: pypardiso, imported only where used

        _MKL = PyPardisoSolver().libmkl
    return _MKL


def _pardiso(A):
    """MKL PARDISO, real SPD (mtype 2), upper triangle in zero-based CSR."""
    lib = _mkl_library()
    fn = lib.pardiso
    U = sp.triu(A, format="csr")
    U.sort_indices()
    n = U.shape[0]
    ia = U.indptr.astype(np.int32)
    ja = U.indices.astype(np.int32)
    a = np.ascontiguousarray(U.data, dtype=float)
    pt = np.zeros(64, dtype=np.int64)
    iparm = np.zeros(64, dtype=np.int32)
    iparm[0] = 1     # own settings
    iparm[1] = 3     # parallel METIS nested dissection
    iparm[9] = 13    # pivot perturbation (unused for SPD)
    iparm[17] = -1   # report nnz of the factor
    iparm[26] = 0    # no matrix checker
    iparm[34] = 1    # zero-based indices
    perm = np.zeros(n, dtype=np.int32)
    i32 = ctypes.POINTER(ctypes.c_int32)
    f64 = ctypes.POINTER(ctypes.c_double)
    err = ctypes.c_int32(0)

    def call(phase, b=None, x=None, nrhs=1):
        dummy = np.zeros(1)
        b = dummy if b is None else b
        x = dummy if x is None else x
        fn(pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), ctypes.byref(ctypes.c_int32(1)),
           ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(2)),
           ctypes.byref(ctypes.c_int32(phase)), ctypes.byref(ctypes.c_int32(n)),
           a.ctypes.data_as(f64), ia.ctypes.data_as(i32), ja.ctypes.data_as(i32),
           perm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(nrhs)),
           iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
           b.ctypes.data_as(f64), x.ctypes.data_as(f64), ctypes.byref(err))
        return err.value

    code = call(12)
    if code == -4:
        call(-1)
        raise NumericalError(_NOT_SPD)
    if code != 0:
        call(-1)
        raise NumericalError(f"MKL PARDISO failed in the factorisation (error {code}); try "
                             f"another factorisation, e.g. method='splu'")

    def solve(b):
        bf = np.asfortranarray(b)
        x = np.zeros_like(bf)
        code = call(33, bf, x, 1 if bf.ndim == 1 else bf.shape[1])
        if code != 0:
            raise NumericalError(f"MKL PARDISO failed in a solve (error {code})")
        return np.ascontiguousarray(x)

    return solve, int(iparm[17]), lambda: call(-1)


def _cholmod(A):
    from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky  # optional: scikit-sparse, imported only where used

    try:
        try:
            F = cholesky(sp.csc_matrix(A), ordering_method="metis")
        except CholmodNotPositiveDefiniteError:
            raise
        except Exception:  # CHOLMOD built without METIS
            F = cholesky(sp.csc_matrix(A))
    except CholmodNotPositiveDefiniteError as exc:
        raise NumericalError(_NOT_SPD) from exc
    try:
        nnz = F.L().nnz
    except Exception:  # pragma: no cover - older scikit-sparse
        nnz = None
    return F.solve_A, nnz, None


def _splu(A):
    lu = sla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    if np.any(lu.U.diagonal() <= 0):
        raise NumericalError(_NOT_SPD + " (a non-positive pivot)")
    return lu.solve, lu.L.nnz, None


_IMPL = {"pardiso": _pardiso, "cholmod": _cholmod, "splu": _splu}


def factorize(A, backend: str | None = None) -> Factor:
    """Factorise the sparse symmetric positive definite ``A`` with ``backend``.

    Parameters
    ----------
    A : scipy.sparse matrix (n, n)
        Symmetric positive definite (both triangles stored).
    backend : str, optional
        One of :data:`BACKENDS`; default :func:`default_backend`.

    Returns
    -------
    Factor

    Raises
    ------
    ModalError
        Unknown backend, or one that is not installed (the message names the install command).
    NumericalError
        ``A`` is not positive definite.
    """
    if backend is None:
        backend = default_backend()
    if backend not in _IMPL:
        raise ModalError(f"unknown factorisation {backend!r}; choose one of {BACKENDS}")
    if not _have(backend):
        raise ModalError(f"factorisation {backend!r} is not installed here: "
                         f"{_INSTALL[backend]}; installed: {available_backends()}")
    if not sp.issparse(A) or A.shape[0] != A.shape[1]:
        raise ModalError("factorize needs a square scipy.sparse matrix")
    t0 = time.perf_counter()
    solve, nnz, release = _IMPL[backend](A)
    return Factor(backend, A.shape[0], solve, time.perf_counter() - t0, nnz, release)


def shift_invert_operator(factor: Factor, log=None, every: float = 10.0):
    """``A^{-1}`` of a :class:`Factor` as a SciPy ``LinearOperator`` that counts its solves.

    Parameters
    ----------
    factor : Factor
        The factorised ``A = K - sigma M``.
    log : callable, optional
        Called with a progress line (solves so far, seconds) at most every ``every`` seconds
        while the eigensolver iterates, e.g. ``logging.getLogger(...).info``.
    every : float
        Seconds between progress lines.

    Returns
    -------
    op : scipy.sparse.linalg.LinearOperator
        ``op.solves`` (a one-element list) holds the number of solves done.
    """
    count = [0]
    t0 = time.perf_counter()
    last = [t0]

    def matvec(b):
        x = factor.solve(b)
        count[0] += 1
        now = time.perf_counter()
        if log is not None and now - last[0] >= every:
            last[0] = now
            log(f"  eigensolver iterating: {count[0]} solves with the {factor.backend} factor, "
                f"{now - t0:.0f} s")
        return x

    op = sla.LinearOperator((factor.n, factor.n), matvec=matvec, dtype=float)
    op.solves = count
    return op
