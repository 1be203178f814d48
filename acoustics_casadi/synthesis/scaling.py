"""The scaled copy of a generalized plant that the H-infinity synthesis works on.

Time scaled by ``omega0`` (:func:`default_omega0`: ``A~ = A / omega0``, ``B~ = B / omega0``),
states balanced (SLICOT TB01ID on the whole system matrix, via
:func:`acoustics_casadi.synthesis.assumptions.balanced_blocks`), control and measurement channels
normalised; :func:`_unscale_controller` maps a controller of the scaled plant back to physical
time and units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.synthesis.assumptions import balanced_blocks
from acoustics_casadi.synthesis.central import SlicotDesign
from acoustics_casadi.synthesis.generalized import GeneralizedPlant

__all__ = ["OMEGA0", "default_omega0"]

#: Time scale of the synthesis for plants built from a room model, rad/s (modes at ~10^3 rad/s).
OMEGA0 = 2.0 * np.pi * 1000.0


@dataclass
class _Scaled:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    omega0: float
    su: np.ndarray
    sy: np.ndarray
    nw: int
    nz: int
    _eig: tuple | None = None

    def eig(self):
        """Eigendecomposition ``(lam, V)`` of the scaled A, computed once."""
        if self._eig is None:
            self._eig = (np.linalg.eig(self.A) if self.A.size
                         else (np.zeros(0, complex), np.zeros((0, 0), complex)))
        return self._eig

    def blocks(self):
        nw, nz = self.nw, self.nz
        B, C, D = self.B, self.C, self.D
        return (self.A, B[:, :nw], B[:, nw:], C[:nz], C[nz:], D[:nz, :nw], D[:nz, nw:],
                D[nz:, :nw])

    @property
    def D22(self):
        return self.D[self.nz:, self.nw:]


def default_omega0(gp: GeneralizedPlant) -> float:
    """The synthesis time scale (rad/s): :data:`OMEGA0` for a plant built from a room model,
    else the spectral radius of A (1 when it is 0)."""
    if gp.plant is not None:
        return OMEGA0
    r = float(np.max(np.abs(np.linalg.eigvals(gp.A)))) if gp.nx else 0.0
    return r if np.isfinite(r) and r > 0 else 1.0


def _scale(gp: GeneralizedPlant, omega0: float) -> _Scaled:
    """The plant on the one balanced, scaled copy of :func:`balanced_blocks`."""
    (A, B1, B2, C1, C2, D11, D12, D21), su, sy = balanced_blocks(gp, omega0)
    D22 = gp.D22 * su[None, :] * sy[:, None]
    return _Scaled(A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, D22]]),
                   omega0, su, sy, gp.nw, gp.nz)


def _unscale_controller(out: SlicotDesign, sc: _Scaled, gp: GeneralizedPlant):
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    w0 = sc.omega0
    Ak = w0 * out.Ak
    Bk = w0 * out.Bk * sc.sy[None, :]
    Ck = sc.su[:, None] * out.Ck
    Dk = sc.su[:, None] * out.Dk * sc.sy[None, :]
    return control.ss(Ak, Bk, Ck, Dk, inputs=list(gp.sensors), outputs=list(gp.controls),
                      states=[f"xk{k}" for k in range(Ak.shape[0])], name="K_hinf")
