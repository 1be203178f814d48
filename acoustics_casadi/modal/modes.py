"""Room modes of an acoustic FEM model and its modal reduction.

The undamped modes solve ``K psi = omega^2 M psi`` (``omega`` in rad/s). The stiffness of a
room with no pressure-release boundary is singular: the constant field is the 0 Hz rigid mode
(for a connected mesh, exactly one). It is found, reported apart (:attr:`ModeSet.rigid_mode`,
:attr:`ModeSet.rigid_shape`) and never counted among the ``n`` modes asked for: a net volume
source drives it without bound, so it has no place in a reduced model.

The eigen-solve is :func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`: shift-invert
Lanczos (``scipy.sparse.linalg.eigsh``) around a small negative shift ``sigma``, so that
``K - sigma M`` is positive definite, factorised once by SuperLU with a symmetric ordering
(MMD on ``A^T + A``, method ``"scipy"``) for small models; large (3-D) models use method
``"auto"`` (CHOLMOD when installed).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.core.checks import positive_int
from acoustics_casadi.fem.walls import reactive_modal_matrices, rediagonalise
from acoustics_casadi.modal.eigensolvers import AUTO_EIGSH_MAX_DOF, lowest_eigenpairs
from acoustics_casadi.modal.compliance import fem_compliance
from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix

__all__ = ["ModeSet", "UnderResolvedModesWarning", "compute_modes", "room_modes",
           "modal_model", "reduce_to_modal_model", "MIN_NODES_PER_WAVELENGTH"]

#: Fewer P1 nodes per wavelength than this at the highest mode triggers a warning. Six linear
#: elements per wavelength is the classical lower limit; the dispersion error of P1 grows fast
#: below it (see :mod:`acoustics_casadi.fem.polygons`).
MIN_NODES_PER_WAVELENGTH = 6.0


class UnderResolvedModesWarning(UserWarning):
    """More modes were asked for than the mesh resolves."""


@dataclass(frozen=True)
class ModeSet:
    """Room modes of an FEM model.

    Attributes
    ----------
    omega : (n,) ndarray
        Natural angular frequencies of the non-rigid modes, rad/s, ascending.
    shapes : (ndof, n) ndarray
        Mass-normalised shapes, ``shapes.T @ M @ shapes = I``; sign: largest entry positive.
    rigid_mode : bool
        A 0 Hz mode was found (and excluded from ``omega``/``shapes``).
    rigid_shape : (ndof,) ndarray or None
        The mass-normalised constant mode.

    Examples
    --------
    The lowest modes of the paper's rectangle, ``c / (2 lx)`` and ``c / (2 ly)`` first:

    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> modes = ac.room_modes(ac.AcousticFEM(ac.Mesh.rectangle(1.40, 1.17, 12, 10)), 2)
    >>> modes.n, bool(np.allclose(modes.frequencies_hz, [340 / 2.80, 340 / 2.34], rtol=0.01))
    (2, True)
    """

    omega: np.ndarray
    shapes: np.ndarray
    rigid_mode: bool
    rigid_shape: np.ndarray | None = None

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies in Hz."""
        return self.omega / (2.0 * np.pi)

    @property
    def n(self) -> int:
        return self.omega.size


