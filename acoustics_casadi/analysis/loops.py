"""Closed loops: a feedback controller ``u = K y`` connected to a plant (the truth model).

The plant is any :class:`~acoustics_casadi.plant.plant.Plant` (a bare room, a room with
transducers), asked for its channels by role::

    x'  = A x + B_w w + B_u u          (w: the disturbances, u: the controls)
    y   = C_y x                        (the sensors: microphone pressure in Pa, or volts)
    y_e = C_e x,  |y_e|^2 = E(x)       (energy channels)

and the controller ``K`` (``control.StateSpace`` or anything with ``A, B, C, D``; input the
sensors, output the controls, sign convention ``u = K y``)::

    x_c' = A_c x_c + B_c y,   u = C_c x_c + D_c y

The closed loop has the state ``[x; x_c]``, the input ``w`` and the outputs ``[y_e; pressures;
sensors that are not pressures; u]``::

    A_cl = [[A + B_u D_c C_p, B_u C_c], [B_c C_p, A_c]],   B_cl = [B_p; 0]

Without a controller: the open room (``A_cl = A``). :func:`pole_summary` gives stability and the
least-damped pole (frequency in Hz and damping ratio).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.core.freqresp import FreqResp
from acoustics_casadi.plant.plant import Plant

__all__ = ["ClosedLoop", "PoleSummary", "close_loop", "open_loop",
           "pole_summary", "controller_matrices"]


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


#: Damping ratios within this relative distance of the least count as equal (:func:`pole_summary`).
ZETA_TIE = 1e-6


def pole_summary(poles, tol: float = 0.0) -> PoleSummary:
    """Stability and least-damped pole of ``poles`` (rad/s).

    The damping ratio of a pole ``p`` is ``zeta = -Re p / |p|``; a pole at the origin counts as
    ``zeta = 0`` (not stable). Of poles as little damped (``zeta`` within :data:`ZETA_TIE` of the
    least; a room with one modal damping for all its modes has dozens), the slowest, the one of
    the lowest ``|p|``, is reported.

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
    tied = np.flatnonzero(zeta <= zeta.min() + ZETA_TIE * max(abs(zeta.min()), 1e-300))
    k = int(tied[np.argmin(mag[tied])])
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
            raise AnalysisError(f"the controller's {name} matrix holds NaN or inf")
    return Ac, Bc, Cc, Dc


@dataclass(frozen=True, repr=False)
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

    Examples
    --------
    A room under a small static gain ``u = -1e-4 y``: 3 modes, 6 states, a stable loop:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> cl = ac.close_loop(ac.modal_plant(room, "primary", "control", "mic"), -1e-4)
    >>> isinstance(cl, ClosedLoop), cl.n_states, cl.summary().stable
    (True, 6, True)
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

    def __repr__(self):
        return (f"ClosedLoop({self.label or 'loop'}: {self.n_states} states ({self.n_plant} of "
                f"the plant); in {list(self.input_names)}; out "
                f"{self.energy_rows.stop - self.energy_rows.start} energy channels + "
                f"{list(self.output_names[self.energy_rows.stop:])})")

    @property
    def Ce(self) -> np.ndarray:
        """Energy output matrix (rows of ``C`` for ``y_e``)."""
        return self.C[self.energy_rows]

    @functools.cached_property
    def eigen(self) -> tuple:
        """``(lam, V)``: the eigendecomposition of ``A`` (rad/s), computed once per loop and
        shared by :meth:`poles` and the frequency responses of :mod:`.spectra`."""
        return np.linalg.eig(self.A)

    @functools.cached_property
    def response(self) -> FreqResp:
        """The frequency response of the whole loop (every input to every output), built once on
        :attr:`eigen`; :mod:`.spectra` takes the rows and columns it needs
        (:meth:`~acoustics_casadi.core.freqresp.FreqResp.select`)."""
        return FreqResp(self.A, self.B, self.C, self.D, eig=self.eigen)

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
        import control  # deferred: heavy (scipy.signal, matplotlib.pyplot); only this conversion
        return control.ss(self.A, self.B, self.C, self.D, inputs=list(self.input_names),
                          outputs=list(self.output_names), name=self.label or None)


