"""Time responses of the total acoustic energy ``E(t)`` with a CasADi integrator.

The impulse response of a loop ``x' = A x + B w`` to a unit impulse ``w = delta(t)`` of the
primary source is the free response from ``x(0+) = B``. It is integrated by SUNDIALS CVODES through
``casadi.integrator`` (casadi >= 3.6 API: ``integrator(name, "cvodes", dae, t0, tgrid, opts)``),
one call over the whole output grid, and the energy is ``E(t) = |C_e x(t)|^2`` (J, or J/m in 2-D).

Form of the ODE
---------------
:func:`impulse_energy` integrates the loop in its real block-diagonal (modal) form: with the
eigendecomposition ``A = V Lambda V^{-1}`` made real (``scipy.linalg.cdf2rdf``), ``A = T A_b T^{-1}``
with ``A_b`` made of ``2 x 2`` blocks ``[[s, w], [-w, s]]`` (a pair ``s +- j w``) and ``1 x 1``
blocks (a real pole). In ``z = T^{-1} x`` every block evolves on its own (``z_b' = A_b z_b``) and
``y_e = C_e T z``. Each block is scaled so that its columns of ``C_e T`` have unit norm and the
bound ``sum_b |C_e T_b| |z_b(0)|`` of ``|y_e|`` is 1: a unit error in any state then means the
same share of ``y_e``, so one absolute tolerance (``1e-4 reltol``) controls the error of ``E``
evenly. Blocks that do not reach ``E`` (``|C_e T_b| |z_b(0)| = 0`` to rounding, for a stable
block) are left out: they cannot change ``E``. The right-hand side then costs two multiplications
per state and the Newton matrix of CVODES is block diagonal.

Because the blocks are decoupled, the blocks of every loop asked for at once
(:func:`impulse_energies`) are integrated in groups of neighbouring rates, each group by one
CVODES call up to the time after which its blocks no longer change ``E``
(:mod:`acoustics_casadi.analysis.modal_groups`): the slow blocks take long steps, the fast ones
stop early. When the eigenvectors are
ill-conditioned (``cond(T) > 1e8``, close to a defective ``A``) the loop is integrated in its
original coordinates instead (:func:`simulate_linear`).

:func:`energy_matrix_exponential` is the exact reference (``x(t_k) = expm(A t_k) x0``, stepped
with one ``expm(A dt)`` on a uniform grid) used in the tests.

Interrupts
----------
Ctrl-C during an integrator call raises ``KeyboardInterrupt`` (CVODES stops at its next
right-hand-side evaluation), never a solver error.

Decay time
----------
``decay_time_60db_s`` is the *last* time at which ``E(t)`` is at or above ``peak * 10**(-60/10)``,
i.e. 60 dB below the peak of ``E`` (``E`` is an energy, so 60 dB is a factor ``1e6``), located
between the two samples that bracket the crossing by interpolating ``log E`` linearly. Taking the
last crossing makes it well defined when ``E`` is not monotone (a controller can put energy back).
For a single mode with damping ratio ``zeta`` and frequency ``omega``, ``E`` is non-increasing and
``E(t) ~ E(0) exp(-2 zeta omega t)``, so ``T60 = ln(1e6) / (2 zeta omega)``, the reverberation
time of that mode. If ``E`` is still above the threshold at the end of the horizon the decay time
is ``nan`` (make ``[simulation] duration_s`` longer).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cdf2rdf, expm

from acoustics_casadi.analysis import modal_groups as mg
from acoustics_casadi.analysis.cvodes import METHODS, integrate, options
from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.core.parallel import fork_split

__all__ = ["EnergyResponse", "impulse_energy", "impulse_energies", "energy_matrix_exponential", "decay_time",
           "simulate_linear", "modal_form"]



@dataclass(frozen=True)
class EnergyResponse:
    """``E(t)`` after a unit impulse of the primary source.

    Attributes
    ----------
    t : (k,) ndarray
        Output time grid, s (starts at 0).
    energy : (k,) ndarray
        Total acoustic energy, J (J/m in 2-D).
    decay_time_60db_s : float
        See the module docstring; ``nan`` if not reached within the horizon.
    peak : float
        ``max E``.
    """

    t: np.ndarray
    energy: np.ndarray
    decay_time_60db_s: float
    peak: float

    @property
    def energy_db(self) -> np.ndarray:
        """``10 log10(E / peak)``, dB (0 at the peak)."""
        with np.errstate(divide="ignore"):
            return 10.0 * np.log10(np.maximum(self.energy, 1e-300) / self.peak)


def decay_time(t, energy, drop_db: float = 60.0) -> float:
    """Last time at which ``energy`` is at or above its peak minus ``drop_db`` dB.

    Parameters
    ----------
    t : (k,) array_like
        Increasing times, s.
    energy : (k,) array_like
        Non-negative energies.
    drop_db : float
        Level drop in dB (60 for a reverberation-like time).

    Returns
    -------
    float
        Seconds; log-linear interpolation between the bracketing samples; ``nan`` if the energy is
        still above the threshold at the last sample.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(energy, dtype=float)
    if t.shape != e.shape or t.ndim != 1 or t.size < 2:
        raise AnalysisError("t and energy must be 1-D arrays of the same length (>= 2)")
    if np.any(e < 0) or not np.all(np.isfinite(e)):
        raise AnalysisError("energy must be finite and >= 0")
    peak = e.max()
    if peak <= 0:
        raise AnalysisError("the energy is zero everywhere: the source does not excite the room")
    thr = peak * 10.0 ** (-drop_db / 10.0)
    i = np.nonzero(e >= thr)[0][-1]
    if i == e.size - 1:
        return float("nan")
    e0, e1 = e[i], e[i + 1]
    if e1 <= 0:
        return float(t[i])
    s = (np.log(thr) - np.log(e0)) / (np.log(e1) - np.log(e0))
    return float(t[i] + np.clip(s, 0.0, 1.0) * (t[i + 1] - t[i]))


