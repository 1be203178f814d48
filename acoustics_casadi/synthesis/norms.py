"""H-infinity norms of stable systems and frequency-wise lower bounds of the synthesis.

- :func:`hinf_norm`: ``"sweep"`` (a sampled lower bound from one eigendecomposition),
  ``"hamiltonian"`` (two-step bisection of Boyd & Balakrishnan / Bruinsma & Steinbuch) or
  ``"ab13dd"`` (SLICOT AB13DD);
- :func:`norm_below`: the Hamiltonian test ``||G||_inf < gamma`` (the upper bound that
  :func:`acoustics_casadi.synthesis.certified.certified_norm` builds on);
- :func:`parrott_lower_bound`: Parrott's frequency-wise bound on the optimal gamma, sampled at
  frequencies kept off the plant's imaginary-axis poles.

Frequencies in rad/s; the engine is :class:`acoustics_casadi.core.freqresp.FreqResp`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import slycot

from acoustics_casadi.core.freqresp import FreqResp, avoid_poles
from acoustics_casadi.synthesis.errors import SynthesisError

__all__ = ["hinf_norm", "norm_below", "ab13dd_norm", "parrott_lower_bound"]


_dgeev = sla.get_lapack_funcs("geev", (np.zeros((1, 1)),))


def _sigma_at(fr, omegas):
    """``sigma_max(G(j w))`` at the frequencies ``omegas`` (rad/s) by :func:`_sigma_max`; ``inf``
    where the response is not finite (on a pole)."""
    G = fr(omegas)
    ok = np.all(np.isfinite(G), axis=(1, 2))
    if ok.all():
        return _sigma_max(G) if G.size else np.zeros(G.shape[0])
    out = np.full(G.shape[0], np.inf)
    if np.any(ok):
        out[ok] = _sigma_max(G[ok]) if G.size else 0.0
    return out


def _samples(fr, lam, n_top, n_grid, extra=()):
    """``(omegas, hw, sigma)``: ``sigma_max`` sampled at 0, at the damped natural frequencies of
    the ``n_top`` poles with the largest modal peaks ``|c_k||b_k| / |Re lam_k|`` (all poles when
    there are fewer), on a logarithmic grid of ``n_grid`` points spanning the poles and at the
    ``extra`` frequencies (rad/s), in one evaluation; ``hw`` the half-power half-widths
    ``|Re lam_k|`` of the pole samples (``inf`` elsewhere)."""
    up = lam.imag >= 0
    lu = lam[up]
    if fr.mode == "eig" and lu.size > n_top:
        peak = (np.linalg.norm(fr.CV[:, up], axis=0) * np.linalg.norm(fr.VB[up], axis=1)
                / np.maximum(np.abs(lu.real), 1e-300))
        lu = lu[np.argsort(peak)[-n_top:]]
    om_p = np.abs(lu)
    wid = np.maximum(np.abs(lu.real), 1e-9 * np.maximum(om_p, 1e-300))   # half-power half-widths
    mags = np.abs(lam[np.abs(lam) > 0])
    grid = (np.exp(np.linspace(np.log(mags.min() / 10), np.log(mags.max() * 10), n_grid))
            if mags.size else np.zeros(0))
    extra = np.asarray(extra, dtype=float).ravel()
    om = np.concatenate([[0.0], np.abs(lu.imag), grid, extra])
    hw = np.concatenate([[np.inf], wid, np.full(grid.size + extra.size, np.inf)])
    return om, hw, _sigma_at(fr, om)


def _peak_sweep(fr, lam, rtol=1e-6, n_top=16, n_refine=2, n_grid=12, steps=4):
    """Lower bound of ``max_w sigma_max(G(jw))`` and its frequency from one eigendecomposition.

    Samples ``sigma_max`` at 0, at infinity (``||D||``), at the natural frequencies of the
    ``n_top`` poles with the largest modal peaks ``|c_k||b_k| / |Re lam_k|`` (all poles when there
    are fewer; damped frequencies ``|Im lam_k|``) and on a logarithmic grid of ``n_grid`` points;
    then refines the ``n_refine`` best samples together (vectorised): ``steps`` parabolic steps on
    ``1 / sigma^2`` (exactly a parabola in w for one dominant pole, ``|jw - lam|^2``) through
    three points ``c - d, c, c + d``, d from 1.5 half-power widths ``|Re lam|`` shrinking 8x per
    step (``1 + n_top + n_grid + 3 n_refine steps + n_refine`` = 55 frequency points by
    default; tests/test_hinf.py compares it with the certified value). The
    result is a sampled value of sigma_max, so it never exceeds the true norm.
    """
    w_inf = float(np.linalg.norm(fr.D, 2)) if fr.D.size else 0.0
    om, hw, sig = _samples(fr, lam, n_top, n_grid)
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
        ss = _sigma_at(fr, ww).reshape(3, -1)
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
    sv = _sigma_at(fr, c)
    if sv.max() > best:
        best, w_best = float(sv.max()), float(c[np.argmax(sv)])
    return best, w_best



def _as_abcd(A, B, C, D):
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    if isinstance(A, control.StateSpace):
        A, B, C, D = A.A, A.B, A.C, A.D
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0] if A.size else 0
    B = np.asarray(B, dtype=float).reshape(n, -1) if n else np.atleast_2d(np.asarray(B, float))
    C = np.asarray(C, dtype=float).reshape(-1, n) if n else np.atleast_2d(np.asarray(C, float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    return A, B, C, D, n


def _hamiltonian_axis(A, B, C, D, g):
    """Imaginary parts (>= 0) of the eigenvalues on the imaginary axis of the norm Hamiltonian

        [[A + B R^-1 D^T C,        B R^-1 B^T            ],
         [-C^T (I + D R^-1 D^T) C, -(A + B R^-1 D^T C)^T]],   R = g^2 I - D^T D

    (``sigma_max(G(jw)) = g`` exactly at those ``w``), sorted and merged.
    """
    n, m = A.shape[0], B.shape[1]
    R = -(D.T @ D)
    R.flat[::m + 1] += g * g
    RiDC, RiBt = np.split(np.linalg.solve(R, np.hstack([D.T @ C, B.T])), [n], axis=1)
    Ah = A + B @ RiDC
    DC = D @ RiDC                                  # D R^-1 D^T C
    Ham = np.empty((2 * n, 2 * n))
    Ham[:n, :n], Ham[:n, n:] = Ah, B @ RiBt
    Ham[n:, :n], Ham[n:, n:] = -C.T @ (C + DC), -Ah.T
    if not np.all(np.isfinite(Ham)):
        raise np.linalg.LinAlgError("the norm Hamiltonian holds non-finite entries")
    wr, wi, _, _, info = _dgeev(Ham, compute_vl=0, compute_vr=0, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK dgeev: info = {info}")
    scale = max(1.0, float(np.max(np.hypot(wr, wi)))) if wr.size else 1.0
    im = wi[(np.abs(wr) < 1e-8 * scale) & (wi >= 0)]
    if im.size:
        im = np.unique(np.round(im / (1e-12 * scale)) * (1e-12 * scale))
    return im


def norm_below(A, B=None, C=None, D=None, gamma=1.0, stable=None) -> bool:
    """True when ``||G||_inf < gamma`` is proven: A stable, ``gamma > ||D||`` and the norm
    Hamiltonian at ``gamma`` has no eigenvalue on the imaginary axis.

    Parameters
    ----------
    A, B, C, D : ndarray, or a control.StateSpace as the first argument
        The system (continuous time).
    gamma : float
        The level.
    stable : bool, optional
        A is known to be stable (skips its eigenvalues).
    """
    A, B, C, D, n = _as_abcd(A, B, C, D)
    if n and not stable and np.max(np.linalg.eigvals(A).real) >= 0:
        return False
    if D.size and not gamma > np.linalg.norm(D, 2):
        return False
    if n == 0:
        return True
    try:
        return _hamiltonian_axis(A, B, C, D, gamma).size == 0
    except np.linalg.LinAlgError:
        return False


def ab13dd_norm(A, B, C, D, tol=1e-10) -> tuple:
    """``(norm, peak frequency in rad/s)`` by SLICOT AB13DD (with its own equilibration).

    Parameters
    ----------
    A, B, C, D : ndarray
        A stable continuous-time system.
    tol : float
        AB13DD's relative accuracy.

    Raises
    ------
    slycot.exceptions.SlycotError
        When AB13DD fails (the caller falls back to the Hamiltonian bisection).
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    g, f = slycot.ab13dd("C", "I", "S", "D", n, m, p, A, np.eye(n), B, C, D, tol=tol)
    return float(g), float(f)


