"""Room modes of an acoustic FEM model and its modal reduction.

The undamped modes solve ``K psi = omega^2 M psi`` (``omega`` in rad/s). The stiffness of a
room with no pressure-release boundary is singular: the constant field is the 0 Hz rigid mode
(for a connected mesh, exactly one). It is found, reported apart (:attr:`ModeSet.rigid_mode`,
:attr:`ModeSet.rigid_shape`) and never counted among the ``n`` modes asked for: a net volume
source drives it without bound, so it has no place in a reduced model.

The eigen-solve lives in one function, :func:`lowest_eigenpairs`: shift-invert Lanczos
(``scipy.sparse.linalg.eigsh``) around a small negative shift ``sigma``, so that
``K - sigma M`` is positive definite, factorised once by SuperLU with a symmetric ordering
(MMD on ``A^T + A``) for small models; large (3-D) models go to
:func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs` (CHOLMOD when installed).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix

__all__ = ["ModeSet", "UnderResolvedModesWarning", "lowest_eigenpairs", "compute_modes", "room_modes", "modal_model",
           "reduce_to_modal_model", "MIN_NODES_PER_WAVELENGTH"]

#: Fewer P1 nodes per wavelength than this at the highest mode triggers a warning. Six linear
#: elements per wavelength is the classical lower limit (e.g. Marburg, J. Comput. Acoust. 10,
#: 2002); the dispersion error of P1 grows fast below it.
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


def _scipy_shift_invert(K, M, k, sigma):
    A = (K - sigma * M).tocsc()
    lu = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    op = sla.LinearOperator(A.shape, matvec=lu.solve, dtype=float)
    ncv = min(A.shape[0], max(2 * k + 1, k + 20))
    lam, vecs = sla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=op, ncv=ncv)
    return lam, vecs


def lowest_eigenpairs(K, M, k: int, sigma: float | None = None, method: str | None = None,
                      **options):
    """The ``k`` eigenpairs of ``K v = lam M v`` with the smallest ``lam`` (including ~0).

    Parameters
    ----------
    K, M : scipy.sparse matrix (ndof, ndof)
        Symmetric; ``K`` positive semidefinite, ``M`` positive definite.
    k : int
        Number of eigenpairs.
    sigma : float, optional
        Shift (rad^2/s^2), must be < 0 so that ``K - sigma M`` is positive definite. Default:
        ``-1e-3 * max(diag K / diag M) / ndof``, well below the first non-zero eigenvalue.
    method : str, optional
        ``"scipy"``: shift-invert ``eigsh`` with a SuperLU factorisation in symmetric ordering.
        Anything else (``"auto"``, ``"cholmod"``, ``"splu"``, ``"lobpcg"``, ``"eigsh"``) goes to
        :func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`. Default (None): ``"scipy"`` up to
        ``eigensolvers.AUTO_EIGSH_MAX_DOF`` unknowns, ``"auto"`` (CHOLMOD with a nested-dissection
        ordering when scikit-sparse is installed) above.

    Returns
    -------
    lam : (k,) ndarray ascending
    vecs : (ndof, k) ndarray, ``vecs.T M vecs = I``
    """
    n = K.shape[0]
    if not 1 <= k < n:
        raise ValueError(f"cannot compute {k} eigenpairs of a {n}-dof model (need 1 <= k < {n})")
    if sigma is None:
        ratio = K.diagonal() / M.diagonal()
        sigma = -1e-3 * float(np.max(ratio)) / n
    if sigma >= 0:
        raise ValueError(f"the shift sigma must be < 0 (K - sigma M positive definite), got {sigma}")
    from acoustics_casadi.modal import eigensolvers
    if method is None:
        # small problems: SuperLU shift-invert; large (3-D) ones: CHOLMOD when installed
        method = "scipy" if n <= eigensolvers.AUTO_EIGSH_MAX_DOF else "auto"
    if method == "scipy":
        lam, vecs = _scipy_shift_invert(sp.csr_matrix(K), sp.csr_matrix(M), k, sigma)
    else:
        lam, vecs = eigensolvers.lowest_eigenpairs(K, M, k, method=method, sigma=sigma,
                                                   **options)
    order = np.argsort(lam)
    lam, vecs = np.asarray(lam)[order], np.asarray(vecs)[:, order]
    # mass-normalise explicitly (ARPACK's M-orthonormality is to round-off already)
    norms = np.sqrt(np.einsum("ij,ij->j", vecs, M @ vecs))
    vecs = vecs / norms
    big = np.argmax(np.abs(vecs), axis=0)
    vecs = vecs * np.sign(vecs[big, np.arange(vecs.shape[1])])
    return lam, vecs


def compute_modes(fem, n: int, sigma: float | None = None, method: str | None = None,
                  **options) -> ModeSet:
    """The ``n`` lowest non-rigid modes of ``fem`` (an :class:`~.fem.AcousticFEM`).

    Raises
    ------
    ValueError
        ``n`` < 1 or not below the number of dofs; several zero modes (a disconnected mesh).

    Warns
    -----
    UnderResolvedModesWarning
        The highest mode has fewer than :data:`MIN_NODES_PER_WAVELENGTH` nodes per wavelength,
        measured with the longest edge of the mesh (``c / (f_n h_max)``).
    """
    if int(n) != n or n < 1:
        raise ValueError(f"the number of modes must be an integer >= 1, got {n!r}")
    n = int(n)
    if n + 1 >= fem.ndof:
        raise ValueError(f"{n} modes asked of a {fem.ndof}-dof model; at most {fem.ndof - 2}")
    lam, vecs = lowest_eigenpairs(fem.K, fem.M, n + 1, sigma=sigma, method=method, **options)
    scale = max(abs(lam[-1]), np.finfo(float).tiny)
    zero = np.abs(lam) <= 1e-8 * scale
    if zero.sum() > 1:
        raise ValueError(f"{int(zero.sum())} zero-frequency modes: the mesh has disconnected "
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
        raise ValueError("negative eigenvalue: K is not positive semidefinite (check the mesh)")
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


def reduce_to_modal_model(fem, modes: ModeSet, n: int, zeta=None) -> ModalModel:
    """Modal reduction (paper Eq. 21) of ``fem`` on its ``n`` lowest non-rigid modes.

    Damping: the wall damping ``Psi^T D Psi`` (full, symmetric PSD; kept as it is, no
    diagonalisation), plus ``diag(2 zeta omega)`` when ``zeta`` is given (the two are *summed*:
    a modal ratio stands for the losses the walls do not model; with no absorbing wall it is the
    paper's modal damping alone). Source coupling ``Psi^T F``; sensor shapes ``Cs Psi``.

    Complex wall impedances: the reactive term ``-omega D_imag`` is interpolated at the modal
    frequencies by a modal stiffness and mass ``(K_r, M_r)`` and the pencil re-diagonalised,
    ``K_r V = M_r V diag(omega_r^2)`` (:mod:`.walls`): the model's frequencies are the shifted
    ones, its shapes ``Psi V`` (``M_r``-normalised, no longer ``M``-normalised), its damping
    ``V^T Psi^T D Psi V``; ``zeta`` then applies to the shifted frequencies. ``extra["omega_rigid_walls"]`` keeps the rigid-wall frequencies (rad/s).
    """
    from acoustics_casadi.fem.walls import reactive_modal_matrices, rediagonalise

    if n > modes.n:
        raise ValueError(f"{n} modes asked, only {modes.n} computed")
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
        extra=extra)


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
    """
    return compute_modes(fem, n, sigma=sigma, method=method, **options)


def modal_model(fem, n: int, zeta=None, modes: ModeSet | None = None) -> ModalModel:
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
    """
    if modes is None:
        modes = compute_modes(fem, n)
    return reduce_to_modal_model(fem, modes, n, zeta)
