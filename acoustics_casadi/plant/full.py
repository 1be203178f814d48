"""The full FEM state-space model of the sound field (Eq. 13), for checks of the modal reduction.

(The modal model of Eq. 21 is :func:`acoustics_casadi.plant.modal.modal_plant`.)

Full model (Eq. 13): state ``x = [phi; phi']`` at the FEM nodes,
``A_p = [[0, I], [-M^-1 K, -M^-1 D]]``, ``B_p = [0; M^-1 F]``, ``C_p = [0, rho C_s]``, ``B_w = I``,
energy output from the exact element factor. ``M^-1 K`` fills in, so this is for small meshes
(checks of the reduction); the descriptor form ``E x' = A_d x + B_d u`` with ``E = blkdiag(I, M)``
stays sparse and is returned as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from acoustics_casadi.plant import energy
from acoustics_casadi.plant.errors import PlantError
from acoustics_casadi.plant.signals import select

__all__ = ["full_plant", "FullPlant"]


@dataclass
class FullPlant:
    """Full FEM state-space model of Eq. 13 (state ``[phi; phi']``, sparse matrices).

    Attributes
    ----------
    A, B, Bw, Cp, Ce : scipy.sparse.csr_matrix
        ``x' = A x + Bw w2 + B u``, ``p = Cp x``, ``y_e = Ce x``.
    E_desc, A_desc, B_desc : scipy.sparse.csr_matrix
        Descriptor form ``E x' = A_d x + B_d u`` (no inverse of M, sparse).
    R : scipy.sparse.csr_matrix
        Energy weight ``E(x) = x^T R x`` (half the CasADi Hessian).
    input_names, output_names : list of str
    """

    A: sp.csr_matrix
    B: sp.csr_matrix
    Bw: sp.csr_matrix
    Cp: sp.csr_matrix
    Ce: sp.csr_matrix
    E_desc: sp.csr_matrix
    A_desc: sp.csr_matrix
    B_desc: sp.csr_matrix
    R: sp.csr_matrix
    input_names: list
    output_names: list

    @property
    def n_states(self):
        return self.A.shape[0]

    def to_statespace(self, max_states=4000) -> control.StateSpace:
        """Dense ``control.StateSpace`` (inputs: sources; outputs: sensors then e0..)."""
        if self.n_states > max_states:
            raise PlantError(f"{self.n_states} states are too many for a dense StateSpace "
                             f"(max_states = {max_states}); use the sparse matrices or a "
                             f"modal model")
        C = sp.vstack([self.Cp, self.Ce]).toarray()
        return control.ss(self.A.toarray(), self.B.toarray(), C,
                          np.zeros((C.shape[0], self.B.shape[1])),
                          inputs=self.input_names, outputs=self.output_names)


def full_plant(fem, inputs=None, outputs=None) -> FullPlant:
    """The full FEM model of Eq. 13, sparse, with its energy output (small meshes, for checks).

    Parameters
    ----------
    fem : AcousticFEM
        With sparse ``M, K, D``, ``F`` (ndof x n_sources), ``Cs`` (n_sensors x ndof),
        ``source_names``, ``sensor_names``, ``rho``, ``c`` and ``mesh``.
    inputs, outputs : str or list of str, optional
        Source and sensor names (default all).
    """
    iu, unames = select(inputs, fem.source_names, "source")
    iy, ynames = select(outputs, fem.sensor_names, "sensor")
    M = sp.csc_matrix(fem.M)
    K = sp.csr_matrix(fem.K)
    D = sp.csr_matrix(fem.D) if getattr(fem, "D", None) is not None else sp.csr_matrix(K.shape)
    F = np.asarray(fem.F, dtype=float)
    if F.ndim == 1:
        F = F[:, None]
    F = F[:, iu]
    n = M.shape[0]
    lu = spla.splu(M)
    MiK = lu.solve(K.toarray())
    MiD = lu.solve(D.toarray())
    MiF = lu.solve(F)
    I = sp.identity(n, format="csr")
    Z = sp.csr_matrix((n, n))
    A = sp.bmat([[Z, I], [sp.csr_matrix(-MiK), sp.csr_matrix(-MiD)]], format="csr")
    B = sp.csr_matrix(np.vstack([np.zeros_like(MiF), MiF]))
    Cs = sp.csr_matrix(fem.Cs)[iy]
    Cp = sp.hstack([sp.csr_matrix((len(iy), n)), fem.rho * Cs], format="csr")
    E_sym, x = energy.energy_expression(fem)
    R = energy.energy_weight(E_sym, x, sparse=True)
    if getattr(fem, "mesh", None) is not None:
        Ce = energy.element_energy_factor(fem)
    else:
        Ce = sp.csr_matrix(energy.energy_factor(R))
    E_desc = sp.bmat([[I, None], [None, M]], format="csr")
    A_desc = sp.bmat([[Z, I], [-K, -D]], format="csr")
    B_desc = sp.csr_matrix(np.vstack([np.zeros_like(F), F]))
    names = ynames + [f"e{k}" for k in range(Ce.shape[0])]
    return FullPlant(A=A, B=B, Bw=sp.identity(2 * n, format="csr"), Cp=Cp, Ce=sp.csr_matrix(Ce),
                     E_desc=E_desc, A_desc=A_desc, B_desc=B_desc, R=R,
                     input_names=unames, output_names=names)