def hinf_norm(A, B=None, C=None, D=None, rtol=1e-6, max_iter=40, return_peak=False,
              eig=None, method="hamiltonian"):
    """H-infinity norm of a stable continuous-time system.

    ``method="hamiltonian"`` (default): a lower bound from the frequency sweep
    (:func:`_peak_sweep`), then, with ``g = (1 + 2 rtol) lb``, the imaginary eigenvalues
    ``j w_i`` of the norm Hamiltonian (:func:`norm_below`) are the frequencies where
    ``sigma_max = g``; sigma_max at their midpoints is the new lower bound. When the
    Hamiltonian has no imaginary eigenvalue, ``||G|| < g`` (certified).
    ``method="sweep"``: the sweep alone (one eigendecomposition of A, about a hundred frequency
    points): a lower bound, not certified.
    ``method="ab13dd"``: SLICOT AB13DD.

    Parameters
    ----------
    A, B, C, D : ndarray, or a control.StateSpace as the first argument
        The system.
    rtol : float
        Relative accuracy of the result.
    max_iter : int
        Hamiltonian steps at most.
    return_peak : bool
        Also return the peak frequency (rad/s).
    eig : (lam, V), optional
        Eigendecomposition of A if already known.
    method : {"hamiltonian", "sweep", "ab13dd"}
        See above.

    Returns
    -------
    float
        The norm (``inf`` if A is not stable); with ``return_peak``, also the peak frequency.

    Examples
    --------
    ``G(s) = 1 / (s^2 + 2 zeta s + 1)`` peaks at ``1 / (2 zeta sqrt(1 - zeta^2))``:

    >>> import control
    >>> zeta = 0.05
    >>> round(hinf_norm(control.ss(control.tf([1.0], [1.0, 2 * zeta, 1.0]))), 4)
    10.0125
    """
    if method not in ("hamiltonian", "sweep", "ab13dd"):
        raise SynthesisError(f"method must be 'hamiltonian', 'sweep' or 'ab13dd', got {method!r}")
    A, B, C, D, n = _as_abcd(A, B, C, D)
    if n == 0:
        lb = float(np.linalg.norm(D, 2)) if D.size else 0.0
        return (lb, np.inf) if return_peak else lb
    lam, V = eig if eig is not None else np.linalg.eig(A)
    if np.max(lam.real) >= 0:
        return (np.inf, np.nan) if return_peak else np.inf
    if method == "ab13dd":
        g, w = ab13dd_norm(A, B, C, D, tol=min(rtol, 1e-2))
        return (g, w) if return_peak else g
    fr = FreqResp(A, B, C, D, eig=(lam, V))
    lb, w_peak = _peak_sweep(fr, lam, rtol=rtol)
    if lb == 0.0 or method == "sweep":
        return (lb, w_peak) if return_peak else lb
    for _ in range(max_iter):
        im = _hamiltonian_axis(A, B, C, D, (1.0 + 2.0 * rtol) * lb)
        if im.size == 0:
            break
        mids = im if im.size == 1 else 0.5 * (im[:-1] + im[1:])
        s = _sigma_at(fr, mids)
        j = int(np.argmax(s))
        if s[j] <= lb * (1.0 + rtol):
            break
        lb, w_peak = float(s[j]), float(mids[j])
    return (lb, w_peak) if return_peak else lb


