"""Absorbing walls in the modal model: reactive correction, exact FEM poles, FEM energy.

Wall impedances enter the FEM as (see :mod:`.fem`, time dependence ``exp(+j omega t)``)

    D = rho oint Re(1/z) N N        (real, PSD for Re z >= 0: all the absorbed power)
    D_imag = rho oint Im(1/z) N N   (reactive part; enters as -omega D_imag at omega > 0)

The modal reduction on the rigid-wall modes ``Psi`` (``Psi^T M Psi = I``, ``Psi^T K Psi =
Omega^2``) keeps ``Xi = Psi^T D Psi`` in full (wall damping couples the modes: no
diagonalisation).

Reactive part. A frequency-independent complex ``z`` has no exact real, causal time-domain form:
the modal dynamic matrix ``Omega^2 - omega S - omega^2 I`` (``S = Psi^T D_imag Psi``) holds a term
linear in ``omega`` that would have to change sign with ``omega``. It is replaced by a real,
frequency-independent stiffness and mass, ``K_r - omega^2 M_r``, that *interpolates* it at the
modal frequencies: for every pair ``(m, n)``

    K_r[m, n] - omega^2 M_r[m, n] = -omega S[m, n]   at omega = omega_m and at omega = omega_n

(for ``m = n``: value and slope at ``omega_n``), which gives

    M_r = I + S o C,   K_r = Omega^2 - S o (Omega C Omega),   C[m, n] = 1 / (omega_m + omega_n)

(``o`` the entrywise product; ``C`` is a Cauchy matrix, positive definite). The reactance is then
exact at every resonance for the coupling of each mode with every other, so the model converges
as modes are added. The brief's first proposal, the stiffness ``Omega^2 - Omega^(1/2) S
Omega^(1/2)`` (reactance at ``sqrt(omega_m omega_n)``), overweights the coupling of a low mode to
high modes by ``sqrt(omega_n / omega_m)``; its error *grows* with the number of modes (measured in
``tests/test_walls.py``: the 1-D duct with ``z = (10 + 5j) rho c``, first-mode frequency shift
8 % low at 160 modes and drifting further, against 3 % for the interpolation at 10-160 modes)
and it is kept only as
:func:`reactive_modal_stiffness` for comparison.

The pencil ``(K_r, M_r)`` is re-diagonalised, ``K_r V = M_r V diag(omega_r^2)``, ``V^T M_r V = I``;
the returned model has the frequencies ``omega_r``, the damping ``V^T Xi V`` (still full, PSD),
the couplings ``V^T Psi^T F`` and the sensor shapes ``Cs Psi V``. Its energy
``rho/2 |x|^2 = rho/2 (xi'^T M_r xi' + xi^T K_r xi)`` includes the energy stored by the wall
reactance, is conserved when ``D = 0`` and decays when ``D`` is PSD. ``M_r`` and ``K_r`` must be
positive definite (a mass-like wall, ``Im z > 0``, lowers ``M_r``; a spring-like one lowers
``K_r``); otherwise :class:`FEMError`.

What is not captured: the 0 Hz mode of the rigid room is not in a :class:`~.modal_model.ModalModel`
(by design). With absorbing walls it is a decaying state (the mean pressure), coupled to the modes
whose wall average is non-zero through ``Psi^T D psi_0``; leaving it out biases those modes'
poles by an amount that does not shrink with more modes (measured in ``tests/test_walls.py``).

The FEM energy ``E = rho/2 (phi'^T M phi' + phi^T K phi)`` obeys ``dE/dt = -rho phi'^T D phi' <= 0``
without sources (:func:`fem_energy`, :func:`fem_energy_rate`).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from acoustics_casadi.fem.errors import FEMError

__all__ = ["reactive_modal_matrices", "reactive_modal_stiffness", "rediagonalise", "quadratic_poles",
           "fem_state_matrix", "fem_energy", "fem_energy_rate", "modal_poles"]


def reactive_modal_matrices(omega, s_imag) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness ``K_r`` and mass ``M_r`` interpolating the reactive wall term at the modes.

    Parameters
    ----------
    omega : (n,) array_like
        Rigid-wall natural frequencies, rad/s (> 0).
    s_imag : (n, n) array_like
        ``Psi^T D_imag Psi``, 1/s (``D_imag`` projected on mass-normalised modes).

    Returns
    -------
    K_r : (n, n) ndarray
        ``Omega^2 - S o (Omega C Omega)``, rad^2/s^2.
    M_r : (n, n) ndarray
        ``I + S o C``, dimensionless; ``C[m, n] = 1 / (omega_m + omega_n)``.
    """
    omega = np.asarray(omega, dtype=float)
    s = np.asarray(s_imag, dtype=float)
    s = 0.5 * (s + s.T)
    C = 1.0 / (omega[:, None] + omega[None, :])
    K = np.diag(omega ** 2) - s * (omega[:, None] * omega[None, :]) * C
    M = np.eye(omega.size) + s * C
    return K, M