def _check(A, x0, t, method):
    A = np.asarray(A, dtype=float)
    x0 = np.asarray(x0, dtype=float).ravel()
    t = np.asarray(t, dtype=float).ravel()
    n = A.shape[0] if A.ndim == 2 else -1
    if A.shape != (n, n) or x0.shape != (n,):
        raise AnalysisError(f"A must be square and x0 match it, got {A.shape} and {x0.shape}")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise AnalysisError("the time grid must hold >= 2 strictly increasing times")
    if method not in METHODS:
        raise AnalysisError(f"method must be one of {', '.join(map(repr, METHODS))}, "
                            f"got {method!r}")
    return A, x0, t


# ----------------------------------------------------------------------------- modal form
def modal_form(A, cond_max: float = 1e8, eig=None):
    """The real block-diagonal form ``A = T A_b T^{-1}`` (see the module docstring).

    Parameters
    ----------
    A : (n, n) array_like
        State matrix, 1/s.
    cond_max : float
        Largest accepted condition number of ``T``.
    eig : (lam, V), optional
        ``np.linalg.eig(A)`` when already known (a loop's cached ``eigen``).

    Returns
    -------
    (A_b, T, blocks) or None
        ``A_b`` block diagonal (exact eigenvalues), ``T`` real, ``blocks`` a list of index
        arrays (one per ``1 x 1`` or ``2 x 2`` block); ``None`` when ``T`` is ill-conditioned.
    """
    A = np.asarray(A, dtype=float)
    if A.shape[0] == 0:
        return None
    lam, V = np.linalg.eig(A) if eig is None else eig
    try:
        Ab, T = cdf2rdf(lam, V)
    except ValueError:                   # conjugate pairs not adjacent
        return None
    c = np.linalg.cond(T)
    if not np.isfinite(c) or c > cond_max:
        return None
    pair = np.concatenate([np.diag(Ab, 1) != 0, [False]])
    blocks, i = [], 0
    while i < A.shape[0]:
        blocks.append(np.arange(i, i + 2) if pair[i] else np.array([i]))
        i += 2 if pair[i] else 1
    return Ab, T, blocks


