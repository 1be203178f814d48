"""The standard assumptions of the H-infinity problem, checked on a generalized plant.

A free function of :class:`~acoustics_casadi.synthesis.generalized.GeneralizedPlant`, apart
from any synthesis (as RobustAndOptimalControl.jl's ``hinfassumptions``):
:func:`check_assumptions` raises :class:`AssumptionError` naming the assumption that fails and
what to change (in acoustic terms for a plant built from a room). :func:`balanced_blocks` is the
one balanced, scaled copy of a plant that the checks and the synthesis share.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import slycot

from acoustics_casadi.synthesis.errors import AssumptionError, SynthesisError

__all__ = ["check_assumptions", "balanced_blocks"]


def check_assumptions(gp, tol=1e-9, zero_tol=1e-12, eigenvalues=None, balanced=None):
    """Check the standard assumptions of the H-infinity problem (Glover & Doyle 1988).

    (A1) (A, B2) stabilisable and (C2, A) detectable; (A2) D12 full column rank and D21
    full row rank; (A3) ``[[A - jwI, B2], [C1, D12]]`` full column rank for all real w;
    (A4) ``[[A - jwI, B1], [C2, D21]]`` full row rank for all real w.

    The tests run on a balanced, scaled copy of the plant (time scaled by the spectral
    radius of A, states balanced by SLICOT TB01ID, control columns and measurement rows
    normalised: none of this changes an assumption), with tolerances relative to that copy's
    own norms, so a plant with badly scaled states gives the verdict of the well-scaled one.
    An invariant zero counts as on the axis only when the pencil loses rank on the axis
    itself (smallest singular value below ``zero_tol`` times its scale): a lightly damped
    but stable zero (e.g. a mode with zeta = 1e-9 not excited by w) does not.

    Parameters
    ----------
    gp : GeneralizedPlant
    tol : float
        Relative rank tolerance of the PBH tests and of the D ranks.
    zero_tol : float
        Relative rank tolerance of the pencils on the imaginary axis.
    eigenvalues : ndarray, optional
        The eigenvalues of ``A`` (rad/s) if already known, so that A is not decomposed
        twice.
    balanced : (blocks, w0), optional
        A balanced copy already formed (the synthesis' own): the blocks ``(A, B1, B2, C1,
        C2, D11, D12, D21)`` with time scaled by ``w0`` (rad/s).

    Raises
    ------
    AssumptionError
        Naming the first assumption that fails, the offending eigenvalue or rank, and what
        to change (in acoustic terms when the plant came from a room model).

    Examples
    --------
    The paper's generalized plant satisfies them (a failure raises, naming the assumption):

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> w = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> check_assumptions(ac.generalized_plant(ac.modal_plant(room, "primary", "control", "mic"),
    ...                                        w, alpha=0.5))
    True
    """
    n = gp.nx
    if eigenvalues is None:
        lam = np.linalg.eigvals(gp.A) if n else np.zeros(0, complex)
    else:
        lam = np.asarray(eigenvalues, dtype=complex).ravel()
        if lam.size != n:
            raise SynthesisError(f"eigenvalues must hold the {n} eigenvalues of A, got "
                                 f"{lam.size}")
    if balanced is None:
        w0 = max(float(np.max(np.abs(lam))), np.finfo(float).tiny) if n else 1.0
        blocks = balanced_blocks(gp, w0)[0]
    else:
        blocks, w0 = balanced
    A, B1, B2, C1, C2, D11, D12, D21 = blocks
    scale = max(1.0, np.linalg.norm(A, 1)) if n else 1.0
    room = gp.plant is not None
    _check_a1(A, B2, C2, lam / w0, w0, tol, scale, room)
    _check_a2(D12, D21, gp.nu, gp.ny, tol, room)
    _check_a3(A, B2, C1, D12, w0, zero_tol * scale, room)
    _check_a4(A, B1, C2, D21, w0, zero_tol * scale, room)
    return True


def _check_a1(A, B2, C2, lam, w0, tol, scale, room):
    """(A1) stabilisability / detectability by PBH on the non-decaying eigenvalues ``lam`` of the
    scaled A (rank tolerance ``tol * scale``)."""
    n = A.shape[0]
    atol = tol * scale
    for l in lam[lam.real >= -tol * np.maximum(1.0, np.abs(lam))]:
        M = np.hstack([A - l * np.eye(n), B2])
        if _smin(M) < atol:
            raise AssumptionError(
                f"(A1) (A, B2) is not stabilisable: the mode at s = {l * w0:.6g} rad/s is not "
                "decaying and the control input cannot reach it. " + _ADVICE["A1u"][room])
        M = np.vstack([A - l * np.eye(n), C2])
        if _smin(M) < atol:
            raise AssumptionError(
                f"(A1) (C2, A) is not detectable: the mode at s = {l * w0:.6g} rad/s is not "
                "decaying and the measurement does not see it. " + _ADVICE["A1y"][room])


def _check_a2(D12, D21, nu, ny, tol, room):
    """(A2) D12 full column rank and D21 full row rank (relative tolerance ``tol``)."""
    s12 = np.linalg.svd(D12, compute_uv=False)
    if D12.shape[0] < nu or s12[-1] <= tol * max(1.0, s12[0]):
        raise AssumptionError(
            "(A2) D12 does not have full column rank: some control input has no direct "
            "feed-through to z, so its size is not penalised at high frequency. "
            + _ADVICE["A2u"][room])
    s21 = np.linalg.svd(D21, compute_uv=False)
    if D21.shape[1] < ny or s21[-1] <= tol * max(1.0, s21[0]):
        raise AssumptionError(
            "(A2) D21 does not have full row rank: some measurement is noise-free. "
            + _ADVICE["A2y"][room])


def _check_a3(A, B2, C1, D12, w0, atol, room):
    """(A3) no invariant zero of (A, B2, C1, D12) on the imaginary axis."""
    n = A.shape[0]
    Dp = np.linalg.pinv(D12)
    At = A - B2 @ Dp @ C1
    Ct = (np.eye(C1.shape[0]) - D12 @ Dp) @ C1
    for l in _axis_candidates(np.linalg.eigvals(At)):
        M = np.vstack([At - l * np.eye(n), Ct])
        if _smin(M) < atol:
            raise AssumptionError(
                f"(A3) P12 has an invariant zero on the imaginary axis at s = {l * w0:.6g} "
                "rad/s ([A - jwI, B2; C1, D12] loses column rank): the controller could "
                "cancel it only with a pole there. " + _ADVICE["A3"][room])


def _check_a4(A, B1, C2, D21, w0, atol, room):
    """(A4) no invariant zero of (A, B1, C2, D21) on the imaginary axis."""
    n = A.shape[0]
    Dp = np.linalg.pinv(D21)
    At = A - B1 @ Dp @ C2
    Bt = B1 @ (np.eye(B1.shape[1]) - Dp @ D21)
    for l in _axis_candidates(np.linalg.eigvals(At)):
        M = np.hstack([At - l * np.eye(n), Bt])
        if _smin(M) < atol:
            raise AssumptionError(
                f"(A4) P21 has an invariant zero on the imaginary axis at s = {l * w0:.6g} "
                "rad/s ([A - jwI, B1; C2, D21] loses row rank): an undamped mode is not "
                "excited by the disturbance w. " + _ADVICE["A4"][room])


# advice per assumption: (any plant, a plant built from a room model)
_ADVICE = {
    "A1u": ("Add a control input that reaches that mode, or stabilise it first.",
            "Put the control source where it couples to that mode, or remove the mode."),
    "A1y": ("Add a measurement that sees that mode, or remove it from the plant.",
            "Move the microphone off that mode's nodal line."),
    "A2u": ("Penalise every control input in z with a non-zero direct term (D12 full column "
            "rank), e.g. a bi-proper weight on u.",
            "Use an actuator weight W_a with a non-zero high-frequency gain (D_a != 0, e.g. a "
            "high-pass of odd order or a bi-proper filter)."),
    "A2y": ("Give every measurement a noise input (D21 full row rank).",
            "Give every sensor its own noise input w1 (y = C_p x + w1)."),
    "A3": ("Move the weights' zeros on the imaginary axis (e.g. an integrator in a weight at "
           "s = 0 to s = -eps).",
           "Change W_a or W_s so that they have no zero on the imaginary axis at that "
           "frequency (e.g. move a zero at s = 0 to s = -eps)."),
    "A4": ("Let the disturbance w excite every undamped mode, or give it damping.",
           "Give every mode damping (zeta > 0) and let w2 enter every state (B_w = I)."),
}


def balanced_blocks(gp, w0):
    """The blocks of ``gp`` with time scaled by ``w0``, states balanced (SLICOT TB01ID on the
    whole system matrix) and control columns / measurement rows normalised.

    The one balancing of the package: the assumption checks and the H-infinity synthesis
    (:func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`) both work on it.

    Returns
    -------
    blocks : tuple
        ``(A, B1, B2, C1, C2, D11, D12, D21)`` of the scaled plant.
    su, sy : ndarray
        The factors of the control columns and of the measurement rows.
    """
    nw, nz, n = gp.nw, gp.nz, gp.nx
    A, B, C, D = gp.A / w0, gp.B / w0, gp.C.copy(), gp.D.copy()
    if n:
        _, A, B, C, _ = slycot.tb01id(n, B.shape[1], C.shape[0], 0.0, A.copy(), B.copy(),
                                       C.copy(), job="A")
    B, C, D = B.copy(), C.copy(), D.copy()
    su = np.linalg.norm(np.vstack([B[:, nw:], D[:nz, nw:]]), axis=0)
    sy = np.linalg.norm(np.hstack([C[nz:], D[nz:, :nw]]), axis=1)
    su = 1.0 / np.where(su > 0, su, 1.0)
    sy = 1.0 / np.where(sy > 0, sy, 1.0)
    B[:, nw:] *= su
    D[:, nw:] *= su
    C[nz:] *= sy[:, None]
    D[nz:] *= sy[:, None]
    return ((A, B[:, :nw], B[:, nw:], C[:nz], C[nz:], D[:nz, :nw], D[:nz, nw:], D[nz:, :nw]),
            su, sy)


def _smin(M):
    """Smallest singular value of a real or complex matrix (LAPACK gesdd directly)."""
    M = np.asarray(M)
    if not np.all(np.isfinite(M)):
        raise np.linalg.LinAlgError("SVD of a matrix with non-finite entries")
    gesdd = _GESDD_C if np.iscomplexobj(M) else _GESDD_R
    _, s, _, info = gesdd(M, compute_uv=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"LAPACK gesdd: info = {info}")
    return s[-1] if s.size else 0.0


_GESDD_R, _GESDD_C = (sla.get_lapack_funcs("gesdd", (np.zeros((1, 1), dtype=t),))
                      for t in (float, complex))


def _axis_candidates(ev, rel=1e-3, merge=1e-12):
    """Points ``j w`` (w >= 0) on the imaginary axis to test for invariant zeros.

    The eigenvalues ``ev`` with ``|Re l| <= rel max(1, |l|)`` (multiple ones are perturbed by
    ``eps^(1/k)``), projected onto the axis. The rank of ``M(jw)`` equals that at ``-jw`` (complex
    conjugate of a real pencil), so only ``w = |Im l|`` is kept, and points closer than
    ``merge max(1, w)`` are tested once.
    """
    ev = np.asarray(ev)
    near = ev[np.abs(ev.real) <= rel * np.maximum(1.0, np.abs(ev))]
    w = np.sort(np.abs(near.imag))
    keep = []
    for x in w:
        if not keep or x - keep[-1] > merge * max(1.0, x):
            keep.append(x)
    return [1j * x for x in keep]