def reactive_modal_stiffness(omega, s_imag) -> np.ndarray:
    """``Omega^2 - Omega^(1/2) S Omega^(1/2)``: the reactance at ``sqrt(omega_m omega_n)``.

    Kept for comparison only (see the module doc: it does not converge with the number of modes).

    Parameters
    ----------
    omega : (n,) array_like
        Modal frequencies, rad/s.
    s_imag : (n, n) array_like
        ``Psi^T D_imag Psi`` (1/s).
    """
    omega = np.asarray(omega, dtype=float)
    s = np.asarray(s_imag, dtype=float)
    s = 0.5 * (s + s.T)
    r = np.sqrt(omega)
    return np.diag(omega ** 2) - r[:, None] * s * r[None, :]


def rediagonalise(stiffness, mass=None) -> tuple[np.ndarray, np.ndarray]:
    """``stiffness V = mass V diag(omega_r^2)``, ``V^T mass V = I``, ascending.

    The sign of each column of ``V`` makes its largest entry positive (``V`` close to ``I`` for a
    small reactance). ``mass`` defaults to ``I``.

    Parameters
    ----------
    stiffness : (n, n) array_like
        Modal stiffness, rad^2/s^2 (symmetrised).
    mass : (n, n) array_like, optional
        Modal mass (symmetrised), dimensionless.

    Raises
    ------
    FEMError
        ``mass`` or ``stiffness`` not positive definite: the wall reactance is too strong for the
        modal approximation.
    """
    K = 0.5 * (stiffness + np.asarray(stiffness).T)
    M = np.eye(K.shape[0]) if mass is None else 0.5 * (mass + np.asarray(mass).T)
    mmin = np.linalg.eigvalsh(M)[0]
    if mmin <= 0:
        raise FEMError(
            f"the wall reactance makes the modal mass indefinite (eigenvalue {mmin:.3g}): the "
            f"mass-like part of the impedance (Im z > 0) is too strong for the modal "
            f"approximation; use a larger |z| or a smaller Im z")
    lam, V = la.eigh(K, M)
    if lam[0] <= 0:
        raise FEMError(
            f"the wall reactance makes a modal stiffness eigenvalue {lam[0]:.4g} rad^2/s^2 <= 0: "
            f"the spring-like part of the impedance (Im z < 0) is too strong for the modal "
            f"approximation; use a larger |z| or a smaller |Im z|")
    big = np.argmax(np.abs(V), axis=0)
    V = V * np.sign(V[big, np.arange(V.shape[1])])
    return np.sqrt(lam), V


def fem_state_matrix(fem, dense: bool = True):
    """First-order form ``x' = A x`` of ``M phi'' + D phi' + K phi = 0``, ``x = [phi; phi']``.

    The reactive part ``D_imag`` has no time-domain form and is ignored here. Dense (small meshes
    only, the tests) unless ``dense=False`` (then a sparse ``(A_sp, M)`` pair for the generalized
    form ``blockdiag(I, M) x' = [[0, I], [-K, -D]] x``).

    Parameters
    ----------
    fem : AcousticFEM
        The model.
    dense : bool
        A dense ``(2 ndof, 2 ndof)`` matrix (``ndof`` up to 4000) or the sparse pair.
    """
    n = fem.ndof
    if dense:
        if n > 4000:
            raise FEMError(f"a dense {2 * n}-state FEM matrix is too large; use dense=False")
        Mi = np.linalg.inv(fem.M.toarray())
        return np.block([[np.zeros((n, n)), np.eye(n)],
                         [-Mi @ fem.K.toarray(), -Mi @ fem.D.toarray()]])
    I = sp.identity(n, format="csr")
    A = sp.bmat([[None, I], [-fem.K, -fem.D]], format="csc")
    B = sp.block_diag([I, fem.M], format="csc")
    return A, B


