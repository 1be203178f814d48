"""H-infinity synthesis: own gamma bisection over single-gamma SLICOT SB10AD calls, with scaling.

Why not ``control.hinfsyn`` as is (python-control issues #152 and #367): it starts SLICOT's own
gamma search at 1e100 with no range or tolerance, does no scaling, checks no assumption, reports
failures as SLICOT codes, and on this project's plant it reported gamma ~ 1.01 for a controller
whose closed loop had an H-infinity norm ~ 6.9. Here:

1. the assumptions are checked first (:meth:`GeneralizedPlant.check_assumptions`);
2. the plant is scaled: time by ``omega0`` (``s = omega0 s~``, so ``A~ = A / omega0``,
   ``B~ = B / omega0``), states balanced (SLICOT TB01ID on the whole system matrix), control and
   measurement channels normalised; the controller is unscaled at the end
   (``A_k = omega0 A~_k``, ``B_k = omega0 B~_k diag(s_y)``, ``C_k = diag(s_u) C~_k``);
3. gamma is bracketed by cheap bounds: above by the norm with ``K = 0`` when the plant is stable
   (``||P11||``), below by the frequency-wise Parrott bound
   ``max_w max(||P12(jw)^perp* P11(jw)||, ||P11(jw) P21(jw)^perp||)`` at the plant's natural
   frequencies; then bisected (geometric) with single-gamma ``slycot.sb10ad(job=4)`` calls, a
   gamma being feasible when SB10AD returns a controller, the closed loop is stable and the
   Riccati conditions hold (``X >= 0, Y >= 0, rho(XY) < gamma^2``, own Hamiltonian solutions);
4. the central controller is computed at ``suboptimal * gamma_opt`` (better conditioned than at
   the optimum), the closed loop w -> z is formed in physical units and its H-infinity norm is
   measured independently (:func:`hinf_norm`, a Hamiltonian bisection in the style of
   Boyd-Balakrishnan / Bruinsma-Steinbuch, no SLICOT). That measured norm is ``.gamma``.

Sign convention: ``u = K y`` (positive feedback, SLICOT's convention), physical time, SI units.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg as sla
import slycot
from slycot.exceptions import SlycotArithmeticError, SlycotParameterError

from acoustics_casadi.synthesis.generalized import GeneralizedPlant
from acoustics_casadi.core.errors import NumericalError

__all__ = [
    "OMEGA0",
    "HinfError",
    "HinfInfeasibleError",
    "HinfSolverError",
    "HinfDesign",
    "hinf_synthesis",
    "hinfsyn_reference",
    "hinf_norm",
    "riccati_solutions",
    "closed_loop",
]

#: Default time scale of the synthesis, rad/s (the plant's modes lie at ~10^3 rad/s).
OMEGA0 = 2.0 * np.pi * 1000.0


class HinfError(NumericalError):
    """H-infinity synthesis failed."""


class HinfInfeasibleError(HinfError, ValueError):
    """No controller reaches the requested gamma; ``.best_gamma`` is the lowest feasible one found
    (or None)."""

    def __init__(self, msg, best_gamma=None):
        super().__init__(msg)
        self.best_gamma = best_gamma


class HinfSolverError(HinfError):
    """SLICOT failed for a structural or numerical reason (translated INFO code in the message)."""

    def __init__(self, msg, info=None):
        super().__init__(msg)
        self.info = info


# Plain-words translation of the SB10AD INFO codes, with the fix.
_SB10AD_INFO = {
    1: "P12 has a zero on the imaginary axis ([A - jwI, B2; C1, D12] loses column rank). "
       "Change W_a / W_s so that they have no zero on the imaginary axis.",
    2: "P21 has a zero on the imaginary axis ([A - jwI, B1; C2, D21] loses row rank): some "
       "undamped mode is not excited by w. Give every mode damping and keep B_w = I.",
    3: "D12 is not of full column rank: the control signal is not penalised at high frequency. "
       "Use an actuator weight W_a with non-zero high-frequency gain.",
    4: "D21 is not of full row rank: a measurement is noise-free. Add sensor noise w1 on every "
       "microphone.",
    5: "the SVD inside SLICOT did not converge: the plant is badly scaled or holds huge entries. "
       "Check the model's units; the synthesis scales time and states, check omega0.",
    6: "gamma is too small: the controller is not admissible.",
    7: "the X-Riccati equation could not be solved (gamma too small or numerical difficulties).",
    8: "the Y-Riccati equation could not be solved (gamma too small or numerical difficulties).",
    9: "the determinant of Im2 + Tu*D11HAT*Ty*D22 is zero (singular loop transformation).",
    10: "numerical problems estimating singular values of D11 blocks.",
    11: "I - D22*DK or I - DK*D22 is singular to working precision (the loop is not well posed).",
    12: "no stabilising controller was found at this gamma.",
}
_INFEASIBLE_INFO = {6, 7, 8, 12}


@dataclass
class HinfDesign:
    """Result of :func:`hinf_synthesis`.

    Attributes
    ----------
    controller : control.StateSpace
        ``u = K y``: input the measured pressure(s) (Pa), output the control source strength(s)
        (1/s); physical time.
    gamma : float
        Achieved closed-loop H-infinity norm from w to z, measured independently on the closed
        loop with the nominal generalized plant.
    gamma_opt : float
        Lowest feasible gamma of the bisection (within ``rtol``).
    gamma_design : float
        Gamma at which the central controller was computed (``suboptimal * gamma_opt``).
    order : int
        Controller order.
    closed_loop_poles : ndarray
        Poles of the closed loop (generalized plant with controller), rad/s.
    alpha : float or None
        The weighting factor of the generalized plant.
    closed_loop : control.StateSpace
        w -> z, physical units.
    rcond : ndarray
        SB10AD's reciprocal condition numbers at the design gamma.
    n_solver_calls : int
    timings : dict
        ``"solver"`` (time inside SB10AD), ``"riccati_check"`` (own Riccati feasibility tests),
        ``"achieved_norm"`` (closing the loop and measuring its norm), ``"total"`` (s).
    """

    controller: control.StateSpace
    gamma: float
    gamma_opt: float
    gamma_design: float
    order: int
    closed_loop_poles: np.ndarray
    alpha: float | None
    closed_loop: control.StateSpace
    rcond: np.ndarray
    n_solver_calls: int
    timings: dict = field(default_factory=dict)
    history: list = field(default_factory=list)


# --------------------------------------------------------------------------- norms
class _FreqResp:
    """Frequency responses ``C (jwI - A)^-1 B + D`` of one system at many frequencies.

    Diagonalises A once (``A = V diag(lam) V^-1``: O(n^3) once, then O(n (m + p)) per
    frequency); when V is ill-conditioned (near-defective A) it falls back to a Hessenberg form
    and batched solves.
    """

    def __init__(self, A, B, C, D, lam=None, V=None):
        self.A, self.B, self.C, self.D = A, B, C, D
        n = A.shape[0]
        self.n = n
        self.mode = "static" if n == 0 else "eig"
        if n:
            if V is None:
                lam, V = np.linalg.eig(A)
            # one LU of V gives V^-1 B and (LAPACK gecon, O(n^2)) the 1-norm condition number
            lu, piv = sla.lu_factor(V, check_finite=False)
            gecon = sla.get_lapack_funcs("gecon", (lu,))
            rcond, _ = gecon(lu, np.linalg.norm(V, 1), norm="1")
            if not rcond > 1e-8:
                self.mode = "hess"
                H, Q = sla.hessenberg(A, calc_q=True)
                self.H, self.Bh, self.Ch = H, Q.T @ B, C @ Q
            else:
                self.lam = lam
                self.CV = C @ V
                self.VB = sla.lu_solve((lu, piv), B.astype(V.dtype), check_finite=False)

    def __call__(self, omegas):
        w = np.atleast_1d(np.asarray(omegas, dtype=float))
        if self.mode == "static":
            return np.broadcast_to(self.D, (w.size,) + self.D.shape).astype(complex)
        if self.mode == "eig":
            p, m = self.D.shape
            out = np.empty((w.size, p, m), dtype=complex)
            # chunks of ~32 MB of (f, p, n) intermediates; one batched matmul per chunk
            chunk = max(1, int(2e6 // max(1, min(p, m) * self.n)))
            for i0 in range(0, w.size, chunk):
                r = 1.0 / (1j * w[i0:i0 + chunk, None] - self.lam[None, :])       # (f, n)
                f = r.shape[0]
                # one large GEMM per chunk ((f p) x n times n x m), not f small ones
                if p <= m:
                    X = (self.CV[None, :, :] * r[:, None, :]).reshape(f * p, self.n)
                    out[i0:i0 + f] = (X @ self.VB).reshape(f, p, m)
                else:
                    X = (r[:, :, None] * self.VB[None, :, :]).transpose(1, 0, 2)   # (n, f, m)
                    out[i0:i0 + f] = (self.CV @ X.reshape(self.n, f * m)).reshape(
                        p, f, m).transpose(1, 0, 2)
            if np.any(self.D):
                out += self.D
            return out
        n = self.n
        out = np.empty((w.size,) + self.D.shape, dtype=complex)
        chunk = max(1, int(2e7 // (16 * n * n)))
        eye = np.eye(n)
        for i0 in range(0, w.size, chunk):
            ww = w[i0:i0 + chunk]
            X = np.linalg.solve(1j * ww[:, None, None] * eye - self.H,
                                np.broadcast_to(self.Bh, (ww.size,) + self.Bh.shape))
            out[i0:i0 + chunk] = self.Ch @ X + self.D
        return out

    def sigma_max(self, omegas):
        return np.linalg.svd(self(omegas), compute_uv=False)[:, 0]


def _peak_sweep(fr, lam, rtol=1e-6, n_top=16, n_refine=2, n_grid=12, steps=4):
    """Lower bound of ``max_w sigma_max(G(jw))`` and its frequency from one eigendecomposition.

    Samples ``sigma_max`` at 0, at infinity (``||D||``), at the natural frequencies of the
    ``n_top`` poles with the largest modal peaks ``|c_k||b_k| / |Re lam_k|`` (all poles when there
    are fewer; damped frequencies ``|Im lam_k|``) and on a logarithmic grid of ``n_grid`` points;
    then refines the ``n_refine`` best samples together (vectorised): ``steps`` parabolic steps on
    ``1 / sigma^2`` (exactly a parabola in w for one dominant pole, ``|jw - lam|^2``) through
    three points ``c - d, c, c + d``, d from 1.5 half-power widths ``|Re lam|`` shrinking 8x per
    step (``1 + n_top + n_grid + 3 n_refine steps + n_refine`` = 55 frequency points by
    default; on the paper's designs, N = 7 and 30, alpha = 0.1, 0.5, 5, this matched the
    Hamiltonian value to 1e-12 relative, as did 24/3/24 at 1.7x the cost). The
    result is a sampled value of sigma_max, so it never exceeds the true norm.
    """
    w_inf = float(np.linalg.norm(fr.D, 2)) if fr.D.size else 0.0
    up = lam.imag >= 0
    lu = lam[up]
    if fr.mode == "eig" and lu.size > n_top:
        peak = (np.linalg.norm(fr.CV[:, up], axis=0) * np.linalg.norm(fr.VB[up], axis=1)
                / np.maximum(np.abs(lu.real), 1e-300))
        lu = lu[np.argsort(peak)[-n_top:]]
    om_p = np.abs(lu)
    wid = np.maximum(np.abs(lu.real), 1e-9 * np.maximum(om_p, 1e-300))   # half-power half-widths
    mags = np.abs(lam[np.abs(lam) > 0])
    grid = (np.geomspace(mags.min() / 10, mags.max() * 10, n_grid) if mags.size
            else np.zeros(0))
    om = np.concatenate([[0.0], np.abs(lu.imag), grid])
    hw = np.concatenate([[np.inf], wid, np.full(grid.size, np.inf)])
    sig = fr.sigma_max(om)
    k = int(np.argmax(sig))
    best, w_best = float(sig[k]), float(om[k])
    if w_inf > best:
        best, w_best = w_inf, np.inf
    # refine the best samples; h: a half-power width where known, else the local grid spacing
    order = np.argsort(sig)[::-1]
    starts, hs = [], []
    for j in order:
        if len(starts) == n_refine:
            break
        h = hw[j] if np.isfinite(hw[j]) else max(0.3 * om[j], 1e-12)
        if om[j] == 0.0 or any(abs(om[j] - s0) < 0.5 * h0 for s0, h0 in zip(starts, hs)):
            continue
        starts.append(om[j])
        hs.append(1.5 * h)
    if not starts:
        return best, w_best
    c = np.array(starts)
    d = np.array(hs)
    # near a resonance sigma^-2 is close to a parabola in w (|jw - lam|^2 for one dominant pole):
    # parabolic steps on 1 / sigma^2 through c - d, c, c + d, d shrinking 8x per step
    for _ in range(steps):
        ww = np.abs(np.concatenate([c - d, c, c + d]))
        ss = fr.sigma_max(ww).reshape(3, -1)
        k = int(np.argmax(ss))
        if ss.flat[k] > best:
            best, w_best = float(ss.flat[k]), float(ww[k])
        y = 1.0 / np.maximum(ss, 1e-300) ** 2
        den = y[0] - 2.0 * y[1] + y[2]
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(den > 0, 0.5 * d * (y[0] - y[2]) / den, 0.0)
        # no convex fit (not a peak): move to the best of the three samples
        best3 = np.argmax(ss, axis=0)
        step = np.where(den > 0, np.clip(step, -2 * d, 2 * d), (best3 - 1) * d)
        c = np.abs(c + step)
        d = np.maximum(d / 8.0, 1e-12 * np.maximum(c, 1e-300))
    sv = fr.sigma_max(c)
    if sv.max() > best:
        best, w_best = float(sv.max()), float(c[np.argmax(sv)])
    return best, w_best


def hinf_norm(A, B=None, C=None, D=None, rtol=1e-6, max_iter=40, return_peak=False,
              eig=None, method="hamiltonian"):
    """H-infinity norm of a stable continuous-time system.

    ``method="hamiltonian"`` (default): the two-step algorithm of Boyd & Balakrishnan (1990) /
    Bruinsma & Steinbuch (1990): a lower bound from a frequency sweep (:func:`_peak_sweep`: 0,
    infinity, the natural frequencies of the poles, local refinement); then, with
    ``g = (1 + 2 rtol) lb``, the imaginary eigenvalues ``j w_i`` of the Hamiltonian

        [[A + B R^-1 D^T C,        B R^-1 B^T            ],
         [-C^T (I + D R^-1 D^T) C, -(A + B R^-1 D^T C)^T]],   R = g^2 I - D^T D,

    are the frequencies where ``sigma_max = g``; sigma_max at their midpoints is the new lower
    bound. When the Hamiltonian has no imaginary eigenvalue, ``||G|| < g`` (certified).

    ``method="sweep"``: the sweep alone (one eigendecomposition of A, about a hundred frequency
    points, no Hamiltonian): a lower bound that, for the lightly damped loops of this project,
    equals the Hamiltonian value to ~1e-6 (tested against it); about 10x cheaper on a 366-state
    loop, since a Hamiltonian eigenvalue problem is 8x the size of ``eig(A)`` and the bisection
    needs several.

    Parameters
    ----------
    A, B, C, D : ndarray, or a control.StateSpace as the first argument
    rtol : float
        Relative accuracy of the result.
    eig : (lam, V), optional
        Eigen-decomposition of A if already known.
    method : {"hamiltonian", "sweep"}

    Returns
    -------
    float
        The norm (``inf`` if A is not stable); with ``return_peak``, also the peak frequency.
    """
    if method not in ("hamiltonian", "sweep"):
        raise ValueError(f"method must be 'hamiltonian' or 'sweep', got {method!r}")
    if isinstance(A, control.StateSpace):
        A, B, C, D = A.A, A.B, A.C, A.D
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    n = A.shape[0] if A.size else 0
    if eig is None:
        lam, V = np.linalg.eig(A) if n else (np.array([]), None)
    else:
        lam, V = eig
    if n and np.max(lam.real) >= 0:
        return (np.inf, np.nan) if return_peak else np.inf
    fr = _FreqResp(A, B, C, D, lam, V)
    if n == 0:
        lb = float(np.linalg.norm(D, 2)) if D.size else 0.0
        return (lb, np.inf) if return_peak else lb
    lb, w_peak = _peak_sweep(fr, lam, rtol=rtol)
    if lb == 0.0:
        return (0.0, 0.0) if return_peak else 0.0
    if method == "sweep":
        return (lb, w_peak) if return_peak else lb
    m, p = B.shape[1], C.shape[0]
    for _ in range(max_iter):
        g = (1.0 + 2.0 * rtol) * lb
        R = g * g * np.eye(m) - D.T @ D
        Ri = np.linalg.inv(R)
        Ah = A + B @ Ri @ D.T @ C
        Ham = np.block([[Ah, B @ Ri @ B.T],
                        [-C.T @ (np.eye(p) + D @ Ri @ D.T) @ C, -Ah.T]])
        ev = np.linalg.eigvals(Ham)
        scale = max(1.0, np.max(np.abs(ev)))
        im = ev[(np.abs(ev.real) < 1e-8 * scale) & (ev.imag >= 0)].imag
        if im.size == 0:
            break
        im = np.unique(np.round(im / (1e-12 * scale)) * (1e-12 * scale))
        if im.size == 1:
            mids = im
        else:
            mids = 0.5 * (im[:-1] + im[1:])
        s = fr.sigma_max(mids)
        j = int(np.argmax(s))
        if s[j] <= lb * (1.0 + rtol):
            break
        lb, w_peak = s[j], mids[j]
    return (lb, w_peak) if return_peak else lb


# ------------------------------------------------------------------------- Riccati
def _ric(H):
    """Stabilising solution X = U21 U11^-1 of the Hamiltonian H (ordered real Schur form)."""
    n = H.shape[0] // 2
    T, U, sdim = sla.schur(H, output="real", sort="lhp")
    if sdim != n:
        return None
    U11, U21 = U[:n, :n], U[n:, :n]
    if np.linalg.cond(U11) > 1e12:
        return None
    X = np.linalg.solve(U11.T, U21.T).T
    return 0.5 * (X + X.T)


def riccati_solutions(A, B1, B2, C1, C2, D11, D12, D21, gamma):
    """X and Y Riccati solutions of the general H-infinity problem at ``gamma``.

    Zhou, Doyle & Glover, *Robust and Optimal Control* (1996), Sec. 17.1 (general formulas with
    ``D1. = [D11 D12]``, ``D.1 = [D11; D21]``, ``R = D1.^T D1. - diag(gamma^2 I, 0)``,
    ``R~ = D.1 D.1^T - diag(gamma^2 I, 0)``)::

        H = [[A, 0], [-C1^T C1, -A^T]] - [[B], [-C1^T D1.]] R^-1 [D1.^T C1, B^T],  X = Ric(H)
        J = [[A^T, 0], [-B1 B1^T, -A]] - [[C^T], [-B1 D.1^T]] R~^-1 [D.1 B1^T, C], Y = Ric(J)

    Returns
    -------
    dict
        ``X, Y`` (None if the Hamiltonian has imaginary-axis eigenvalues or no stable graph
        subspace), ``res_X, res_Y`` (relative residuals of the Riccati equations
        ``H11^T X + X H11 + X H12 X - H21 = 0``), ``feasible`` (X >= 0, Y >= 0,
        rho(XY) < gamma^2), ``rho`` = rho(XY) / gamma^2.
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
    out = {"X": None, "Y": None, "res_X": np.inf, "res_Y": np.inf, "feasible": False,
           "rho": np.inf}
    try:
        Ri, Rti = np.linalg.inv(R), np.linalg.inv(Rt)
    except np.linalg.LinAlgError:
        return out
    H = (np.block([[A, np.zeros((n, n))], [-C1.T @ C1, -A.T]])
         - np.vstack([B, -C1.T @ D1]) @ Ri @ np.hstack([D1.T @ C1, B.T]))
    J = (np.block([[A.T, np.zeros((n, n))], [-B1 @ B1.T, -A]])
         - np.vstack([C.T, -B1 @ Dd1.T]) @ Rti @ np.hstack([Dd1 @ B1.T, C]))

    def residual(Hm, X):
        H11, H12, H21 = Hm[:n, :n], Hm[:n, n:], Hm[n:, :n]
        r = H11.T @ X + X @ H11 + X @ H12 @ X - H21
        den = (np.linalg.norm(H21) + 2 * np.linalg.norm(H11) * np.linalg.norm(X)
               + np.linalg.norm(H12) * np.linalg.norm(X) ** 2)
        return np.linalg.norm(r) / max(den, np.finfo(float).tiny)

    X, Y = _ric(H), _ric(J)
    out["X"], out["Y"] = X, Y
    if X is None or Y is None:
        return out
    out["res_X"], out["res_Y"] = residual(H, X), residual(J, Y)
    ex, ey = np.linalg.eigvalsh(X), np.linalg.eigvalsh(Y)
    tolx = 1e-9 * max(1.0, ex[-1])
    toly = 1e-9 * max(1.0, ey[-1])
    rho = np.max(np.abs(np.linalg.eigvals(X @ Y))) / g2
    out["rho"] = rho
    out["feasible"] = bool(ex[0] >= -tolx and ey[0] >= -toly and rho < 1.0)
    return out


