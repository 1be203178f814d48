"""Lowest eigenpairs of the generalized symmetric problem ``K v = lam M v`` for large FEM models.

``K`` is the stiffness (symmetric positive *semi*definite; for a closed room its null space is
the constant field, the 0 Hz rigid mode), ``M`` the mass (symmetric positive definite), and
``lam = omega^2`` (rad^2/s^2). :func:`lowest_eigenpairs` returns the ``n`` smallest eigenvalues
*including* the ~0 rigid mode: a caller who wants ``n`` room modes asks for ``n + 1`` and drops
the first (``acoustics_casadi.modal`` does that).

Where the shift sits
--------------------
Every method here works with a shift ``sigma`` strictly *below* the lowest eigenvalue, in
practice ``sigma < 0``. Then ``A = K - sigma M`` is symmetric positive definite (so a Cholesky
factorisation exists and no pivoting is needed), the shifted-inverted operator
``T = A^{-1} M`` has eigenvalues ``theta = 1 / (lam - sigma) > 0``, largest for the smallest
``lam``, and the rigid mode (``lam ~ 0``) is found like any other mode. The default shift is
``-1e-3 * max(diag K / diag M) / ndof`` (the one ``acoustics_casadi.modal`` uses): far below the
first non-zero eigenvalue of any reasonable mesh yet large enough that ``A`` is well conditioned.

Methods
-------
``"eigsh"``
    The baseline, as a user calls SciPy: ``eigsh(K, n, M, sigma=sigma, which="LM")``. SciPy
    factorises ``K - sigma M`` with SuperLU in its default ordering (COLAMD, a column ordering
    for unsymmetric LU, with partial pivoting) and runs ARPACK's implicitly restarted Lanczos.
``"cholmod"``
    Sparse Cholesky ``A = L L^T`` by CHOLMOD (scikit-sparse), METIS nested-dissection ordering,
    supernodal (dense BLAS-3 kernels on the fronts), handed to the same ARPACK shift-invert
    Lanczos as ``OPinv``. On a 3-D mesh the nested-dissection factor has far less fill than
    SuperLU's column ordering and the supernodal kernels run at BLAS speed, so both the
    factorisation and every solve are much cheaper. Needs ``scikit-sparse``
    (:data:`HAVE_CHOLMOD`); CHOLMOD uses the system BLAS, so an optimised one (OpenBLAS) matters.
    The factorisation uses all BLAS threads, the Lanczos loop one (:func:`_one_blas_thread`).
``"splu"``
    Pure SciPy: SuperLU of ``A`` in the symmetric minimum-degree ordering (MMD on ``A^T + A``,
    no pivoting since ``A`` is SPD) as ``OPinv`` of the same ARPACK iteration.
``"lobpcg"``
    Pure pip: LOBPCG (``scipy.sparse.linalg.lobpcg``) preconditioned by one smoothed-aggregation
    AMG V-cycle (pyamg) on ``K + s M`` with ``s = -1e3 * sigma``, restarted until the residual
    test below passes (:mod:`acoustics_casadi.modal.lobpcg`). No factorisation, low memory;
    slower to reach tight tolerances.
``"scipy"``
    ``"splu"`` with more Lanczos vectors (``ncv = max(2 n + 1, n + 20)``): the default of
    :func:`acoustics_casadi.modal.modes.room_modes` up to :data:`AUTO_EIGSH_MAX_DOF` unknowns.
``"pardiso"``
    Intel MKL PARDISO (pip: ``pypardiso``), real SPD Cholesky in parallel METIS ordering, as
    ``OPinv`` of the same ARPACK iteration (:mod:`acoustics_casadi.modal.factorize`). The
    fastest factorisation a plain ``pip install`` gives (``scripts/bench_modes.py``).
``"slepc"``
    PETSc/SLEPc in a separate ``mpiexec -n mpi_ranks`` process (:mod:`acoustics_casadi.modal.slepc`):
    Krylov-Schur shift-invert with a parallel direct solver (MUMPS), for models larger than
    one machine. Options ``mpi_ranks``, ``hostfile``, ``mpiexec``, ``python``.
``"auto"``
    ``"eigsh"`` below :data:`AUTO_EIGSH_MAX_DOF` unknowns (the set-up of the others does not pay
    there), otherwise the first installed of ``"pardiso"``, ``"cholmod"``, ``"splu"``
    (:data:`acoustics_casadi.modal.factorize.PREFERENCE`). The factorisation that runs is logged
    (logger ``acoustics_casadi.modal.eigensolvers``, level INFO) and returned in ``info``.

Accuracy
--------
The ARPACK-based methods run with ARPACK's ``tol=0`` (machine precision) by default; measured
on 3-D boxes they give relative residuals ``||K v - lam M v|| / ||K v||`` of ``1e-13`` or better
for every non-rigid mode, and eigenvalues agreeing with each other to ``1e-12`` relative (see
``scripts/bench_modes.py``). ``lobpcg`` stops when every wanted pair has a relative residual
``||K v - lam M v|| / max(||K v||, |lam| ||M v||) <= tol`` (default ``1e-9``) or, for the rigid
mode whose ``K v`` is pure round-off, ``||K v - lam M v|| / (lam_1 ||M v||) <= tol`` with
``lam_1`` the first non-zero wanted eigenvalue; for a
symmetric pencil the eigenvalue error is of the order of the *square* of the residual (a
standard result for symmetric eigenproblems). :func:`residual_norms` computes both
measures (:mod:`acoustics_casadi.modal.residuals`). Vectors are returned ``M``-orthonormal (``vecs.T M vecs = I`` to round-off);
within a degenerate eigenvalue (a cube's triple modes) they are some ``M``-orthonormal basis of
the eigenspace.
"""