def _as_plant(plant, what):
    if not isinstance(plant, Plant):
        raise AnalysisError(
            f"{what} needs a Plant, got {type(plant).__name__}; make one with "
            f"modal_plant(model, disturbances, controls, sensors) (a bare room) or "
            f"transducer_plant(...) (a room with a loudspeaker and a microphone)")
    if not plant.disturbances:
        raise AnalysisError(f"{what}: the plant has no disturbance input (give "
                            f"modal_plant(..., disturbances=...))")
    return plant


def _observed_rows(plant):
    """Rows of the loop's outputs from the plant: energy, pressures, then sensors that are not
    pressures; with their names."""
    idx = plant.output_index("energy") + plant.output_index("pressure")
    idx += [i for i in plant.output_index("sensor") if i not in idx]
    return idx, tuple(plant.outputs[i].name for i in idx)


def open_loop(plant: Plant, label="open room") -> ClosedLoop:
    """The room without control: from the disturbance(s) to ``[y_e; pressures; other sensors]``.

    Parameters
    ----------
    plant : Plant
    label : str

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> ol = ac.open_loop(ac.modal_plant(room, disturbances="primary"))
    >>> ol.summary().stable, ol.output_names[-1]
    (True, 'mic')
    """
    plant = _as_plant(plant, "open_loop")
    rows, names = _observed_rows(plant)
    n_e = len(plant.output_index("energy"))
    iw = plant.input_index("disturbance")
    return ClosedLoop(A=plant.A, B=plant.B[:, iw], C=plant.C[rows], D=plant.D[np.ix_(rows, iw)],
                      n_plant=plant.n_states, input_names=plant.disturbances, output_names=names,
                      energy_rows=slice(0, n_e), label=label)


def close_loop(plant: Plant, K, label="closed loop") -> ClosedLoop:
    """Connect the controller ``K`` (``u = K y``) to ``plant``.

    Parameters
    ----------
    plant : Plant
        The plant (e.g. the 51-mode truth model), with its disturbance, control and sensor
        channels.
    K : control.StateSpace or (A, B, C, D) or array_like
        Controller: input the plant's sensors, output its controls, ``u = K y`` (no extra minus
        sign), physical time (s).
    label : str

    Returns
    -------
    ClosedLoop
        State ``[x; x_c]``, input the disturbance(s), outputs ``[y_e; pressures; other sensors;
        u]``.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> cl = ac.close_loop(plant, -1e-4)          # a static gain u = -1e-4 y
    >>> cl.n_states, cl.output_names[-2:]
    (14, ('mic', 'control'))
    """
    plant = _as_plant(plant, "close_loop")
    Ac, Bc, Cc, Dc = controller_matrices(K)
    ny, nu = len(plant.sensors), len(plant.controls)
    if Dc.shape != (nu, ny):
        raise AnalysisError(
            f"the controller maps {Dc.shape[1]} input(s) to {Dc.shape[0]} output(s), but the loop "
            f"has {ny} sensor(s) {list(plant.sensors)} and {nu} control(s) "
            f"{list(plant.controls)}: give a controller with {ny} input(s) and {nu} output(s)")
    if np.any(plant.feedthrough("sensor", "control")):
        raise AnalysisError("the plant has a direct feed-through from its controls to its "
                            "sensors; close_loop needs a strictly proper plant")
    Bu, Cy, Bw = plant.columns("control"), plant.rows("sensor"), plant.columns("disturbance")
    A, n, nc = plant.A, plant.n_states, Ac.shape[0]
    Acl = np.block([[A + Bu @ Dc @ Cy, Bu @ Cc], [Bc @ Cy, Ac]])
    Bcl = np.vstack([Bw, np.zeros((nc, Bw.shape[1]))])
    rows, names = _observed_rows(plant)
    Co = plant.C[rows]
    Ccl = np.vstack([np.hstack([Co, np.zeros((Co.shape[0], nc))]), np.hstack([Dc @ Cy, Cc])])
    n_e = len(plant.output_index("energy"))
    return ClosedLoop(A=Acl, B=Bcl, C=Ccl, D=np.zeros((Ccl.shape[0], Bw.shape[1])), n_plant=n,
                      input_names=plant.disturbances, output_names=names + plant.controls,
                      energy_rows=slice(0, n_e), label=label)