# ------------------------------------------------------------------------ scaling
@dataclass
class _Scaled:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    omega0: float
    su: np.ndarray
    sy: np.ndarray
    nw: int
    nz: int
    _eig: tuple | None = None

    def eig(self):
        """Eigendecomposition ``(lam, V)`` of the scaled A, computed once."""
        if self._eig is None:
            self._eig = (np.linalg.eig(self.A) if self.A.size
                         else (np.zeros(0, complex), np.zeros((0, 0), complex)))
        return self._eig

    def blocks(self):
        nw, nz = self.nw, self.nz
        B, C, D = self.B, self.C, self.D
        return (self.A, B[:, :nw], B[:, nw:], C[:nz], C[nz:], D[:nz, :nw], D[:nz, nw:],
                D[nz:, :nw])


def _scale(gp: GeneralizedPlant, omega0: float) -> _Scaled:
    nw, nz = gp.nw, gp.nz
    A = gp.A / omega0
    B = gp.B / omega0
    C = gp.C.copy()
    D = gp.D.copy()
    n = A.shape[0]
    if n:
        _, A, B, C, _ = slycot.tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(), B.copy(),
                                       C.copy(), job="A")
    # normalise control columns [B2; D12] and measurement rows [C2, D21]
    su = 1.0 / np.maximum(np.linalg.norm(np.vstack([B[:, nw:], D[:nz, nw:]]), axis=0), 1e-300)
    sy = 1.0 / np.maximum(np.linalg.norm(np.hstack([C[nz:], D[nz:, :nw]]), axis=1), 1e-300)
    B = B.copy()
    B[:, nw:] *= su
    D = D.copy()
    D[:, nw:] *= su
    C = C.copy()
    C[nz:] *= sy[:, None]
    D[nz:] *= sy[:, None]
    return _Scaled(A, B, C, D, omega0, su, sy, nw, nz)