def parrott_lower_bound(blocks, eig=None, n_extra=16, n_top=16, rel_gap=1e-4) -> float:
    """Frequency-wise lower bound on the optimal gamma (Parrott's theorem).

    ``gamma_opt >= max_w max(||(I - P12 P12^+) P11||, ||P11 (I - P21^+ P21)||)`` at every ``w``
    (and at ``w = inf`` with the ``D`` blocks). Sampled at the natural frequencies of the
    ``n_top`` poles with the largest modal peaks of ``P11`` and on a logarithmic grid of
    ``n_extra`` points, every frequency kept a relative ``rel_gap`` off the poles on the
    imaginary axis (:func:`acoustics_casadi.core.freqresp.avoid_poles`, so ``s = 0`` is never
    sampled on a pole there). The projections use an orthonormal basis (Householder QR) of a space
    containing the range of ``P12`` (of ``P21^H``); where ``P12(jw)`` is rank-deficient that space
    is larger, which gives a smaller, still valid bound; a sample that cannot be evaluated is
    skipped (the bound only becomes weaker).

    Parameters
    ----------
    blocks : sequence of ndarray
        ``(A, B1, B2, C1, C2, D11, D12, D21)``.
    eig : (lam, V), optional
        Eigendecomposition of A if already known.
    n_extra, n_top : int
        Grid points and pole frequencies sampled.
    rel_gap : float
        Relative distance kept from the imaginary-axis poles.
    """
    A, B1, B2, C1, C2, D11, D12, D21 = blocks
    nw, nz, nu, ny = B1.shape[1], C1.shape[0], B2.shape[1], C2.shape[0]
    Dall = np.block([[D11, D12], [D21, np.zeros((ny, nu))]])
    n = A.shape[0] if A.size else 0
    try:
        if n == 0:
            raise ValueError("no states")  # internal: caught just below (the static bound)
        lam, V = eig if eig is not None else np.linalg.eig(A)
        fr = FreqResp(A, np.hstack([B1, B2]), np.vstack([C1, C2]), Dall, eig=(lam, V))
    except (np.linalg.LinAlgError, ValueError):
        return _parrott(Dall[None].astype(complex), nz, nw)
    mags = np.abs(lam[np.abs(lam) > 0])
    wmax = max(1e-3, 2 * np.max(mags)) if mags.size else 1.0
    wmin = max(1e-6 * wmax, np.min(mags) / 10) if mags.size else 1e-3
    up = lam.imag >= 0
    lu = lam[up]
    if fr.mode == "eig" and lu.size > n_top:
        # the bound peaks at lightly damped modes of P11: the n_top largest modal peaks
        with np.errstate(divide="ignore", invalid="ignore"):
            peak = (np.linalg.norm(fr.CV[:nz, up], axis=0) * np.linalg.norm(fr.VB[up, :nw], axis=1)
                    / np.maximum(np.abs(lu.real), 1e-300))
        lu = lu[np.argsort(np.nan_to_num(peak, posinf=1e300))[-n_top:]]
    grid = np.exp(np.linspace(np.log(wmin), np.log(wmax), n_extra))
    om = np.unique(np.concatenate([[0.0], np.abs(lu), grid]))
    om = avoid_poles(om, lam, rel=rel_gap)
    best = 0.0
    for i0 in range(0, om.size, 512):
        try:
            G = fr(om[i0:i0 + 512])
            if i0 == 0:                                  # the sample at w = inf: the D blocks
                G = np.concatenate([Dall[None].astype(complex), G])
            best = max(best, _parrott(G, nz, nw))
        except (np.linalg.LinAlgError, ValueError):
            continue
    return best


