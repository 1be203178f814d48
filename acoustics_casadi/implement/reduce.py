"""Order reduction of a designed controller: balanced truncation, re-checked on the truth model.

Balanced truncation (square-root Balance & Truncate, SLICOT AB09MD via slycot) of the stable part
of the controller; an unstable part is kept whole (AB09MD's ALPHA-stable decomposition). For a
stable controller the error bound is ``||K - K_r||_inf <= 2 sum_{i > r} sigma_i`` (the discarded
Hankel singular values). The feedthrough ``D`` is kept.

Which reduction: also built is a closed-loop (frequency-weighted, Enns) balanced truncation
(:func:`weighted_truncation` with the stability weight ``G (1 - K G)^-1`` of the nominal loop,
:func:`loop_weight`). On the paper case the two keep the same performance at every order
(``scripts/dsp_tables.py`` prints the comparison; the README quotes it). Plain balanced
truncation is the one used: it has the error bound, keeps an unstable part and needs no plant;
every reduced controller is judged by its loop with the truth model, not by the bound.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import slycot
from slycot.exceptions import SlycotError

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.errors import ImplementError

__all__ = ["Reduced", "balanced_truncation",
           "weighted_truncation", "loop_weight",
           "hankel_singular_values", "lowest_order", "check_order"]


@dataclass
class Reduced:
    """A reduced controller (``u = K y``) with the Hankel singular values of the full one.

    Attributes
    ----------
    A, B, C, D : ndarray
    order : int
        Achieved order (may be below the requested one when the controller is not minimal).
    n_unstable : int
        States of the kept unstable part.
    hsv : ndarray
        Hankel singular values of the stable part, decreasing.
    dt : float or None
        Sample period (s) of a discrete controller, None for continuous time.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    order: int
    n_unstable: int
    hsv: np.ndarray
    dt: float | None = None

    def discrete(self) -> DiscreteSystem:
        if self.dt is None:
            raise ImplementError("a continuous reduced controller has no sample period")
        return DiscreteSystem(self.A, self.B, self.C, self.D, self.dt)


def _abcd(K):
    return tuple(np.atleast_2d(np.asarray(getattr(K, m), dtype=float)) for m in "ABCD")


def _dt(K):
    dt = getattr(K, "dt", None)
    return None if dt in (None, 0, True) else float(dt)


def check_order(order, full_order) -> int:
    """``order`` as an int from 1 to ``full_order`` (a :class:`ImplementError` otherwise)."""
    if isinstance(order, bool) or int(order) != order:
        raise ImplementError(f"the controller order must be a whole number, got {order!r}")
    if not 1 <= order <= full_order:
        raise ImplementError(f"the controller order must be between 1 and the full order "
                             f"{full_order}, got {order}")
    return int(order)


def hankel_singular_values(K) -> np.ndarray:
    """Hankel singular values of a stable controller from its Gramians (decreasing).

    Parameters
    ----------
    K : object with A, B, C (and ``dt`` for discrete time)
    """
    A, B, C, _ = _abcd(K)
    if _dt(K) is None:
        P = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    else:
        P = sla.solve_discrete_lyapunov(A, B @ B.T)
        Q = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]


def balanced_truncation(K, order) -> Reduced:
    """Balanced truncation of ``K`` to ``order`` states (stable part; unstable part kept).

    Parameters
    ----------
    K : control.StateSpace, DiscreteSystem or object with A, B, C, D (``dt`` for discrete)
        The controller.
    order : int
        Requested order, ``1 .. K's order``.

    Returns
    -------
    Reduced

    Examples
    --------
    ``(s + 1.001) / ((s + 1) (s + 2))`` is nearly ``1 / (s + 2)``: one state is enough, with the DC
    gain ``1.001 / 2`` nearly kept:

    >>> import numpy as np, control
    >>> r = balanced_truncation(control.ss(control.tf([1.0, 1.001], [1.0, 3.0, 2.0])), 1)
    >>> dc = (r.D - r.C @ np.linalg.solve(r.A, r.B)).item()
    >>> r.order, round(dc, 3), len(r.hsv)
    (1, 0.5, 2)
    """
    A, B, C, D = _abcd(K)
    n = A.shape[0]
    order = check_order(order, n)
    dt = _dt(K)
    dico = "C" if dt is None else "D"
    alpha = 0.0 if dt is None else 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")             # "order > minimal order": nr is reduced
        try:
            nr, Ar, Br, Cr, ns, hsv = slycot.ab09md(dico, "B", "N", n, B.shape[1], C.shape[0],
                                                    A.copy(), B.copy(), C.copy(), alpha=alpha,
                                                    nr=order, tol=0.0)
        except SlycotError as exc:
            raise NumericalError(f"balanced truncation (SLICOT AB09MD) failed: {exc}") from exc
    nr = int(nr)
    if n - ns > order:
        raise ImplementError(f"the controller has {n - ns} unstable states, which are kept: "
                             f"the order must be at least {n - ns}, got {order}")
    return Reduced(A=Ar[:nr, :nr].copy(), B=Br[:nr].copy(), C=Cr[:, :nr].copy(), D=D.copy(),
                   order=nr, n_unstable=n - int(ns), hsv=np.asarray(hsv[:ns]), dt=dt)


