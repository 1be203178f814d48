"""Order reduction of a designed controller: balanced truncation, re-checked on the truth model.

Balanced truncation (square-root Balance & Truncate, SLICOT AB09MD via slycot) of the stable part
of the controller; an unstable part is kept whole (AB09MD's ALPHA-stable decomposition). For a
stable controller the error bound is ``||K - K_r||_inf <= 2 sum_{i > r} sigma_i`` (the discarded
Hankel singular values). The feedthrough ``D`` is kept.

Which reduction: frequency-weighted (closed-loop) balancing keeps the controller's behaviour where
the loop gain matters, but on the paper case plain balanced truncation already keeps the mode-1
reduction within 0.05 dB of the full 45-state design from order 10 on (the controller's
minimal order is 19), so the plain method is the one used; every reduced controller is judged by
its loop with the truth model, not by the bound.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import slycot
from slycot.exceptions import SlycotError

from acoustics_casadi.core.errors import InputError, NumericalError
from acoustics_casadi.implement.discretise import DiscreteSystem

__all__ = ["ReductionError", "UnstableReductionError", "Reduced", "balanced_truncation",
           "hankel_singular_values", "lowest_order", "check_order"]


class ReductionError(InputError):
    """An order that cannot be used (below 1 or above the full order)."""


class UnstableReductionError(InputError):
    """The reduced controller destabilises the truth model; the message names the lowest stable
    order found."""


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
            raise InputError("a continuous reduced controller has no sample period")
        return DiscreteSystem(self.A, self.B, self.C, self.D, self.dt)


def _abcd(K):
    return tuple(np.atleast_2d(np.asarray(getattr(K, m), dtype=float)) for m in "ABCD")


def _dt(K):
    dt = getattr(K, "dt", None)
    return None if dt in (None, 0, True) else float(dt)


def check_order(order, full_order) -> int:
    """``order`` as an int in ``1 .. full_order`` (a :class:`ReductionError` otherwise)."""
    if isinstance(order, bool) or int(order) != order:
        raise ReductionError(f"the controller order must be a whole number, got {order!r}")
    if not 1 <= order <= full_order:
        raise ReductionError(f"the controller order must be between 1 and the full order "
                             f"{full_order}, got {order}")
    return int(order)


def hankel_singular_values(K) -> np.ndarray:
    """Hankel singular values of a stable controller from its Gramians (decreasing).

    Parameters
    ----------
    K : object with A, B, C (and ``dt`` for discrete time)
    """
    import scipy.linalg as sla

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
        raise ReductionError(f"the controller has {n - ns} unstable states, which are kept: "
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
        ``stable_with_truth``, ``reduction_db_at_mode1``, ``max_increase_db_above_mode8``.
    reference : dict
        The same metrics of the full design.
    tol_mode1_db : float
        Allowed loss of mode-1 reduction, dB.
    tol_increase_db : float
        Allowed rise of the largest increase above mode 8, dB.
    orders : iterable of int, optional
        Orders to try, ascending (default ``1 .. full order``).

    Returns
    -------
    (Reduced, dict, list)
        The chosen reduced controller, its metrics and every ``(order, metrics)`` tried.

    Raises
    ------
    UnstableReductionError
        No order passes (the message names the lowest stable order).
    """
    n = np.atleast_2d(np.asarray(K.A)).shape[0]
    tried = []
    for r in (orders or range(1, n + 1)):
        try:
            red = balanced_truncation(K, r)
        except ReductionError:
            continue
        m = evaluate(red)
        tried.append((red.order, m))
        if (m["stable_with_truth"]
                and m["reduction_db_at_mode1"] >= reference["reduction_db_at_mode1"] - tol_mode1_db
                and m["max_increase_db_above_mode8"]
                <= reference["max_increase_db_above_mode8"] + tol_increase_db):
            return red, m, tried
    stable = [o for o, m in tried if m["stable_with_truth"]]
    raise UnstableReductionError(
        "no reduced order keeps the full design's performance "
        f"(mode 1 within {tol_mode1_db} dB, increase within +{tol_increase_db} dB); "
        + (f"the lowest stable order found is {min(stable)}" if stable else
           "no reduced order is stable with the truth model"))
