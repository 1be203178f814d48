"""Total acoustic energy as a CasADi expression of the state, its weight R and the factor C_e.

Eq. 14 of the paper: ``E = rho/2 int |grad phi|^2 dV + rho/(2 c^2) int phi_t^2 dV``. In the FEM
state ``x = [phi; phi']`` this is ``E = x^T R x`` with ``R = blkdiag(rho/2 K, rho/2 M)``; in the
modal state of the project ``x = [Omega xi; xi']`` it is ``E = rho/2 (xi^T Omega^2 xi +
xi'^T xi') = rho/2 |x|^2``.

Here E is written once as a CasADi ``SX`` expression of the state (:func:`energy_expression`),
``R`` is half its Hessian computed by CasADi (:func:`energy_weight`), and ``C_e`` with
``C_e^T C_e = R`` comes from :func:`energy_factor` (symmetric eigendecomposition; copes with the
semidefinite R of a closed room, whose rigid mode carries no potential energy). For the FEM,
:func:`element_energy_factor` gives the exact sparse factor element by element,
``E = sum_e rho/2 V_e |grad phi_e|^2 + rho/(2 c^2) phi_e'^T M_e phi_e'``. Then Eq. 16 holds:
``||y_e||_2^2 = int E dt`` for ``y_e = C_e x``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

from acoustics_casadi.core.checks import positive
from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.plant.errors import PlantError

__all__ = [
    "energy_expression",
    "energy_weight",
    "energy_factor",
    "element_energy_factor",
    "DEFAULT_RANK_RTOL",
]

#: Eigenvalues of R below ``DEFAULT_RANK_RTOL * max eigenvalue`` are treated as zero.
DEFAULT_RANK_RTOL = 1e-10


def _to_dm(mat):
    """scipy.sparse or ndarray -> casadi.DM keeping the sparsity."""
    if sp.issparse(mat):
        csc = sp.csc_matrix(mat)
        csc.sort_indices()
        sparsity = ca.Sparsity(csc.shape[0], csc.shape[1], csc.indptr.tolist(), csc.indices.tolist())
        return ca.DM(sparsity, csc.data.tolist())
    return ca.DM(np.asarray(mat, dtype=float))


def energy_expression(model=None, *, K=None, M=None, rho=None):
    """The instantaneous total acoustic energy E(x) as a CasADi SX expression.

    Parameters
    ----------
    model : ModalModel or FEM-like, optional
        A :class:`ModalModel` (state ``x = [Omega xi; xi']``, 2n entries) or an object with
        sparse ``K``, ``M`` and ``rho`` (an ``AcousticFEM``; state ``x = [phi; phi']``).
    K, M : scipy.sparse or ndarray, optional
        Stiffness ``int grad N_i . grad N_j`` and mass ``(1/c^2) int N_i N_j`` when no model
        is given.
    rho : float, optional
        Density in kg/m^3 (taken from the model when one is given).

    Returns
    -------
    E : casadi.SX
        Scalar energy in J (J/m in 2-D).
    x : casadi.SX
        The state symbol E depends on.
    """
    if isinstance(model, ModalModel):
        n = model.n_modes
        x = ca.SX.sym("x", model.n_states)
        omega = ca.DM(model.omega)
        xi = x[:n] / omega                   # modal amplitudes
        xi_dot = x[n:2 * n]
        E = 0.5 * model.rho * (ca.sumsqr(omega * xi) + ca.sumsqr(xi_dot))
        if model.compliance is not None:     # the mean pressure's potential energy, rho/2 xi_0'^2
            E = E + 0.5 * model.rho * ca.sumsqr(x[2 * n:])
        return E, x
    if model is not None:
        K, M, rho = model.K, model.M, model.rho
    if K is None or M is None or rho is None:
        raise PlantError("energy_expression needs a ModalModel, an FEM with K, M, rho, "
                         "or K=..., M=..., rho=...")
    rho = positive(rho, "rho (density)", "kg/m^3", error=PlantError)
    ndof = K.shape[0]
    if K.shape != (ndof, ndof) or M.shape != (ndof, ndof):
        raise PlantError(f"K and M must be square and of equal size, got {K.shape}, {M.shape}")
    x = ca.SX.sym("x", 2 * ndof)
    phi, phi_dot = x[:ndof], x[ndof:]
    Kd, Md = _to_dm(K), _to_dm(M)
    E = 0.5 * rho * (ca.dot(phi, ca.mtimes(Kd, phi)) + ca.dot(phi_dot, ca.mtimes(Md, phi_dot)))
    return E, x


def energy_weight(E, x, sparse=None):
    """``R = 1/2 d^2E/dx^2`` by ``casadi.hessian`` (so that ``E = x^T R x`` for a quadratic E).

    Parameters
    ----------
    E, x : casadi.SX
        From :func:`energy_expression`.
    sparse : bool, optional
        Return ``scipy.sparse.csr_matrix`` (default when x has more than 400 entries) or a
        dense ndarray.
    """
    H, _ = ca.hessian(E, x)
    f = ca.Function("R", [x], [0.5 * H])
    R = f.call([ca.DM.zeros(x.shape)])[0]
    if sparse is None:
        sparse = x.numel() > 400
    if sparse:
        R = R.tocsc() if hasattr(R, "tocsc") else sp.csc_matrix(R.sparse())
        return sp.csr_matrix(R)
    return np.asarray(ca.densify(R).full())


def energy_factor(R, rtol=DEFAULT_RANK_RTOL, max_dense=6000):
    """``C_e`` with ``C_e^T C_e = R`` for a symmetric positive semidefinite R.

    A diagonal R (the modal state) gives ``C_e = diag(sqrt(R_ii))`` with zero rows removed, so
    channel k of y_e is state k scaled. Otherwise the symmetric eigendecomposition
    ``R = V diag(lam) V^T`` gives ``C_e = diag(sqrt(lam)) V^T`` over the eigenvalues
    ``lam > rtol * max(lam)``; the ones below are dropped (the rigid mode's null space of K).

    Parameters
    ----------
    R : (n, n) ndarray or scipy.sparse
        Energy weight.
    rtol : float
        Relative threshold for the eigenvalues kept (default 1e-10).
    max_dense : int
        Largest n decomposed densely; for bigger FEM weights use :func:`element_energy_factor`.

    Returns
    -------
    C_e : (r, n) ndarray
        ``r`` = numerical rank of R.

    Raises
    ------
    PlantError
        If R is not square, not symmetric, has an eigenvalue below ``-sqrt(rtol) * max`` (not
        semidefinite), or is too large for a dense decomposition.
    """
    n = R.shape[0]
    if R.ndim != 2 or R.shape != (n, n):
        raise PlantError(f"R must be square, got shape {R.shape}")
    if sp.issparse(R):
        if n > max_dense:
            raise PlantError(
                f"R is {n}x{n}: too large for a dense eigendecomposition; use "
                "energy.element_energy_factor(fem) for the exact sparse element factor")
        R = R.toarray()
    R = np.asarray(R, dtype=float)
    if not np.all(np.isfinite(R)):
        raise PlantError("R holds NaN or inf")
    scale = np.max(np.abs(R)) if R.size else 0.0
    if scale == 0.0:
        raise PlantError("R is zero: the energy does not depend on the state")
    if np.max(np.abs(R - R.T)) > 1e-12 * scale:
        raise PlantError("R is not symmetric; E(x) = x^T R x needs a symmetric R")
    off = R - np.diag(np.diag(R))
    if not np.any(off):
        d = np.diag(R)
        if np.any(d < -np.sqrt(rtol) * scale):
            raise PlantError(f"R has a negative diagonal entry {d.min():.3g}: not semidefinite")
        keep = d > rtol * scale
        return np.diag(np.sqrt(np.where(keep, d, 0.0)))[keep]
    lam, V = np.linalg.eigh(0.5 * (R + R.T))
    if lam[0] < -np.sqrt(rtol) * lam[-1]:
        raise PlantError(f"R has eigenvalue {lam[0]:.3g} < 0 (largest {lam[-1]:.3g}): the "
                         "energy weight must be positive semidefinite")
    keep = lam > rtol * lam[-1]
    return np.sqrt(lam[keep])[:, None] * V[:, keep].T


def element_energy_factor(fem):
    """Exact sparse ``C_e`` of the FEM state ``[phi; phi']`` built element by element (P1).

    For a linear simplex e with volume ``V_e`` and constant gradient matrix ``G_e`` (d x (d+1)),
    ``K_e = V_e G_e^T G_e`` and ``M_e = V_e / (c^2 (d+1)(d+2)) (I + 1 1^T)``, and
    ``(I + 1 1^T) = S^2`` with ``S = I + beta 1 1^T``, ``beta = (sqrt(d+2) - 1)/(d+1)``. The rows
    ``sqrt(rho V_e / 2) G_e`` (potential part) and ``sqrt(rho V_e / (2 c^2 (d+1)(d+2))) S``
    (kinetic part) stacked over all elements give ``C_e^T C_e = blkdiag(rho/2 K, rho/2 M)``
    exactly, sparse, with ``(2d+1) n_cells`` rows.

    Parameters
    ----------
    fem : AcousticFEM-like
        With ``mesh.points`` (n, d), ``mesh.cells`` (m, d+1), ``c`` and ``rho``.

    Returns
    -------
    scipy.sparse.csr_matrix
        ``((2d+1) m, 2 n)``.
    """
    pts = np.asarray(fem.mesh.points, dtype=float)
    cells = np.asarray(fem.mesh.cells, dtype=np.int64)
    n, d = pts.shape
    m = cells.shape[0]
    if cells.shape[1] != d + 1:
        raise PlantError(f"element_energy_factor needs linear simplices ({d + 1} nodes per "
                         f"cell in {d}-D), got {cells.shape[1]}")
    X = pts[cells]                               # (m, d+1, d)
    J = np.transpose(X[:, 1:, :] - X[:, :1, :], (0, 2, 1))   # (m, d, d): columns x_i - x_0
    detJ = np.linalg.det(J)
    vol = np.abs(detJ) / np.prod(np.arange(1, d + 1))
    dref = np.hstack([-np.ones((d, 1)), np.eye(d)])          # reference gradients (d, d+1)
    G = np.linalg.solve(np.transpose(J, (0, 2, 1)), np.broadcast_to(dref, (m, d, d + 1)))
    rho, c = float(fem.rho), float(fem.c)
    gk = np.sqrt(0.5 * rho * vol)[:, None, None] * G                       # (m, d, d+1)
    beta = (np.sqrt(d + 2.0) - 1.0) / (d + 1.0)
    S = np.eye(d + 1) + beta
    gm = np.sqrt(0.5 * rho * vol / (c * c * (d + 1) * (d + 2)))[:, None, None] * S  # (m, d+1, d+1)
    rows_k = np.arange(m * d).reshape(m, d, 1).repeat(d + 1, axis=2)
    cols_k = np.broadcast_to(cells[:, None, :], (m, d, d + 1))
    rows_m = m * d + np.arange(m * (d + 1)).reshape(m, d + 1, 1).repeat(d + 1, axis=2)
    cols_m = n + np.broadcast_to(cells[:, None, :], (m, d + 1, d + 1))
    data = np.concatenate([gk.ravel(), gm.ravel()])
    rows = np.concatenate([rows_k.ravel(), rows_m.ravel()])
    cols = np.concatenate([cols_k.ravel(), cols_m.ravel()])
    return sp.csr_matrix((data, (rows, cols)), shape=(m * (2 * d + 1), 2 * n))