from __future__ import annotations

import contextlib
import logging
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from acoustics_casadi.core.checks import real_number
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.modal import factorize as _fz
from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.modal.lobpcg import lobpcg_amg
from acoustics_casadi.modal.residuals import residual_norms
from acoustics_casadi.modal.slepc import slepc_eigenpairs

try:  # CHOLMOD through scikit-sparse (needs SuiteSparse headers to build; optional)
    from sksparse.cholmod import CholmodNotPositiveDefiniteError
    from sksparse.cholmod import cholesky as _cholmod_cholesky

    HAVE_CHOLMOD = True
except ImportError:  # pragma: no cover - depends on the machine
    HAVE_CHOLMOD = False

try:  # to keep the BLAS thread pools from fighting during the iteration (see _one_blas_thread)
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover
    threadpool_limits = None

__all__ = ["lowest_eigenpairs", "residual_norms", "default_shift",
           "HAVE_CHOLMOD", "METHODS", "AUTO_EIGSH_MAX_DOF"]

#: Method names accepted by :func:`lowest_eigenpairs`.
METHODS = ("auto", "eigsh", "cholmod", "splu", "scipy", "lobpcg", "pardiso", "slepc")

_log = logging.getLogger(__name__)

#: Below this many unknowns ``method="auto"`` uses plain ``eigsh`` (fast enough, no set-up).
AUTO_EIGSH_MAX_DOF = 5000


# --------------------------------------------------------------------------- helpers
def default_shift(K, M) -> float:
    """Default shift ``sigma = -1e-3 * max(diag K / diag M) / ndof`` (rad^2/s^2), negative.

    ``max(diag K / diag M)`` is of the order of the largest eigenvalue (``~ c^2 / h^2``); divided
    by the number of unknowns it stays below the lowest non-zero eigenvalue (``~ c^2 / L^2``) for
    any mesh with at least a few nodes per side, and the extra ``1e-3`` keeps it well below.

    Parameters
    ----------
    K, M : scipy.sparse matrix (ndof, ndof)
        Stiffness and mass.
    """
    ratio = K.diagonal() / M.diagonal()
    return -1e-3 * float(np.max(ratio)) / K.shape[0]


def _check_inputs(K, M, n):
    if not (sp.issparse(K) and sp.issparse(M)):
        raise ModalError("K and M must be scipy.sparse matrices (convert with "
                         "scipy.sparse.csr_matrix)")
    if K.ndim != 2 or K.shape[0] != K.shape[1] or M.shape != K.shape:
        raise ModalError(f"K and M must be square and of the same shape, got {K.shape} and "
                         f"{M.shape}")
    N = K.shape[0]
    if int(n) != n or not 1 <= n < N:
        raise ModalError(f"cannot compute n={n!r} eigenpairs of a {N}-dof problem: need an "
                         f"integer 1 <= n < {N}")
    for name, A in (("K", K), ("M", M)):
        a = abs(A).max()
        if not np.isfinite(a):
            raise ModalError(f"{name} has non-finite entries")
        if a > 0 and abs(A - A.T).max() > 1e-12 * a:
            raise ModalError(f"{name} is not symmetric (max |{name} - {name}^T| = "
                             f"{abs(A - A.T).max():.3g}); symmetrise it or fix the assembly")
    if np.any(M.diagonal() <= 0):
        raise ModalError("M has a non-positive diagonal entry: the mass matrix must be "
                         "positive definite")
    return int(n)


