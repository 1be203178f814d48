"""Time responses of the total acoustic energy ``E(t)`` with a CasADi integrator.

The impulse response of a closed loop ``x' = A x + B w`` to a unit impulse ``w = delta(t)`` of the
primary source is the free response from ``x(0+) = B``. It is integrated by SUNDIALS CVODES through
``casadi.integrator`` (casadi >= 3.6 API: ``integrator(name, "cvodes", dae, t0, tgrid, opts)``)
with the output time grid, and the energy is ``E(t) = |C_e x(t)|^2`` (J, or J/m in 2-D).

:func:`energy_matrix_exponential` is the exact reference (``x(t_k) = expm(A t_k) x0``, stepped
with one ``expm(A dt)`` on a uniform grid) used in the tests.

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

__all__ = ["EnergyResponse", "impulse_energy", "energy_matrix_exponential", "decay_time",
           "simulate_linear"]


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
        raise ValueError("t and energy must be 1-D arrays of the same length (>= 2)")
    if np.any(e < 0) or not np.all(np.isfinite(e)):
        raise ValueError("energy must be finite and >= 0")
    peak = e.max()
    if peak <= 0:
        raise ValueError("the energy is zero everywhere: the source does not excite the room")
    thr = peak * 10.0 ** (-drop_db / 10.0)
    above = np.nonzero(e >= thr)[0]
    i = above[-1]
    if i == e.size - 1:
        return float("nan")
    e0, e1 = e[i], e[i + 1]
    if e1 <= 0:
        return float(t[i])
    s = (np.log(thr) - np.log(e0)) / (np.log(e1) - np.log(e0))
    return float(t[i] + np.clip(s, 0.0, 1.0) * (t[i + 1] - t[i]))


def _sparse_dm(M):
    """A CasADi DM holding only the nonzeros of ``M`` (so SX products cost one op per nonzero)."""
    import casadi as ca
    import scipy.sparse as sp

    M = sp.csc_matrix(np.atleast_2d(np.asarray(M, dtype=float)))
    M.eliminate_zeros()
    return ca.DM(ca.Sparsity(M.shape[0], M.shape[1], M.indptr.tolist(), M.indices.tolist()),
                 M.data.tolist())


def _controller_basis(parts):
    """The controller in a basis with a sparse ``Ac``; returns ``(parts', T)`` with ``x_c = T z_c``.

    A controller's state basis does not change the loop's response (only plant states enter ``E``).
    The real block-diagonal (modal) form of ``Ac`` (2 x 2 blocks, via ``scipy.linalg.cdf2rdf``) cuts
    the ODE's operations and lets CVODES run without a Jacobian; when the eigenvectors are
    ill-conditioned (``cond > 1e6``) the orthogonal Hessenberg form is used instead.
    """
    from scipy.linalg import cdf2rdf, hessenberg

    Ac = parts["Ac"]
    if Ac.shape[0] == 0:
        return parts, None
    lam, V = np.linalg.eig(Ac)
    T = None
    if np.isfinite(np.linalg.cond(V)) and np.linalg.cond(V) < 1e6:
        try:
            _, T = cdf2rdf(lam, V)
        except ValueError:
            T = None
    if T is not None and np.linalg.cond(T) < 1e6:
        Ti = np.linalg.inv(T)
        Az = Ti @ Ac @ T
        Az[np.abs(Az) < 1e-13 * np.abs(Az).max()] = 0.0
        out = dict(parts, Ac=Az, Bc=Ti @ parts["Bc"], Cc=parts["Cc"] @ T)
        return out, T
    H, Q = hessenberg(Ac, calc_q=True)
    return dict(parts, Ac=H, Bc=Q.T @ parts["Bc"], Cc=parts["Cc"] @ Q), Q


def _ode(A, x, parts=None):
    """``x' = A x`` as a CasADi SX expression.

    With ``parts`` (plant ``Ap, Bu, Cy`` and controller ``Ac, Bc, Cc, Dc``, see
    :class:`~acoustics_casadi.analysis.loops.ClosedLoop`) the closed loop is written in its structured
    form ``y = Cy xp, u = Cc xc + Dc y, xp' = Ap xp + Bu u, xc' = Ac xc + Bc y``: the same ODE,
    with far fewer operations than the dense ``A`` (the modal plant is sparse, the loop is rank 1).
    """
    import casadi as ca

    if parts is None or "Bu" not in parts:
        M = parts["Ap"] if parts is not None and "Ap" in parts and parts["Ap"].shape == A.shape else A
        return ca.mtimes(_sparse_dm(M), x)
    n = parts["Ap"].shape[0]
    xp, xc = x[:n], x[n:]
    y = ca.mtimes(_sparse_dm(parts["Cy"]), xp)
    u = ca.mtimes(_sparse_dm(parts["Dc"]), y)
    if parts["Ac"].shape[0]:
        u = u + ca.mtimes(_sparse_dm(parts["Cc"]), xc)
    dxp = ca.mtimes(_sparse_dm(parts["Ap"]), xp) + ca.mtimes(_sparse_dm(parts["Bu"]), u)
    if not parts["Ac"].shape[0]:
        return dxp
    dxc = ca.mtimes(_sparse_dm(parts["Ac"]), xc) + ca.mtimes(_sparse_dm(parts["Bc"]), y)
    return ca.vertcat(dxp, dxc)


def simulate_linear(A, x0, t, method: str = "auto", reltol: float = 1e-10,
                    abstol: float | None = None, parts: dict | None = None) -> np.ndarray:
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
        (fixed-point) iteration, no Jacobian, the classic choice for a non-stiff, lightly damped,
        oscillatory system like the room; ``adams-newton``: Adams with Newton iteration on the
        exact Jacobian; ``bdf``: BDF with Newton, for stiff loops (fast controller poles).
        ``auto`` (default): ``adams-newton`` for the open room and controllers of order <= 20
        (the Newton matrix stays sparse or small), ``adams`` for larger controllers (their rank-1
        couplings make it dense and its factorisations dominate); a speed choice only, both are
        accurate to the tolerances.
    reltol : float
        CVODES relative tolerance.
    abstol : float, optional
        CVODES absolute tolerance; default ``1e-13 |x0|``.
    parts : dict, optional
        Structured form of a closed loop (``ClosedLoop.extra["parts"]``); the ODE is then built from
        the parts (the same ``A``, fewer operations).

    Returns
    -------
    (n, k) ndarray
        The states on the grid (the first column is ``x0``).
    """
    import casadi as ca

    A = np.asarray(A, dtype=float)
    x0 = np.asarray(x0, dtype=float).ravel()
    t = np.asarray(t, dtype=float).ravel()
    n = A.shape[0]
    if A.shape != (n, n) or x0.shape != (n,):
        raise ValueError(f"A must be square and x0 match it, got {A.shape} and {x0.shape}")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("the time grid must hold >= 2 strictly increasing times")
    if method not in ("auto", "adams", "adams-newton", "bdf"):
        raise ValueError(f"method must be 'auto', 'adams', 'adams-newton' or 'bdf', got {method!r}")
    if method == "auto":
        nc = parts["Ac"].shape[0] if parts is not None and "Ac" in parts else 0
        method = "adams" if nc > 20 else "adams-newton"
    scale = float(np.linalg.norm(x0)) or 1.0
    if abstol is None:
        abstol = 1e-13 * scale
    T = None
    if parts is not None and "Bu" in parts:
        parts, T = _controller_basis(parts)
    z0 = x0.copy()
    npl = n - (T.shape[0] if T is not None else 0)
    if T is not None:
        z0[npl:] = np.linalg.solve(T, x0[npl:])
    x = ca.SX.sym("x", n)
    dae = {"x": x, "ode": _ode(A, x, parts)}
    opts = {"reltol": float(reltol), "abstol": float(abstol),
            "linear_multistep_method": "bdf" if method == "bdf" else "adams",
            "max_num_steps": 10 ** 8}
    if method == "adams":
        opts["nonlinear_solver_iteration"] = "functional"
    F = ca.integrator("energy_impulse", "cvodes", dae, float(t[0]), [float(v) for v in t[1:]], opts)
    Z = np.hstack([z0[:, None], np.array(F(x0=ca.DM(z0))["xf"]).reshape(n, t.size - 1)])
    if T is not None:
        Z[npl:] = T @ Z[npl:]
    Z[:, 0] = x0
    return Z


def _grid(duration_s: float, n_samples: int) -> np.ndarray:
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be > 0 s, got {duration_s}")
    if int(n_samples) != n_samples or n_samples < 2:
        raise ValueError(f"n_samples must be an integer >= 2, got {n_samples}")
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
        See :func:`simulate_linear`.
    drop_db : float
        Level drop for the decay time (60 dB).
    """
    t = _grid(duration_s, n_samples)
    X = simulate_linear(loop.A, loop.B[:, input_index], t, method=method, reltol=reltol,
                        parts=loop.extra.get("parts"))
    E = loop.energy(X)
    return EnergyResponse(t=t, energy=E, decay_time_60db_s=decay_time(t, E, drop_db),
                          peak=float(E.max()))


def energy_matrix_exponential(loop, t, input_index: int = 0) -> np.ndarray:
    """Exact ``E(t_k) = |C_e expm(A t_k) B|^2`` (reference for the tests).

    On a uniform grid it steps with one ``expm(A dt)``; otherwise one ``expm`` per interval.
    """
    from scipy.linalg import expm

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