def _parrott_lower_bound(sc: _Scaled, n_extra=16, n_top=16):
    """Frequency-wise lower bound on gamma_opt (Parrott's theorem, no causality/stability).

    Sampled at the natural frequencies of the ``n_top`` poles with the largest modal peaks of
    P11 and on a logarithmic grid of ``n_extra`` points, from the plant's one
    eigendecomposition (:meth:`_Scaled.eig`, shared with the K = 0 upper bound).
    """
    A, B1, B2, C1, C2, D11, D12, D21 = sc.blocks()
    lam, V = sc.eig()
    wmax = max(1e-3, 2 * np.max(np.abs(lam))) if lam.size else 1.0
    wmin = max(1e-6, np.min(np.abs(lam)) / 10) if lam.size else 1e-3
    Dall = np.block([[D11, D12], [D21, np.zeros((C2.shape[0], B2.shape[1]))]])
    nw, nz = B1.shape[1], C1.shape[0]
    fr = _FreqResp(A, np.hstack([B1, B2]), np.vstack([C1, C2]), Dall, lam, V)
    up = lam.imag >= 0
    lu = lam[up]
    if n_top is not None and fr.mode == "eig" and lu.size > n_top:
        # the bound peaks at lightly damped modes of P11: the n_top largest modal peaks
        peak = (np.linalg.norm(fr.CV[:nz, up], axis=0) * np.linalg.norm(fr.VB[up, :nw], axis=1)
                / np.maximum(np.abs(lu.real), 1e-300))
        lu = lu[np.argsort(peak)[-n_top:]]
    om = np.unique(np.concatenate([np.abs(lu), np.geomspace(wmin, wmax, n_extra)]))
    best = 0.0
    for i0 in range(0, om.size, 512):
        w = om[i0:i0 + 512]
        G = fr(w)
        P11, P12, P21 = G[:, :nz, :nw], G[:, :nz, nw:], G[:, nz:, :nw]
        # projections on the orthogonal complements of range(P12) and of the row space of P21
        # (rank-nu and rank-ny updates of P11: no nz x nz projector is formed)
        P12h = np.conj(np.transpose(P12, (0, 2, 1)))
        M1 = P11 - P12 @ np.linalg.solve(P12h @ P12, P12h @ P11)
        b1 = np.linalg.svd(M1, compute_uv=False)[:, 0]
        P21h = np.conj(np.transpose(P21, (0, 2, 1)))
        M2 = P11 - np.conj(np.transpose(np.linalg.solve(
            P21 @ P21h, P21 @ np.conj(np.transpose(P11, (0, 2, 1)))), (0, 2, 1))) @ P21
        b2 = np.linalg.svd(M2, compute_uv=False)[:, 0]
        best = max(best, float(np.max(np.maximum(b1, b2))))
    return best


