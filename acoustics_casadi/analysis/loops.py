"""Closed loops: a feedback controller ``u = K y`` connected to a modal plant (the truth model).

The plant is a :class:`~acoustics_casadi.modal.model.ModalModel` in the state
``x = [Omega xi; xi']``::

    x'  = A x + B_p w + B_u u          (w: primary source strength, u: control source strength)
    y   = C_p x                        (microphone pressure, Pa)
    y_e = C_e x,  |y_e|^2 = E(x)       (energy channels, C_e = sqrt(rho/2) I)

and the controller ``K`` (``control.StateSpace`` or anything with ``A, B, C, D``; input the
measured pressure, output the control source strength, sign convention ``u = K y``)::

    x_c' = A_c x_c + B_c y,   u = C_c x_c + D_c y

The closed loop has the state ``[x; x_c]``, the input ``w`` and the outputs ``[y_e; y; u]``::

    A_cl = [[A + B_u D_c C_p, B_u C_c], [B_c C_p, A_c]],   B_cl = [B_p; 0]

Without a controller: the open room (``A_cl = A``). :func:`pole_summary` gives stability and the
least-damped pole (frequency in Hz and damping ratio).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.core.errors import InputError

__all__ = ["ClosedLoop", "ClosedLoopError", "PoleSummary", "close_loop", "open_loop",
           "pole_summary", "controller_matrices"]


class ClosedLoopError(InputError):
    """A controller and a plant that cannot be connected."""


@dataclass(frozen=True)
class PoleSummary:
    """Stability facts of a set of poles.

    Attributes
    ----------
    stable : bool
        All poles strictly in the left half plane (``Re p < -tol``).
    max_real : float
        The largest real part, 1/s.
    least_damped_hz : float
        ``|Im p| / 2 pi`` of the least-damped pole (smallest damping ratio), Hz.
    least_damped_zeta : float
        Its damping ratio ``-Re p / |p|`` (negative for an unstable pole).
    """

    stable: bool
    max_real: float
    least_damped_hz: float
    least_damped_zeta: float


def pole_summary(poles, tol: float = 0.0) -> PoleSummary:
    """Stability and least-damped pole of ``poles`` (rad/s).

    The damping ratio of a pole ``p`` is ``zeta = -Re p / |p|``; a pole at the origin counts as
    ``zeta = 0`` (not stable).

    Parameters
    ----------
    poles : array_like
        Poles, rad/s.
    tol : float
        Stable means ``Re p < -tol`` for every pole, 1/s.
    """
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size == 0:
        return PoleSummary(True, -np.inf, float("nan"), float("nan"))
    mag = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -p.real / np.where(mag > 0, mag, 1.0), 0.0)
    k = int(np.argmin(zeta))
    return PoleSummary(stable=bool(np.all(p.real < -tol)), max_real=float(p.real.max()),
                       least_damped_hz=float(abs(p[k].imag) / (2 * np.pi)),
                       least_damped_zeta=float(zeta[k]))


def controller_matrices(K):
    """``(A_c, B_c, C_c, D_c)`` of a controller as 2-D float arrays (SISO or MIMO).

    Accepts a ``control.StateSpace``, an object with ``A, B, C, D`` attributes, a
    ``(A, B, C, D)`` tuple, or a plain number / matrix (a static gain).
    """
    if isinstance(K, tuple) and len(K) == 4:
        mats = K
    elif all(hasattr(K, a) for a in ("A", "B", "C", "D")):
        mats = (K.A, K.B, K.C, K.D)
    else:
        D = np.atleast_2d(np.asarray(K, dtype=float))
        mats = (np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)
    Ac, Bc, Cc, Dc = (np.atleast_2d(np.asarray(m, dtype=float)) for m in mats)
    n = Ac.shape[0] if Ac.size else 0
    Ac = Ac.reshape(n, n)
    Dc = Dc.reshape(Dc.shape)
    Bc = Bc.reshape(n, Dc.shape[1])
    Cc = Cc.reshape(Dc.shape[0], n)
    for name, m in (("A", Ac), ("B", Bc), ("C", Cc), ("D", Dc)):
        if not np.all(np.isfinite(m)):
            raise ClosedLoopError(f"the controller's {name} matrix holds NaN or inf")
    return Ac, Bc, Cc, Dc


@dataclass(frozen=True)
class ClosedLoop:
    """A plant with (or without) a feedback controller, as dense state-space matrices.

    Attributes
    ----------
    A : (n, n) ndarray
        Closed-loop state matrix, 1/s; state ``[x_plant; x_controller]``.
    B : (n, n_w) ndarray
        From the disturbance sources (the primary source(s)).
    C : (n_out, n) ndarray
        To the outputs ``[y_e (2 n_modes channels); microphones; control signals]``.
    D : (n_out, n_w) ndarray
        Zero for a strictly proper plant (the modal plant is).
    n_plant : int
        Number of plant states (the first ``n_plant`` entries of the state).
    output_names, input_names : tuple of str
    energy_rows : slice
        The rows of ``C`` that are the energy channels ``y_e`` (``|y_e|^2 = E``).
    label : str
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    n_plant: int
    input_names: tuple
    output_names: tuple
    energy_rows: slice
    label: str = ""

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def Ce(self) -> np.ndarray:
        """Energy output matrix (rows of ``C`` for ``y_e``)."""
        return self.C[self.energy_rows]

    @functools.cached_property
    def eigen(self) -> tuple:
        """``(lam, V)``: the eigendecomposition of ``A`` (rad/s), computed once per loop and
        shared by :meth:`poles` and the frequency responses of :mod:`.spectra`."""
        return np.linalg.eig(self.A)

    def poles(self) -> np.ndarray:
        """Closed-loop poles, rad/s."""
        return self.eigen[0].copy()

    def summary(self) -> PoleSummary:
        return pole_summary(self.poles())

    def energy(self, x: np.ndarray) -> np.ndarray:
        """``E = |C_e x|^2`` for states ``x`` of shape (n,) or (n, k)."""
        y = self.Ce @ x
        return np.sum(y * y, axis=0)

    def to_statespace(self):
        """The closed loop as a ``control.StateSpace`` with named signals."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, inputs=list(self.input_names),
                          outputs=list(self.output_names), name=self.label or None)


def _plant_parts(plant: ModalModel, primary, control, sensor):
    if not isinstance(plant, ModalModel):
        raise ClosedLoopError(f"the plant must be a ModalModel, got {type(plant).__name__}")
    A, B, Cp, Ce = plant.state_matrices()
    primary = [primary] if isinstance(primary, str) else list(primary)
    iw = [plant.source_index(n) for n in primary]
    iu = None
    if control is not None:
        control = [control] if isinstance(control, str) else list(control)
        iu = [plant.source_index(n) for n in control]
    sensor = [sensor] if isinstance(sensor, str) else list(sensor)
    iy = [plant.sensor_index(n) for n in sensor]
    return A, B, Cp, Ce, iw, iu, iy, primary, control, sensor


def open_loop(plant: ModalModel, primary="primary", sensor="mic", label="open room") -> ClosedLoop:
    """The room without control: from the primary source(s) to ``[y_e; microphones]``.

    Parameters
    ----------
    plant : ModalModel
    primary, sensor : str or list of str
        Disturbance source(s) and microphone(s) of ``plant``.
    label : str
    """
    A, B, Cp, Ce, iw, _, iy, primary, _, sensor = _plant_parts(plant, primary, None, sensor)
    C = np.vstack([Ce, Cp[iy]])
    n_e = Ce.shape[0]
    names = tuple(f"e{k}" for k in range(n_e)) + tuple(sensor)
    return ClosedLoop(A=A, B=B[:, iw], C=C, D=np.zeros((C.shape[0], len(iw))), n_plant=A.shape[0],
                      input_names=tuple(primary), output_names=names, energy_rows=slice(0, n_e),
                      label=label)


def close_loop(plant: ModalModel, K, primary="primary", control="control", sensor="mic",
               label="closed loop") -> ClosedLoop:
    """Connect the controller ``K`` (``u = K y``) to ``plant``.

    Parameters
    ----------
    plant : ModalModel
        The plant (e.g. the 51-mode truth model).
    K : control.StateSpace or (A, B, C, D) or array_like
        Controller: input the measured pressure(s) (Pa), output the control source strength(s),
        ``u = K y`` (no extra minus sign), physical time (s).
    primary, control, sensor : str or list of str
        Names of the disturbance source(s), the control source(s) and the microphone(s) in
        ``plant``.

    Returns
    -------
    ClosedLoop
        State ``[x; x_c]``, input the primary source, outputs ``[y_e; y; u]``.
    """
    A, B, Cp, Ce, iw, iu, iy, primary, control, sensor = _plant_parts(plant, primary, control, sensor)
    Ac, Bc, Cc, Dc = controller_matrices(K)
    ny, nu = len(iy), len(iu)
    if Dc.shape != (nu, ny):
        raise ClosedLoopError(
            f"the controller maps {Dc.shape[1]} input(s) to {Dc.shape[0]} output(s), but the loop "
            f"has {ny} sensor(s) {sensor} and {nu} control source(s) {control}: give a controller "
            f"with {ny} input(s) and {nu} output(s)")
    Bu, Cy, Bw = B[:, iu], Cp[iy], B[:, iw]
    n, nc = A.shape[0], Ac.shape[0]
    Acl = np.block([[A + Bu @ Dc @ Cy, Bu @ Cc], [Bc @ Cy, Ac]])
    Bcl = np.vstack([Bw, np.zeros((nc, Bw.shape[1]))])
    n_e = Ce.shape[0]
    Ccl = np.vstack([np.hstack([Ce, np.zeros((n_e, nc))]),
                     np.hstack([Cy, np.zeros((ny, nc))]),
                     np.hstack([Dc @ Cy, Cc])])
    names = tuple(f"e{k}" for k in range(n_e)) + tuple(sensor) + tuple(control)
    return ClosedLoop(A=Acl, B=Bcl, C=Ccl, D=np.zeros((Ccl.shape[0], Bw.shape[1])), n_plant=n,
                      input_names=tuple(primary), output_names=names, energy_rows=slice(0, n_e),
                      label=label)
