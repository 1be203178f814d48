"""The room's 0 Hz (compliance) mode and its leak: one first-order state of the modal model.

The lowest mode of a closed room is the uniform one, ``psi_0 = const`` at 0 Hz. Mass-normalised
like the other modes, ``(1/c^2) int Psi_0^2 dV = 1``, it is ``Psi_0 = c / sqrt(V)`` (``V`` the area
in 2-D, the volume in 3-D). It has no gradient, hence no stiffness: its modal equation is
``xi_0'' = G_0 u - xi_0' / tau`` with ``G_0 = int_src q Psi_0 dV`` and ``tau`` the time constant
with which the room's leaks let a mean over-pressure escape. Only the rate ``x_0 = xi_0'`` is
observable, so the mode is one state:

    x_0' = -x_0 / tau + G_0 u,     p_0 = rho Psi_0 x_0,     E_0 = rho/2 x_0^2 = V p_0^2 / (2 rho c^2)

``E_0`` is the potential energy of the mean pressure, part of the total acoustic energy. For a
source box of area ``A_s`` (``q = u`` inside) ``G_0 = Psi_0 A_s`` and ``dp_0/dt = -p_0/tau +
rho c^2 A_s u / V``: a net volume velocity ``Q = A_s u`` raises the mean pressure by ``rho c^2 / V``
per unit volume displaced. Below mode 1 the pressure of a sealed room (``tau = inf``) is
``rho c^2 Q / (j omega V)``, of a leaky one ``rho c^2 Q / (V (j omega + 1/tau))``.

Absorbing walls leak too: ``Psi_0^T D Psi_0 = rho c^2 / V oint Re(1/z) dS`` adds to the rate
``1/tau`` (:attr:`Compliance.wall_rate`; its small coupling to the other modes through ``D`` is
left out).

Examples
--------
A 1.40 m x 1.17 m room, a 0.1167 m x 0.117 m source box, a 1 s leak:

>>> import numpy as np
>>> c, rho, V, A_s = 340.0, 1.21, 1.40 * 1.17, 0.1167 * 0.117
>>> mode = cuboid_compliance(V, c, [A_s], 1, leak_time_s=1.0)
>>> bool(np.isclose(rho * mode.shapes[0] * mode.coupling[0], rho * c**2 * A_s / V))   # dp0/dt per u
True
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from acoustics_casadi.core.checks import finite_array, positive
from acoustics_casadi.modal.errors import ModalError

__all__ = ["Compliance", "cuboid_compliance", "fem_compliance", "check_leak_time"]


def check_leak_time(tau) -> float:
    """``tau`` (s) as a float: > 0, ``inf`` for a sealed room (:class:`ModalError` otherwise).

    Examples
    --------
    >>> check_leak_time(float("inf"))
    inf
    """
    try:
        tau = float(tau)
    except (TypeError, ValueError) as exc:
        raise ModalError(f"leak_time_s (the leak's time constant) must be a number of seconds, "
                         f"got {tau!r}") from exc
    if np.isnan(tau) or tau <= 0:
        raise ModalError(f"leak_time_s (the leak's time constant) must be > 0 s, or inf for a "
                         f"sealed room, got {tau!r}")
    return tau


@dataclass(frozen=True)
class Compliance:
    """The 0 Hz mode of a room: couplings, leak and volume (see the module doc).

    Parameters
    ----------
    leak_time_s : float
        Time constant ``tau`` of the leak, s (> 0; ``inf``: a sealed room, a pole at s = 0).
    coupling : (n_sources,) ndarray
        ``G_0`` of each source for unit strength.
    shapes : (n_sensors,) ndarray
        ``Psi_0`` at each microphone (``c / sqrt(V)`` everywhere).
    volume : float
        ``V``: the area (m^2) of a 2-D room, the volume (m^3) of a 3-D one.
    wall_rate : float
        Leak rate of the absorbing walls, 1/s (0 for rigid walls).

    Examples
    --------
    >>> mode = Compliance(2.0, np.array([0.1]), np.array([5.0]), 1.6, wall_rate=0.25)
    >>> mode.rate                                  # 1/tau + wall_rate, 1/s
    0.75
    >>> mode.with_leak(float("inf")).rate
    0.25
    """

    leak_time_s: float
    coupling: np.ndarray
    shapes: np.ndarray
    volume: float
    wall_rate: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "leak_time_s", check_leak_time(self.leak_time_s))
        for name in ("coupling", "shapes"):
            arr = finite_array(getattr(self, name), f"compliance {name}", error=ModalError)
            object.__setattr__(self, name, np.atleast_1d(arr).reshape(-1))
        object.__setattr__(self, "volume", positive(self.volume, "volume", "m^2 or m^3",
                                                    error=ModalError))
        object.__setattr__(self, "wall_rate", positive(self.wall_rate, "wall leak rate", "1/s",
                                                       allow_zero=True, error=ModalError))

    @property
    def rate(self) -> float:
        """``1/tau + wall_rate``, 1/s (0 for a sealed rigid room)."""
        return 1.0 / self.leak_time_s + self.wall_rate

    @property
    def sealed(self) -> bool:
        """True when nothing leaks (a pole at s = 0)."""
        return self.rate == 0.0

    def with_leak(self, leak_time_s) -> "Compliance":
        """The same mode with another leak time constant, s."""
        return replace(self, leak_time_s=check_leak_time(leak_time_s))

    def subset(self, sources=None, sensors=None) -> "Compliance":
        """The mode for the given source columns and sensor rows (index arrays)."""
        g = self.coupling if sources is None else self.coupling[np.asarray(sources, dtype=int)]
        s = self.shapes if sensors is None else self.shapes[np.asarray(sensors, dtype=int)]
        return replace(self, coupling=g, shapes=s)


def cuboid_compliance(volume, c, source_measures, n_sensors, leak_time_s) -> Compliance:
    """The exact 0 Hz mode of a rigid rectangle or box.

    Parameters
    ----------
    volume : float
        Area (2-D) or volume (3-D).
    c : float
        Speed of sound, m/s.
    source_measures : sequence of float
        ``int_src q dV`` for unit strength: the box's area (volume) for a source box, 1 for a point.
    n_sensors : int
        Number of microphones.
    leak_time_s : float
        ``tau``, s (``inf`` sealed).
    """
    psi0 = float(c) / np.sqrt(float(volume))
    return Compliance(leak_time_s=leak_time_s,
                      coupling=psi0 * np.asarray(source_measures, dtype=float),
                      shapes=np.full(int(n_sensors), psi0), volume=float(volume))


def fem_compliance(fem, leak_time_s) -> Compliance:
    """The 0 Hz mode of a finite-element model: the M-normalised constant vector.

    ``Psi_0 = 1 / sqrt(1^T M 1)`` (``1^T M 1 = V / c^2``), ``G_0 = Psi_0 1^T F``, the sensor rows
    ``Psi_0 Cs 1`` and the walls' rate ``Psi_0^2 1^T D 1``.

    Parameters
    ----------
    fem : AcousticFEM
        The model (``M``, ``D``, ``F``, ``Cs``, ``c``).
    leak_time_s : float
        ``tau``, s (``inf`` sealed).
    """
    ones = np.ones(fem.ndof)
    m1 = float(ones @ (fem.M @ ones))
    psi0 = 1.0 / np.sqrt(m1)
    return Compliance(leak_time_s=leak_time_s,
                      coupling=psi0 * np.asarray(ones @ fem.F).reshape(-1),
                      shapes=psi0 * np.asarray(fem.Cs @ ones).reshape(-1),
                      volume=m1 * fem.c ** 2,
                      wall_rate=float(psi0 ** 2 * (ones @ (fem.D @ ones))))
