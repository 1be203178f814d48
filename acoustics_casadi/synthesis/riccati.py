"""Riccati solutions of the H-infinity problem and the gamma-feasibility test built on them.

The test of a gamma needs no controller: with the general formulas (``D11 != 0`` and
non-normalised ``D12, D21`` allowed) a controller achieving ``||T_zw|| < gamma`` exists if and only
if (Glover & Doyle 1988; the formulas in the form of Zhou, Doyle & Glover, *Robust and Optimal
Control*, Sec. 17.1)

1. ``gamma`` exceeds the high-frequency bound: ``R = D1.^T D1. - diag(gamma^2 I, 0)`` and
   ``R~ = D.1 D.1^T - diag(gamma^2 I, 0)`` have ``nw`` (``nz``) negative eigenvalues and ``nu``
   (``ny``) positive ones;
2. the Hamiltonians ``H`` and ``J`` have no eigenvalue on the imaginary axis and stabilising
   solutions ``X = Ric(H) >= 0``, ``Y = Ric(J) >= 0``;
3. ``rho(X Y) < gamma^2``.

Each condition is an eigenvalue problem of size ``2 n`` (two ordered real Schur forms and one
``n x n`` eigenvalue problem per gamma); tolerances are relative to the matrices' own norms, so
the test is meant for a balanced plant (:func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`
calls it on its scaled copy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["RiccatiResult", "riccati_solutions", "gamma_feasible"]

#: Hamiltonian eigenvalues with ``|Re l| <= AXIS_TOL * ||H||_1`` count as on the imaginary axis.
AXIS_TOL = 1e-11
#: ``U11`` of the stable invariant subspace with a larger condition number: no Riccati solution.
U11_COND_MAX = 1e12
#: Relative tolerance of the semidefiniteness tests ``X >= 0``, ``Y >= 0``.
PSD_TOL = 1e-9


@dataclass
class RiccatiResult:
    """The Riccati conditions at one gamma.

    Attributes
    ----------
    X, Y : ndarray or None
        Stabilising solutions (None when they do not exist).
    res_X, res_Y : float
        Relative residuals of the two Riccati equations (``inf`` when not solved).
    rho : float
        ``rho(X Y) / gamma^2`` (``inf`` when not solved).
    feasible : bool
        All three conditions hold.
    reason : str
        The first condition that fails ("ok" when feasible).
    cond_X, cond_Y : float
        Condition numbers of ``U11`` of the two stable invariant subspaces (how close the
        Riccati solutions are to not existing).
    """

    X: np.ndarray | None = None
    Y: np.ndarray | None = None
    res_X: float = np.inf
    res_Y: float = np.inf
    rho: float = np.inf
    feasible: bool = False
    reason: str = ""
    cond_X: float = np.inf
    cond_Y: float = np.inf

    def __getitem__(self, key):
        # dict-style access kept for callers written against the earlier dict result
        return getattr(self, key)


def _ric(H):
    """``(X, cond(U11), why)``: stabilising solution ``X = U21 U11^-1`` of the Hamiltonian H."""
    n = H.shape[0] // 2
    ev = np.linalg.eigvals(H)
    if not np.all(np.isfinite(ev)):
        return None, np.inf, "the Hamiltonian holds non-finite entries"
    if np.min(np.abs(ev.real)) <= AXIS_TOL * max(np.linalg.norm(H, 1), np.finfo(float).tiny):
        return None, np.inf, "the Hamiltonian has eigenvalues on the imaginary axis"
    T, U, sdim = sla.schur(H, output="real", sort="lhp")
    if sdim != n:
        return None, np.inf, "the Hamiltonian has no n-dimensional stable subspace"
    U11, U21 = U[:n, :n], U[n:, :n]
    c = np.linalg.cond(U11)
    if not c < U11_COND_MAX:
        return None, c, "the stable subspace is not a graph (the Riccati solution does not exist)"
    X = np.linalg.solve(U11.T, U21.T).T
    return 0.5 * (X + X.T), c, "ok"


def _inertia_ok(R, n_neg, n_pos):
    """``R`` symmetric with ``n_neg`` negative and ``n_pos`` positive eigenvalues (relative)."""
    ev = np.linalg.eigvalsh(0.5 * (R + R.T))
    tol = 1e-12 * max(np.max(np.abs(ev)), np.finfo(float).tiny) if ev.size else 0.0
    return int(np.sum(ev < -tol)) == n_neg and int(np.sum(ev > tol)) == n_pos


def _psd(X, ref):
    """``X >= 0`` up to ``PSD_TOL`` relative to ``X``'s own size or, for ``X ~ 0``, to the
    plant's scale ``ref`` of that Riccati solution."""
    ev = np.linalg.eigvalsh(X)
    return bool(ev[0] >= -PSD_TOL * max(np.max(np.abs(ev)), 1e-3 * ref, np.finfo(float).tiny))


