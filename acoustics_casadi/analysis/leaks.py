"""Stability of every design across the leak of the room's 0 Hz mode, and the DC loop gain.

A design sees the room's compliance mode (:mod:`acoustics_casadi.modal.compliance`) with one
leak time constant ``tau``; the real room's ``tau`` is rarely known (a door, a vent, the seals of
a cabin). :func:`leak_stability` closes each controller with the truth plant at every ``tau`` of a
sweep (:data:`LEAK_SWEEP_S`, from a leaky room to a sealed one) and reports where the loop stays
stable. The DC loop gain ``L(0) = K(0) G(0)`` in the loop's sign convention ``u = K y``:
**positive is positive feedback at DC**, and for a loop dominated at DC by the compliance mode's
first-order pole a positive ``L(0)`` above 1 is unstable. The compliance mode's DC gain grows with
``tau`` (``G(0) ~ rho c^2 A_s tau / V``), which is why a design with ``K(0) G(0) > 0`` loses
stability in a tighter room, and one with negative feedback at DC does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.analysis.loops import close_loop, controller_matrices, pole_summary

__all__ = ["LEAK_SWEEP_S", "LeakStability", "leak_stability", "dc_gain", "dc_loop_gain",
           "conserved_modes", "stable_stretch"]

#: The leak time constants of the sweep, s: a leaky room (0.05 s) to a sealed one (``inf``).
LEAK_SWEEP_S = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, math.inf)


def dc_gain(A, B, C, D) -> np.ndarray:
    """``D - C A^{-1} B``, the DC gain of a state-space system (``inf`` where ``A`` is singular).

    Examples
    --------
    >>> dc_gain([[-2.0]], [[1.0]], [[4.0]], [[0.5]]).tolist()        # 0.5 + 4 / 2
    [[2.5]]
    >>> dc_gain([[0.0]], [[1.0]], [[1.0]], [[0.0]]).tolist()         # an integrator
    [[inf]]
    """
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    if A.size == 0:
        return D.copy()
    try:
        if np.linalg.cond(A) > 1e14:
            raise np.linalg.LinAlgError
        return D - C @ np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        return np.full(D.shape, np.inf)


def dc_loop_gain(plant, K) -> float:
    """``L(0)``: the real part of the dominant (largest in magnitude) eigenvalue of ``K(0) G_yu(0)``
    (``u = K y``; > 0 is positive feedback; with several loudspeakers the others are the
    directions the mean pressure does not see), ``inf`` for a sealed room's integrator.

    Parameters
    ----------
    plant : Plant
        The truth (or nominal) plant.
    K : control.StateSpace or (A, B, C, D)
        The controller, sensors in, controls out.

    Examples
    --------
    A static negative feedback ``u = -0.01 y`` on a leaky room: negative feedback at DC.

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]}, leak_time_s=1.0)
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> dc_loop_gain(plant, -0.01) < 0
    True
    """
    iu, iy = plant.input_index("control"), plant.output_index("sensor")
    G0 = dc_gain(plant.A, plant.B[:, iu], plant.C[iy], plant.D[np.ix_(iy, iu)])
    K0 = dc_gain(*controller_matrices(K))
    if not np.all(np.isfinite(G0)):
        return math.inf
    L0 = K0 @ G0
    if not np.all(np.isfinite(L0)):
        return math.inf
    lam = np.linalg.eigvals(L0)
    return float(lam[np.argmax(np.abs(lam))].real)


@dataclass(frozen=True)
class LeakStability:
    """Stability of each controller with the truth plant at each leak time constant.

    Attributes
    ----------
    leak_times_s : tuple of float
        The sweep, s (``inf``: sealed).
    model_leak_time_s : float
        The model file's ``tau`` (``[damping] leak_time_s``), s.
    stable : dict
        Controller name -> one bool per leak time.
    max_real : dict
        Controller name -> the largest real part of the closed-loop poles per leak time, 1/s.
    dc_loop_gain : dict
        Controller name -> ``L(0)`` at the model's ``tau`` (:func:`dc_loop_gain`).

    Examples
    --------
    >>> s = LeakStability((0.1, 1.0, math.inf), 1.0, {"k": (True, True, False)},
    ...                   {"k": (-3.0, -1.0, 2.0)}, {"k": 0.5})
    >>> s.stable_range("k"), s.always_stable("k")
    ((0.1, 1.0), False)
    """

    leak_times_s: tuple
    model_leak_time_s: float
    stable: dict
    max_real: dict
    dc_loop_gain: dict

    def always_stable(self, name: str) -> bool:
        """Stable at every leak time of the sweep."""
        return all(self.stable[name])

    def stable_range(self, name: str) -> tuple | None:
        """``(tau_min, tau_max)``, s: the contiguous stretch of the sweep around the model's
        ``tau`` (or, if unstable there, the first stable stretch) where the loop is stable;
        None if it is stable nowhere."""
        flags, taus = self.stable[name], self.leak_times_s
        if not any(flags):
            return None
        k0 = int(np.argmin([abs(math.log(t) - math.log(self.model_leak_time_s))
                            if math.isfinite(t) and math.isfinite(self.model_leak_time_s)
                            else (0.0 if t == self.model_leak_time_s else math.inf)
                            for t in taus]))
        if not flags[k0]:
            k0 = flags.index(True)
        lo, hi = stable_stretch(flags, k0)
        return (taus[lo], taus[hi])


def stable_stretch(flags, k0: int) -> tuple:
    """``(lo, hi)``: the indices of the run of true ``flags`` around index ``k0`` (True there).

    Examples
    --------
    >>> stable_stretch([False, True, True, False, True], 2)
    (1, 2)
    """
    lo = hi = int(k0)
    while lo > 0 and flags[lo - 1]:
        lo -= 1
    while hi < len(flags) - 1 and flags[hi + 1]:
        hi += 1
    return lo, hi


def conserved_modes(plant, tol: float = 1e-9) -> int:
    """How many of the plant's poles at s = 0 no control input can move (PBH test
    ``rank [A, B_u] < n``).

    A sealed room driven by a closed-box loudspeaker conserves the volume of its air: the cone's
    volume velocity has a zero at s = 0 that cancels the 0 Hz mode's integrator, so whatever the
    controller, the loop keeps one pole at s = 0 (marginal, bounded: the primary source's
    injected volume stays). A source-strength input (the bare room) injects volume and moves it.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> p = SimpleNamespace(A=np.diag([0.0, -1.0]), input_index=lambda role: [0],
    ...                     B=np.array([[0.0], [1.0]]))
    >>> conserved_modes(p)
    1
    """
    A = np.asarray(plant.A, dtype=float)
    Bu = np.asarray(plant.B, dtype=float)[:, plant.input_index("control")]
    lam = np.linalg.eigvals(A)
    n0 = int(np.sum(np.abs(lam) < tol * max(1.0, np.abs(lam).max())))
    if n0 == 0:
        return 0
    sv = np.linalg.svd(np.hstack([A, Bu]), compute_uv=False)
    rank = int(np.sum(sv > tol * sv[0]))
    return min(n0, A.shape[0] - rank)


def _summary(cl_A, n_conserved):
    """The loop's pole summary without the ``n_conserved`` poles nearest s = 0 (see
    :func:`conserved_modes`)."""
    p = np.linalg.eigvals(cl_A)            # the poles only: a third of an eigendecomposition
    if n_conserved:
        p = np.delete(p, np.argsort(np.abs(p))[:n_conserved])
    return pole_summary(p)


def leak_stability(plant, controllers: dict, leak_times_s=LEAK_SWEEP_S) -> LeakStability:
    """Close every controller with ``plant`` at every leak time of the sweep.

    A sealed room's pole at s = 0 that no control input can move (:func:`conserved_modes`: a
    closed-box loudspeaker conserves the room's air volume) is left out of the stability test:
    the loop is judged on its other poles.

    Parameters
    ----------
    plant : Plant
        The truth plant, with the 0 Hz mode (``plant.with_leak``).
    controllers : dict
        Name -> controller (``u = K y``).
    leak_times_s : sequence of float
        The sweep, s (``inf``: sealed).

    Examples
    --------
    Negative feedback at DC stays stable from a leaky to a sealed room:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]}, leak_time_s=1.0)
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> leak_stability(plant, {"k": -1e-4}).always_stable("k")
    True
    """
    model = getattr(plant, "model", None)
    if model is None or getattr(model, "compliance", None) is None:
        raise AnalysisError("the plant has no 0 Hz mode to sweep the leak of: build its modal "
                            "model with leak_time_s (a model file: [truth] compliance_mode = true)")
    taus = tuple(float(t) for t in leak_times_s)
    plants = [plant.with_leak(t) for t in taus]
    # only a sealed room has a pole at s = 0 to test
    conserved = [conserved_modes(p) if p.model.compliance.sealed else 0 for p in plants]
    stable, max_real, dc = {}, {}, {}
    for name, K in controllers.items():
        summaries = [_summary(close_loop(p, K).A, c) for p, c in zip(plants, conserved)]
        stable[name] = tuple(bool(s.stable) for s in summaries)
        max_real[name] = tuple(float(s.max_real) for s in summaries)
        dc[name] = dc_loop_gain(plant, K)
    return LeakStability(taus, float(model.compliance.leak_time_s), stable, max_real, dc)