# --------------------------------------------------------------------------- factorisations
def _cholmod_solver(A):
    if not HAVE_CHOLMOD:
        raise ModalError("method 'cholmod' needs scikit-sparse (CHOLMOD): apt-get install "
                         "libsuitesparse-dev, then pip install 'scikit-sparse==0.4.16'; or "
                         "use method='splu' or 'lobpcg'")
    try:
        try:
            F = _cholmod_cholesky(A, ordering_method="metis")
        except Exception as exc:  # CHOLMOD built without METIS
            if isinstance(exc, CholmodNotPositiveDefiniteError):
                raise
            F = _cholmod_cholesky(A)
    except CholmodNotPositiveDefiniteError as exc:
        raise ModalError(
            "K - sigma M is not positive definite: sigma must lie below the lowest eigenvalue "
            "(use sigma < 0 for a positive semidefinite K), and K must be positive semidefinite"
        ) from exc
    return F


def _splu_solver(A):
    lu = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    d = lu.U.diagonal()
    if np.any(d <= 0):
        raise ModalError(
            "K - sigma M is not positive definite (a non-positive pivot): sigma must lie below the "
            "lowest eigenvalue (use sigma < 0 for a positive semidefinite K)")
    return lu.solve


def _one_blas_thread():
    """Context limiting every BLAS thread pool in the process to one thread.

    With CHOLMOD, three OpenBLAS copies live in one process (NumPy's, SciPy's and the system one
    CHOLMOD links); during ARPACK's loop they alternate with short calls and their spinning
    worker threads starve each other on a small machine, so the Lanczos phase runs with one
    thread each (the effect is in the README's benchmarks, ``scripts/bench_modes.py``). The
    factorisation itself (BLAS-3 on large fronts) runs before this, with all threads.
    """
    if threadpool_limits is None:  # pragma: no cover
        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


#: Entries within this relative distance of a vector's largest magnitude count as its largest
#: (a symmetric room's mode is as large at mirrored nodes, to round-off).
SIGN_TIE = 1e-6


def _fix_output(lam, vecs, M):
    """Ascending order, exact M-normalisation, sign: the largest entry of each vector positive,
    of several as large (within :data:`SIGN_TIE`) the one of the lowest node number, so the sign
    does not depend on round-off (nor on the solver's start vector)."""
    order = np.argsort(lam)
    lam = np.asarray(lam, dtype=float)[order]
    vecs = np.asarray(vecs)[:, order]
    # exact M-normalisation (Rayleigh-Ritz / ARPACK vectors are M-orthogonal to round-off)
    nrm = np.sqrt(np.einsum("ij,ij->j", vecs, M @ vecs))
    vecs = vecs / nrm
    mag = np.abs(vecs)
    first = np.argmax(mag >= (1.0 - SIGN_TIE) * mag.max(axis=0), axis=0)
    return lam, vecs * np.sign(vecs[first, np.arange(vecs.shape[1])])


