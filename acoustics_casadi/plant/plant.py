"""The one plant type: a state-space model of a room with named, typed channels.

Every room kind the project knows is a :class:`Plant`: the bare modal model
(:func:`~acoustics_casadi.plant.modal.modal_plant`), the room coupled with a loudspeaker and a
microphone (:func:`~acoustics_casadi.plant.transducers.transducer_plant`), the analytic and FEM
truth models (modal models too). The generalized plant, the designs, the closed loops, the
spectra and the DSP export take a :class:`Plant` and ask it for its channels by role; none of
them switches on what kind of room it is.

Conventions: physical time (s), SI units; ``x' = A x + B u_all``, ``y_all = C x + D u_all``
over all inputs and outputs in the order of :attr:`Plant.inputs` / :attr:`Plant.outputs`. The
states need not come in modal pairs (the transducers' states, a leak state).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from acoustics_casadi.core.freqresp import FreqResp
from acoustics_casadi.plant.errors import PlantError, SignalError
from acoustics_casadi.plant.signals import INPUT_ROLES, OUTPUT_ROLES, select

__all__ = ["Plant", "FrequencyResponse"]


class FrequencyResponse:
    """The frequency-response half of a plant: named channels and ``freqresp``.

    A plant known only by measured responses implements this much; :class:`Plant` implements
    it from its state-space matrices.

    Examples
    --------
    Every :class:`Plant` is one, with its responses from its state-space matrices:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> isinstance(plant, FrequencyResponse), plant.freqresp([50.0, 121.4]).shape
    (True, (1, 1, 2))
    """

    inputs: tuple
    outputs: tuple

    def freqresp(self, f_hz, inputs="control", outputs="sensor") -> np.ndarray:
        raise NotImplementedError

    def input_names(self, role: str | None = None) -> list:
        """Names of the inputs (with ``role``, only those playing it), in order."""
        return [s.name for s in self.inputs if role is None or s.has(role)]

    def output_names(self, role: str | None = None) -> list:
        """Names of the outputs (with ``role``, only those playing it), in order."""
        return [s.name for s in self.outputs if role is None or s.has(role)]

    @property
    def disturbances(self) -> tuple:
        """Names of the disturbance inputs."""
        return tuple(self.input_names("disturbance"))

    @property
    def controls(self) -> tuple:
        """Names of the control inputs (the controller's outputs)."""
        return tuple(self.input_names("control"))

    @property
    def sensors(self) -> tuple:
        """Names of the sensor outputs (the controller's inputs)."""
        return tuple(self.output_names("sensor"))

    @property
    def pressures(self) -> tuple:
        """Names of the outputs that are the pressure (Pa) at a microphone position."""
        return tuple(self.output_names("pressure"))

    def _index(self, signals, role, names, roles):
        if role is not None and role not in roles:
            raise SignalError(f"unknown role {role!r} for this side of the plant; the roles are "
                              f"{list(roles)}")
        have = [s.name for s in signals if role is None or s.has(role)]
        idx, _ = select(names, have, role or "channel")
        pos = [s.name for s in signals]
        return [pos.index(have[i]) for i in idx]

    def input_index(self, role: str | None = None, names=None) -> list:
        """Columns of the inputs playing ``role`` (``names``: those, in that order)."""
        return self._index(self.inputs, role, names, INPUT_ROLES)

    def output_index(self, role: str | None = None, names=None) -> list:
        """Rows of the outputs playing ``role`` (``names``: those, in that order)."""
        return self._index(self.outputs, role, names, OUTPUT_ROLES)

    def unit(self, name: str) -> str:
        """The unit of the channel ``name`` (an input or an output)."""
        for s in self.inputs + self.outputs:
            if s.name == name:
                return s.unit
        raise SignalError(f"no channel {name!r}; there are "
                          f"{[s.name for s in self.inputs + self.outputs]}")


@dataclass(frozen=True, eq=False, repr=False)
class Plant(FrequencyResponse):
    """A room as a linear system with named channels.

    Parameters
    ----------
    A, B, C, D : ndarray
        State space over all inputs and outputs (``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``).
    inputs, outputs : tuple of Signal
        One per column of ``B`` and row of ``C``.
    modal_frequencies_hz : (k,) ndarray
        Natural frequencies of the room's modes, Hz (they set the bands of the metrics).
    noise_states : slice
        The states the process noise ``w2`` of the generalized plant enters (the room's).
    label : str
        Where the model comes from ("FEM P1, 525 dofs", "analytic rectangle", ...).
    description : str
        One sentence on the state and the channels (written with the systems files).
    parts : dict
        Name -> slice of the state (``"room"``, ``"compliance"`` (the room's 0 Hz mode, one state),
        ``"loudspeaker"``, ``"microphone"``, ...).
    transducers : object, optional
        The loudspeaker and microphone in the plant (:class:`~acoustics_casadi.plant.
        transducers.TransducerSet`), None for a bare room.
    model : ModalModel, optional
        The room's modal model the plant was made from.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> plant
    Plant(analytic rectangle 1.4 m x 1.17 m, 7 modes: 14 states; in primary [disturbance, 1/s], control [control, 1/s]; out mic [sensor+pressure, Pa], e0..e13 [energy]; modes 121-315 Hz)
    >>> plant.controls, plant.sensors
    (('control',), ('mic',))
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple
    outputs: tuple
    modal_frequencies_hz: np.ndarray
    noise_states: slice
    label: str = ""
    description: str = ""
    parts: dict = field(default_factory=dict)
    transducers: object = None
    model: object = None

    def __post_init__(self):
        A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in
                      (self.A, self.B, self.C, self.D))
        n = A.shape[0]
        A = A.reshape(n, n)
        if B.shape != (n, len(self.inputs)) or C.shape != (len(self.outputs), n):
            raise PlantError(f"B must be ({n}, {len(self.inputs)}) and C ({len(self.outputs)}, "
                             f"{n}) for {len(self.inputs)} inputs and {len(self.outputs)} "
                             f"outputs, got {B.shape} and {C.shape}")
        if D.shape != (len(self.outputs), len(self.inputs)):
            raise PlantError(f"D must be ({len(self.outputs)}, {len(self.inputs)}), got {D.shape}")
        for what, sig in (("input", self.inputs), ("output", self.outputs)):
            names = [s.name for s in sig]
            if len(set(names)) != len(names):
                raise PlantError(f"{what} names repeated: {names}")
        for nm, m in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(m)):
                raise PlantError(f"the plant's {nm} matrix holds NaN or inf")
        for k, v in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, k, v)
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "modal_frequencies_hz",
                           np.asarray(self.modal_frequencies_hz, dtype=float).ravel())

    # ------------------------------------------------------------------ views
    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_modes(self) -> int:
        """Number of room modes (the bands of the metrics are counted in them)."""
        return int(self.modal_frequencies_hz.size)

    def columns(self, role: str, names=None) -> np.ndarray:
        """The columns of ``B`` of the inputs playing ``role`` (``names``: those only)."""
        return self.B[:, self.input_index(role, names)]

    def rows(self, role: str, names=None) -> np.ndarray:
        """The rows of ``C`` of the outputs playing ``role`` (``names``: those only)."""
        return self.C[self.output_index(role, names)]

    def feedthrough(self, out_role: str, in_role: str) -> np.ndarray:
        """The block of ``D`` from the inputs playing ``in_role`` to the outputs ``out_role``."""
        return self.D[np.ix_(self.output_index(out_role), self.input_index(in_role))]

    @property
    def Ce(self) -> np.ndarray:
        """Energy output rows, ``|Ce x|^2 = E`` (J, J/m in 2-D)."""
        return self.rows("energy")

    def noise_input(self) -> np.ndarray:
        """``B_w``: the identity on :attr:`noise_states`, zero elsewhere (process noise)."""
        idx = np.arange(self.n_states)[self.noise_states]
        Bw = np.zeros((self.n_states, idx.size))
        Bw[idx, np.arange(idx.size)] = 1.0
        return Bw

    def sensor_noise(self) -> np.ndarray:
        """``D21`` of the sensor noise: diag of each sensor's output per pascal of noise."""
        return np.diag([s.noise_per_pa for s in self.outputs if s.has("sensor")])

    def _first(self, role: str):
        """The first channel of ``role``: ``"sensor"`` among the outputs, else the inputs."""
        return next(s for s in (self.outputs if role == "sensor" else self.inputs) if s.has(role))

    @property
    def controller_units(self) -> str:
        """What a controller ``u = K y`` of this plant takes and gives, in words and units."""
        y, u = self._first("sensor"), self._first("control")
        return (f"{y.quantity or 'sensor'} ({y.unit}) in, "
                f"{u.quantity or 'control'} ({u.unit}) out")

    @property
    def loop_unit(self) -> str:
        """The unit of the plant from its (first) loudspeaker to its (first) microphone, that of
        a model error ``Delta`` and of ``W_a``: ``Pa·s`` for a pressure per source strength
        (1/s), ``V/V`` with transducers."""
        sensor, control = self._first("sensor").unit, self._first("control").unit
        if (sensor, control) == ("Pa", "1/s"):
            return "Pa·s"
        return f"{sensor}/{control}" if sensor == control else f"{sensor}/({control})"

    # ------------------------------------------------------------------ responses
    def freqresp(self, f_hz, inputs="control", outputs="sensor") -> np.ndarray:
        """Frequency response ``G(j 2 pi f)`` between channels, ``(n_out, n_in, k)`` complex.

        Parameters
        ----------
        f_hz : (k,) array_like
            Frequencies, Hz.
        inputs, outputs : str or list of str
            A role (``"control"``, ``"sensor"``, ...) or a list of channel names.

        Examples
        --------
        >>> import numpy as np
        >>> import acoustics_casadi as ac
        >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
        ...                                 {"primary": {"point": [0.0, 0.0]},
        ...                                  "control": {"point": [1.40, 1.17]}},
        ...                                 {"mic": [1.34, 1.11]})
        >>> G = ac.modal_plant(room, "primary", "control", "mic").freqresp([50.0, 121.4])
        >>> G.shape
        (1, 1, 2)
        """
        iu = self._channels(self.inputs, inputs, self.input_index)
        iy = self._channels(self.outputs, outputs, self.output_index)
        f = np.atleast_1d(np.asarray(f_hz, dtype=float)).ravel()
        G = FreqResp(self.A, self.B[:, iu], self.C[iy], self.D[np.ix_(iy, iu)])(2 * np.pi * f)
        return np.moveaxis(G, 0, -1)

    @staticmethod
    def _channels(signals, which, index):
        """Indices of a role (a role's name) or of a list of channel names."""
        if isinstance(which, str) and which in INPUT_ROLES + OUTPUT_ROLES:
            return index(which)
        return index(None, which)

    def to_statespace(self, inputs=("disturbance", "control"), outputs=("sensor", "energy")):
        """A named ``control.StateSpace`` of the channels playing the given roles, in that
        order (default: every input; the sensors, then the energy channels)."""
        iu = [i for r in inputs for i in self.input_index(r)]
        iy = [i for r in outputs for i in self.output_index(r)]
        import control  # deferred: heavy (scipy.signal, matplotlib.pyplot); only this conversion
        return control.ss(self.A, self.B[:, iu], self.C[iy], self.D[np.ix_(iy, iu)],
                          inputs=[self.inputs[i].name for i in iu],
                          outputs=[self.outputs[i].name for i in iy],
                          states=[f"x{k}" for k in range(self.n_states)], name="plant")

    def with_controls(self, names) -> "Plant":
        """The same plant with only the control inputs ``names`` (the others dropped)."""
        keep_u = set(self.input_index("control", names))
        cols = [i for i, s in enumerate(self.inputs) if not s.has("control") or i in keep_u]
        return replace(self, B=self.B[:, cols], D=self.D[:, cols],
                       inputs=tuple(self.inputs[i] for i in cols))

    @property
    def leak_time_s(self) -> float | None:
        """The leak time constant of the room's 0 Hz mode, s (None: the plant has no such mode)."""
        mode = getattr(self.model, "compliance", None)
        return None if mode is None or "compliance" not in self.parts else mode.leak_time_s

    def with_leak(self, leak_time_s) -> "Plant":
        """The same plant with the 0 Hz mode's leak time constant ``leak_time_s`` (s, ``inf``:
        sealed): one diagonal entry of ``A`` changes (see :mod:`acoustics_casadi.modal.compliance`).

        Examples
        --------
        >>> import acoustics_casadi as ac
        >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
        ...                                 {"s": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]},
        ...                                 leak_time_s=1.0)
        >>> plant = ac.modal_plant(room, "s")
        >>> sealed = plant.with_leak(float("inf"))
        >>> plant.n_states, float(plant.A[6, 6]), abs(float(sealed.A[6, 6])), sealed.leak_time_s
        (7, -1.0, 0.0, inf)
        """
        if self.leak_time_s is None:
            raise PlantError("the plant has no 0 Hz (compliance) mode: build its modal model "
                             "with leak_time_s (a model file: compliance_mode = true)")
        model = self.model.with_leak(leak_time_s)
        k = self.parts["compliance"].start
        A = self.A.copy()
        A[k, k] = -model.compliance.rate
        return replace(self, A=A, model=model)

    def __repr__(self):
        def group(sigs):
            out, k = [], 0
            while k < len(sigs):
                s = sigs[k]
                if s.has("energy"):
                    j = k
                    while j + 1 < len(sigs) and sigs[j + 1].has("energy"):
                        j += 1
                    out.append(f"{s.name}..{sigs[j].name} [energy]" if j > k
                               else f"{s.name} [energy]")
                    k = j + 1
                    continue
                out.append(f"{s.name} [{'+'.join(s.roles)}, {s.unit}]")
                k += 1
            return ", ".join(out)

        f = self.modal_frequencies_hz
        band = f"; modes {f[0]:.0f}-{f[-1]:.0f} Hz" if f.size else ""
        return (f"Plant({self.label or 'plant'}: {self.n_states} states; in {group(self.inputs)}; "
                f"out {group(self.outputs)}{band})")