def _parrott(G, nz, nw):
    """max over the samples ``G (f, nz + ny, nw + nu)`` of the two Parrott projections."""
    G = G[np.all(np.isfinite(G), axis=(1, 2))]
    if G.shape[0] == 0:
        return 0.0
    P11, P12, P21 = G[:, :nz, :nw], G[:, :nz, nw:], G[:, nz:, :nw]
    if not P11.size:
        return 0.0
    U12 = _range_basis(P12)                                        # span contains range(P12)
    M1 = P11 - U12 @ (_herm(U12) @ P11)
    V21 = _range_basis(_herm(P21))                                 # ... the span of P21's rows
    M2 = P11 - (P11 @ V21) @ _herm(V21)
    return float(max(np.max(_sigma_max(M1)), np.max(_sigma_max(M2))))


def _herm(M):
    return np.conj(np.swapaxes(M, -1, -2))


def _range_basis(M):
    """Orthonormal columns (batched, ``(f, p, min(p, k))``) whose span contains the range of every
    ``M[i]``: Householder QR. Where ``M[i]`` is rank-deficient the span is larger than its range:
    the projection's complement is then smaller, the Parrott bound smaller but valid."""
    if M.shape[2] == 1:                          # one column: normalised (a zero one stays 0)
        nm = np.sqrt(np.sum(M.real ** 2 + M.imag ** 2, axis=1, keepdims=True))
        return M / np.where(nm > 0, nm, 1.0)
    return np.linalg.qr(M)[0]


def _sigma_max(M):
    """Largest singular value of every ``M[i]`` (batched), from the eigenvalues of the smaller
    Gram matrix (closed forms up to 2 x 2): ``sqrt(lam_max(M^H M))`` is accurate to rounding
    relative to ``sigma_max`` itself."""
    if M.shape[1] < M.shape[2]:
        M = _herm(M)
    k = M.shape[2]
    if k <= 1:
        return np.sqrt(np.sum(M.real ** 2 + M.imag ** 2, axis=(1, 2)))
    S = _herm(M) @ M
    if k == 2:
        a, d, b = S[:, 0, 0].real, S[:, 1, 1].real, np.abs(S[:, 0, 1])
        return np.sqrt(np.maximum(0.5 * (a + d) + np.hypot(0.5 * (a - d), b), 0.0))
    return np.sqrt(np.maximum(np.linalg.eigvalsh(S)[:, -1], 0.0))
