"""Textbook and benchmark H-infinity problems (used by the tests and scripts/bench_synthesis.py).

Each builder returns a :class:`GeneralizedPlant` (``u = K y``). Published optimal gammas and their
sources are listed in ``PUBLISHED`` (the tests cite them). COMPleib's data files are not available
here: :func:`compleib_like` builds regular plants of the same families (sizes, poles at ``s = 0``,
lightly damped modes, unstable modes), seeded, whose optimal gamma the tests compute by an
independent bisection.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import scipy.linalg as sla

from acoustics_casadi.synthesis.generalized import GeneralizedPlant

__all__ = ["PUBLISHED", "sp_2_11", "sp_3_8", "sp_9_3", "glover_mcfarlane", "gm_gamma_opt",
           "sb10fd_example", "compleib_like", "badly_scaled", "all_problems"]

#: name -> (published optimal gamma, source)
PUBLISHED = {
    "SP2.11": (1.37, "Skogestad & Postlethwaite, Multivariable Feedback Control, Example 2.11"),
    "SP3.8-1": (2.80, "Skogestad & Postlethwaite, Example 3.8, design 1 (wB1 = wB2 = 0.25)"),
    "SP3.8-2": (2.92, "Skogestad & Postlethwaite, Example 3.8, design 2 (wB1 = 0.25, wB2 = 25)"),
    "SP3.8-3": (6.73, "Skogestad & Postlethwaite, Example 3.8, design 3 (wB1 = 25, wB2 = 0.25)"),
    "SP9.3": (2.34, "Skogestad & Postlethwaite, Example 9.3 (Glover-McFarlane, gamma_min = 2.34)"),
}

_S = control.tf([1, 0], 1)


def _augw(g, w1, w2):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # python-control's FutureWarning on augw
        return control.augw(g, w1, w2)


def sp_2_11() -> GeneralizedPlant:
    """S/KS mixed sensitivity: ``G = 200 / ((10 s + 1)(0.05 s + 1)^2)``,
    ``W_P = (s / 1.5 + 10) / (s + 10 * 1e-4)``, ``W_u = 1``."""
    g = 200 / (10 * _S + 1) / (0.05 * _S + 1) ** 2
    wp = (_S / 1.5 + 10) / (_S + 10 * 1e-4)
    return GeneralizedPlant.from_statespace(_augw(g, wp, control.tf(1, 1)), 1, 1)


def sp_3_8(wb1: float, wb2: float) -> GeneralizedPlant:
    """MIMO S/KS: ``G = [[1, 1], [1 + 2 s, 2]] / (0.2 s^2 + 1.2 s + 1)`` (RHP zero at 0.5),
    ``W_P = diag((s / 1.5 + wB_i) / (s + wB_i 1e-4))``, ``W_u = I``.

    Parameters
    ----------
    wb1, wb2 : float
        The two bandwidths ``wB_i`` (rad/s).
    """
    den = [0.2, 1.2, 1]
    g = control.ss(control.tf([[[1], [1]], [[2, 1], [2]]], [[den, den], [den, den]]))
    wp = [control.ss((_S / 1.5 + wb) / (_S + wb * 1e-4)) for wb in (wb1, wb2)]
    return GeneralizedPlant.from_statespace(
        _augw(g, wp[0].append(wp[1]), control.ss([], [], [], np.eye(2))), 2, 2)


def glover_mcfarlane(G) -> GeneralizedPlant:
    """Robust stabilisation of the normalised coprime factors of a strictly proper ``G``:
    ``w = [w1 (output), w2 (input)]``, ``y = G (u + w2) + w1``, ``z = [y; u]``, so that
    ``T_zw = [I; K] (I - G K)^-1 [I, G]`` with ``u = K y`` (``D11 != 0``)."""
    G = control.ss(G)
    A, B, C = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    B1 = np.hstack([np.zeros((n, p)), B])
    C1 = np.vstack([C, np.zeros((m, n))])
    D11 = np.zeros((p + m, p + m))
    D11[:p, :p] = np.eye(p)
    D12 = np.vstack([np.zeros((p, m)), np.eye(m)])
    D21 = np.hstack([np.eye(p), np.zeros((p, m))])
    P = control.ss(A, np.hstack([B1, B]), np.vstack([C1, C]),
                   np.block([[D11, D12], [D21, np.zeros((p, m))]]))
    return GeneralizedPlant.from_statespace(P, p, m)


def gm_gamma_opt(G) -> float:
    """``gamma_opt = sqrt(1 + rho(X Z))`` of :func:`glover_mcfarlane` (McFarlane & Glover 1990;
    S&P Sec. 9.4.1): X, Z the stabilising solutions of the control and filter Riccati equations
    of ``G`` (strictly proper)."""
    G = control.ss(G)
    A, B, C = (np.asarray(M, dtype=float) for M in (G.A, G.B, G.C))
    X = sla.solve_continuous_are(A, B, C.T @ C, np.eye(B.shape[1]))
    Z = sla.solve_continuous_are(A.T, C.T, B @ B.T, np.eye(C.shape[0]))
    return float(np.sqrt(1.0 + np.max(np.abs(np.linalg.eigvals(X @ Z)))))


def sp_9_3_shaped():
    """The shaped plant of S&P Example 9.3: ``G W1``, ``W1 = (s + 2) / s`` (pole at s = 0)."""
    g = 200 / (10 * _S + 1) / (0.05 * _S + 1) ** 2
    return control.minreal(g * (_S + 2) / _S, verbose=False)


def sp_9_3() -> GeneralizedPlant:
    """Glover-McFarlane loop shaping of S&P Example 9.3 (shaped plant with a pole at s = 0)."""
    return glover_mcfarlane(sp_9_3_shaped())


def sb10fd_example() -> GeneralizedPlant:
    """The example of the SLICOT SB10FD documentation (6 states, 2 controls, 2 measurements;
    the documentation designs at gamma = 15)."""
    A = np.array([[-1.0, 0, 4, 5, -3, -2], [-2, 4, -7, -2, 0, 3], [-6, 9, -5, 0, 2, -1],
                  [-8, 4, 7, -1, -3, 0], [2, 5, 8, -9, 1, -4], [3, -5, 8, 0, 2, -6]])
    B = np.array([[-3.0, -4, -2, 1, 0], [2, 0, 1, -5, 2], [-5, -7, 0, 7, -2], [4, -6, 1, 1, -2],
                  [-3, 9, -8, 0, 5], [1, -2, 3, -6, -2]])
    C = np.array([[1.0, -1, 2, -4, 0, -3], [-3, 0, 5, -1, 1, 1], [-7, 5, 0, -8, 2, -2],
                  [9, -3, 4, 0, 3, 7], [0, 1, -2, 1, -6, -2]])
    D = np.array([[1.0, -2, -3, 0, 0], [0, 4, 0, 1, 0], [5, -3, -4, 0, 1], [0, 1, 0, 1, -3],
                  [0, 0, 1, 7, 1]])
    return GeneralizedPlant.from_statespace(control.ss(A, B, C, D), 2, 2)


#: family -> (states, controls, measurements, what characterises it)
_FAMILIES = {
    "AC": (5, 2, 2, "aircraft-like: a pole at s = 0 and a slow unstable mode"),
    "DIS": (8, 2, 2, "two weakly coupled 4-state subsystems"),
    "HE": (8, 2, 2, "helicopter-like: two unstable modes"),
    "NN": (3, 1, 1, "small academic unstable plant"),
    "EB": (10, 1, 1, "beam-like: five lightly damped modes (zeta = 0.005)"),
    "JE": (12, 2, 2, "engine-like: a pole at s = 0, spread time scales"),
}


def compleib_like(family: str, seed: int = 0, shift_zero_pole: float = 0.0) -> GeneralizedPlant:
    """A regular plant of a COMPleib family (not COMPleib's data: see the module docstring).

    ``x' = A x + B1 w + B2 u``, ``z = [C1z x; u]``, ``y = C2 x + [0, I] w`` with
    ``w = [w_x; w_y]`` (``D12 = [0; I]``, ``D21 = [0, I]``, ``D11 = 0``).

    Parameters
    ----------
    family : {"AC", "DIS", "HE", "NN", "EB", "JE"}
        See ``_FAMILIES``.
    seed : int
        Random seed of the entries.
    shift_zero_pole : float
        Move the pole at ``s = 0`` (AC, JE) to ``s = -shift_zero_pole``.
    """
    n, nu, ny, _ = _FAMILIES[family]
    rng = np.random.default_rng(seed)
    if family == "EB":
        w = np.array([1.0, 2.8, 5.5, 9.1, 13.6])
        blocks = [np.array([[0.0, wk], [-wk, -2 * 0.005 * wk]]) for wk in w]
        A = _block_diag(blocks)
        B2 = rng.standard_normal((n, nu))
        C2 = rng.standard_normal((ny, n))
    else:
        if family == "DIS":
            A = _block_diag([_stable_random(rng, 4), _stable_random(rng, 4)])
            A[:4, 4:] += 0.1 * rng.standard_normal((4, 4))
        elif family == "JE":
            A = _block_diag([_stable_random(rng, 6, scale=10.0), _stable_random(rng, 5, 0.3),
                             np.zeros((1, 1))])
            A[-1, :-1] = rng.standard_normal(n - 1)
        else:
            A = _stable_random(rng, n)
        if family == "AC":
            A[0, :] = 0.0                       # integrator state: pole at s = 0
            A[0, 1] = 1.0
            A[1, 1] = 0.2                       # slow unstable mode
            A[1, 0] = 0.0
        elif family in ("HE", "NN"):
            A += np.diag(np.r_[0.4, 0.25, np.zeros(n - 2)][:n])
        B2 = rng.standard_normal((n, nu))
        C2 = rng.standard_normal((ny, n))
    if shift_zero_pole and family in ("AC", "JE"):
        k = 0 if family == "AC" else n - 1
        A[k, k] -= shift_zero_pole
    B1 = np.hstack([rng.standard_normal((n, n)) * 0.5, np.zeros((n, ny))])
    nzx = max(2, n // 2)
    C1 = np.vstack([rng.standard_normal((nzx, n)), np.zeros((nu, n))])
    D12 = np.vstack([np.zeros((nzx, nu)), np.eye(nu)])
    D21 = np.hstack([np.zeros((ny, n)), np.eye(ny)])
    D11 = np.zeros((C1.shape[0], B1.shape[1]))
    P = control.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]),
                   np.block([[D11, D12], [D21, np.zeros((ny, nu))]]))
    return GeneralizedPlant.from_statespace(P, ny, nu)


def _stable_random(rng, n, scale=1.0):
    M = rng.standard_normal((n, n))
    return scale * (M - (np.max(np.linalg.eigvals(M).real) + 0.5) * np.eye(n))


def _block_diag(blocks):
    return sla.block_diag(*blocks)


def badly_scaled(gp: GeneralizedPlant, lo=-6.0, hi=6.0) -> GeneralizedPlant:
    """``gp`` with its states scaled by ``T = diag(logspace(lo, hi, n))``: ``x = T x~``
    (the same system, badly scaled matrices).

    Parameters
    ----------
    gp : GeneralizedPlant
        The plant.
    lo, hi : float
        Decades of the smallest and largest scale.
    """
    t = np.logspace(lo, hi, gp.nx)
    A = gp.A * t[None, :] / t[:, None]
    B = gp.B / t[:, None]
    C = gp.C * t[None, :]
    return GeneralizedPlant.from_statespace(control.ss(A, B, C, gp.D), gp.ny, gp.nu)


def all_problems() -> dict:
    """name -> GeneralizedPlant for every problem of this module (the benchmark's list)."""
    out = {"SP2.11": sp_2_11(), "SP3.8-1": sp_3_8(0.25, 0.25), "SP3.8-2": sp_3_8(0.25, 25.0),
           "SP3.8-3": sp_3_8(25.0, 0.25), "SP9.3": sp_9_3(),
           "GM 1/(s(s+1))": glover_mcfarlane(1 / (_S * (_S + 1))), "SB10FD": sb10fd_example()}
    for fam in _FAMILIES:
        out[f"{fam}-like"] = compleib_like(fam)
    return out