def compute_modes(fem, n: int, sigma: float | None = None, method: str | None = None,
                  **options) -> ModeSet:
    """The ``n`` lowest non-rigid modes of ``fem`` (an :class:`~.fem.AcousticFEM`).

    Parameters
    ----------
    fem : AcousticFEM
        The finite-element model (its ``K``, ``M``, ``c`` and mesh).
    n : int
        Number of non-rigid modes, >= 1.
    sigma : float, optional
        Shift of the shift-invert eigensolver (rad^2/s^2, < 0); default from the matrices.
    method : str, optional
        Eigensolver method of :func:`~acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`;
        default ``"scipy"`` up to ``AUTO_EIGSH_MAX_DOF`` unknowns, ``"auto"`` above.

    Raises
    ------
    ModalError
        ``n`` < 1 or not below the number of dofs; several zero modes (a disconnected mesh).

    Warns
    -----
    UnderResolvedModesWarning
        The highest mode has fewer than :data:`MIN_NODES_PER_WAVELENGTH` nodes per wavelength,
        measured with the longest edge of the mesh (``c / (f_n h_max)``).
    """
    n = positive_int(n, "n (the number of modes)", error=ModalError)
    if n + 1 >= fem.ndof:
        raise ModalError(f"{n} modes asked of a {fem.ndof}-dof model; at most {fem.ndof - 2}: "
                         f"ask for fewer modes or refine the mesh")
    if method is None:  # small models: SuperLU shift-invert; large (3-D) ones: CHOLMOD if installed
        method = "scipy" if fem.ndof <= AUTO_EIGSH_MAX_DOF else "auto"
    lam, vecs = lowest_eigenpairs(fem.K, fem.M, n + 1, sigma=sigma, method=method, **options)
    scale = max(abs(lam[-1]), np.finfo(float).tiny)
    zero = np.abs(lam) <= 1e-8 * scale
    if zero.sum() > 1:
        raise ModalError(f"{int(zero.sum())} zero-frequency modes: the mesh has disconnected "
                         f"parts; mesh one connected room")
    rigid = bool(zero.any())
    if rigid:
        rigid_shape = vecs[:, zero][:, 0]
        keep = ~zero
    else:
        rigid_shape = None
        keep = np.arange(lam.size) < n
    lam, vecs = lam[keep][:n], vecs[:, keep][:, :n]
    if np.any(lam <= 0):
        raise ModalError("negative eigenvalue: K is not positive semidefinite (check the mesh)")
    omega = np.sqrt(lam)
    f_top = omega[-1] / (2 * np.pi)
    per_wl = fem.c / (f_top * fem.mesh.h_max)
    if per_wl < MIN_NODES_PER_WAVELENGTH:
        warnings.warn(f"mode {n} at {f_top:.1f} Hz has only {per_wl:.1f} nodes per wavelength "
                      f"(longest edge {fem.mesh.h_max:.4g} m); P1 needs about "
                      f"{MIN_NODES_PER_WAVELENGTH:g}: ask for fewer modes or refine the mesh "
                      f"(h <= {fem.c / (MIN_NODES_PER_WAVELENGTH * f_top):.4g} m)",
                      UnderResolvedModesWarning, stacklevel=3)
    return ModeSet(omega=omega, shapes=vecs, rigid_mode=rigid, rigid_shape=rigid_shape)


def reduce_to_modal_model(fem, modes: ModeSet, n: int, zeta=None,
                          leak_time_s=None) -> ModalModel:
    """Modal reduction (paper Eq. 21) of ``fem`` on its ``n`` lowest non-rigid modes.

    Damping: the wall damping ``Psi^T D Psi`` (full, symmetric PSD; kept as it is, no
    diagonalisation), plus ``diag(2 zeta omega)`` when ``zeta`` is given (the two are *summed*:
    a modal ratio stands for the losses the walls do not model; with no absorbing wall it is the
    paper's modal damping alone). Source coupling ``Psi^T F``; sensor shapes ``Cs Psi``.

    Complex wall impedances: the reactive term ``-omega D_imag`` is interpolated at the modal
    frequencies by a modal stiffness and mass ``(K_r, M_r)`` and the pencil re-diagonalised,
    ``K_r V = M_r V diag(omega_r^2)`` (:mod:`.walls`): the model's frequencies are the shifted
    ones, its shapes ``Psi V`` (``M_r``-normalised, no longer ``M``-normalised), its damping
    ``V^T Psi^T D Psi V``; ``zeta`` then applies to the shifted frequencies.
    ``extra["omega_rigid_walls"]`` keeps the rigid-wall frequencies (rad/s).

    Parameters
    ----------
    fem : AcousticFEM
        The finite-element model (``D``, ``D_imag``, ``F``, ``Cs``, ``rho``, ``c``).
    modes : ModeSet
        Its modes (at least ``n``).
    n : int
        Number of retained non-rigid modes.
    zeta : float or (n,) array_like, optional
        Modal damping ratio(s), >= 0, added to the wall damping.
    leak_time_s : float, optional
        Include the 0 Hz mode (:func:`~acoustics_casadi.modal.compliance.fem_compliance`) with
        this leak time constant, s (``inf``: sealed); None leaves it out.
    """
    n = positive_int(n, "n (the number of modes)", error=ModalError)
    if n > modes.n:
        raise ModalError(f"{n} modes asked, only {modes.n} computed; compute more modes")
    psi = modes.shapes[:, :n]
    omega = modes.omega[:n]
    damping = np.asarray(psi.T @ (fem.D @ psi))
    damping = 0.5 * (damping + damping.T)
    parts = []
    if fem.walls:
        parts.append("wall damping Psi^T D Psi (full)")
    extra = {}
    if getattr(fem, "reactive_walls", False):
        s_imag = np.asarray(psi.T @ (fem.D_imag @ psi))
        omega_r, V = rediagonalise(*reactive_modal_matrices(omega, s_imag))
        extra["omega_rigid_walls"] = omega.copy()
        psi, omega = psi @ V, omega_r
        damping = V.T @ damping @ V
        damping = 0.5 * (damping + damping.T)
        parts.append("wall reactance at the modes")
    if zeta is not None:
        damping = damping + modal_damping_matrix(omega, zeta)
        parts.append(f"modal damping {np.round(np.atleast_1d(zeta)[:3], 4).tolist()}")
    how = " + ".join(parts) if parts else "undamped (no walls, no zeta)"
    kind = "triangles" if fem.mesh.dim == 2 else "tetrahedra"
    return ModalModel(
        omega=omega, damping=damping, source_coupling=np.asarray(psi.T @ fem.F),
        source_names=fem.source_names, sensor_shapes=np.asarray(fem.Cs @ psi),
        sensor_names=fem.sensor_names, rho=fem.rho, c=fem.c,
        label=f"FEM P1, {fem.ndof} dofs, {fem.mesh.n_cells} {kind}, {n} modes, {how}",
        extra=extra,
        compliance=None if leak_time_s is None else fem_compliance(fem, leak_time_s))