# ------------------------------------------------------------------------ solver
class _Solver:
    def __init__(self, sc: _Scaled, nmeas, ncon, verify="norm"):
        self.sc = sc
        self.nmeas, self.ncon = nmeas, ncon
        self.calls = 0
        self.t_solver = 0.0
        self.verify = verify
        self.t_riccati = 0.0
        self.t_check = 0.0
        self.use_sb10fd = False
        self.history = []

    def _sb10fd(self, gamma):
        """SB10FD at ``gamma``, returned in SB10AD's layout ``(gamma, Ak, Bk, Ck, Dk, Ac, Bc, Cc,
        Dc, rcond)`` with the closed loop formed here (lower LFT of the scaled plant)."""
        from types import SimpleNamespace

        sc = self.sc
        n, m, p = sc.A.shape[0], sc.B.shape[1], sc.C.shape[0]
        Ak, Bk, Ck, Dk, rcond = slycot.sb10fd(n, m, p, self.ncon, self.nmeas, gamma, sc.A, sc.B,
                                              sc.C, sc.D)
        A, B1, B2, C1, C2, D11, D12, D21 = sc.blocks()
        D22 = sc.D[sc.nz:, sc.nw:]
        g = SimpleNamespace(A=A, B1=B1, B2=B2, C1=C1, C2=C2, D11=D11, D12=D12, D21=D21, D22=D22,
                            nx=A.shape[0], nw=B1.shape[1], nu=B2.shape[1], nz=C1.shape[0],
                            ny=C2.shape[0])
        cl = closed_loop(g, control.ss(Ak, Bk, Ck, Dk) if Ak.size else Dk)
        return (gamma, Ak, Bk, Ck, Dk, np.asarray(cl.A), np.asarray(cl.B), np.asarray(cl.C),
                np.asarray(cl.D), np.asarray(rcond))

    def __call__(self, gamma, check=None):
        """(feasible, output tuple or None, reason).

        ``check``: ``"riccati"`` (the Riccati conditions, which with SB10AD's success also imply
        a stabilising central controller), ``"norm"`` (the central controller's closed loop is
        stable and its measured norm is below gamma: feasibility by definition), ``"stability"``
        (closed-loop poles only) or ``"none"`` (the caller checks the closed loop itself);
        default: ``self.verify``.
        """
        sc = self.sc
        if check is None:
            check = self.verify
        n, m, p = sc.A.shape[0], sc.B.shape[1], sc.C.shape[0]
        self.calls += 1
        t0 = time.perf_counter()
        try:
            if self.use_sb10fd:
                out = self._sb10fd(gamma)
            else:
                out = slycot.sb10ad(n, m, p, self.ncon, self.nmeas, gamma, sc.A, sc.B, sc.C,
                                    sc.D, job=4)
        except SlycotArithmeticError as e:
            self.t_solver += time.perf_counter() - t0
            info = getattr(e, "info", None)
            if info == 6 and not self.use_sb10fd and not np.any(sc.blocks()[5]):
                # SB10AD reports "gamma too small" at every gamma for some plants with more
                # measurements than controls (measured: 1 loudspeaker, 2 microphones), which
                # with D11 = 0 cannot be true: use SB10FD (same formulas, fixed gamma)
                self.use_sb10fd = True
                self.calls -= 1
                return self(gamma, check)
            if info in _INFEASIBLE_INFO:
                self.history.append((gamma, False, f"SB10AD info={info}"))
                return False, None, _SB10AD_INFO[info]
            raise HinfSolverError(
                f"SLICOT SB10AD failed at gamma = {gamma:.6g} with INFO = {info}: "
                f"{_SB10AD_INFO.get(info, str(e))}", info=info) from None
        except SlycotParameterError as e:
            self.t_solver += time.perf_counter() - t0
            raise HinfSolverError(f"SLICOT SB10AD rejected its arguments: {e}") from None
        self.t_solver += time.perf_counter() - t0
        if check == "riccati":
            t0 = time.perf_counter()
            r = riccati_solutions(*sc.blocks(), gamma)
            self.t_riccati += time.perf_counter() - t0
            if not r["feasible"]:
                self.history.append((gamma, False, "Riccati conditions fail"))
                return False, None, ("the Riccati conditions X >= 0, Y >= 0, rho(XY) < gamma^2 "
                                     "fail")
        elif check == "norm":
            # SB10AD's own closed loop (scaled time and signals: the same norm): a gamma is
            # feasible when the central controller stabilises and achieves less than gamma
            t0 = time.perf_counter()
            Ac, Bc, Cc, Dc = out[5], out[6], out[7], out[8]
            lam, V = np.linalg.eig(Ac)
            if Ac.size and np.max(lam.real) >= 0:
                self.t_check += time.perf_counter() - t0
                self.history.append((gamma, False, "closed loop unstable"))
                return False, None, "the closed loop of the central controller is unstable"
            g = hinf_norm(Ac, Bc, Cc, Dc, eig=(lam, V), method="sweep")
            self.t_check += time.perf_counter() - t0
            if not g < gamma:
                self.history.append((gamma, False, f"achieves {g:.6g} > gamma"))
                return False, None, (f"the central controller achieves {g:.6g} > gamma = "
                                     f"{gamma:.6g}")
        elif check == "stability":
            Ac = out[5]
            if Ac.size and np.max(np.linalg.eigvals(Ac).real) >= 0:
                self.history.append((gamma, False, "closed loop unstable"))
                return False, None, "the closed loop of the central controller is unstable"
        self.history.append((gamma, True, "ok" if check != "none" else "unchecked"))
        return True, out, "ok"


