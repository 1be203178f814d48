"""Tests of the analytic truth models (paper appendix, Eqs. A.1-A.8)."""

from pathlib import Path

import numpy as np
import pytest

from acoustics_casadi.config import load_model
from acoustics_casadi.config.errors import ConfigError
from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.modal.truth import box_modal_model, cuboid_modes, rectangle_modal_model
from acoustics_casadi.run.build import build_fem, build_truth, truth_mesh

PAPER = Path(__file__).resolve().parents[1] / "models" / "paper2d.toml"
_RECT_KEYS = dict.fromkeys(("lx", "ly", "nx", "ny"))  # removed when the geometry kind changes

LX, LY, C, RHO = 1.40, 1.17, 340.0, 1.21


def _brute_force_freqs(lengths, n, kmax=40):
    """Eq. A.5 (Kuttruff, Room Acoustics, Eq. 3.14): f = c/2 sqrt(sum (n_i / L_i)^2), enumerated."""
    grids = np.meshgrid(*[np.arange(kmax)] * len(lengths), indexing="ij")
    idx = np.stack([g.ravel() for g in grids], 1)[1:]
    f = C / 2 * np.sqrt(((idx / np.asarray(lengths)) ** 2).sum(1))
    return np.sort(f)[:n]


def _gauss_grid(a, b, n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


def _shapes_on(model, X, Y):
    """Psi_n(x, y) rebuilt from the mode indices: (c/sqrt(V)) eps cos cos (Eq. A.2 with A.3)."""
    idx = model.extra["mode_indices"][: model.n_modes]
    eps = np.sqrt(np.prod(np.where(idx == 0, 1.0, 2.0), axis=1))
    kx, ky = idx[:, 0] * np.pi / LX, idx[:, 1] * np.pi / LY
    s = C / np.sqrt(LX * LY) * eps
    P = s * np.cos(X[..., None] * kx) * np.cos(Y[..., None] * ky)
    Px = -s * kx * np.sin(X[..., None] * kx) * np.cos(Y[..., None] * ky)
    Py = -s * ky * np.cos(X[..., None] * kx) * np.sin(Y[..., None] * ky)
    return P, Px, Py


@pytest.fixture(scope="module")
def paper_truth():
    return rectangle_modal_model(LX, LY, C, RHO, 51, 0.01,
                                 {"primary": {"box": [[0.0, 0.1167], [0.0, 0.117]]},
                                  "control": {"box": [[1.2833, 1.40], [1.053, 1.17]]}},
                                 {"mic": [1.3417, 1.1115]})


def test_rectangle_frequencies_match_eq_a5(paper_truth):
    """The 51 lowest non-rigid modes equal the enumerated Eq. A.5; the 51st is near 995 Hz (paper 4.1)."""
    f = _brute_force_freqs((LX, LY), 51)
    np.testing.assert_allclose(paper_truth.frequencies_hz, f, rtol=1e-12)
    assert 985 < paper_truth.frequencies_hz[-1] < 1005
    assert abs(paper_truth.frequencies_hz[6] - 316) < 3          # the 7th mode, "about 316 Hz"


def test_box_frequencies_and_degeneracy():
    """A cube's first non-rigid frequency c/(2L) is triple (Kuttruff); all degenerate modes kept."""
    om, idx = cuboid_modes((2.0, 2.0, 2.0), C, 10)
    f = om / (2 * np.pi)
    np.testing.assert_allclose(f[:3], C / 4.0, rtol=1e-12)
    np.testing.assert_allclose(f[3:6], C / 4.0 * np.sqrt(2), rtol=1e-12)
    assert len({tuple(r) for r in idx.tolist()}) == 10
    np.testing.assert_allclose(f, _brute_force_freqs((2.0, 2.0, 2.0), 10), rtol=1e-12)
    m = box_modal_model(1.0, 1.3, 0.7, C, RHO, 20, 0.02, {"s": {"point": [0.1, 0.2, 0.3]}},
                        {"m": [0.9, 1.0, 0.6]})
    np.testing.assert_allclose(m.frequencies_hz, _brute_force_freqs((1.0, 1.3, 0.7), 20), rtol=1e-12)
    np.testing.assert_allclose(np.diag(m.damping), 2 * 0.02 * m.omega)


def test_shapes_mass_normalised_and_orthogonal(paper_truth):
    """(1/c^2) int Psi_n Psi_m dA = delta_nm (Eq. A.3 with Psi = c psi / sqrt(V)), by Gauss quadrature."""
    m = paper_truth.truncated(20)
    x, wx = _gauss_grid(0, LX, 60)
    y, wy = _gauss_grid(0, LY, 60)
    X, Y = np.meshgrid(x, y, indexing="ij")
    W = np.outer(wx, wy)
    P, _, _ = _shapes_on(m, X, Y)
    gram = np.einsum("ij,ijn,ijm->nm", W, P, P) / C ** 2
    np.testing.assert_allclose(gram, np.eye(20), atol=1e-10)


def test_energy_equals_field_integral(paper_truth):
    """E = rho/2 |x|^2 equals rho/2 int (|grad phi|^2 + phi_t^2 / c^2) dA (paper Eq. 14 and A.8)."""
    m = paper_truth.truncated(15)
    rng = np.random.default_rng(0)
    xi, xid = rng.normal(size=15), rng.normal(size=15)
    x = m.state_from_potential(xi, xid)
    gx, wx = _gauss_grid(0, LX, 70)
    gy, wy = _gauss_grid(0, LY, 70)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    W = np.outer(wx, wy)
    P, Px, Py = _shapes_on(m, X, Y)
    phi_x, phi_y, phi_t = Px @ xi, Py @ xi, P @ xid
    E_field = RHO / 2 * np.sum(W * (phi_x ** 2 + phi_y ** 2 + phi_t ** 2 / C ** 2))
    np.testing.assert_allclose(x @ m.energy_weight() @ x, E_field, rtol=1e-10)


def test_box_source_coupling_equals_quadrature(paper_truth):
    """G_n = int_box Psi_n dA (Eq. A.7, q_p times V/c^2 in Psi scaling), against Gauss quadrature."""
    box = np.array([[1.2833, 1.40], [1.053, 1.17]])
    x, wx = _gauss_grid(*box[0], 40)
    y, wy = _gauss_grid(*box[1], 40)
    X, Y = np.meshgrid(x, y, indexing="ij")
    P, _, _ = _shapes_on(paper_truth, X, Y)
    G = np.einsum("ij,ijn->n", np.outer(wx, wy), P)
    np.testing.assert_allclose(paper_truth.source_coupling[:, 1], G, rtol=1e-9, atol=1e-12)


def test_small_box_tends_to_point_source():
    """A box of area a around r couples like a Psi(r) as a -> 0 (error O(a * (k h)^2))."""
    r = np.array([0.37, 0.81])
    h = 1e-4
    m = rectangle_modal_model(LX, LY, C, RHO, 30, 0.01,
                              {"box": {"box": [[r[0] - h, r[0] + h], [r[1] - h, r[1] + h]]},
                               "pt": {"point": r.tolist()}}, {"mic": r.tolist()})
    a = (2 * h) ** 2
    np.testing.assert_allclose(m.source_coupling[:, 0] / a, m.source_coupling[:, 1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(m.sensor_shapes[0], m.source_coupling[:, 1], rtol=1e-14)


def test_build_truth_paper(paper_truth):
    cfg = load_model(PAPER)
    m = build_truth(cfg)
    assert m.n_modes == cfg.truth.n_modes == 51
    assert m.source_names == ("primary", "control") and m.sensor_names == ("mic",)
    np.testing.assert_allclose(m.source_coupling, paper_truth.source_coupling, rtol=1e-12)


def test_truth_errors():
    cfg = load_model(PAPER)
    with pytest.raises(ConfigError, match="analytic truth model exists only"):
        cfg.replace(geometry={"kind": "polygon", "vertices": [[0, 0], [3, 0], [0, 3]], "h": 0.1,
                              **_RECT_KEYS})
    with pytest.raises(ConfigError, match="analytic truth model exists only"):
        cfg.replace(geometry={"kind": "mesh", "file": "x.msh", **_RECT_KEYS})
    with pytest.raises(ModalError, match="outside the room"):
        rectangle_modal_model(1, 1, C, RHO, 5, 0.01, {"s": {"point": [1.5, 0.5]}}, {"m": [0.5, 0.5]})
    with pytest.raises(ModalError, match="min < max"):
        rectangle_modal_model(1, 1, C, RHO, 5, 0.01, {"s": {"box": [[0.5, 0.2], [0, 1]]}}, {"m": [0.5, 0.5]})
    with pytest.raises(ModalError, match="positive integer"):
        cuboid_modes((1, 1), C, 0)


# ----------------------------------------------------------------------------- FEM truth
def _fem_truth_cfg(refine, n_modes=20, geometry=None, **truth):
    cfg = load_model(PAPER)
    return cfg.replace(truth={"kind": "fem", "refine": refine, "n_modes": n_modes, **truth},
                       spectra={"f_max_hz": 500.0}, **({"geometry": geometry} if geometry else {}))


@pytest.fixture(scope="module")
def fem_truths():
    return {r: build_truth(_fem_truth_cfg(r)) for r in (2, 4)}


def _cluster_projectors(model, f_ref, gap=0.01):
    """For every group of modes closer than ``gap`` (relative) in ``f_ref``: the sum over the group of
    v v^T with v = (G_primary, G_control, Psi(mic)) per mode. Invariant under the sign of each mode
    and under rotations inside a (near-)degenerate group, where single FEM modes mix."""
    v = np.column_stack([model.source_coupling, model.sensor_shapes.T])
    groups, start = [], 0
    for k in range(1, f_ref.size + 1):
        if k == f_ref.size or f_ref[k] > f_ref[k - 1] * (1 + gap):
            groups.append(slice(start, k))
            start = k
    return [v[g].T @ v[g] for g in groups]


def test_fem_truth_of_rectangle_matches_analytic_to_discretisation_error(fem_truths, paper_truth):
    """FEM truth (nominal grid refined x2 and x4) against the analytic modes (Eq. A.5):

    * the P1 eigenvalues are upper bounds of the exact ones and decrease under nested refinement
      (Rayleigh-Ritz min-max principle, e.g. Strang & Fix, An Analysis of the FEM, Sec. 6.3);
    * the frequency error falls as h^2 (ratio ~4 for h/2; P1 eigenvalue error O(h^2), ibid. Thm. 6.1);
    * the source and microphone couplings converge to the analytic ones (Eq. A.7), compared per group
      of near-degenerate modes (see ``_cluster_projectors``), also at second order.
    """
    ana = paper_truth.truncated(20)
    f = ana.frequencies_hz
    err = {}
    for r, m in fem_truths.items():
        assert m.n_modes == 20 and m.extra["refine"] == r
        assert m.source_names == ana.source_names and m.sensor_names == ana.sensor_names
        assert np.all(m.frequencies_hz >= f * (1 - 1e-12))
        e_f = np.max(m.frequencies_hz / f - 1)
        P_a, P_f = _cluster_projectors(ana, f), _cluster_projectors(m, f)
        e_g = max(np.linalg.norm(a - b) / np.linalg.norm(a) for a, b in zip(P_a, P_f))
        err[r] = (e_f, e_g)
        np.testing.assert_allclose(np.diag(m.damping), 2 * 0.01 * m.omega, rtol=1e-12)
    assert np.all(fem_truths[4].frequencies_hz <= fem_truths[2].frequencies_hz * (1 + 1e-12))
    assert err[4][0] < 2e-3 and err[4][1] < 3e-2
    assert 3.3 < err[2][0] / err[4][0] < 4.7
    assert err[2][1] / err[4][1] > 3.0


def test_fem_truth_polygon_is_a_remesh_at_h_over_refine():
    """A polygon room's FEM truth re-meshes the outline at h / refine (about refine^2 x the nodes
    in 2-D), with the sources and microphone placed by the same coordinates and the same walls."""
    cfg = _fem_truth_cfg(2, n_modes=16)
    rect = [[0.0, 0.0], [LX, 0.0], [LX, LY], [0.0, LY]]
    poly = cfg.replace(geometry={"kind": "polygon", "vertices": rect, "h": 0.1,
                                 "wall_names": ["ymin", "xmax", "ymax", "xmin"], **_RECT_KEYS},
                       damping={"walls": {"xmax": 5 * RHO * C}})
    nominal = build_fem(poly)
    mesh, what = truth_mesh(poly)
    assert "h = 0.05" in what
    assert 3.0 < mesh.n_nodes / nominal.ndof < 5.0
    m = build_truth(poly, mesh=mesh)
    ana = rectangle_modal_model(LX, LY, C, RHO, 16, 0.01, {"primary": {"box": [[0.0, 0.1167], [0.0, 0.117]]},
                                                          "control": {"box": [[1.2833, 1.40], [1.053, 1.17]]}},
                                {"mic": [1.3417, 1.1115]})
    # wall damping rho/z oint Psi^2: off-diagonal terms kept, all modes damped more than zeta alone
    assert np.abs(m.damping - np.diag(np.diag(m.damping))).max() > 0
    assert np.all(np.diag(m.damping) > 2 * 0.01 * m.omega)
    # the wall's damping of mode (1, 0): rho/z * 2 c^2 Ly / (Lx Ly) (Psi of Eq. A.2 on x = Lx)
    np.testing.assert_allclose(m.damping[0, 0] - 2 * 0.01 * m.omega[0], 2 * C / (5 * LX), rtol=0.03)
    np.testing.assert_allclose(m.frequencies_hz[:5], ana.frequencies_hz[:5], rtol=0.01)


def test_fem_truth_warns_when_it_stops_below_the_spectra():
    """14 modes of the paper rectangle end at about 420 Hz, below the spectra's 500 Hz."""
    from acoustics_casadi.fem.mesh import Mesh
    from acoustics_casadi.modal.truth import TruthModelWarning, fem_truth_model

    with pytest.warns(TruthModelWarning, match="below the spectra's f_max_hz"):
        build_truth(_fem_truth_cfg(2, n_modes=14))
    mesh = Mesh.rectangle(LX, LY, 24, 20)
    with pytest.warns(TruthModelWarning, match="below the spectra's f_max_hz"):
        m = fem_truth_model(mesh, C, RHO, {}, {"s": {"point": [0.1, 0.1]}}, {"m": [1.3, 1.1]}, 14,
                            0.01, f_max_hz=500.0, mesh_label="grid 24 x 20")
    assert m.extra["truth_mesh"] == "grid 24 x 20" and m.extra["n_nodes"] == 25 * 21
    assert set(m.extra["timings_s"]) == {"assembly", "eigen", "reduction"}


def test_analytic_truth_refuses_walls():
    cfg = load_model(PAPER)
    with pytest.raises(ConfigError, match="rigid walls"):
        cfg.replace(damping={"walls": {"xmax": 2000.0}})


def test_degenerate_modes_up_to_round_off_are_sorted():
    """In a 4 x 3 x 2.5 m room (3,0,0)... (0,3,0) and (4,0,0) have the same k = pi exactly
    (Eq. A.5), but 3 pi / 3 and 4 pi / 4 differ in floating point: frequencies stay ascending and
    the degenerate pair gets one value, ordered by the index tuple."""
    om, idx = cuboid_modes((4.0, 3.0, 2.5), 343.0, 130)
    assert np.all(np.diff(om) >= 0)
    k = [i for i, r in enumerate(idx.tolist()) if r in ([0, 3, 0], [4, 0, 0])]
    assert len(k) == 2 and om[k[0]] == om[k[1]] and idx[k[0]].tolist() == [0, 3, 0]
    np.testing.assert_allclose(om[k[0]], 343.0 * np.pi, rtol=1e-14)
    np.testing.assert_allclose(om / (2 * np.pi), _brute_force_freqs((4.0, 3.0, 2.5), 130, kmax=12)
                               * 343.0 / C, rtol=1e-12)


def test_fem_truth_of_a_mesh_file_room_reads_the_finer_file(tmp_path, fem_truths):
    """[geometry] kind = "mesh": the truth is [truth] mesh_file; the 48 x 40 grid written and read
    back gives the same modes as the rectangle refined x2 (same mesh, same coordinates)."""
    from acoustics_casadi.fem.mesh import Mesh

    Mesh.rectangle(LX, LY, 24, 20).write(tmp_path / "room.msh")
    Mesh.rectangle(LX, LY, 48, 40).write(tmp_path / "fine.msh")
    cfg = _fem_truth_cfg(2, mesh_file=str(tmp_path / "fine.msh"),
                         geometry={"kind": "mesh", "file": str(tmp_path / "room.msh"), **_RECT_KEYS})
    m = build_truth(cfg)
    assert list(m.extra["timings_s"]) == ["mesh", "assembly", "eigen", "reduction"]
    assert m.extra["truth_mesh"] == "mesh file fine.msh" and m.extra["n_nodes"] == 49 * 41
    np.testing.assert_allclose(m.frequencies_hz, fem_truths[2].frequencies_hz, rtol=1e-9)
    np.testing.assert_allclose(np.abs(m.source_coupling), np.abs(fem_truths[2].source_coupling),
                               rtol=1e-6, atol=1e-9)
