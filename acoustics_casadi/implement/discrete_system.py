"""A discrete-time state space: the controller a DSP runs (:class:`DiscreteSystem`).

Produced by :mod:`acoustics_casadi.implement.discretise` (ZOH, Tustin, the two design routes) and
consumed by the reduction, the second-order sections, the C code and the sampled-data check.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import control

__all__ = ["DiscreteSystem"]


@dataclass
class DiscreteSystem:
    """A discrete-time state space ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Matrices (SI units of the signals).
    dt : float
        Sample period, s.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def response(self, f_hz) -> np.ndarray:
        """Frequency response ``H(e^{j 2 pi f dt})``, shape ``(n_out, n_in, len(f))``."""
        z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * self.dt)
        n = self.order
        out = np.empty((self.C.shape[0], self.B.shape[1], z.size), dtype=complex)
        if n == 0:
            out[:] = self.D[:, :, None]
            return out
        lam, V = np.linalg.eig(self.A)
        if np.linalg.cond(V) < 1e8:
            CV, ViB = self.C @ V, np.linalg.solve(V, self.B)
            out[:] = np.einsum("ik,kl,kj->ijl", CV, 1.0 / (z[None, :] - lam[:, None]), ViB)
        else:
            eye = np.eye(n)
            for i, zi in enumerate(z):
                out[:, :, i] = self.C @ np.linalg.solve(zi * eye - self.A, self.B)
        return out + self.D[:, :, None]

    def to_statespace(self) -> control.StateSpace:
        import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
        return control.ss(self.A, self.B, self.C, self.D, self.dt)