def closed_loop(gp: GeneralizedPlant, K: control.StateSpace) -> control.StateSpace:
    """Closed loop w -> z of the generalized plant with ``u = K y`` (lower LFT), physical units."""
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (K.A, K.B, K.C, K.D))
    if np.any(gp.D22):
        Mi = np.linalg.inv(np.eye(gp.ny) - gp.D22 @ Dk)
    else:
        Mi = np.eye(gp.ny)
    # y = C2 x + D21 w + D22 u ; u = Ck xk + Dk y
    # (I - D22 Dk) y = C2 x + D22 Ck xk + D21 w
    Cy = Mi @ np.hstack([gp.C2, gp.D22 @ Ck])
    Dy = Mi @ gp.D21
    Cu = np.hstack([np.zeros((gp.nu, gp.nx)), Ck]) + Dk @ Cy
    Du = Dk @ Dy
    nk = Ak.shape[0]
    Acl = np.block([[gp.A, np.zeros((gp.nx, nk))], [np.zeros((nk, gp.nx)), Ak]])
    Acl = Acl + np.vstack([gp.B2, np.zeros((nk, gp.nu))]) @ Cu
    Acl = Acl + np.vstack([np.zeros((gp.nx, gp.ny)), Bk]) @ Cy
    Bcl = np.vstack([gp.B1, np.zeros((nk, gp.nw))]) + np.vstack(
        [gp.B2, np.zeros((nk, gp.nu))]) @ Du + np.vstack([np.zeros((gp.nx, gp.ny)), Bk]) @ Dy
    Ccl = np.hstack([gp.C1, np.zeros((gp.nz, nk))]) + gp.D12 @ Cu
    Dcl = gp.D11 + gp.D12 @ Du
    return control.ss(Acl, Bcl, Ccl, Dcl)