def room_modes(fem, n: int, sigma: float | None = None, method: str | None = None,
               **options) -> ModeSet:
    """The ``n`` lowest non-rigid room modes of an :class:`~acoustics_casadi.fem.model.AcousticFEM`.

    Parameters
    ----------
    fem : AcousticFEM
        The finite-element model (its ``K``, ``M``).
    n : int
        Number of non-rigid modes.
    sigma : float, optional
        Shift of the shift-invert eigensolver (rad^2/s^2); default from the matrices.
    method : str, optional
        Eigensolver (see :func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`), e.g.
        ``"pardiso"``, ``"cholmod"`` or ``"slepc"``.
    **options
        Passed to the eigensolver, e.g. ``mpi_ranks=4, hostfile="hosts"`` for ``"slepc"``.

    Examples
    --------
    Against the analytic ``c / 2 sqrt((m / lx)^2 + (n / ly)^2)`` of a rigid rectangle:

    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> modes = room_modes(ac.AcousticFEM(ac.Mesh.rectangle(1.40, 1.17, 12, 10), c=340.0), 3)
    >>> analytic = [340 / 2 / 1.40, 340 / 2 / 1.17, 340 / 2 * np.hypot(1 / 1.40, 1 / 1.17)]
    >>> bool(np.allclose(modes.frequencies_hz, analytic, rtol=0.02))
    True
    """
    return compute_modes(fem, n, sigma=sigma, method=method, **options)


def modal_model(fem, n: int, zeta=None, modes: ModeSet | None = None,
                leak_time_s=None) -> ModalModel:
    """Reduced :class:`ModalModel` of the ``n`` lowest non-rigid modes of a FEM model.

    Parameters
    ----------
    fem : AcousticFEM
        The finite-element model.
    n : int
        Number of retained non-rigid modes.
    zeta : float or (n,) array_like, optional
        Modal damping ratio(s): adds ``diag(2 zeta omega)`` to the wall damping ``Psi^T D Psi``
        (the two are summed: ``zeta`` stands for the losses the walls do not model, e.g. air
        absorption or unlisted surfaces). Without walls and without ``zeta`` the model is
        undamped. See :func:`reduce_to_modal_model`.
    modes : ModeSet, optional
        Reuse already computed modes (at least ``n`` of them).
    leak_time_s : float, optional
        Include the 0 Hz (compliance) mode with this leak time constant, s (``inf``: sealed);
        None (the default) leaves it out, as the paper does.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> fem = ac.AcousticFEM(ac.Mesh.rectangle(1.40, 1.17, 12, 10),
    ...                      sources={"s": {"point": [0.0, 0.0]}})
    >>> model = modal_model(fem, 3, zeta=0.01)
    >>> model.n_modes, model.n_states                  # [Omega xi; xi'] per mode
    (3, 6)
    """
    if modes is None:
        modes = compute_modes(fem, n)
    return reduce_to_modal_model(fem, modes, n, zeta, leak_time_s)
