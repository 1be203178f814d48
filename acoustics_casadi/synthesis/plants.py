"""State-space models of the sound field: the full FEM model (Eq. 13) and the modal model (Eq. 21).

Modal model (the project's convention, :mod:`acoustics_casadi.modal_model`): state
``x = [Omega xi; xi']``, ``A = [[0, Omega], [-Omega, -Xi]]``, ``B = [0; G]``, microphone pressure
``p = [0, rho Psi(r)] x`` and energy output ``y_e = C_e x`` with ``|y_e|^2 = E(x)``.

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

from acoustics_casadi.core.checks import ArgumentTypeError
from acoustics_casadi.core.errors import InputError
from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.synthesis import energy

__all__ = ["SignalError", "PlantSizeError", "modal_plant", "modal_energy_output", "full_plant",
           "FullPlant", "select"]


class SignalError(InputError):
    """A source or sensor name that the model does not have."""


class PlantSizeError(InputError):
    """A plant too large for the dense form asked for."""


def select(names, available, kind):
    """Indices of ``names`` (a name, a list of names or None = all) in ``available``.

    Parameters
    ----------
    names : str, list of str or None
        The names asked for (None: all of ``available``).
    available : sequence of str
        The names the model has.
    kind : str
        ``"source"`` or ``"sensor"`` (for the message).

    Returns
    -------
    idx : list of int
    names : list of str
    """
    available = tuple(available)
    if names is None:
        return list(range(len(available))), list(available)
    if isinstance(names, str):
        names = [names]
    names = list(names)
    if not names:
        raise SignalError(f"no {kind} given; the model has {list(available)}")
    idx = []
    for nm in names:
        if nm not in available:
            raise SignalError(f"unknown {kind} {nm!r}; the model has {list(available)}. "
                              f"Name one of these (see the [[{kind}s]] entries of the model file).")
        idx.append(available.index(nm))
    if len(set(idx)) != len(idx):
        raise SignalError(f"{kind} names repeated: {names}")
    return idx, names


def modal_energy_output(model: ModalModel) -> np.ndarray:
    """``C_e`` of a modal model, derived from the CasADi energy expression.

    ``E(x)`` from :func:`energy.energy_expression`, ``R`` = half its CasADi Hessian, ``C_e`` from
    :func:`energy.energy_factor` (here ``sqrt(rho/2) I``).
    """
    E, x = energy.energy_expression(model)
    R = energy.energy_weight(E, x, sparse=False)
    return energy.energy_factor(R)


def modal_plant(model: ModalModel, inputs=None, outputs=None) -> control.StateSpace:
    """The modal-reduced plant (Eq. 21 in the project's state) as a named ``control.StateSpace``.

    Parameters
    ----------
    model : ModalModel
        Nominal or truth modal model.
    inputs : str or list of str, optional
        Source names (columns of B), default all sources.
    outputs : str or list of str, optional
        Sensor names (pressure outputs, Pa), default all sensors. The energy channels
        ``e0 .. e{r-1}`` (``|y_e|^2 = E`` in J) always follow.

    Returns
    -------
    control.StateSpace
        States ``x0..x{2n-1}`` = ``[Omega xi; xi']``, inputs = source names (strength q, 1/s),
        outputs = sensor names then ``e0..``; ``D = 0``.
    """
    if not isinstance(model, ModalModel):
        raise ArgumentTypeError(f"modal_plant needs a ModalModel, got {type(model).__name__}")
    iu, unames = select(inputs, model.source_names, "source")
    iy, ynames = select(outputs, model.sensor_names, "sensor")
    A, B, Cp, _ = model.state_matrices()
    Ce = modal_energy_output(model)
    C = np.vstack([Cp[iy], Ce])
    return control.ss(A, B[:, iu], C, np.zeros((C.shape[0], len(iu))),
                      inputs=unames, outputs=ynames + [f"e{k}" for k in range(Ce.shape[0])],
                      states=[f"x{k}" for k in range(A.shape[0])], name="modal_plant")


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
            raise PlantSizeError(f"{self.n_states} states are too many for a dense StateSpace "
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