def fem_energy(fem, phi, phi_dot) -> np.ndarray:
    """``E = rho/2 (phi'^T M phi' + phi^T K phi)`` (J, J/m in 2-D); columns are time samples.

    Parameters
    ----------
    fem : AcousticFEM
        The model.
    phi, phi_dot : (ndof,) or (ndof, n_t) array_like
        Velocity potential (m^2/s) and its rate.
    """
    phi = np.asarray(phi, dtype=float)
    v = np.asarray(phi_dot, dtype=float)
    return 0.5 * fem.rho * (np.sum(v * (fem.M @ v), axis=0) + np.sum(phi * (fem.K @ phi), axis=0))


def fem_energy_rate(fem, phi_dot) -> np.ndarray:
    """``dE/dt = -rho phi'^T D phi'`` (W, W/m in 2-D) of the source-free FEM.

    Parameters
    ----------
    fem : AcousticFEM
        The model.
    phi_dot : (ndof,) or (ndof, n_t) array_like
        Rate of the velocity potential, m^2/s^2.
    """
    v = np.asarray(phi_dot, dtype=float)
    return -fem.rho * np.sum(v * (fem.D @ v), axis=0)


def quadratic_poles(fem, k: int | None = None, near_hz: float | None = None) -> np.ndarray:
    """Exact poles ``s`` (rad/s) of the FEM with its wall impedances.

    Solves ``(s^2 M + s (D + j D_imag) + K) phi = 0`` (the frequency-domain operator at
    ``omega = s / j`` for a frequency-independent ``z``), linearised as a ``2 ndof`` pencil.
    With complex impedances the poles do not come in conjugate pairs: only those with
    ``Im s > 0`` belong to the ``exp(+j omega t)``, ``omega > 0`` model.

    Parameters
    ----------
    fem : AcousticFEM
    k : int, optional
        Without it, all ``2 ndof`` poles by a dense QZ (``ndof`` up to 2000). With it, the ``k``
        poles nearest ``s = j 2 pi near_hz`` by sparse complex shift-invert Arnoldi.
    near_hz : float, optional
        Centre of the sparse search, Hz (required with ``k``).

    Returns
    -------
    (m,) complex ndarray, sorted by imaginary part.
    """
    n = fem.ndof
    Dc = fem.D.astype(complex) + 1j * fem.D_imag
    if k is None:
        if n > 2000:
            raise FEMError(f"dense quadratic eigenproblem of {n} dofs is too large; pass k and "
                           f"near_hz for a sparse search")
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-fem.K.toarray(), -Dc.toarray()]])
        B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), fem.M.toarray()]])
        s = la.eigvals(A, B)
    else:
        if near_hz is None:
            raise FEMError("give near_hz (Hz) with k for the sparse shift-invert search")
        I = sp.identity(n, format="csc")
        A = sp.bmat([[None, I], [-fem.K, -Dc]], format="csc").astype(complex)
        B = sp.block_diag([I, fem.M], format="csc").astype(complex)
        sigma = 2j * np.pi * float(near_hz)
        lu = sla.splu((A - sigma * B).tocsc())
        op = sla.LinearOperator(A.shape, matvec=lambda x: lu.solve(B @ x), dtype=complex)
        mu = sla.eigs(op, k=int(k), which="LM", return_eigenvectors=False,
                      ncv=min(A.shape[0] - 1, max(2 * int(k) + 1, int(k) + 20)))
        s = sigma + 1.0 / mu
    s = s[np.isfinite(s)]
    return s[np.argsort(s.imag)]


def modal_poles(model) -> np.ndarray:
    """Poles of a :class:`~.modal_model.ModalModel` (eigenvalues of its ``A``), sorted by ``Im``."""
    s = np.linalg.eigvals(model.state_matrices()[0])
    return s[np.argsort(s.imag)]