def _unscale_controller(out, sc: _Scaled, gp: GeneralizedPlant):
    Ak, Bk, Ck, Dk = out[1], out[2], out[3], out[4]
    w0 = sc.omega0
    Ak = w0 * Ak
    Bk = w0 * Bk * sc.sy[None, :]
    Ck = sc.su[:, None] * Ck
    Dk = sc.su[:, None] * Dk * sc.sy[None, :]
    inputs = gp.info.get("sensors") or [f"y{k}" for k in range(gp.ny)]
    outputs = gp.info.get("controls") or [f"u{k}" for k in range(gp.nu)]
    return control.ss(Ak, Bk, Ck, Dk, inputs=list(inputs), outputs=list(outputs),
                      states=[f"xk{k}" for k in range(Ak.shape[0])], name="K_hinf")


def _bisect(solver, sc, gp, gamma_range, rtol, suboptimal, max_iter):
    """Geometric bisection on gamma; returns (gamma_opt, gamma_design, SB10AD output)."""
    hi_trusted = False                       # hi known feasible without a solver call
    if gamma_range is not None:
        lo, hi = (float(v) for v in gamma_range)
        if not (0 <= lo < hi and np.isfinite(hi)):
            raise ValueError(f"gamma_range must be (lo, hi) with 0 <= lo < hi, got {gamma_range}")
    else:
        lo, hi = _parrott_lower_bound(sc), None
    out_best, g_best = None, None
    # the frequency-wise lower bound is often tight: try just above it first
    if lo > 0 and (hi is None or lo * (1.0 + rtol) < hi):
        g = lo * (1.0 + rtol)
        ok, out, _ = solver(g)
        if ok:
            return _finish(solver, g, out, suboptimal)
        lo = g
    if hi is None:
        A, B1, _, C1, _, D11, _, _ = sc.blocks()
        lam_a, V_a = sc.eig()
        if lam_a.size and np.max(lam_a.real) < 0:
            # K = 0 is a stabilising controller: ||P11|| bounds gamma_opt from above
            hi = max(1.01 * hinf_norm(A, B1, C1, D11, rtol=1e-3, eig=(lam_a, V_a)), 1.5 * lo,
                     1e-12)
            hi_trusted = True
        else:
            hi = max(10.0 * lo, 1.0)
    if out_best is None and not hi_trusted:
        ok, out, why = solver(hi)
        n_up = 0
        top = hi
        while not ok:
            n_up += 1
            if n_up > 30:
                raise HinfInfeasibleError(
                    f"no feasible gamma found up to {hi:.6g}: {why} Lower alpha, weaken W_s or "
                    "strengthen W_a, or check that the control source couples to the modes.")
            lo, hi = hi, hi * 4.0
            ok, out, why = solver(hi)
        if gamma_range is not None and n_up:
            raise HinfInfeasibleError(
                f"no controller reaches gamma <= {top:.6g} (the top of gamma_range); the lowest "
                f"feasible gamma found searching upward is <= {hi:.6g}. Widen gamma_range, or "
                "lower alpha / relax the weights.", best_gamma=hi)
        out_best, g_best = out, hi
    lo = max(lo, 1e-300)
    it = 0
    while hi / lo > 1.0 + rtol and it < max_iter:
        it += 1
        g = np.sqrt(lo * hi)
        ok, out, _ = solver(g)
        if ok:
            hi, out_best, g_best = g, out, g
        else:
            lo = g
    if out_best is None:                     # trusted hi never tested: get its controller
        ok, out, why = solver(hi)
        if not ok:
            raise HinfSolverError(f"SB10AD fails at gamma = {hi:.6g} although K = 0 reaches it: "
                                  f"{why} The plant is probably badly scaled; check omega0.")
        out_best, g_best = out, hi
    return _finish(solver, g_best, out_best, suboptimal)