# ----------------------------------------------------------------------------- original form
def simulate_linear(A, x0, t, method: str = "auto", reltol: float = 1e-10,
                    abstol: float | None = None) -> np.ndarray:
    """Integrate ``x' = A x`` from ``x(t[0]) = x0`` with CVODES (``casadi.integrator``).

    Parameters
    ----------
    A : (n, n) array_like
        State matrix, 1/s.
    x0 : (n,) array_like
        Initial state.
    t : (k,) array_like
        Output grid, s, strictly increasing; ``t[0]`` is the initial time.
    method : {"auto", "adams", "adams-newton", "bdf"}
        CVODES linear multistep method. ``adams``: Adams-Moulton with functional
        (fixed-point) iteration, no Jacobian; ``adams-newton``: Adams with Newton iteration on the
        exact (sparse) Jacobian, the fastest for the lightly damped, oscillatory room;
        ``bdf``: BDF with Newton, for stiff loops. ``auto`` (default): ``adams-newton``.
    reltol : float
        CVODES relative tolerance.
    abstol : float, optional
        CVODES absolute tolerance; default ``1e-13 |x0|``.

    Returns
    -------
    (n, k) ndarray
        The states on the grid (the first column is ``x0``).
    """
    A, x0, t = _check(A, x0, t, method)
    method = "adams-newton" if method == "auto" else method
    scale = float(np.linalg.norm(x0)) or 1.0
    opts = options(method, reltol, 1e-13 * scale if abstol is None else float(abstol))
    return integrate(A, x0, t, opts)


def _grid(duration_s: float, n_samples: int) -> np.ndarray:
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise AnalysisError(f"duration_s must be > 0 s, got {duration_s}")
    if int(n_samples) != n_samples or n_samples < 2:
        raise AnalysisError(f"n_samples must be an integer >= 2, got {n_samples}")
    return np.linspace(0.0, float(duration_s), int(n_samples))


def impulse_energy(loop, duration_s: float = 1.5, n_samples: int = 3000, input_index: int = 0,
                   method: str = "auto", reltol: float = 1e-10, drop_db: float = 60.0) -> EnergyResponse:
    """``E(t)`` after a unit impulse of the primary source, by the CasADi CVODES integrator.

    Parameters
    ----------
    loop : ClosedLoop
        From :func:`acoustics_casadi.analysis.loops.close_loop` or ``open_loop``.
    duration_s : float
        Horizon, s.
    n_samples : int
        Points of the uniform output grid ``0 .. duration_s``.
    input_index : int
        Which disturbance input is pulsed (column of ``loop.B``).
    method, reltol
        See :func:`simulate_linear`; the ODE is the scaled modal form of the module docstring
        (the loop's own coordinates when its eigenvectors are ill-conditioned).
    drop_db : float
        Level drop for the decay time (60 dB).

    Examples
    --------
    With modal damping the energy after the impulse decays from its peak:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> r = impulse_energy(ac.open_loop(ac.modal_plant(room, "primary")), 0.2, 21)
    >>> r.t.shape, bool(r.energy[-1] < 0.5 * r.peak)
    ((21,), True)
    """
    return impulse_energies([(loop, input_index)], duration_s, n_samples, method, reltol,
                            drop_db)[0]


