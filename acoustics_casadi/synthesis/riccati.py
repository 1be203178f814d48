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

__all__ = ["RiccatiResult", "RiccatiTest", "riccati_solutions", "gamma_feasible"]

#: Hamiltonian eigenvalues with ``|Re l| <= AXIS_TOL * ||H||_1`` count as on the imaginary axis.
AXIS_TOL = 1e-11
#: ``U11`` of the stable invariant subspace with a larger condition number: no Riccati solution.
U11_COND_MAX = 1e10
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
    margin : dict or None
        Continuous measures of the conditions, positive when they hold: ``"rho"``:
        ``-log(rho)`` (about linear in log gamma away from where X or Y stops existing);
        ``"X"``, ``"Y"``: ``ref / lam_ext`` (``lam_ext`` the eigenvalue of largest
        modulus, which passes through infinity where the solution stops being positive
        semidefinite, so this crosses zero there about linearly in gamma). None when X or Y does
        not exist. They guide the search.
    failed : str or None
        The condition that failed among ``"X"``, ``"Y"``, ``"rho"`` (None otherwise).
    cond_X, cond_Y : float
        Error scales of the two solutions (``cond(U11)^2 ||H|| / min |Re lam(H)|``: large when
        a Riccati solution is close to not existing).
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
    margin: dict | None = None
    failed: str | None = None


_TINY, _EPS = np.finfo(float).tiny, np.finfo(float).eps
_dgees, _dgesv, _dgesdd, _dsyevd, _dgeev = sla.get_lapack_funcs(
    ("gees", "gesv", "gesdd", "syevd", "geev"), (np.zeros((1, 1)),))