def _finish(solver, g_opt, out_opt, suboptimal):
    """Central controller at suboptimal * gamma_opt.

    Returns ``(gamma_opt, gamma_design, output, fallback)``: feasibility is monotone in gamma, so
    the call at ``suboptimal * gamma_opt`` needs no Riccati test (its closed loop is checked by
    the caller, which falls back to ``fallback = (gamma_opt, output at gamma_opt)``).
    """
    if suboptimal > 1.0:
        gamma_d = suboptimal * g_opt
        ok, out, _ = solver(gamma_d, check="none")
        if ok:
            return g_opt, gamma_d, out, (g_opt, out_opt)
    return g_opt, g_opt, out_opt, None


def hinf_synthesis(gp: GeneralizedPlant, gamma_range=None, rtol=1e-3, suboptimal=1.05, *,
                   gamma=None, gamma_max=None, omega0=OMEGA0, max_iter=60,
                   verify_riccati=True, check_assumptions=True, norm_rtol=1e-5,
                   norm_method="sweep", verify="norm") -> HinfDesign:
    """H-infinity controller for a generalized plant, with the achieved norm measured.

    Parameters
    ----------
    gp : GeneralizedPlant
        From :func:`acoustics_casadi.synthesis.generalized.generalized_plant` or
        :meth:`GeneralizedPlant.from_statespace`.
    gamma_range : (float, float), optional
        Bracket ``(lo, hi)`` for the bisection. Default: cheap bounds (Parrott below; the K = 0
        norm above when the plant is stable, else a doubling search).
    rtol : float
        Relative tolerance of the bisection on gamma (default 1e-3).
    suboptimal : float
        Design the central controller at ``suboptimal * gamma_opt`` (>= 1; default 1.05).
    gamma : float, optional
        Skip the bisection and design at this gamma (error if infeasible).
    gamma_max : float, optional
        Raise :class:`HinfInfeasibleError` when the achieved norm exceeds it (e.g. 1.0 for the
        paper's robust-performance reading of Eq. 10).
    omega0 : float
        Time scale in rad/s (default 2 pi 1000).
    verify_riccati : bool
        False: accept a gamma on SB10AD's success and a stable closed loop alone (not a
        feasibility test: SB10AD with job=4 returns a controller for gamma below the optimum
        without complaint; measured: at half the optimal gamma on the paper plant it returned a
        controller achieving 6x that gamma). True (default): use ``verify``.
    verify : {"norm", "riccati"}
        The feasibility test at every bisection step besides SB10AD's success. ``"norm"``
        (default): the central controller's closed loop (SB10AD's own) is stable and its norm,
        measured by the sweep of :func:`hinf_norm`, is below gamma -- feasibility by
        definition, one eigendecomposition of the closed loop. ``"riccati"``: the Riccati
        conditions ``X >= 0, Y >= 0, rho(XY) < gamma^2`` (own Hamiltonian solutions,
        :func:`riccati_solutions`; two ordered Schur forms, ~3x the cost). If the final design
        still achieves more than its gamma, the search is redone with ``"riccati"``.
        The call at ``suboptimal * gamma_opt`` is not tested (feasibility is monotone in
        gamma); its closed loop is measured and it falls back to the controller at gamma_opt.
    check_assumptions : bool
        Run :meth:`GeneralizedPlant.check_assumptions` first.
    norm_rtol : float
        Relative accuracy of the independent closed-loop norm.
    norm_method : {"sweep", "hamiltonian"}
        How the achieved norm is measured (:func:`hinf_norm`): ``"sweep"`` (default) from the
        closed loop's one eigendecomposition, a frequency sweep through its resonances with local
        refinement (a lower bound, within 1e-5 of the certified value on the paper's designs,
        tested); ``"hamiltonian"``: certified by Hamiltonian bisection (several eigenvalue
        problems of twice the closed loop's size, ~10x the cost at 30 modes).

    Returns
    -------
    HinfDesign

    Raises
    ------
    AssumptionError, HinfInfeasibleError, HinfSolverError
    """
    t_start = time.perf_counter()
    if not (np.isfinite(rtol) and 0 < rtol < 0.5):
        raise ValueError(f"rtol must be in (0, 0.5), got {rtol}")
    if not (np.isfinite(suboptimal) and suboptimal >= 1.0):
        raise ValueError(f"suboptimal must be >= 1 (a factor on gamma_opt), got {suboptimal}")
    if not (np.isfinite(omega0) and omega0 > 0):
        raise ValueError(f"omega0 must be > 0 rad/s, got {omega0}")
    if verify not in ("norm", "riccati", "stability"):
        raise ValueError(f"verify must be 'norm', 'riccati' or 'stability', got {verify!r}")
    if not verify_riccati:
        verify = "stability"
    sc = _scale(gp, omega0)
    if check_assumptions:
        # the scaled A is similar to A / omega0: its one eigendecomposition (shared with the
        # gamma bounds) gives the eigenvalues of A for the checks
        gp.check_assumptions(eigenvalues=omega0 * sc.eig()[0])
    solver = _Solver(sc, gp.ny, gp.nu, verify=verify)

    def design():
        if gamma is not None:
            ok, out, why = solver(float(gamma))
            if not ok:
                raise HinfInfeasibleError(
                    f"gamma = {gamma:.6g} is infeasible: {why} Call hinf_synthesis without "
                    "gamma= to find the lowest feasible gamma, or lower alpha / relax the "
                    "weights.")
            return float(gamma), float(gamma), out, None
        return _bisect(solver, sc, gp, gamma_range, rtol, suboptimal, max_iter)

    t_norm = 0.0

    def evaluate(gamma_d, out):
        nonlocal t_norm
        t0 = time.perf_counter()
        K = _unscale_controller(out, sc, gp)
        cl = closed_loop(gp, K)
        # one eigendecomposition gives the poles and the modal form of the norm measurement;
        # the norm is time-scale invariant: measure it on the time-scaled closed loop
        lam, V = np.linalg.eig(cl.A / omega0)
        poles = omega0 * lam
        if np.max(poles.real) >= 0:
            t_norm += time.perf_counter() - t0
            return K, cl, poles, np.inf
        g = hinf_norm(cl.A / omega0, cl.B / omega0, cl.C, cl.D, rtol=norm_rtol, eig=(lam, V),
                      method=norm_method)
        t_norm += time.perf_counter() - t0
        return K, cl, poles, g

    def design_and_evaluate():
        g_opt, gamma_d, out, fallback = design()
        res = evaluate(gamma_d, out)
        if fallback is not None and res[3] > gamma_d * (1.0 + 1e-2):
            # the unchecked suboptimal call misbehaved: take the verified controller at gamma_opt
            g_opt, out = fallback
            gamma_d = g_opt
            res = evaluate(gamma_d, out)
        return g_opt, gamma_d, out, res

    g_opt, gamma_d, out, (K, cl, poles, achieved) = design_and_evaluate()
    if achieved > gamma_d * (1.0 + 1e-2) and gamma is None and solver.verify != "riccati":
        # a gamma was accepted that is not truly feasible: redo the search with the own
        # Riccati test at every step, above the rejected design gamma
        solver.verify = "riccati"
        gamma_range_2 = (gamma_d, max(4.0 * gamma_d, achieved if np.isfinite(achieved) else 0))
        g_opt, gamma_d, out, fallback = _bisect(solver, sc, gp, gamma_range_2, rtol, suboptimal,
                                                max_iter)
        K, cl, poles, achieved = evaluate(gamma_d, out)
    if not np.isfinite(achieved):
        raise HinfSolverError(
            f"the controller at gamma = {gamma_d:.6g} does not stabilise the generalized plant "
            "after unscaling (numerical trouble); try a larger suboptimal factor or omega0")
    if achieved > gamma_d * (1.0 + 1e-2):
        warnings.warn(f"the central controller at gamma = {gamma_d:.6g} achieves "
                      f"{achieved:.6g} (> gamma by {100 * (achieved / gamma_d - 1):.2f} %); "
                      "the reported gamma is the achieved norm", RuntimeWarning, stacklevel=2)
    if gamma_max is not None and achieved > gamma_max:
        raise HinfInfeasibleError(
            f"no controller reaches gamma <= {gamma_max:g}: the best found achieves "
            f"{achieved:.6g} (gamma_opt = {g_opt:.6g}). Lower alpha, or relax W_a / W_s.",
            best_gamma=achieved)
    t_total = time.perf_counter() - t_start
    return HinfDesign(controller=K, gamma=float(achieved), gamma_opt=float(g_opt),
                      gamma_design=float(gamma_d), order=K.nstates, closed_loop_poles=poles,
                      alpha=gp.alpha, closed_loop=cl, rcond=np.asarray(out[9]),
                      n_solver_calls=solver.calls,
                      timings={"solver": solver.t_solver,
                               "riccati_check": solver.t_riccati + solver.t_check,
                               "achieved_norm": t_norm, "total": t_total},
                      history=solver.history)


def hinfsyn_reference(gp: GeneralizedPlant):
    """``control.hinfsyn`` called as it is (for the benchmark): ``(K, CL, gam, rcond)``.

    Its gamma is SLICOT's own estimate, not necessarily the achieved norm.
    """
    return control.hinfsyn(gp.sys, gp.ny, gp.nu)