# --------------------------------------------------------------------------- public entry
def lowest_eigenpairs(K, M, n, method="auto", sigma=None, tol=None, return_info=False, **options):
    """The ``n`` smallest eigenpairs of ``K v = lam M v``, the ~0 rigid mode included.

    Parameters
    ----------
    K : scipy.sparse matrix (ndof, ndof)
        Stiffness, symmetric positive semidefinite.
    M : scipy.sparse matrix (ndof, ndof)
        Mass, symmetric positive definite.
    n : int
        Number of pairs, ``1 <= n < ndof``. For ``m`` room modes of a closed room ask ``m + 1``
        and drop ``lam[0]`` (the rigid mode, ``|lam[0]|`` at round-off level).
    method : {"auto", "eigsh", "cholmod", "splu", "scipy", "lobpcg", "pardiso", "slepc"}, optional
        See the module doc. ``"auto"`` (also None): ``eigsh`` for fewer than
        :data:`AUTO_EIGSH_MAX_DOF` unknowns, else ``pardiso`` (or ``cholmod``, or ``splu``,
        whichever is installed).
    sigma : float, optional
        Shift in rad^2/s^2, < 0: below the lowest eigenvalue of the semidefinite ``K``, so that
        ``K - sigma M`` is positive definite. Default :func:`default_shift`.
    tol : float, optional
        ``eigsh`` / ``cholmod`` / ``splu``: ARPACK's tolerance, default 0 (machine precision).
        ``lobpcg``: relative residual target, default ``1e-9``.
    return_info : bool
        Also return a dict: ``method``, ``sigma``, ``seconds`` (factorisation and iteration),
        ``relative``/``backward`` residuals (:func:`residual_norms`) and method counters.
    **options
        ARPACK methods: ``ncv`` (Lanczos vectors, default ``max(2 n + 1, 20)``). ``lobpcg``:
        ``maxiter``, ``block`` (default ``n + max(8, n // 2)``), ``seed``. ``slepc``:
        ``mpi_ranks``, ``hostfile``, ``mpiexec``, ``python``, ``workdir`` (see
        :func:`acoustics_casadi.modal.slepc.slepc_eigenpairs`).

    Returns
    -------
    lam : (n,) ndarray
        Eigenvalues ``omega^2`` in rad^2/s^2, ascending.
    vecs : (ndof, n) ndarray
        ``vecs.T @ M @ vecs = I``; the largest entry of each column is positive.
    info : dict
        Only with ``return_info=True``.

    Raises
    ------
    ModalError
        Bad shapes, asymmetric matrices, ``n`` out of range, an unknown method, a shift that
        does not make ``K - sigma M`` positive definite, a missing optional package.

    Examples
    --------
    ``K = diag(0, 1, 4, 9, 16)``, ``M = I``: the three smallest eigenvalues, the rigid 0 first:

    >>> import numpy as np, scipy.sparse as sp
    >>> K, M = sp.diags([0.0, 1.0, 4.0, 9.0, 16.0]).tocsc(), sp.identity(5).tocsc()
    >>> lam, V = lowest_eigenpairs(K, M, 3)
    >>> bool(np.allclose(lam, [0.0, 1.0, 4.0], atol=1e-9)), V.shape
    (True, (5, 3))
    """
    n = _check_inputs(K, M, n)
    method = "auto" if method is None else method
    if method not in METHODS:
        raise ModalError(f"unknown eigensolver method {method!r}; choose one of {METHODS}")
    K = sp.csr_matrix(K, dtype=float)
    M = sp.csr_matrix(M, dtype=float)
    sigma = _checked_shift(default_shift(K, M) if sigma is None else sigma)
    if method == "auto":
        method = "eigsh" if K.shape[0] < AUTO_EIGSH_MAX_DOF else _fz.default_backend()
    info = {"method": method, "sigma": sigma}
    t0 = time.perf_counter()

    if method == "eigsh":
        lam, vecs = sla.eigsh(K, k=n, M=M, sigma=sigma, which="LM",
                              tol=0.0 if tol is None else tol, ncv=options.get("ncv"))
        t1 = time.perf_counter()
    elif method == "slepc":
        lam, vecs, sinfo = slepc_eigenpairs(K, M, n, sigma=sigma, tol=tol, log=_log.info,
                                            **options)
        info.update(sinfo)
        t1 = t0 + sinfo.get("seconds_setup", 0.0)
    elif method in ("cholmod", "splu", "scipy", "pardiso"):
        lam, vecs, t1 = _factorised_lanczos(K, M, n, method, sigma, tol, options.get("ncv"), t0)
    else:  # lobpcg
        lam, vecs = lobpcg_amg(K, M, n, 1e-9 if tol is None else tol, info, sigma, **options)
        t1 = info.pop("_t_setup")
    t2 = time.perf_counter()
    lam, vecs = _fix_output(lam, vecs, M)
    if return_info:
        rel, back = residual_norms(K, M, lam, vecs)
        info.update(relative=rel, backward=back, seconds_setup=t1 - t0, seconds_iterate=t2 - t1,
                    seconds=t2 - t0)
        return lam, vecs, info
    return lam, vecs


def _checked_shift(sigma) -> float:
    """``sigma`` as a float, < 0 (so that ``K - sigma M`` is positive definite)."""
    sigma = real_number(sigma, "sigma", "rad^2/s^2", error=ModalError)
    if sigma >= 0:
        raise ModalError(f"the shift sigma must be < 0 (K - sigma M positive definite), "
                         f"got {sigma}")
    return sigma


def _factorised_lanczos(K, M, n, method, sigma, tol, ncv, t0):
    """``(lam, vecs, t1)``: ARPACK shift-invert Lanczos with ``OPinv`` a ``method``
    factorisation of ``K - sigma M`` (``t1``: when the factorisation was done)."""
    N = K.shape[0]
    A = (K - sigma * M).tocsc()
    _log.info("modal extraction: %s factorisation of K - sigma M (%d unknowns), then "
              "ARPACK shift-invert Lanczos", method, N)
    if method in ("splu", "scipy"):
        solve = _splu_solver(A)
    elif method == "pardiso":
        try:
            factor = _fz.factorize(A, "pardiso")
            solve = factor.solve
            _log.info("  %s", factor.describe())
        except (NumericalError, ModalError) as exc:
            raise ModalError(str(exc)) from exc
    else:
        solve = _cholmod_solver(A).solve_A
    t1 = time.perf_counter()
    _log.info("  factorised in %.1f s", t1 - t0)
    op = _fz.shift_invert_operator(_fz.Factor(method, N, solve, t1 - t0), log=_log.info)
    if ncv is None and method == "scipy":
        ncv = min(N, max(2 * n + 1, n + 20))
    with _one_blas_thread():
        lam, vecs = sla.eigsh(K, k=n, M=M, sigma=sigma, which="LM", OPinv=op,
                              tol=0.0 if tol is None else tol, ncv=ncv)
    return lam, vecs, t1
