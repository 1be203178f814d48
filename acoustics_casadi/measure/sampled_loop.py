"""The sampled loop with the measured FIR: a time-domain simulation of the controller on the data.

Timing (as :mod:`acoustics_casadi.implement.discretise`): at sample ``k`` the controller reads
``y_k``, computes ``v_k = C x_k + D y_k`` and updates ``x_{k+1} = A x_k + B y_k``; the loudspeaker
plays ``u_k = v_{k-d}`` (latency ``d`` samples). The measured control path is the FIR
``g_j`` (``n_y x n_u``, the measured impulse response from the drive sample to the microphone
sample), so ``y_k = w_k + sum_j g_j u_{k-j}`` with ``w`` the microphones' signal without control
(here: the measured impulse response of a disturbance source). With ``d = 0`` and ``g_0 != 0``
the loop is algebraic in ``y_k`` and solved exactly.

A feedback loop cannot be vectorised over time; the loop over samples does the controller's
few-state update and the FIR lags inside the current block, while the older drives enter by one
FFT convolution per block (:func:`simulate_fir_loop`).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.implement.discrete_system import DiscreteSystem
from acoustics_casadi.implement.discretise import check_latency
from acoustics_casadi.measure.errors import MeasurementError

__all__ = ["simulate_fir_loop", "fir_length", "dtft"]


def fir_length(g, rel_energy: float = 1e-10) -> int:
    """Samples of the FIR ``g`` ``(n_y, n_u, n)`` that hold all but ``rel_energy`` of its energy.

    Examples
    --------
    >>> import numpy as np
    >>> fir_length(0.5 ** np.arange(100)[None, None, :], 1e-6)
    10
    """
    e = np.sum(np.asarray(g, dtype=float) ** 2, axis=(0, 1))
    tail = np.cumsum(e[::-1])[::-1]
    keep = np.nonzero(tail > rel_energy * tail[0])[0]
    return int(keep[-1] + 1) if keep.size else 1


def dtft(x, fs_hz, f_hz) -> np.ndarray:
    """``sum_k x[..., k] exp(-2j pi f k / fs)`` at each ``f_hz`` (exact, ``(..., n_f)``).

    Examples
    --------
    >>> import numpy as np
    >>> complex(np.round(dtft(np.r_[0.0, 1.0], 4.0, [1.0])[0], 12))
    -1j
    """
    x = np.asarray(x, dtype=float)
    k = np.arange(x.shape[-1])
    E = np.exp(-2j * np.pi * np.outer(np.atleast_1d(f_hz), k) / fs_hz)
    return x @ E.T


def _check(g, w, K):
    g = np.asarray(g, dtype=float)
    w = np.atleast_2d(np.asarray(w, dtype=float))
    if g.ndim != 3 or w.shape[0] != g.shape[0]:
        raise MeasurementError(f"the FIR must be (n_y, n_u, n) and the disturbance signal "
                               f"(n_y, N); got {g.shape} and {w.shape}")
    if K.D.shape != (g.shape[1], g.shape[0]):
        raise MeasurementError(f"the controller maps {K.D.shape[1]} microphones to {K.D.shape[0]} "
                               f"loudspeakers; the measured paths are {g.shape[0]} x "
                               f"{g.shape[1]}")
    return g, w


def simulate_fir_loop(g, w, K: DiscreteSystem, latency: int = 0, block: int = 128) -> np.ndarray:
    """Microphone signals ``(n_y, N)`` of the sampled loop ``y = w + g * u``, ``u = z^-d K y``.

    The FIR sum is split (a uniformly partitioned convolution): the drives of finished blocks of
    ``block`` samples reach the later samples through one FFT convolution per block; only the
    lags inside the current block are summed per sample (at most ``block`` terms), so a sample
    costs ``O(block)`` and not ``O(len(g))``.

    Parameters
    ----------
    g : (n_y, n_u, n) array_like
        Measured control-path impulse responses (truncate them first, :func:`fir_length`).
    w : (n_y, N) array_like
        The microphone signals without control (sets the simulated length).
    K : DiscreteSystem
        ``u = K y``, at the measurement's sample rate.
    latency : int
        ``d``, samples.
    block : int
        Samples per block of the partitioned convolution.

    Examples
    --------
    A one-sample path ``g = [0, 0.5]`` and a gain of ``-1``: ``y_k = w_k - 0.5 y_{k-1}``:

    >>> import numpy as np
    >>> K = DiscreteSystem(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), -np.eye(1), 1.0)
    >>> np.round(simulate_fir_loop([[[0.0, 0.5]]], [[1.0, 0.0, 0.0]], K)[0], 12).tolist()
    [1.0, -0.5, 0.25]
    """
    from scipy.signal import fftconvolve  # deferred: heavy (scipy.signal, scipy.stats)
    d = check_latency(latency)
    g, w = _check(g, w, K)
    ny, nu, L = g.shape
    N = w.shape[1]
    A, B, C, D = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
    g0 = g[:, :, 0]
    # lags 1 .. nb - 1 inside the block, time-major and reversed: the lags k - m of the drives
    # u[s0:k] (m = s0 .. k - 1) are the last (k - s0) * n_u columns of G_in
    nb = max(1, min(block, L))
    g_in = np.zeros((ny, nu, nb))
    g_in[:, :, 1:] = g[:, :, nb - 1:0:-1]        # position p holds lag nb - p
    G_in = np.ascontiguousarray(g_in.transpose(0, 2, 1).reshape(ny, nb * nu))
    acc = np.zeros((N + L + nb, ny))        # what finished blocks add to each later sample
    u = np.zeros((N + nb + d, nu))
    y = np.empty((N, ny))
    x = np.zeros(A.shape[0])
    solve = np.linalg.inv(np.eye(ny) - g0 @ D) if d == 0 else None
    wt = np.ascontiguousarray(w.T)
    for s0 in range(0, N, nb):                                   # blocks
        for k in range(s0, min(s0 + nb, N)):                     # samples (a feedback loop)
            i = k - s0
            r = wt[k] + acc[k]
            if i:
                r = r + G_in[:, (nb - i) * nu:] @ u[s0:k].ravel()
            if d == 0:
                yk = solve @ (r + g0 @ (C @ x))
                u[k] = C @ x + D @ yk
            else:
                yk = r + g0 @ u[k]
                u[k + d] = C @ x + D @ yk
            x = A @ x + B @ yk
            y[k] = yk
        e = min(s0 + nb, N)
        c = fftconvolve(g, u[s0:e].T[None, :, :], axes=-1).sum(axis=1)   # (n_y, L + b - 1)
        tail = c[:, e - s0:]
        acc[e:e + tail.shape[1]] += tail.T
    return y.T