def riccati_solutions(A, B1, B2, C1, C2, D11, D12, D21, gamma) -> RiccatiResult:
    """X and Y Riccati solutions of the general H-infinity problem at ``gamma``.

    Zhou, Doyle & Glover, Sec. 17.1 (``D1. = [D11 D12]``, ``D.1 = [D11; D21]``,
    ``R = D1.^T D1. - diag(gamma^2 I, 0)``, ``R~ = D.1 D.1^T - diag(gamma^2 I, 0)``)::

        H = [[A, 0], [-C1^T C1, -A^T]] - [[B], [-C1^T D1.]] R^-1 [D1.^T C1, B^T],  X = Ric(H)
        J = [[A^T, 0], [-B1 B1^T, -A]] - [[C^T], [-B1 D.1^T]] R~^-1 [D.1 B1^T, C], Y = Ric(J)

    Parameters
    ----------
    A, B1, B2, C1, C2, D11, D12, D21 : ndarray
        Blocks of the generalized plant (``D22`` does not enter).
    gamma : float
        The level tested (> 0).

    Returns
    -------
    RiccatiResult
    """
    n = A.shape[0]
    nw, nu, nz, ny = B1.shape[1], B2.shape[1], C1.shape[0], C2.shape[0]
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D1 = np.hstack([D11, D12])
    Dd1 = np.vstack([D11, D21])
    g2 = gamma * gamma
    R = D1.T @ D1 - sla.block_diag(g2 * np.eye(nw), np.zeros((nu, nu)))
    Rt = Dd1 @ Dd1.T - sla.block_diag(g2 * np.eye(nz), np.zeros((ny, ny)))
    out = RiccatiResult()
    if not (_inertia_ok(R, nw, nu) and _inertia_ok(Rt, nz, ny)):
        out.reason = ("gamma is below the high-frequency bound (R or R~ has the wrong inertia: "
                      "gamma <= the Parrott bound of D11, or D12 / D21 rank deficient)")
        return out
    Ri, Rti = np.linalg.inv(R), np.linalg.inv(Rt)
    H = (np.block([[A, np.zeros((n, n))], [-C1.T @ C1, -A.T]])
         - np.vstack([B, -C1.T @ D1]) @ Ri @ np.hstack([D1.T @ C1, B.T]))
    J = (np.block([[A.T, np.zeros((n, n))], [-B1 @ B1.T, -A]])
         - np.vstack([C.T, -B1 @ Dd1.T]) @ Rti @ np.hstack([Dd1 @ B1.T, C]))

    def residual(Hm, X):
        H11, H12, H21 = Hm[:n, :n], Hm[:n, n:], Hm[n:, :n]
        r = H11.T @ X + X @ H11 + X @ H12 @ X - H21
        den = (np.linalg.norm(H21) + 2 * np.linalg.norm(H11) * np.linalg.norm(X)
               + np.linalg.norm(H12) * np.linalg.norm(X) ** 2)
        return float(np.linalg.norm(r) / max(den, np.finfo(float).tiny))

    X, out.cond_X, why = _ric(H)
    if X is None:
        out.reason = f"X: {why}"
        return out
    Y, out.cond_Y, why = _ric(J)
    out.X, out.Y = X, Y
    if Y is None:
        out.reason = f"Y: {why}"
        return out
    out.res_X, out.res_Y = residual(H, X), residual(J, Y)
    tiny = np.finfo(float).tiny
    a = max(np.linalg.norm(A, 1), tiny)
    refs = (np.linalg.norm(C1, 1) ** 2 / a, np.linalg.norm(B1, 1) ** 2 / a)
    for name, ref, Z in (("X", refs[0], X), ("Y", refs[1], Y)):
        if n and not _psd(Z, ref):
            out.reason = f"{name} is not positive semidefinite"
            return out
    out.rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))) / g2) if n else 0.0
    if not out.rho < 1.0:
        out.reason = "rho(XY) >= gamma^2"
        return out
    out.feasible, out.reason = True, "ok"
    return out


def gamma_feasible(blocks, gamma) -> tuple:
    """``(feasible, reason)``: does a controller with ``||T_zw|| < gamma`` exist?

    Parameters
    ----------
    blocks : sequence of ndarray
        ``(A, B1, B2, C1, C2, D11, D12, D21)`` of a (balanced) generalized plant.
    gamma : float
        The level tested.
    """
    try:
        r = riccati_solutions(*blocks, gamma)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return False, f"the Riccati test failed numerically ({exc})"
    return r.feasible, r.reason
