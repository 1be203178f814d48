"""The transducers' own models: a moving-coil loudspeaker and a pressure microphone.

:func:`acoustics_casadi.plant.transducers.transducer_plant` couples them with a room; here each
is alone, as a frozen dataclass with its free-air state space.

Loudspeaker (lumped Thiele-Small model, SI units)
-------------------------------------------------
Voltage ``e`` (V), voice-coil current ``i`` (A), cone displacement ``x_d`` (m) and velocity
``v`` (m/s)::

    Le i' + Re i + Bl v = e
    Mms v' + Rms v + x_d / Cms = Bl i + f

``f`` is an external force on the cone (in a room ``-Sd p_c``, the room's pressure on it). With
``Le = 0`` the current is algebraic, ``i = (e - Bl v) / Re``; ``Re = inf`` (open circuit) gives
``i = 0``.

Microphone
----------
Pressure (Pa) to volts: a sensitivity ``S`` (V/Pa) times a high-pass of order 1
(``s / (s + wc)``) or 2 (Butterworth ``s^2 / (s^2 + sqrt(2) wc s + wc^2)``), ``wc = 2 pi f_c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.core.checks import positive
from acoustics_casadi.plant.errors import PlantError

__all__ = ["Loudspeaker", "Microphone", "DEFAULT_WOOFER", "DEFAULT_MICROPHONE", "param"]


def param(name, value, unit, allow_zero=False, allow_inf=False):
    """``value`` checked > 0 (or >= 0, or inf allowed) as a :class:`PlantError` naming ``name``."""
    return positive(value, name, unit, allow_zero=allow_zero, error=PlantError,
                    allow_inf=allow_inf)


@dataclass(frozen=True)
class Loudspeaker:
    """A moving-coil loudspeaker from its Thiele-Small parameters (SI units).

    Parameters
    ----------
    Re : float
        Voice-coil DC resistance, ohm (> 0; ``inf``: open circuit, no current).
    Le : float
        Voice-coil inductance, H (>= 0; 0: the current is algebraic).
    Bl : float
        Force factor, T m (N/A).
    Mms : float
        Moving mass including the air load, kg.
    Cms : float
        Suspension compliance, m/N.
    Rms : float
        Mechanical resistance of the suspension, kg/s (N s/m), >= 0.
    Sd : float
        Effective piston area, m^2.
    name : str
        A label.

    Examples
    --------
    A 6.5-inch woofer: free-air resonance ``fs = 1 / (2 pi sqrt(Mms Cms))``, mechanical
    ``Qms = 2 pi fs Mms / Rms``:

    >>> spk = Loudspeaker(Re=5.6, Le=0.5e-3, Bl=6.5, Mms=0.015, Cms=1.0e-3, Rms=1.0, Sd=0.0132)
    >>> round(spk.fs_hz, 1), round(spk.Qms, 2)
    (41.1, 3.87)
    """

    Re: float
    Le: float
    Bl: float
    Mms: float
    Cms: float
    Rms: float
    Sd: float
    name: str = "loudspeaker"

    def __post_init__(self):
        for key, unit, zero, inf in (("Re", "ohm", False, True), ("Le", "H", True, False),
                                     ("Bl", "T m", False, False), ("Mms", "kg", False, False),
                                     ("Cms", "m/N", False, False), ("Rms", "kg/s", True, False),
                                     ("Sd", "m^2", False, False)):
            object.__setattr__(self, key, param(key, getattr(self, key), unit, zero, inf))
        if math.isinf(self.Re) and self.Le > 0:
            raise PlantError("Re = inf (open circuit) needs Le = 0: no current flows")

    # ----------------------------------------------------------------- derived
    @property
    def fs_hz(self) -> float:
        """Free-air resonance ``1 / (2 pi sqrt(Mms Cms))``, Hz."""
        return 1.0 / (2 * math.pi * math.sqrt(self.Mms * self.Cms))

    @property
    def Qms(self) -> float:
        """Mechanical quality factor ``2 pi fs Mms / Rms`` (inf without losses)."""
        return 2 * math.pi * self.fs_hz * self.Mms / self.Rms if self.Rms > 0 else math.inf

    @property
    def Qes(self) -> float:
        """Electrical quality factor ``2 pi fs Mms Re / Bl^2``."""
        return 2 * math.pi * self.fs_hz * self.Mms * self.Re / self.Bl ** 2

    @property
    def Qts(self) -> float:
        """Total quality factor ``Qms Qes / (Qms + Qes)``."""
        if math.isinf(self.Qms):
            return self.Qes
        return self.Qms * self.Qes / (self.Qms + self.Qes)

    @property
    def has_current_state(self) -> bool:
        return self.Le > 0

    @property
    def n_states(self) -> int:
        return 3 if self.has_current_state else 2

    def state_matrices(self):
        """Free-air state space of the driver.

        Returns
        -------
        A : (k, k) ndarray
            State ``[x_d (m), v (m/s)(, i (A))]``; ``k = 3`` with ``Le > 0``, else 2.
        B : (k, 2) ndarray
            Inputs ``[e (V), f (N)]``, ``f`` an external force on the cone (``-Sd p_c``).
        C : (2, k) ndarray
            Outputs ``[v (m/s), i (A)]``.
        D : (2, 2) ndarray
            Non-zero only with ``Le = 0`` (``i = (e - Bl v) / Re``).
        """
        M, R, K, Bl = self.Mms, self.Rms, 1.0 / self.Cms, self.Bl
        if self.has_current_state:
            A = np.array([[0.0, 1.0, 0.0],
                          [-K / M, -R / M, Bl / M],
                          [0.0, -Bl / self.Le, -self.Re / self.Le]])
            B = np.array([[0.0, 0.0], [0.0, 1.0 / M], [1.0 / self.Le, 0.0]])
            C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            D = np.zeros((2, 2))
            return A, B, C, D
        g = 0.0 if math.isinf(self.Re) else 1.0 / self.Re     # i = g (e - Bl v)
        A = np.array([[0.0, 1.0], [-K / M, -(R + g * Bl * Bl) / M]])
        B = np.array([[0.0, 0.0], [g * Bl / M, 1.0 / M]])
        C = np.array([[0.0, 1.0], [0.0, -g * Bl]])
        D = np.array([[0.0, 0.0], [g, 0.0]])
        return A, B, C, D

    def impedance(self, f_hz) -> np.ndarray:
        """Free-air electrical input impedance ``e / i`` (ohm) from the state space.

        Parameters
        ----------
        f_hz : array_like
            Frequencies, Hz (> 0).
        """
        A, B, C, D = self.state_matrices()
        s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
        I = np.eye(A.shape[0])
        g = np.array([C[1] @ np.linalg.solve(sk * I - A, B[:, 0]) + D[1, 0] for sk in s])
        return 1.0 / g


# A representative 6.5-inch (165 mm) woofer. Not one manufacturer's datasheet: values in the
# middle of the ranges that published 6.5-inch woofer datasheets give (Re 5-7 ohm, Le 0.3-0.8 mH,
# Bl 5-8 T m, Mms 12-20 g, Cms 0.7-1.3 mm/N, Sd 120-135 cm^2); fs = 41 Hz, Qts = 0.45.
DEFAULT_WOOFER = Loudspeaker(Re=5.6, Le=0.5e-3, Bl=6.5, Mms=0.015, Cms=1.0e-3, Rms=1.0,
                             Sd=0.0132, name="generic 6.5-inch woofer")
"""The default driver: ``Re = 5.6`` ohm, ``Le = 0.5`` mH, ``Bl = 6.5`` T m, ``Mms = 15`` g,
``Cms = 1.0`` mm/N, ``Rms = 1.0`` kg/s, ``Sd = 132`` cm^2 (a 13 cm effective diameter):
``fs = 41.1`` Hz, ``Qms = 3.9``, ``Qes = 0.51``, ``Qts = 0.45`` -- typical of the published
Thiele-Small parameters of 6.5-inch (165 mm) woofers (not one manufacturer's datasheet)."""


@dataclass(frozen=True)
class Microphone:
    """A pressure microphone: sensitivity times a high-pass.

    Parameters
    ----------
    sensitivity : float
        V/Pa in the pass band (> 0).
    cutoff_hz : float
        High-pass corner, Hz (> 0).
    order : int
        1 (``s / (s + wc)``) or 2 (Butterworth).
    name : str

    Examples
    --------
    Its sensitivity in the pass band, ``1 / sqrt(2)`` of it at the first-order corner:

    >>> import numpy as np
    >>> mic = Microphone(sensitivity=0.05, cutoff_hz=10.0)
    >>> np.round(np.abs(mic.response([10.0, 10000.0])), 4).tolist()       # V/Pa
    [0.0354, 0.05]
    """

    sensitivity: float = 0.05
    cutoff_hz: float = 10.0
    order: int = 1
    name: str = "microphone"

    def __post_init__(self):
        object.__setattr__(self, "sensitivity", param("sensitivity", self.sensitivity, "V/Pa"))
        object.__setattr__(self, "cutoff_hz", param("cutoff_hz", self.cutoff_hz, "Hz"))
        if self.order not in (1, 2):
            raise PlantError(f"microphone order must be 1 or 2, got {self.order!r}")

    def state_matrices(self):
        """``(A, B, C, D)`` from pressure (Pa) to voltage (V)."""
        wc, S = 2 * np.pi * self.cutoff_hz, self.sensitivity
        if self.order == 1:                       # S s / (s + wc) = S - S wc / (s + wc)
            return (np.array([[-wc]]), np.array([[1.0]]), np.array([[-S * wc]]), np.array([[S]]))
        # S s^2 / (s^2 + a s + wc^2) = S - S (a s + wc^2) / (s^2 + a s + wc^2), a = sqrt(2) wc
        a = np.sqrt(2.0) * wc
        A = np.array([[0.0, 1.0], [-wc * wc, -a]])
        B = np.array([[0.0], [1.0]])
        C = np.array([[-S * wc * wc, -S * a]])
        return A, B, C, np.array([[S]])

    def response(self, f_hz) -> np.ndarray:
        """Complex response V/Pa at ``f_hz`` (Hz)."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        wc = 2 * np.pi * self.cutoff_hz
        h = s / (s + wc) if self.order == 1 else s * s / (s * s + np.sqrt(2) * wc * s + wc * wc)
        return self.sensitivity * h


DEFAULT_MICROPHONE = Microphone()
"""0.05 V/Pa (a measurement microphone with a preamplifier), first-order high-pass at 10 Hz."""