def _eigvalsh(S):
    """Ascending eigenvalues of the symmetric ``S`` by LAPACK dsyevd directly."""
    if not np.all(np.isfinite(S)):
        raise np.linalg.LinAlgError("eigenvalues of a matrix with non-finite entries")
    w, _, info = _dsyevd(S, compute_v=0, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK dsyevd: info = {info}")
    return w


def _spectral_radius(M):
    """``max |lam(M)|`` by LAPACK dgeev directly (no eigenvectors)."""
    if not np.all(np.isfinite(M)):
        raise np.linalg.LinAlgError("eigenvalues of a matrix with non-finite entries")
    wr, wi, _, _, info = _dgeev(M, compute_vl=0, compute_vr=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK dgeev: info = {info}")
    return float(np.max(np.hypot(wr, wi)))


def _solve(M, B):
    """``M^-1 B`` by LAPACK dgesv directly (M checked nonsingular by the caller)."""
    _, _, x, info = _dgesv(M, B)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK dgesv: info = {info}")
    return x


def _lhp(wr, wi):
    return wr < 0.0


def _ric(H):
    """``(X, err, why)``: stabilising solution ``X = U21 U11^-1`` of the Hamiltonian H and the
    relative error scale of its entries, ``cond(U11)^2 ||H|| / min |Re lam(H)|`` (the stable
    subspace's sensitivity to rounding grows as eigenvalues approach the imaginary axis)."""
    n = H.shape[0] // 2
    hn = float(np.abs(H).sum(axis=0).max())              # ||H||_1 (nan/inf propagate)
    if not np.isfinite(hn):
        return None, np.inf, "the Hamiltonian holds non-finite entries"
    hn = max(hn, _TINY)
    # ordered real Schur form by LAPACK dgees directly (stable eigenvalues first)
    T, sdim, wr, wi, U, _, info = _dgees(_lhp, H, sort_t=1)
    if info < 0:
        # internal assertion: the arguments are built here from a float array, no input reaches it
        raise ValueError(f"LAPACK dgees: illegal argument {-info}")
    sep = float(np.abs(wr).min())
    if info > 0 or sep <= AXIS_TOL * hn:
        return None, np.inf, "the Hamiltonian has eigenvalues on the imaginary axis"
    if sdim != n:
        return None, np.inf, "the Hamiltonian has no n-dimensional stable subspace"
    U11, U21 = U[:n, :n], U[n:, :n]
    _, sv, _, info = _dgesdd(U11, compute_uv=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK dgesdd: info = {info}")
    c = sv[0] / sv[-1] if sv[-1] > 0 else np.inf
    if not c < U11_COND_MAX:
        return None, c, "the stable subspace is not a graph (the Riccati solution does not exist)"
    X = _solve(U11.T, U21.T).T
    return 0.5 * (X + X.T), c * c * hn / sep, "ok"


def _inertia_ok(R, n_neg, n_pos):
    """``R`` symmetric with ``n_neg`` negative and ``n_pos`` positive eigenvalues (relative)."""
    ev = _eigvalsh(0.5 * (R + R.T)) if R.size else np.zeros(0)
    tol = 1e-12 * max(np.max(np.abs(ev)), _TINY) if ev.size else 0.0
    return int(np.sum(ev < -tol)) == n_neg and int(np.sum(ev > tol)) == n_pos


def _psd(ev, ref, err):
    """Eigenvalues ``ev`` of ``X`` all ``>= 0`` up to rounding: ``PSD_TOL`` relative to ``X``'s
    own size or, for ``X ~ 0``, to the plant's scale ``ref`` of that Riccati solution, plus the
    rounding error of ``U21 U11^-1`` (``eps err``, ``err`` from :func:`_ric`)."""
    tol = PSD_TOL * max(abs(ev[0]), abs(ev[-1]), 1e-3 * ref, _TINY) + 1e2 * _EPS * err
    return bool(ev[0] >= -tol)


class RiccatiTest:
    """The Riccati conditions of one plant at any gamma, with the gamma-free parts formed once.

    Zhou, Doyle & Glover, Sec. 17.1 (``D1. = [D11 D12]``, ``D.1 = [D11; D21]``,
    ``R = D1.^T D1. - diag(gamma^2 I, 0)``, ``R~ = D.1 D.1^T - diag(gamma^2 I, 0)``)::

        H = [[A, 0], [-C1^T C1, -A^T]] - [[B], [-C1^T D1.]] R^-1 [D1.^T C1, B^T],  X = Ric(H)
        J = [[A^T, 0], [-B1 B1^T, -A]] - [[C^T], [-B1 D.1^T]] R~^-1 [D.1 B1^T, C], Y = Ric(J)

    Parameters
    ----------
    blocks : sequence of ndarray
        ``(A, B1, B2, C1, C2, D11, D12, D21)`` (``D22`` does not enter).
    """

    def __init__(self, blocks):
        A, B1, B2, C1, C2, D11, D12, D21 = (np.asarray(b, dtype=float) for b in blocks)
        n = self.n = A.shape[0]
        self.nw, self.nu, self.nz, self.ny = B1.shape[1], B2.shape[1], C1.shape[0], C2.shape[0]
        B, C = np.hstack([B1, B2]), np.vstack([C1, C2])
        D1, Dd1 = np.hstack([D11, D12]), np.vstack([D11, D21])
        self.H0, self.J0 = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))
        self.H0[:n, :n], self.H0[n:, :n], self.H0[n:, n:] = A, -C1.T @ C1, -A.T
        self.J0[:n, :n], self.J0[n:, :n], self.J0[n:, n:] = A.T, -B1 @ B1.T, -A
        self.HL, self.HR = np.vstack([B, -C1.T @ D1]), np.hstack([D1.T @ C1, B.T])
        self.JL, self.JR = np.vstack([C.T, -B1 @ Dd1.T]), np.hstack([Dd1 @ B1.T, C])
        self.DD1, self.DD2 = D1.T @ D1, Dd1 @ Dd1.T
        # the inertia condition holds on (gamma_D, inf): cache the known ends
        self._inertia = [0.0, np.inf]           # fails at or below [0], holds from [1] on
        a = max(float(np.abs(A).sum(axis=0).max()) if n else 0.0, _TINY)    # 1-norms
        c1 = float(np.abs(C1).sum(axis=0).max()) if C1.size else 0.0
        b1 = float(np.abs(B1).sum(axis=0).max()) if B1.size else 0.0
        self.refs = (c1 ** 2 / a, b1 ** 2 / a)

    def hamiltonians(self, gamma):
        """``(H, J)`` at ``gamma``, or None when ``R`` or ``R~`` has the wrong inertia."""
        g2 = gamma * gamma
        R, Rt = self.DD1.copy(), self.DD2.copy()
        k, nw = R.shape[0] + 1, self.nw
        R.flat[:nw * k:k] -= g2
        k, nz = Rt.shape[0] + 1, self.nz
        Rt.flat[:nz * k:k] -= g2
        if gamma <= self._inertia[0]:
            return None
        if gamma < self._inertia[1]:
            if not (_inertia_ok(R, self.nw, self.nu) and _inertia_ok(Rt, self.nz, self.ny)):
                self._inertia[0] = max(self._inertia[0], gamma)
                return None
            self._inertia[1] = gamma
        return (self.H0 - self.HL @ _solve(R, self.HR), self.J0 - self.JL @ _solve(Rt, self.JR))

    def __call__(self, gamma, residuals=False) -> RiccatiResult:
        """The :class:`RiccatiResult` at ``gamma`` (residuals computed on request)."""
        n = self.n
        out = RiccatiResult()
        HJ = self.hamiltonians(gamma)
        if HJ is None:
            out.reason = ("gamma is below the high-frequency bound (R or R~ has the wrong "
                          "inertia: gamma <= the Parrott bound of D11, or D12 / D21 rank "
                          "deficient)")
            return out
        H, J = HJ
        X, out.cond_X, why = _ric(H)
        if X is None:
            out.reason = f"X: {why}"
            return out
        Y, out.cond_Y, why = _ric(J)
        out.X, out.Y = X, Y
        if Y is None:
            out.reason = f"Y: {why}"
            return out
        if residuals:
            out.res_X, out.res_Y = _residual(H, X), _residual(J, Y)
        psd = True
        out.margin = {}
        for name, ref, Z, c in (("X", self.refs[0], X, out.cond_X),
                                ("Y", self.refs[1], Y, out.cond_Y)):
            if n:
                ev = _eigvalsh(Z)
                ext = ev[0] if -ev[0] > ev[-1] else ev[-1]
                # ~ (gamma - gamma_X) near the gamma where the solution passes through infinity
                out.margin[name] = max(ref, _TINY) / ext if ext != 0 else np.inf
                if psd and not _psd(ev, ref, c):
                    psd = False
                    out.reason = f"{name} is not positive semidefinite"
                    out.failed = name
        if not psd:
            return out
        out.rho = _spectral_radius(X @ Y) / (gamma * gamma) if n else 0.0
        out.margin["rho"] = -np.log(out.rho) if out.rho > 0 else np.inf
        if not out.rho < 1.0:
            out.reason, out.failed = "rho(XY) >= gamma^2", "rho"
            return out
        out.feasible, out.reason = True, "ok"
        return out


def _residual(Hm, X):
    """Relative residual of ``H11^T X + X H11 + X H12 X - H21 = 0``."""
    n = X.shape[0]
    H11, H12, H21 = Hm[:n, :n], Hm[:n, n:], Hm[n:, :n]
    r = H11.T @ X + X @ H11 + X @ H12 @ X - H21
    den = (np.linalg.norm(H21) + 2 * np.linalg.norm(H11) * np.linalg.norm(X)
           + np.linalg.norm(H12) * np.linalg.norm(X) ** 2)
    return float(np.linalg.norm(r) / max(den, np.finfo(float).tiny))


def riccati_solutions(A, B1, B2, C1, C2, D11, D12, D21, gamma) -> RiccatiResult:
    """X and Y Riccati solutions of the general H-infinity problem at ``gamma``, with residuals.

    Parameters
    ----------
    A, B1, B2, C1, C2, D11, D12, D21 : ndarray
        Blocks of the generalized plant (``D22`` does not enter).
    gamma : float
        The level tested (> 0).

    Returns
    -------
    RiccatiResult
        See :class:`RiccatiTest`.
    """
    return RiccatiTest((A, B1, B2, C1, C2, D11, D12, D21))(gamma, residuals=True)


def gamma_feasible(blocks, gamma) -> tuple:
    """``(feasible, reason)``: does a controller with ``||T_zw|| < gamma`` exist?

    Parameters
    ----------
    blocks : sequence of ndarray or RiccatiTest
        ``(A, B1, B2, C1, C2, D11, D12, D21)`` of a (balanced) generalized plant, or its
        :class:`RiccatiTest` (formed once for many gammas).
    gamma : float
        The level tested.
    """
    try:
        test = blocks if isinstance(blocks, RiccatiTest) else RiccatiTest(blocks)
        r = test(gamma)
    except (np.linalg.LinAlgError, ValueError) as exc:
        return False, f"the Riccati test failed numerically ({exc})"
    return r.feasible, r.reason
