"""Modal description of an enclosure, shared by the FEM nominal model and the truth models.

This is the one hand-over point between the physics (FEM modes or analytic room modes) and the
control side. Both produce a :class:`ModalModel`; everything downstream (state-space plant,
generalized plant, closed loops, spectra) consumes it.

Conventions (see ``DESIGN.md``)
-------------------------------
* Velocity potential ``phi``; pressure ``p = rho * dphi/dt``.
* Mode shapes ``Psi`` are mass-normalised with the FEM mass ``M = (1/c^2) int N_i N_j``:
  ``Psi^T M Psi = I``, i.e. ``(1/c^2) int psi_n^2 dV = 1``. Modal coordinates ``xi = Psi^T M phi``.
* Modal equations: ``xi'' + Xi xi' + Omega^2 xi = G u`` with ``Omega = diag(omega)`` (rad/s),
  ``Xi`` the modal damping matrix (``diag(2 zeta omega)`` for modal damping, a full matrix when
  it comes from wall impedances), and ``G = Psi^T f`` the modal coupling of each source for a unit
  source strength.
* Source strength ``u`` is the source density ``q`` of the wave equation
  ``lap(phi) - phi_tt / c^2 = -q`` (unit 1/s), uniform over the source region.
* The state is ``x = [Omega xi ; xi']`` (``2n`` entries). Then every entry of ``A`` is of the
  order of ``omega`` and the total acoustic energy is ``E = rho/2 |x|^2`` (J, or J/m in 2-D).
* The 0 Hz (compliance) mode of the closed room is optional (:attr:`ModalModel.compliance`, a
  :class:`~acoustics_casadi.modal.compliance.Compliance`): one more state ``x_0 = xi_0'``
  appended to the state, ``x = [Omega xi; xi'; x_0]``, with its leak ``x_0' = -x_0 / tau + G_0 u``
  and its energy ``rho/2 x_0^2`` (so ``E = rho/2 |x|^2`` still holds). Without it (the default
  of the Python constructors; a model file includes it) the model is the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from acoustics_casadi.core.checks import finite_array, positive, positive_int
from acoustics_casadi.modal.compliance import Compliance
from acoustics_casadi.modal.errors import ModalError, UnknownNameError

__all__ = ["ModalModel", "modal_damping_matrix"]


def modal_damping_matrix(omega: np.ndarray, zeta) -> np.ndarray:
    """Diagonal modal damping matrix ``diag(2 zeta_n omega_n)`` (1/s).

    Parameters
    ----------
    omega : (n,) array_like
        Natural angular frequencies in rad/s.
    zeta : float or (n,) array_like
        Modal damping ratio(s), dimensionless, >= 0.
    """
    omega = finite_array(omega, "omega", error=ModalError)
    if np.ndim(zeta) == 0:
        zeta = positive(zeta, "zeta (modal damping ratio)", allow_zero=True, error=ModalError)
    zeta = finite_array(zeta, "zeta (modal damping ratio)", error=ModalError)
    try:
        zeta = np.broadcast_to(zeta, omega.shape)
    except ValueError as exc:
        raise ModalError(f"zeta (modal damping ratio) must be a number or one per mode "
                         f"({omega.size}), got shape {zeta.shape}") from exc
    if np.any(zeta < 0):
        raise ModalError(f"zeta (modal damping ratio) must be >= 0, got {zeta!r}")
    return np.diag(2.0 * zeta * omega)


@dataclass(frozen=True, repr=False)
class ModalModel:
    """Modal model of a sound field in an enclosure.

    Parameters
    ----------
    omega : (n,) ndarray
        Natural angular frequencies of the retained non-rigid modes, rad/s, ascending, > 0.
    damping : (n, n) ndarray
        Modal damping matrix ``Xi`` (1/s) in ``xi'' + Xi xi' + Omega^2 xi = G u``.
    source_coupling : (n, n_sources) ndarray
        ``G = Psi^T f``: modal load of each source for unit strength (units: see module doc).
    source_names : tuple of str
        One name per column of ``source_coupling``.
    sensor_shapes : (n_sensors, n) ndarray
        Mass-normalised mode shapes at each microphone, ``Psi_n(r_k)``.
    sensor_names : tuple of str
        One name per row of ``sensor_shapes``.
    rho : float
        Density of the fluid, kg/m^3.
    c : float
        Speed of sound, m/s.
    label : str
        Human-readable origin ("FEM P1, 525 dofs", "analytic rectangle", ...).
    extra : dict
        Origin-specific data (mode indices, mesh sizes, timings).
    compliance : Compliance, optional
        The 0 Hz mode and its leak (one more state); None leaves it out.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 7, 0.01, {"s": {"point": [0.0, 0.0]}},
    ...                          {"mic": [1.34, 1.11]})
    ModalModel(analytic rectangle 1.4 m x 1.17 m, 7 modes: 7 modes 121.4-314.9 Hz, c = 340 m/s, rho = 1.21 kg/m^3, sources ['s'], sensors ['mic'])
    """

    omega: np.ndarray
    damping: np.ndarray
    source_coupling: np.ndarray
    source_names: tuple
    sensor_shapes: np.ndarray
    sensor_names: tuple
    rho: float
    c: float
    label: str = ""
    extra: dict = field(default_factory=dict, compare=False)
    compliance: Compliance | None = None

    def __post_init__(self):
        omega = np.asarray(self.omega, dtype=float).reshape(-1)
        n = omega.size
        damping = np.asarray(self.damping, dtype=float)
        g = np.asarray(self.source_coupling, dtype=float)
        s = np.asarray(self.sensor_shapes, dtype=float)
        if g.ndim == 1:
            g = g[:, None]
        if s.ndim == 1:
            s = s[None, :]
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "damping", damping)
        object.__setattr__(self, "source_coupling", g)
        object.__setattr__(self, "sensor_shapes", s)
        object.__setattr__(self, "source_names", tuple(self.source_names))
        object.__setattr__(self, "sensor_names", tuple(self.sensor_names))
        if n == 0:
            raise ModalError("a ModalModel needs at least one mode")
        if not np.all(np.isfinite(omega)) or np.any(omega <= 0):
            raise ModalError("modal frequencies must be finite and > 0 (the rigid mode is "
                             "excluded)")
        if np.any(np.diff(omega) < 0):
            raise ModalError("modal frequencies must be sorted ascending")
        if damping.shape != (n, n):
            raise ModalError(f"damping must be ({n}, {n}), got {damping.shape}")
        if g.shape[0] != n or g.shape[1] != len(self.source_names):
            raise ModalError(
                f"source_coupling must be ({n}, {len(self.source_names)}), got {g.shape}")
        if s.shape[1] != n or s.shape[0] != len(self.sensor_names):
            raise ModalError(
                f"sensor_shapes must be ({len(self.sensor_names)}, {n}), got {s.shape}")
        for name, arr in (("damping", damping), ("source_coupling", g), ("sensor_shapes", s)):
            if not np.all(np.isfinite(arr)):
                raise ModalError(f"{name} holds NaN or inf")
        object.__setattr__(self, "rho", positive(self.rho, "rho", "kg/m^3", error=ModalError))
        object.__setattr__(self, "c", positive(self.c, "c", "m/s", error=ModalError))
        self._check_compliance()

    def _check_compliance(self):
        mode = self.compliance
        if mode is None:
            return
        if not isinstance(mode, Compliance):
            raise ModalError(f"compliance must be a Compliance or None, got {type(mode).__name__}")
        if mode.coupling.size != len(self.source_names) or mode.shapes.size != len(self.sensor_names):
            raise ModalError(f"the 0 Hz mode needs one coupling per source "
                             f"({len(self.source_names)}) and one shape per sensor "
                             f"({len(self.sensor_names)}), got {mode.coupling.size} and "
                             f"{mode.shapes.size}")

    def __repr__(self):
        f = self.frequencies_hz
        zero = ("" if self.compliance is None else
                f" + 0 Hz mode (leak tau = {self.compliance.leak_time_s:g} s)")
        return (f"ModalModel({self.label or 'modal model'}: {self.n_modes} modes {f[0]:.1f}-"
                f"{f[-1]:.1f} Hz{zero}, c = {self.c:g} m/s, rho = {self.rho:g} kg/m^3, sources "
                f"{list(self.source_names)}, sensors {list(self.sensor_names)})")

    # ------------------------------------------------------------------ views
    @property
    def n_modes(self) -> int:
        return self.omega.size

    @property
    def n_states(self) -> int:
        """``2 n``, plus one for the 0 Hz mode."""
        return 2 * self.omega.size + (self.compliance is not None)

    @property
    def leak_time_s(self) -> float | None:
        """The leak's time constant of the 0 Hz mode, s (None: no 0 Hz mode)."""
        return None if self.compliance is None else self.compliance.leak_time_s

    def with_leak(self, leak_time_s) -> "ModalModel":
        """The same room with the 0 Hz mode's leak time constant ``leak_time_s`` (s)."""
        if self.compliance is None:
            raise ModalError("this modal model has no 0 Hz mode: build it with leak_time_s=...")
        return replace(self, compliance=self.compliance.with_leak(leak_time_s))

    def without_compliance(self) -> "ModalModel":
        """The same modes without the 0 Hz mode (the paper's model)."""
        return replace(self, compliance=None)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies in Hz."""
        return self.omega / (2.0 * np.pi)

    def source_index(self, name: str) -> int:
        """Column of source ``name`` in :attr:`source_coupling` (:class:`UnknownNameError`)."""
        try:
            return self.source_names.index(name)
        except ValueError as exc:
            raise UnknownNameError(f"unknown source {name!r}; the model has "
                                   f"{list(self.source_names)}") from exc

    def sensor_index(self, name: str) -> int:
        """Row of sensor ``name`` in :attr:`sensor_shapes` (:class:`UnknownNameError`)."""
        try:
            return self.sensor_names.index(name)
        except ValueError as exc:
            raise UnknownNameError(f"unknown sensor {name!r}; the model has "
                                   f"{list(self.sensor_names)}") from exc

    def truncated(self, n: int) -> "ModalModel":
        """The model restricted to its ``n`` lowest modes."""
        n = positive_int(n, "n", error=ModalError)
        if n > self.n_modes:
            raise ModalError(f"cannot keep {n} modes of a {self.n_modes}-mode model")
        # per-mode entries of ``extra`` (arrays with one row per mode) are sliced with the modes
        extra = {k: (v[:n] if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == self.n_modes
                     else v) for k, v in self.extra.items()}
        return replace(self, omega=self.omega[:n], damping=self.damping[:n, :n],
                       source_coupling=self.source_coupling[:n], sensor_shapes=self.sensor_shapes[:, :n],
                       extra=extra)

    def with_modal_damping(self, zeta) -> "ModalModel":
        """The same modes with damping ``diag(2 zeta omega)``."""
        return replace(self, damping=modal_damping_matrix(self.omega, zeta))

    # ------------------------------------------------------------ state space
    def state_matrices(self):
        """State-space matrices in the state ``x = [Omega xi ; xi']``.

        Returns
        -------
        A : (N, N) ndarray
            ``[[0, Omega], [-Omega, -Xi]]`` (1/s), and ``-1/tau`` (minus the walls' leak rate)
            for the 0 Hz mode; ``N = 2n`` or ``2n + 1``.
        B : (N, n_sources) ndarray
            ``[0 ; G (; G_0)]``.
        Cp : (n_sensors, N) ndarray
            Pressure at the microphones, ``[0, rho Psi(r) (, rho Psi_0)]`` (Pa per state unit).
        Ce : (N, N) ndarray
            Energy output ``sqrt(rho/2) I`` so that ``|Ce x|^2 = E(x)``.
        """
        n = self.n_modes
        om = np.diag(self.omega)
        A = np.block([[np.zeros((n, n)), om], [-om, -self.damping]])
        B = np.vstack([np.zeros_like(self.source_coupling), self.source_coupling])
        Cp = np.hstack([np.zeros_like(self.sensor_shapes), self.rho * self.sensor_shapes])
        mode = self.compliance
        if mode is not None:
            A = np.block([[A, np.zeros((2 * n, 1))], [np.zeros((1, 2 * n)), -np.array([[mode.rate]])]])
            B = np.vstack([B, mode.coupling[None, :]])
            Cp = np.hstack([Cp, self.rho * mode.shapes[:, None]])
        Ce = np.sqrt(self.rho / 2.0) * np.eye(self.n_states)
        return A, B, Cp, Ce

    def energy_weight(self) -> np.ndarray:
        """``R`` with ``E = x^T R x`` (``rho/2 I`` in this state)."""
        return 0.5 * self.rho * np.eye(self.n_states)

    def state_from_potential(self, xi: np.ndarray, xi_dot: np.ndarray,
                             xi0_dot: float = 0.0) -> np.ndarray:
        """The state ``[Omega xi; xi' (; xi_0')]`` from modal amplitudes and their rates.

        Parameters
        ----------
        xi : (n,) array_like
            Modal amplitudes.
        xi_dot : (n,) array_like
            Their time derivatives.
        xi0_dot : float
            The 0 Hz mode's rate ``x_0`` (a model with :attr:`compliance` only).
        """
        parts = [self.omega * np.asarray(xi), np.asarray(xi_dot)]
        if self.compliance is not None:
            parts.append([float(xi0_dot)])
        return np.concatenate(parts)
