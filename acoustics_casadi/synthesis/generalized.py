"""The generalized plant of Eq. 20, assembled symbolically in CasADi from any :class:`Plant`.

States ``[x_a, x_s, x_p]`` (actuator weight on every control channel, performance weight on
every energy channel, the plant), inputs ``[w1, w2, u]`` (sensor noise at each sensor, process
noise entering the plant's room states through ``B_w``, the controls), outputs
``[z1, z2, z3, y]``::

    x_a' = A_a x_a + B_a u                 z1 = C_a x_a + D_a u
    x_s' = A_s x_s + B_s C_e x_p           z2 = alpha (C_s x_s + D_s C_e x_p)
    x_p' = A_p x_p + B_w w2 + B_u u        z3 = diag(weight) C_z x_p        (penalty outputs)
                                           y  = C_y x_p + N w1

with ``W_a = (A_a, B_a, C_a, D_a)`` and ``W_s = (A_s, B_s, C_s, D_s)`` in block-diagonal
copies, ``C_y`` the plant's sensor rows, ``N`` each sensor's output per pascal of noise and
``C_z`` its penalty rows (a loudspeaker's cone excursion: without it a constant voltage moves
the cone without radiating, an invariant zero at ``s = 0``). The right-hand sides are CasADi
``SX`` expressions and ``A .. D22`` their Jacobians (``casadi.jacobian``), evaluated once.

The same builder serves every plant (the bare room, the room with transducers, a room with a
leak state): it asks the plant for its channels by role.

alpha in this project's scaling: the plant is in physical time and SI units (``|C_e x_p|^2 = E``
in J, J/m in 2-D; ``B_w = I`` on the room's states; ``w1`` in Pa); the paper's 13 dB at its
largest alpha corresponds to ``alpha ~ 0.5`` here (the README's tables and its alpha sweep).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from acoustics_casadi.core.checks import ArgumentTypeError, positive
from acoustics_casadi.plant.plant import Plant
from acoustics_casadi.synthesis import weights as _weights
from acoustics_casadi.synthesis.assumptions import check_assumptions
from acoustics_casadi.synthesis.errors import SynthesisError

if TYPE_CHECKING:
    import control

__all__ = ["GeneralizedPlant", "Partition", "Weights", "generalized_plant",
           "check_assumptions"]


@dataclass(frozen=True)
class Weights:
    """The weighting filters of Eq. 20.

    Attributes
    ----------
    W_a : control.StateSpace
        Actuator weight, on each control channel (SISO) or square.
    W_s : control.StateSpace
        Performance weight, on each energy channel (SISO) or square.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> w = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> w.W_a.nstates, w.W_s.nstates
    (3, 2)
    """

    W_a: object
    W_s: object

    @classmethod
    def of(cls, weights) -> "Weights":
        """A :class:`Weights`, or a pair ``(W_a, W_s)`` (each a system or a filter config)."""
        if isinstance(weights, cls):
            return weights
        try:
            W_a, W_s = weights
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"weights must be Weights(W_a, W_s) or a pair (W_a, W_s), "
                                    f"got {type(weights).__name__}") from None
        return cls(_as_weight(W_a, "W_a"), _as_weight(W_s, "W_s"))


@dataclass(frozen=True)
class Partition:
    """Where each signal and state group of a generalized plant sits (slices).

    Inputs ``w1`` (sensor noise), ``w2`` (process noise), ``u``; outputs ``z1`` (``W_a u``),
    ``z2`` (``alpha W_s y_e``), ``z3`` (penalties), ``y``; states ``x_a``, ``x_s``, ``x_p``.
    Slices of inputs and outputs count within ``w`` / ``z`` (``u`` and ``y`` within their own).
    """

    w1: slice
    w2: slice
    z1: slice
    z2: slice
    z3: slice
    x_a: slice
    x_s: slice
    x_p: slice

    def state_names(self) -> list:
        """``x_a0, .., x_s0, .., x_p0, ..``: the state names the systems files carry."""
        names = []
        for part in ("x_a", "x_s", "x_p"):
            sl = getattr(self, part)
            names += [f"{part}{k}" for k in range(sl.stop - sl.start)]
        return names


@dataclass
class GeneralizedPlant:
    """Partitioned generalized plant ``P = [[A, B1, B2], [C1, D11, D12], [C2, D21, D22]]``.

    ::

              w = [w1; w2] ──►┌─────┐──► z = [z1; z2; z3]
                              │  P  │
                    u ───────►└─────┘──► y
                      └──────── K ◄──────┘          u = K y

    Attributes
    ----------
    A, B1, B2, C1, C2, D11, D12, D21, D22 : ndarray
        The blocks (physical time, SI units).
    sys : control.StateSpace
        The whole plant with named signals (inputs ``w1_*, w2_*, controls``; outputs
        ``z1_*, z2_*, z3_*, sensors``).
    alpha : float or None
        Weighting factor on ``W_s`` (None for a plant not built by :func:`generalized_plant`).
    plant : Plant or None
        The room the plant was built from (None for a plant given as a state space).
    weights : Weights or None
    partition : Partition or None
    Bw : ndarray or None
        The process-noise input matrix on the plant's states.
    uncertainty : object
        Room for uncertainty channels (none yet).

    Examples
    --------
    A room with 3 modes: its 6 states, 3 of ``W_a`` and 2 of ``W_s`` on each of the 6 energy
    channels ``y_e``:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> w = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> gp = ac.generalized_plant(ac.modal_plant(room, "primary", "control", "mic"), w, alpha=0.5)
    >>> gp.nx, gp.nu, gp.ny, gp.controls, gp.sensors
    (21, 1, 1, ['control'], ['mic'])
    """

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    D22: np.ndarray
    sys: control.StateSpace
    alpha: float | None = None
    plant: Plant | None = None
    weights: Weights | None = None
    partition: Partition | None = None
    Bw: np.ndarray | None = None
    uncertainty: object = field(default=None)

    @property
    def nx(self):
        return self.A.shape[0]

    @property
    def nw(self):
        return self.B1.shape[1]

    @property
    def nu(self):
        return self.B2.shape[1]

    @property
    def nz(self):
        return self.C1.shape[0]

    @property
    def ny(self):
        return self.C2.shape[0]

    @property
    def B(self):
        return np.hstack([self.B1, self.B2])

    @property
    def C(self):
        return np.vstack([self.C1, self.C2])

    @property
    def D(self):
        D = np.empty((self.nz + self.ny, self.nw + self.nu))
        D[:self.nz, :self.nw], D[:self.nz, self.nw:] = self.D11, self.D12
        D[self.nz:, :self.nw], D[self.nz:, self.nw:] = self.D21, self.D22
        return D

    @property
    def controls(self) -> list:
        """Names of the control inputs ``u`` (the controller's outputs)."""
        return list(self.sys.input_labels[self.nw:])

    @property
    def sensors(self) -> list:
        """Names of the measurements ``y`` (the controller's inputs)."""
        return list(self.sys.output_labels[self.nz:])

    def __repr__(self):
        a = "" if self.alpha is None else f", alpha = {self.alpha:g}"
        src = f" of {self.plant.label}" if self.plant is not None else ""
        return (f"GeneralizedPlant({self.nx} states, w {self.nw}, u {self.nu}, z {self.nz}, "
                f"y {self.ny}{a}{src})")

    @classmethod
    def from_statespace(cls, sys, nmeas, ncon, alpha=None):
        """Partition any ``control.StateSpace``: the last ``ncon`` inputs are u, the last
        ``nmeas`` outputs are y.

        Examples
        --------
        >>> import control
        >>> from acoustics_casadi.synthesis.generalized import GeneralizedPlant
        >>> P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
        >>> gp = GeneralizedPlant.from_statespace(P, 1, 1)
        >>> gp.nw, gp.nu, gp.nz, gp.ny
        (1, 1, 1, 1)
        """
        import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only at design time
        sys = control.ss(sys)
        nin, nout = sys.ninputs, sys.noutputs
        if not (0 < ncon < nin and 0 < nmeas < nout):
            raise SynthesisError(f"need 0 < ncon < {nin} inputs and 0 < nmeas < {nout} outputs, "
                                 f"got ncon={ncon}, nmeas={nmeas}")
        nw, nz = nin - ncon, nout - nmeas
        A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        return cls(A=A, B1=B[:, :nw], B2=B[:, nw:], C1=C[:nz], C2=C[nz:], D11=D[:nz, :nw],
                   D12=D[:nz, nw:], D21=D[nz:, :nw], D22=D[nz:, nw:], sys=sys, alpha=alpha)


def _kron_eye(n, M):
    return np.kron(np.eye(n), np.asarray(M, dtype=float))


def _weight_blocks(W, n, name):
    """Block-diagonal copies of a SISO weight on n channels (or a square n x n weight as is)."""
    W = _weights.check_weight(W, name)
    if W.ninputs == 1 and W.noutputs == 1:
        return _kron_eye(n, W.A), _kron_eye(n, W.B), _kron_eye(n, W.C), _kron_eye(n, W.D)
    if W.ninputs == n and W.noutputs == n:
        return W.A, W.B, W.C, W.D
    raise SynthesisError(
        f"{name} must be SISO (applied to each of the {n} channels) or {n}x{n}, "
        f"got {W.noutputs}x{W.ninputs}")


def _as_weight(W, name):
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only at design time
    if isinstance(W, (control.StateSpace, control.TransferFunction)):
        return _weights.check_weight(W, name)
    return _weights.from_config(W)


def _process_noise(plant: Plant, Bw):
    if Bw is None:
        return plant.noise_input()
    Bw = np.asarray(Bw, dtype=float)
    if Bw.ndim != 2 or Bw.shape[0] != plant.n_states:
        raise SynthesisError(f"Bw must have {plant.n_states} rows (one per state of the plant), "
                             f"got shape {Bw.shape}")
    return Bw


def _jacobians(plant, Bw, Wa, Ws, alpha):
    """The blocks of Eq. 20 as CasADi Jacobians of the symbolic interconnection."""
    Ap, Bu, Cy, Ce = plant.A, plant.columns("control"), plant.rows("sensor"), plant.Ce
    pen = [s for s in plant.outputs if s.has("penalty")]
    Cz = np.diag([s.weight for s in pen]) @ plant.rows("penalty") if pen else np.zeros((0, Ap.shape[0]))
    N = plant.sensor_noise()
    (Aa, Ba, Ca, Da), (As, Bs, Cs, Ds) = Wa, Ws
    DM = ca.DM
    xa, xs, xp = (ca.SX.sym(nm, M.shape[0]) for nm, M in (("x_a", Aa), ("x_s", As), ("x_p", Ap)))
    w1, w2, u = ca.SX.sym("w1", N.shape[1]), ca.SX.sym("w2", Bw.shape[1]), ca.SX.sym("u", Bu.shape[1])
    ye = ca.mtimes(DM(Ce), xp)
    rhs = ca.vertcat(ca.mtimes(DM(Aa), xa) + ca.mtimes(DM(Ba), u),
                     ca.mtimes(DM(As), xs) + ca.mtimes(DM(Bs), ye),
                     ca.mtimes(DM(Ap), xp) + ca.mtimes(DM(Bw), w2) + ca.mtimes(DM(Bu), u))
    outs = ca.vertcat(ca.mtimes(DM(Ca), xa) + ca.mtimes(DM(Da), u),
                      alpha * (ca.mtimes(DM(Cs), xs) + ca.mtimes(DM(Ds), ye)),
                      ca.mtimes(DM(Cz), xp),
                      ca.mtimes(DM(Cy), xp) + ca.mtimes(DM(N), w1))
    x, w = ca.vertcat(xa, xs, xp), ca.vertcat(w1, w2)
    f = ca.Function("P", [x, w, u], [ca.jacobian(rhs, x), ca.jacobian(rhs, w), ca.jacobian(rhs, u),
                                     ca.jacobian(outs, x), ca.jacobian(outs, w),
                                     ca.jacobian(outs, u)],
                    ["x", "w", "u"], ["A", "B1", "B2", "C", "Dw", "Du"])
    vals = f(x=np.zeros(x.shape[0]), w=np.zeros(w.shape[0]), u=np.zeros(u.shape[0]))
    return {k: np.asarray(ca.densify(v).full(), dtype=float) for k, v in vals.items()}, Cz.shape[0]


def generalized_plant(plant: Plant, weights, alpha, *, Bw=None) -> GeneralizedPlant:
    """The generalized plant of Eq. 20 for any :class:`~acoustics_casadi.plant.plant.Plant`.

    Parameters
    ----------
    plant : Plant
        The design model (:func:`~acoustics_casadi.plant.modal.modal_plant`,
        :func:`~acoustics_casadi.plant.transducers.transducer_plant`, ...); its control inputs
        are ``u``, its sensors ``y``, its energy channels weighted by ``W_s``, its penalty
        outputs ``z3``.
    weights : Weights or (W_a, W_s)
        Actuator weight (on each control channel) and performance weight (on each energy
        channel): ``control.StateSpace``, ``TransferFunction`` or filter config; SISO or square.
    alpha : float
        Weighting factor > 0 multiplying ``W_s``.
    Bw : (n, nw2) array_like, optional
        Process-noise input matrix; default the identity on the plant's room states.

    Returns
    -------
    GeneralizedPlant
        ``3 + 2 * (2n) + 2n`` states for the paper's weights and a bare ``n``-mode room
        (45 for 7 modes).

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> weights = (ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> gp = ac.generalized_plant(plant, weights, alpha=0.5)
    >>> gp.nx, gp.controls, gp.sensors, gp.partition.x_p
    (45, ['control'], ['mic'], slice(31, 45, None))
    """
    if not isinstance(plant, Plant):
        raise ArgumentTypeError(
            f"generalized_plant needs a Plant, got {type(plant).__name__}; make one with "
            f"modal_plant(model, disturbances, controls, sensors) or transducer_plant(...)")
    alpha = positive(alpha, "alpha")
    w = Weights.of(weights)
    if not plant.controls or not plant.sensors:
        raise SynthesisError(f"the plant needs control inputs and sensors for a design; it has "
                             f"controls {list(plant.controls)}, sensors {list(plant.sensors)}")
    Bw = _process_noise(plant, Bw)
    Wa = _weight_blocks(w.W_a, len(plant.controls), "W_a")
    Ws = _weight_blocks(w.W_s, plant.Ce.shape[0], "W_s")
    J, n_pen = _jacobians(plant, Bw, Wa, Ws, alpha)
    nxa, nxs, nxp = Wa[0].shape[0], Ws[0].shape[0], plant.n_states
    nz1, nz2 = Wa[2].shape[0], Ws[2].shape[0]
    nz, ny = nz1 + nz2 + n_pen, len(plant.sensors)
    A, C, Dw, Du = J["A"], J["C"], J["Dw"], J["Du"]
    sens = [s for s in plant.outputs if s.has("sensor")]
    win = [f"w1_{s.position or s.name}" for s in sens] + [f"w2_{k}" for k in range(Bw.shape[1])]
    zout = ([f"z1_{c}" for c in plant.controls] if nz1 == len(plant.controls)
            else [f"z1_{k}" for k in range(nz1)]) + [f"z2_e{k}" for k in range(nz2)] + \
        [f"z3_{s.name}" for s in plant.outputs if s.has("penalty")]
    part = Partition(w1=slice(0, ny), w2=slice(ny, ny + Bw.shape[1]), z1=slice(0, nz1),
                     z2=slice(nz1, nz1 + nz2), z3=slice(nz1 + nz2, nz), x_a=slice(0, nxa),
                     x_s=slice(nxa, nxa + nxs), x_p=slice(nxa + nxs, nxa + nxs + nxp))
    states = ([f"xa{k}" for k in range(nxa)] + [f"xs{k}" for k in range(nxs)]
              + [f"xp{k}" for k in range(nxp)])
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only at design time
    sys = control.ss(A, np.hstack([J["B1"], J["B2"]]), C, np.hstack([Dw, Du]),
                     inputs=win + list(plant.controls), outputs=zout + list(plant.sensors),
                     states=states, name="generalized_plant")
    return GeneralizedPlant(A=A, B1=J["B1"], B2=J["B2"], C1=C[:nz], C2=C[nz:], D11=Dw[:nz],
                            D12=Du[:nz], D21=Dw[nz:], D22=Du[nz:], sys=sys, alpha=alpha,
                            plant=plant, weights=w, partition=part, Bw=Bw)