def impulse_energies(jobs, duration_s: float = 1.5, n_samples: int = 3000, method: str = "auto",
                     reltol: float = 1e-10, drop_db: float = 60.0, processes: int = 1) -> list:
    """``E(t)`` of several loops at once: one :class:`EnergyResponse` per ``(loop, input)``.

    The modal blocks of all loops are integrated together, grouped by rate, one CVODES call per
    group (:mod:`acoustics_casadi.analysis.modal_groups`); a loop without a well-conditioned
    modal form is integrated on its own in its original coordinates. Which loops are asked for
    together changes the groups, so the numbers only to the integration's tolerance.

    Parameters
    ----------
    jobs : list of (ClosedLoop, int)
        Each loop with the index of the disturbance input that is pulsed.
    duration_s, n_samples, method, reltol, drop_db
        See :func:`impulse_energy`.
    processes : {1, 2}
        With 2, the groups are split in two halves of about equal modelled work, the second
        computed by a forked child (:func:`acoustics_casadi.core.parallel.fork_split`; one
        process where fork is not available).

    Examples
    --------
    The same loop asked for twice: each job is scaled to its own bound, so both get the same
    numbers:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"p": {"point": [0.0, 0.0]}, "q": {"point": [0.0, 0.0]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> ol = ac.open_loop(ac.modal_plant(room, "p"))
    >>> r1, r2 = impulse_energies([(ol, 0), (ol, 0)], 0.2, 21)
    >>> bool(abs(r2.energy - r1.energy).max() == 0)
    True
    """
    t = _grid(duration_s, n_samples)
    method = "adams-newton" if method == "auto" else method
    checked = [_check(loop.A, loop.B[:, i], t, method)[:2] for loop, i in jobs]
    forms = [modal_form(A, eig=getattr(loop, "eigen", None)) if A.shape[0] else None
             for (A, _), (loop, _) in zip(checked, jobs)]
    prepared = [mg.prepare(f, x0, loop.Ce, t[-1]) if f is not None else None
                for f, (_, x0), (loop, _) in zip(forms, checked, jobs)]
    modal = [j for j, f in enumerate(forms) if f is not None and prepared[j] is not None]
    E = {j: np.zeros(t.size) for j, f in enumerate(forms) if f is not None and prepared[j] is None}
    E |= dict(zip(modal, _grouped([prepared[j] for j in modal], t, method, reltol, processes)))
    for j, (A, x0) in enumerate(checked):
        if j not in E:
            E[j] = jobs[j][0].energy(simulate_linear(A, x0, t, method=method, reltol=reltol))
    return [EnergyResponse(t=t, energy=E[j], decay_time_60db_s=decay_time(t, E[j], drop_db),
                           peak=float(E[j].max())) for j in range(len(jobs))]


def _grouped(jobs, t, method, reltol, processes) -> list:
    """``E(t)`` of prepared :class:`~acoustics_casadi.analysis.modal_groups.ModalJob` s."""
    groups = mg.plan(jobs, t)
    opts = mg.tolerances(method, reltol)

    def run(part):
        return [mg.integrate_group(jobs, groups[g], t, opts) for g in part]

    if processes >= 2 and len(groups) > 1:
        first, second = _halves(groups, t)
        a, b = fork_split(lambda: run(first), lambda: run(second))
        states = dict(zip(first, a)) | dict(zip(second, b))
    else:
        states = dict(enumerate(run(range(len(groups)))))
    return mg.energies(jobs, groups, [states[g] for g in range(len(groups))], t)


def _halves(groups, t):
    """Group indices in two sets of about equal modelled work (largest first, to the lighter)."""
    cost = [mg.group_cost(g.rate, t[g.k], g.n_states, g.k) for g in groups]
    first, second, w1, w2 = [], [], 0.0, 0.0
    for g in np.argsort(cost)[::-1]:
        if w1 <= w2:
            first.append(int(g))
            w1 += cost[g]
        else:
            second.append(int(g))
            w2 += cost[g]
    return sorted(first), sorted(second)


def energy_matrix_exponential(loop, t, input_index: int = 0) -> np.ndarray:
    """Exact ``E(t_k) = |C_e expm(A t_k) B|^2`` (reference for the tests).

    On a uniform grid it steps with one ``expm(A dt)``; otherwise one ``expm`` per interval.

    Parameters
    ----------
    loop : ClosedLoop
    t : (k,) array_like
        Increasing times, s.
    input_index : int
        Which disturbance input is pulsed.
    """
    t = np.asarray(t, dtype=float)
    x = loop.B[:, input_index].astype(float)
    X = np.empty((x.size, t.size))
    X[:, 0] = expm(loop.A * t[0]) @ x if t[0] != 0 else x
    dt = np.diff(t)
    uniform = dt.size > 0 and np.allclose(dt, dt[0], rtol=1e-12, atol=0)
    Phi = expm(loop.A * dt[0]) if uniform else None
    for k in range(1, t.size):
        X[:, k] = (Phi if uniform else expm(loop.A * dt[k - 1])) @ X[:, k - 1]
    return loop.energy(X)
