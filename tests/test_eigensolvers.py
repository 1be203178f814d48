"""Tests of :mod:`acoustics_casadi.eigensolvers` on P1 boxes assembled independently (scikit-fem).

Reference values:

* rigid-box room modes ``f = c/2 sqrt((l/lx)^2 + (m/ly)^2 + (n/lz)^2)`` (Kuttruff, *Room
  Acoustics*, 5th ed., Eq. 3.14), so ``lam = (2 pi f)^2`` for ``K v = lam M v`` with
  ``M = (1/c^2) int N_i N_j``, ``K = int grad N_i . grad N_j``;
* P1 eigenvalues converge from above at rate ``h^2`` (Strang & Fix, *An Analysis of the Finite
  Element Method*, Sec. 6.3: ``lam_h - lam = O(h^{2k})`` for degree ``k``; min-max principle
  for the sign);
* SciPy's ``eigsh`` in shift-invert mode as the numerical reference for the fast methods.
"""

import itertools

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

skfem = pytest.importorskip("skfem")
from skfem.helpers import dot, grad  # noqa: E402

from acoustics_casadi.modal import eigensolvers as es
from acoustics_casadi.modal.errors import ModalError

C = 343.0
ROOM = (4.0, 3.0, 2.5)

FAST = ["splu", "lobpcg"] + (["cholmod"] if es.HAVE_CHOLMOD else [])


def box_matrices(lengths, divisions):
    """P1 ``K`` and ``M = (1/c^2) int N N`` of a box on a tensor tetrahedral mesh (scikit-fem)."""
    m = skfem.MeshTet.init_tensor(*(np.linspace(0.0, L, d + 1) for L, d in zip(lengths, divisions)))
    basis = skfem.Basis(m, skfem.ElementTetP1())
    K = skfem.BilinearForm(lambda u, v, w: dot(grad(u), grad(v))).assemble(basis)
    M = skfem.BilinearForm(lambda u, v, w: u * v).assemble(basis) / C ** 2
    return K.tocsr(), M.tocsr()


def analytic_lam(lengths, count):
    """Lowest ``count`` eigenvalues ``(2 pi f)^2`` of the rigid box, the 0 mode included."""
    r = range(8)
    f = sorted(C / 2 * np.sqrt(sum((q / L) ** 2 for q, L in zip(idx, lengths)))
               for idx in itertools.product(r, r, r))
    return (2 * np.pi * np.array(f[:count])) ** 2


@pytest.fixture(scope="module")
def room():
    K, M = box_matrices(ROOM, (12, 9, 8))  # 13 * 10 * 9 = 1170 nodes
    lam, vecs = sla.eigsh(K, 13, M, sigma=-1.0, which="LM")
    order = np.argsort(lam)
    return K, M, lam[order], vecs[:, order]


@pytest.mark.parametrize("method", FAST + ["eigsh", "auto"])
def test_matches_eigsh_reference(room, method):
    """Every method gives eigsh's eigenvalues to 1e-8 relative (issue 5) and the rigid mode."""
    K, M, lam_ref, _ = room
    lam, vecs = es.lowest_eigenpairs(K, M, 13, method=method, sigma=-1.0)
    assert lam.shape == (13,) and vecs.shape == (K.shape[0], 13)
    assert np.all(np.diff(lam) >= 0)
    np.testing.assert_allclose(lam[1:], lam_ref[1:], rtol=1e-8)
    # rigid mode: lam ~ 0 against the first room mode, shape constant
    assert abs(lam[0]) < 1e-8 * lam[1]
    v0 = vecs[:, 0]
    assert np.ptp(v0) < 1e-6 * np.abs(v0).max()


@pytest.mark.parametrize("method", FAST + ["eigsh"])
def test_mass_orthonormal_and_residuals(room, method):
    """``V^T M V = I``; relative residuals ``||K v - lam M v|| / ||K v||`` small; the rigid
    mode's residual small against the first room mode's scale."""
    K, M, _, _ = room
    lam, vecs, info = es.lowest_eigenpairs(K, M, 13, method=method, sigma=-1.0,
                                           return_info=True)
    np.testing.assert_allclose(vecs.T @ (M @ vecs), np.eye(13), atol=1e-10)
    rel, back = es.residual_norms(K, M, lam, vecs)
    assert np.all(rel[1:] < 1e-8)
    # rigid mode (K v is round-off): residual against the scale of the first room mode
    r0 = K @ vecs[:, 0] - lam[0] * (M @ vecs[:, 0])
    assert np.linalg.norm(r0) < 1e-8 * lam[1] * np.linalg.norm(M @ vecs[:, 0])
    if method != "lobpcg":  # factorisation + Lanczos: backward error at round-off level
        assert back[0] < 1e-13
    # the info dict reports the same measures
    np.testing.assert_allclose(info["relative"], rel)
    # direct check of the residual definition on one pair
    r = K @ vecs[:, 3] - lam[3] * (M @ vecs[:, 3])
    assert np.linalg.norm(r) / np.linalg.norm(K @ vecs[:, 3]) == pytest.approx(rel[3])


def test_analytic_box_modes_converge_second_order():
    """FEM room modes lie above the analytic ones (min-max) and the error falls like h^2."""
    n = 6
    exact = analytic_lam(ROOM, n + 1)[1:]
    errs = []
    for d in (1, 2):
        K, M = box_matrices(ROOM, (8 * d, 6 * d, 5 * d))
        lam, _ = es.lowest_eigenpairs(K, M, n + 1, method=FAST[-1], sigma=-1.0)
        rel = lam[1:] / exact - 1
        assert np.all(rel > 0)
        errs.append(rel)
    order = np.log2(errs[0] / errs[1])
    assert np.all((order > 1.7) & (order < 2.3)), order
    assert np.max(errs[1]) < 0.02  # 4 m / 16 elements: within 2 % of Kuttruff's values


