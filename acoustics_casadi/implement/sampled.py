"""Sampled-data verification: the truth model sampled exactly, the loop delay, a discrete controller.

The room (a :class:`~acoustics_casadi.plant.plant.Plant`: the bare modal room or the room with
its transducers, asked for its disturbance, control, sensor and energy channels) between samples
is driven by the loudspeaker's hold; sampled exactly at ``T = 1/fs`` (ZOH, one matrix
exponential) it is ``x[k+1] = Phi x[k] + Gamma_u u_k``, ``y_k = C_y x[k]``. With the
discrete controller ``K = (A_k, B_k, C_k, D_k)`` (``v_k = C_k x_k + D_k y_k``) and the latency
``d`` (``u_k = v_{k-d}``), the closed loop has the state ``[x; x_k; q_1 .. q_d]``.

Excitation: a unit impulse of the primary source at ``t = 0`` puts the room in ``x(0+) = B_w``;
from there the samples ``x[k] = x(k T)`` are exact. The energy ``E(t_k) = |C_e x[k]|^2`` and the
spectra are those of this sampled impulse response: ``S(f) = sum |T C_e X(e^{j 2 pi f T})|^2`` with
``X(z) = sum_k x[k] z^-k = z (zI - Phi_cl)^-1 x(0+)`` (the impulse-invariant spectrum, which
approaches the continuous spectrum below fs/2 up to aliasing); the open room is treated the same
way, so the reductions compare like with like.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg as sla

from acoustics_casadi.analysis.metrics import (PAPER_N_CONTROLLED, frequency_bands,
                                               increase_metrics, largest_increase)
from acoustics_casadi.analysis.spectra import to_db
from acoustics_casadi.analysis.timeresponse import decay_time
from acoustics_casadi.core.checks import positive, positive_int
from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.discretise import check_latency, zoh
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.plant.plant import Plant

__all__ = ["SampledLoop", "SampledMetrics", "sampled_loop", "sampled_open_loop",
           "sampled_spectrum",
           "sampled_energy", "sampled_metrics", "simulate_continuous"]


@dataclass
class SampledLoop:
    """A sampled closed loop (or the sampled open room, ``controller=None``).

    Attributes
    ----------
    A : ndarray
        ``Phi_cl`` (state ``[x; x_k; q]``).
    x0 : ndarray
        State after a unit impulse of the primary source (``[B_w; 0; 0]``).
    Ce : ndarray
        Energy output rows on the loop state.
    dt : float
        Sample period, s.
    n_plant : int
    parts : dict
        ``Phi``, ``Gu``, ``Cy`` of the room and the controller matrices.
    """

    A: np.ndarray
    x0: np.ndarray
    Ce: np.ndarray
    dt: float
    n_plant: int
    latency: int = 0
    parts: dict = field(default_factory=dict)

    def eig(self):
        """``(eigenvalues, eigenvectors)`` of ``Phi_cl`` (computed once)."""
        if "_eig" not in self.parts:
            self.parts["_eig"] = np.linalg.eig(self.A)
        return self.parts["_eig"]

    def poles(self) -> np.ndarray:
        return self.eig()[0]

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.poles()))) if self.A.size else 0.0

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0


def _disturbance(plant: Plant, disturbance):
    """The column of ``B`` of one disturbance input (default the plant's first)."""
    if not isinstance(plant, Plant):
        raise ImplementError(f"the sampled loop needs a Plant (modal_plant(...), "
                             f"transducer_plant(...)), got {type(plant).__name__}")
    if not plant.disturbances:
        raise ImplementError("the plant has no disturbance input: the sampled impulse response "
                             "starts from one (give modal_plant(..., disturbances=...))")
    name = plant.disturbances[0] if disturbance is None else disturbance
    return plant.columns("disturbance", name)[:, 0]


def sampled_open_loop(plant: Plant, fs_hz, disturbance=None) -> SampledLoop:
    """The open room sampled at ``fs_hz`` (same excitation and outputs as :func:`sampled_loop`).

    Parameters
    ----------
    plant : Plant
        The room (e.g. the truth plant), with a disturbance input and energy outputs.
    fs_hz : float
        Sample rate, Hz.
    disturbance : str, optional
        The disturbance input the impulse enters (default the plant's first).
    """
    dt = 1.0 / positive(fs_hz, "fs", "Hz")
    Bw = _disturbance(plant, disturbance)
    A = plant.A
    Phi, _ = zoh(A, np.zeros((A.shape[0], 1)), dt)
    return SampledLoop(A=Phi, x0=Bw.copy(), Ce=plant.Ce, dt=dt, n_plant=A.shape[0])


def sampled_loop(plant: Plant, K: DiscreteSystem, latency, disturbance=None) -> SampledLoop:
    """Close the discrete controller ``K`` (``u = K y``) around the exactly sampled room.

    Parameters
    ----------
    plant : Plant
        The room (e.g. the 51-mode truth plant): its control input is held by the zero-order
        hold, its sensor sampled, its energy channels ``plant.Ce`` measured.
    K : DiscreteSystem
        SISO discrete controller, sample period ``K.dt``.
    latency : int
        Samples from the microphone sample to the loudspeaker's hold.
    disturbance : str, optional
        The disturbance input the impulse enters (default the plant's first).
    """
    d = check_latency(latency)
    dt = float(K.dt)
    Bw = _disturbance(plant, disturbance)
    A, Bu, Cy, Ce = plant.A, plant.columns("control"), plant.rows("sensor"), plant.Ce
    if Bu.shape[1] != 1 or Cy.shape[0] != 1:
        raise ImplementError(f"the sampled loop is for one control and one sensor; the plant has "
                             f"controls {list(plant.controls)} and sensors {list(plant.sensors)}")
    if np.any(plant.feedthrough("sensor", "control")):
        raise ImplementError("the plant has a direct feed-through from its control to its sensor; "
                             "the sampled loop needs a strictly proper plant")
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    if Dk.shape != (1, 1):
        raise ImplementError(f"the sampled loop needs a SISO controller, got {Dk.shape[0]} x "
                             f"{Dk.shape[1]}")
    Phi, Gu = zoh(A, Bu, dt)
    n, nk = A.shape[0], Ak.shape[0]
    N = n + nk + d
    Acl = np.zeros((N, N))
    # v_k = Dk Cy x + Ck xk
    v_row = np.hstack([Dk @ Cy, Ck, np.zeros((1, d))])
    Acl[:n, :n] = Phi
    Acl[n:n + nk, :n] = Bk @ Cy
    Acl[n:n + nk, n:n + nk] = Ak
    if d == 0:
        Acl[:n] += Gu @ v_row
    else:
        Acl[:n, N - 1:] = Gu
        Acl[n + nk] = v_row[0]
        for j in range(1, d):
            Acl[n + nk + j, n + nk + j - 1] = 1.0
    x0 = np.concatenate([Bw, np.zeros(nk + d)])
    Ce_cl = np.hstack([Ce, np.zeros((Ce.shape[0], nk + d))])
    return SampledLoop(A=Acl, x0=x0, Ce=Ce_cl, dt=dt, n_plant=n, latency=d,
                       parts={"Phi": Phi, "Gu": Gu, "Cy": Cy, "Ak": Ak, "Bk": Bk, "Ck": Ck,
                              "Dk": Dk, "A": A, "Bu": Bu})


def sampled_spectrum(loop: SampledLoop, f_hz) -> np.ndarray:
    """The energy spectrum ``sum_channels |T C_e z (zI - Phi_cl)^-1 x0|^2`` at ``f_hz`` (SI units).

    Parameters
    ----------
    loop : SampledLoop
    f_hz : array_like
        Frequencies, Hz (0 .. fs/2).
    """
    f = np.asarray(f_hz, dtype=float)
    z = np.exp(2j * np.pi * f * loop.dt)
    lam, V = loop.eig()
    if "_modal" not in loop.parts:
        cond = np.linalg.cond(V)
        loop.parts["_modal"] = ((loop.Ce @ V, np.linalg.solve(V, loop.x0.astype(complex)))
                                if cond < 1e10 else None)
    if loop.parts["_modal"] is not None:
        CV, a = loop.parts["_modal"]
        X = CV @ (a[:, None] * (z[None, :] / (z[None, :] - lam[:, None])))
    else:
        # ill-conditioned eigenvectors (the delay line's Jordan block at z = 0): complex Schur form,
        # one triangular solve per frequency
        T, Z = sla.schur(loop.A.astype(complex), output="complex")
        CZ, b = loop.Ce @ Z, Z.conj().T @ loop.x0.astype(complex)
        eye = np.eye(T.shape[0])
        X = np.stack([CZ @ sla.solve_triangular(zi * eye - T, zi * b) for zi in z], axis=1)
    return np.sum(np.abs(loop.dt * X) ** 2, axis=0)


def sampled_energy(loop: SampledLoop, n_steps) -> tuple:
    """``(t_k, E(t_k))`` of the sampled impulse response, ``0 <= k < n_steps``.

    Parameters
    ----------
    loop : SampledLoop
    n_steps : int
        Number of samples.
    """
    n_steps = positive_int(n_steps, "n_steps", minimum=2)
    X = np.empty((loop.A.shape[0], n_steps))
    x = loop.x0.copy()
    for k in range(n_steps):
        X[:, k] = x
        x = loop.A @ x
    Y = loop.Ce @ X
    return np.arange(n_steps) * loop.dt, np.sum(Y * Y, axis=0)


@dataclass(frozen=True)
class SampledMetrics:
    """The numbers of a sampled loop with the truth model (``results.json``'s key names).

    Attributes
    ----------
    stable_with_truth : bool
    spectral_radius : float
        Largest ``|z|`` of the closed-loop poles.
    reduction_db_at_mode1 : float or None
        Open minus closed level at the open room's mode-1 peak, dB.
    max_increase_db_residual : float or None
        Largest closed minus open level in the residual band, from truth mode ``n + 1`` to
        ``f_max_hz`` (``n`` the nominal model's mode count), dB.
    max_increase_hz_residual : float or None
        Where it occurs, Hz.
    max_increase_db_any, max_increase_hz_any : float or None
        The largest increase over 0 < f <= fs/2, dB, and where, Hz (results.json's names).
    max_increase_db_below_mode1, max_increase_hz_below_mode1 : float or None
        The same below the truth model's first natural frequency.
    max_reduction_db_controlled : float or None
        Largest open minus closed level in the controlled band, 0 Hz to truth mode ``n`` times
        ``1 + 3 zeta``, dB.
    decay_time_60db_s : float or None
    mode1_peak_hz : float or None
    """

    stable_with_truth: bool
    spectral_radius: float
    reduction_db_at_mode1: float | None = None
    max_increase_db_residual: float | None = None
    max_increase_hz_residual: float | None = None
    max_increase_db_any: float | None = None
    max_increase_hz_any: float | None = None
    max_increase_db_below_mode1: float | None = None
    max_increase_hz_below_mode1: float | None = None
    max_reduction_db_controlled: float | None = None
    decay_time_60db_s: float | None = None
    mode1_peak_hz: float | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def _grid(loop_open, loop, fs, n_points):
    f = np.linspace(0.0, fs / 2.0, int(n_points))
    extra = []
    for lp in (loop_open, loop):
        s = np.log(lp.poles().astype(complex)) / lp.dt
        fp = np.abs(s.imag) / (2 * np.pi)
        extra.append(fp[(fp > 0) & (fp < fs / 2)])
    return np.unique(np.concatenate([f] + extra))


def sampled_metrics(truth: Plant, loop: SampledLoop, open_loop: SampledLoop | None = None,
                    f_max_hz=1000.0, n_points=4000, zeta=0.01, duration_s=1.5,
                    with_spectra=False, n_controlled: int = PAPER_N_CONTROLLED):
    """Stability and the energy metrics of a sampled loop (see :class:`SampledMetrics`).

    Parameters
    ----------
    truth : Plant
        The room the loop was built on (its modal frequencies set the bands).
    loop : SampledLoop
    open_loop : SampledLoop, optional
        The sampled open room (default: built from ``truth``).
    f_max_hz : float
        Upper end of the residual band, Hz (the continuous run's ``f_max``).
    n_points : int
        Uniform points of the 0 .. fs/2 grid (plus the poles' frequencies).
    zeta : float
        Modal damping ratio (the controlled band's top, ``f_n (1 + 3 zeta)``).
    duration_s : float
        Horizon of ``E(t_k)`` for the decay time, s.
    with_spectra : bool
        Also return ``(f_hz, open_db, closed_db, t, E)``.
    n_controlled : int
        The nominal model's mode count ``n`` (sets the bands); default: the paper's 7, only for
        callers without a nominal model.
    """
    fs = 1.0 / loop.dt
    ol = open_loop or sampled_open_loop(truth, fs)
    rho = loop.spectral_radius
    if rho >= 1.0:
        m = SampledMetrics(stable_with_truth=False, spectral_radius=rho)
        return (m, None) if with_spectra else m
    fr = truth.modal_frequencies_hz
    f = _grid(ol, loop, fs, n_points)
    od, cd = to_db(sampled_spectrum(ol, f)), to_db(sampled_spectrum(loop, f))
    bands = frequency_bands(fr, n_controlled, zeta, f_max_hz)
    res = [float(v) if np.isfinite(v) else None          # NaN: an empty residual band
           for v in largest_increase(f, od, cd, bands.residual(f))]
    lo = bands.controlled(f)
    f_loc = np.linspace(0.95 * fr[0], min(1.05 * fr[0], 0.5 * (fr[0] + fr[1])), 801)
    f1 = float(f_loc[np.argmax(sampled_spectrum(ol, f_loc))])
    red1 = float(to_db(sampled_spectrum(ol, [f1]))[0] - to_db(sampled_spectrum(loop, [f1]))[0])
    t, E = sampled_energy(loop, max(2, int(round(duration_s * fs))))
    inc = increase_metrics(f, od, cd, fr, fs / 2, n_controlled)
    m = SampledMetrics(
        stable_with_truth=True, spectral_radius=rho, reduction_db_at_mode1=red1,
        max_increase_db_residual=res[0], max_increase_hz_residual=res[1],
        max_increase_db_any=inc.max_increase_db_any, max_increase_hz_any=inc.max_increase_hz_any,
        max_increase_db_below_mode1=inc.max_increase_db_below_mode1,
        max_increase_hz_below_mode1=inc.max_increase_hz_below_mode1,
        max_reduction_db_controlled=float(np.max(od[lo] - cd[lo])),
        decay_time_60db_s=decay_time(t, E), mode1_peak_hz=f1)
    return (m, (f, od, cd, t, E)) if with_spectra else m


def simulate_continuous(loop: SampledLoop, n_steps, reltol=1e-11, abstol=1e-14) -> np.ndarray:
    """The loop of :func:`sampled_loop` with the room integrated in continuous time.

    Between samples CasADi's CVODES integrates ``x' = A x + B_u u_k`` (``u_k`` held); the
    controller and the delay line run in discrete time. Returns the states ``x(t_k)`` of the room,
    shape ``(n_plant, n_steps)``, for the comparison with the matrix-exponential loop.

    Parameters
    ----------
    loop : SampledLoop
        From :func:`sampled_loop` (not the open room).
    n_steps : int
        Number of samples.
    reltol, abstol : float
        CVODES tolerances.
    """
    p = loop.parts
    A, Bu, Cy = p["A"], p["Bu"], p["Cy"]
    Ak, Bk, Ck, Dk = p["Ak"], p["Bk"], p["Ck"], p["Dk"]
    n, d = A.shape[0], loop.latency
    x = ca.MX.sym("x", n)
    u = ca.MX.sym("u", 1)
    F = ca.integrator("room", "cvodes", {"x": x, "p": u, "ode": ca.mtimes(ca.DM(A), x)
                                         + ca.mtimes(ca.DM(Bu), u)},
                      0.0, loop.dt, {"reltol": reltol, "abstol": abstol})
    xs = np.empty((n, n_steps))
    xr = loop.x0[:n].copy()
    xk = np.zeros(Ak.shape[0])
    q = [0.0] * d
    for k in range(n_steps):
        xs[:, k] = xr
        y = Cy @ xr
        v = float((Ck @ xk + Dk @ y)[0])
        xk = Ak @ xk + Bk @ y
        if d:
            uk = q[-1]
            q = [v] + q[:-1]
        else:
            uk = v
        xr = np.asarray(F(x0=xr, p=uk)["xf"]).ravel()
    return xs