def lowest_order(K, evaluate, reference, tol_mode1_db=0.5, tol_increase_db=0.5, orders=None):
    """The lowest order whose loop with the truth model keeps the full design's performance.

    Parameters
    ----------
    K : controller (see :func:`balanced_truncation`)
    evaluate : callable ``Reduced -> dict``
        Metrics of the reduced controller in its loop with the truth model: keys
        ``stable_with_truth``, ``reduction_db_at_mode1``, ``max_increase_db_residual``.
    reference : dict
        The same metrics of the full design.
    tol_mode1_db : float
        Allowed loss of mode-1 reduction, dB.
    tol_increase_db : float
        Allowed rise of the largest increase in the residual band, dB.
    orders : iterable of int, optional
        Orders to try, ascending (default ``1 .. full order``).

    Returns
    -------
    (Reduced, dict, list)
        The chosen reduced controller, its metrics and every ``(order, metrics)`` tried.

    Raises
    ------
    ImplementError
        No order passes (the message names the lowest stable order).
    """
    n = np.atleast_2d(np.asarray(K.A)).shape[0]
    tried = []
    for r in (orders or range(1, n + 1)):
        try:
            red = balanced_truncation(K, r)
        except ImplementError:
            continue
        m = evaluate(red)
        tried.append((red.order, m))
        if (m["stable_with_truth"]
                and m["reduction_db_at_mode1"] >= reference["reduction_db_at_mode1"] - tol_mode1_db
                and m["max_increase_db_residual"]
                <= reference["max_increase_db_residual"] + tol_increase_db):
            return red, m, tried
    stable = [o for o, m in tried if m["stable_with_truth"]]
    raise ImplementError(
        "no reduced order keeps the full design's performance "
        f"(mode 1 within {tol_mode1_db} dB, increase within +{tol_increase_db} dB); "
        + (f"the lowest stable order found is {min(stable)}" if stable else
           "no reduced order is stable with the truth model"))


def loop_weight(gp, K):
    """The stability weight ``W = G (1 - K G)^-1`` of a SISO loop ``u = K y`` on ``G = P22``.

    A reduced controller ``K + Delta`` keeps the nominal loop stable when
    ``||Delta W||_inf < 1`` (small gain), so ``W`` is the input weight of a closed-loop reduction.

    Parameters
    ----------
    gp : GeneralizedPlant
        Its ``P22 = (A, B2, C2, D22)`` is the nominal plant (with a delay, if it has one).
    K : control.StateSpace
        The continuous controller, ``u = K y``.

    Returns
    -------
    (A, B, C, D) : ndarray
        ``W`` from a disturbance at the plant input to the measurement.
    """
    A, B2, C2 = gp.A, gp.B2, gp.C2
    Ak, Bk, Ck, Dk = _abcd(K)
    if np.any(gp.D22) or np.any(Dk):
        raise ImplementError("the closed-loop weight needs D22 = 0 and a strictly proper "
                             "controller")
    Acl = np.block([[A, B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B2, np.zeros((Ak.shape[0], B2.shape[1]))])
    Ccl = np.hstack([C2, np.zeros((C2.shape[0], Ak.shape[0]))])
    return Acl, Bcl, Ccl, np.zeros((C2.shape[0], B2.shape[1]))


def weighted_truncation(K, order, W) -> Reduced:
    """Frequency-weighted balanced truncation (Enns) of a stable continuous controller.

    The controllability Gramian is that of ``K`` driven through the input weight ``W`` (its
    ``K`` block), the observability Gramian that of ``K``; both balanced by the square-root
    method and truncated. Unlike plain balanced truncation there is no error bound and no
    guaranteed stability: every result is checked with the truth model by the caller.

    Parameters
    ----------
    K : control.StateSpace
        Stable continuous controller (SISO).
    order : int
        Target order.
    W : (A, B, C, D)
        Stable input weight, e.g. :func:`loop_weight`.
    """
    A, B, C, D = _abcd(K)
    n = A.shape[0]
    order = check_order(order, n)
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ImplementError("the weighted reduction needs a stable controller; use "
                             "balanced_truncation (it keeps the unstable part)")
    Aw, Bw, Cw, Dw = (np.atleast_2d(np.asarray(M, dtype=float)) for M in W)
    nw = Aw.shape[0]
    Aa = np.block([[Aw, np.zeros((nw, n))], [B @ Cw, A]])
    Ba = np.vstack([Bw, B @ Dw])
    P = sla.solve_continuous_lyapunov(Aa, -Ba @ Ba.T)[nw:, nw:]
    Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    P, Q = 0.5 * (P + P.T), 0.5 * (Q + Q.T)
    # square-root balancing on the (numerically) positive parts
    wp, Vp = np.linalg.eigh(P)
    wq, Vq = np.linalg.eigh(Q)
    Lp = Vp * np.sqrt(np.clip(wp, 0, None))
    Lq = Vq * np.sqrt(np.clip(wq, 0, None))
    U, s, Vt = np.linalg.svd(Lq.T @ Lp)
    r = min(order, int(np.sum(s > s[0] * 1e-14)))
    S = np.diag(1.0 / np.sqrt(s[:r]))
    T = Lp @ Vt[:r].T @ S
    Ti = S @ U[:, :r].T @ Lq.T
    return Reduced(A=Ti @ A @ T, B=Ti @ B, C=C @ T, D=D.copy(), order=r, n_unstable=0,
                   hsv=s, dt=None)