@pytest.mark.parametrize("method", FAST)
def test_degenerate_cube_modes(method):
    """A cube's (1,0,0), (0,1,0), (0,0,1) modes share one frequency c/(2L): the solver returns
    three M-orthonormal vectors spanning the same eigenspace as eigsh's, and the triple lies
    close to the analytic value. Likewise the (1,1,0) family."""
    L = 1.0
    K, M = box_matrices((L, L, L), (8, 8, 8))
    lam, vecs = es.lowest_eigenpairs(K, M, 7, method=method, sigma=-1.0)
    ref_lam, ref = sla.eigsh(K, 7, M, sigma=-1.0, which="LM")
    ref = ref[:, np.argsort(ref_lam)]
    trip, ref_trip = vecs[:, 1:4], ref[:, 1:4]
    exact = (2 * np.pi * C / (2 * L)) ** 2
    np.testing.assert_allclose(lam[1:4], exact, rtol=0.03)
    assert lam[4] > 1.5 * lam[3]  # next family (1,1,0) at twice the eigenvalue
    np.testing.assert_allclose(trip.T @ (M @ trip), np.eye(3), atol=1e-10)
    # same subspace: the M-projection of our vectors onto eigsh's loses nothing
    resid = trip - ref_trip @ (ref_trip.T @ (M @ trip))
    assert np.sqrt(np.max(np.einsum("ij,ij->j", resid, M @ resid))) < 1e-6


def test_sign_does_not_depend_on_round_off(room):
    """A box's mode is as large at mirrored nodes (its corners), so "the largest entry positive"
    alone would leave the sign to round-off, and a shape would flip from one solve to the next
    (the paper room's mode 7 did, between runs). Of the entries as large, the lowest node's is
    made positive: signs and round-off of the solver's vectors change nothing."""
    K, M, lam, vecs = room
    mag = np.abs(vecs[:, 1:])
    assert np.all(np.sum(mag >= (1 - es.SIGN_TIE) * mag.max(axis=0), axis=0) >= 2)  # ties
    _, ref = es._fix_output(lam, vecs, M)
    rng = np.random.default_rng(1)
    for _ in range(8):
        noisy = (vecs * (1 + 1e-10 * rng.standard_normal(vecs.shape))
                 * rng.choice([-1.0, 1.0], vecs.shape[1]))
        _, v = es._fix_output(lam, noisy, M)
        np.testing.assert_allclose(v, ref, atol=1e-8 * np.abs(ref).max())


def test_repeated_solves_give_the_same_shapes(room):
    """ARPACK starts every solve from a new random vector; the shapes come out the same."""
    K, M, _, _ = room
    first = es.lowest_eigenpairs(K, M, 13, method="eigsh", sigma=-1.0)[1]
    for _ in range(3):
        again = es.lowest_eigenpairs(K, M, 13, method="eigsh", sigma=-1.0)[1]
        np.testing.assert_allclose(again, first, atol=1e-6 * np.abs(first).max())


def test_auto_choice(room, monkeypatch):
    """'auto' uses eigsh on small problems and a factorisation method above the threshold."""
    K, M, _, _ = room
    *_, info = es.lowest_eigenpairs(K, M, 5, return_info=True)
    assert info["method"] == "eigsh"
    monkeypatch.setattr(es, "AUTO_EIGSH_MAX_DOF", 100)
    *_, info = es.lowest_eigenpairs(K, M, 5, return_info=True)
    have = es._fz.available_backends()
    assert info["method"] == ("pardiso" if "pardiso" in have
                              else "cholmod" if es.HAVE_CHOLMOD else "splu")


def test_default_shift_is_below_spectrum(room):
    """The default shift is negative and far below the first room mode, so K - sigma M is SPD."""
    K, M, lam_ref, _ = room
    s = es.default_shift(K, M)
    assert s < 0 and abs(s) < 1e-3 * lam_ref[1]
    lam, _, info = es.lowest_eigenpairs(K, M, 4, method="splu", return_info=True)
    assert info["sigma"] == s
    np.testing.assert_allclose(lam[1:], lam_ref[1:4], rtol=1e-8)


@pytest.mark.parametrize("method", ["splu"] + (["cholmod"] if es.HAVE_CHOLMOD else []))
def test_shift_inside_spectrum_is_rejected(room, method):
    """sigma above the first room mode makes K - sigma M indefinite: a clear error."""
    K, M, lam_ref, _ = room
    with pytest.raises(ModalError, match="positive definite"):
        es.lowest_eigenpairs(K, M, 4, method=method, sigma=1.5 * lam_ref[1])


def test_bad_input(room):
    K, M, _, _ = room
    with pytest.raises(ModalError, match="not symmetric"):
        es.lowest_eigenpairs(K + sp.random(*K.shape, density=1e-3, random_state=1), M, 3)
    with pytest.raises(ModalError, match="1 <= n"):
        es.lowest_eigenpairs(K, M, K.shape[0])
    with pytest.raises(ModalError, match="unknown eigensolver method"):
        es.lowest_eigenpairs(K, M, 3, method="magic")
    with pytest.raises(ModalError, match="same shape"):
        es.lowest_eigenpairs(K, M[:-1, :-1], 3)
    with pytest.raises(ModalError, match="scipy.sparse"):
        es.lowest_eigenpairs(K.toarray(), M, 3)
