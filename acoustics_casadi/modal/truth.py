"""Truth models: the "real room" that the designed controllers are tested against.

The analytic modal model of the paper's appendix (Eqs. A.1-A.8) for a rectangle (2-D) and a box
(3-D) with rigid walls, written in the project's modal state (see :mod:`.modal_model`):

* room modes ``psi_n = eps_n prod_i cos(n_i pi x_i / L_i)`` with ``int psi_n^2 dV = V``
  (``eps_n = sqrt(prod_i (2 - delta_{n_i 0}))``, Eq. A.2-A.3), natural frequencies
  ``omega_n = c sqrt(sum_i (n_i pi / L_i)^2)`` (Eq. A.5);
* mass-normalised shapes ``Psi_n = (c / sqrt(V)) psi_n`` (so ``(1/c^2) int Psi_n^2 dV = 1``,
  the FEM normalisation ``Psi^T M Psi = I``) and ``xi_n = eta_n sqrt(V) / c``; the modal equation
  A.6 becomes ``xi'' + 2 zeta omega xi' + omega^2 xi = int_src q Psi_n dV``, and the energy of
  Eq. A.8 becomes ``E = rho/2 |x|^2`` in the state ``x = [Omega xi; xi']``;
* the source coupling of a uniform source box (``q = 1`` inside) is the analytic integral of the
  cosine product over the box; a point source couples with ``Psi_n(r_s)``.

``V`` is the area (m^2) in 2-D and the volume (m^3) in 3-D; the 2-D energy is then per metre of
depth (J/m). The 0 Hz mode is included with ``leak_time_s`` (:mod:`.compliance`, exact here). Modes are sorted by frequency; degenerate
modes (equal frequencies, e.g. in a square) are all kept, in a fixed order (by the index tuple).

Where no analytic modes exist, :func:`fem_truth_model` (a finer FEM of the same room, at least
twice the resolution and many more modes than the nominal model, with the same walls and damping)
plays the real room; ``acoustics_casadi.run.build.build_truth`` builds either from a model file.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import replace

import numpy as np

from acoustics_casadi.core.checks import finite_array, positive, positive_int
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.compliance import cuboid_compliance
from acoustics_casadi.modal.errors import ModalError
from acoustics_casadi.modal.model import ModalModel, modal_damping_matrix
from acoustics_casadi.modal.modes import modal_model, room_modes

__all__ = ["TruthModelWarning", "rectangle_modal_model", "box_modal_model",
           "cuboid_modes", "fem_truth_model"]


class TruthModelWarning(UserWarning):
    """A truth model that can be built but may not play the real room well (too few modes)."""


# ----------------------------------------------------------------------------- mode indices
def cuboid_modes(lengths, c: float, n_modes: int):
    """The lowest ``n_modes`` non-rigid modes of a rigid-walled rectangle or box.

    Parameters
    ----------
    lengths : sequence of float
        Side lengths ``(Lx, Ly)`` or ``(Lx, Ly, Lz)``, m.
    c : float
        Speed of sound, m/s.
    n_modes : int
        Number of non-rigid modes.

    Returns
    -------
    omega : (n_modes,) ndarray
        Natural angular frequencies, rad/s, ascending (Eq. A.5).
    indices : (n_modes, d) ndarray of int
        The mode numbers ``(n_x, n_y(, n_z))`` of each mode.

    Examples
    --------
    ``omega = c pi sqrt((m / lx)^2 + (n / ly)^2)``: (1, 0), (0, 1), (1, 1) of the paper's rectangle:

    >>> import numpy as np
    >>> omega, mn = cuboid_modes((1.40, 1.17), 340.0, 3)
    >>> np.round(omega / (2 * np.pi), 1).tolist(), mn.tolist()
    ([121.4, 145.3, 189.4], [[1, 0], [0, 1], [1, 1]])
    """
    lengths = finite_array(lengths, "lengths (side lengths)", error=ModalError)
    if lengths.ndim != 1 or lengths.size not in (2, 3) or np.any(~(lengths > 0)):
        raise ModalError(f"side lengths must be 2 or 3 positive numbers (m), got {lengths!r}")
    c = positive(c, "c (speed of sound)", "m/s", error=ModalError)
    n_modes = positive_int(n_modes, "n_modes", error=ModalError)
    d = lengths.size
    kmax = 2
    while True:
        grids = np.meshgrid(*[np.arange(kmax + 1)] * d, indexing="ij")
        idx = np.stack([g.ravel() for g in grids], axis=1)
        idx = idx[np.any(idx > 0, axis=1)]
        k2 = ((idx * np.pi / lengths) ** 2).sum(axis=1)
        # order by frequency; modes degenerate up to round-off (e.g. 3 pi / 3 and 4 pi / 4) are
        # grouped, given one value (the group's smallest) and ordered by the index tuple
        order = np.argsort(k2, kind="stable")
        idx, k2 = idx[order], k2[order]
        group = np.concatenate([[0], np.cumsum(np.diff(k2) > 1e-12 * k2[1:])])
        k2 = k2[np.searchsorted(group, group)]
        order = np.lexsort(tuple(idx[:, j] for j in reversed(range(d))) + (group,))
        idx, k2 = idx[order], k2[order]
        # every mode outside the grid has some n_i >= kmax + 1, hence k >= (kmax+1) pi / max(L)
        bound = ((kmax + 1) * np.pi / lengths.max()) ** 2
        if idx.shape[0] >= n_modes and k2[n_modes - 1] < bound:
            break
        kmax *= 2
    return c * np.sqrt(k2[:n_modes]), idx[:n_modes]


def _normalisation(idx: np.ndarray) -> np.ndarray:
    """``eps_n`` of Eq. A.2-A.3: ``int psi_n^2 dV = V``."""
    return np.sqrt(np.prod(np.where(idx == 0, 1.0, 2.0), axis=1))


def _psi_at(points: np.ndarray, idx: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``psi_n(r_k)`` (without eps), shape (n_points, n_modes)."""
    k = idx * np.pi / lengths                         # (n, d)
    return np.prod(np.cos(points[:, None, :] * k[None, :, :]), axis=2)


def _cos_integral(a: np.ndarray, b: np.ndarray, k: np.ndarray) -> np.ndarray:
    """``int_a^b cos(k x) dx``, with the ``k = 0`` limit ``b - a``; broadcasts."""
    with np.errstate(divide="ignore", invalid="ignore"):
        val = (np.sin(k * b) - np.sin(k * a)) / k
    return np.where(k == 0, b - a, val)


def _box_integral(box: np.ndarray, idx: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``int_box prod_i cos(n_i pi x_i / L_i) dV`` for every mode, shape (n_modes,)."""
    k = idx * np.pi / lengths
    return np.prod(_cos_integral(box[:, 0][None, :], box[:, 1][None, :], k), axis=1)


def _check_inside(name: str, pts: np.ndarray, lengths: np.ndarray, what: str):
    tol = 1e-12 * lengths.max()
    if np.any(pts < -tol) or np.any(pts > lengths + tol):
        raise ModalError(
            f"{what} {name!r} at {pts.tolist()} lies outside the room [0, L] with L = "
            f"{lengths.tolist()} m: move it inside")


def _parse_source(name, spec, d, lengths):
    """A source spec -> ('box', (d, 2) array) or ('point', (d,) array)."""
    if isinstance(spec, dict):
        if "point" in spec:
            spec = ("point", spec["point"])
        elif "box" in spec:
            spec = ("box", spec["box"])
        else:
            raise ModalError(f"source {name!r}: give {{'box': ...}} or {{'point': ...}}, "
                             f"got keys {sorted(spec)}")
    elif isinstance(spec, tuple) and len(spec) == 2 and spec[0] in ("box", "point"):
        pass
    else:
        arr = finite_array(spec, f"source {name!r}", error=ModalError)
        spec = ("box", arr) if arr.ndim == 2 else ("point", arr)
    kind, value = spec
    arr = finite_array(value, f"the {kind} of source {name!r}", error=ModalError)
    if kind == "box":
        if arr.shape != (d, 2):
            raise ModalError(f"source {name!r}: a box in {d}-D is [[xmin, xmax], ...] with "
                             f"{d} rows, got shape {arr.shape}")
        if np.any(arr[:, 1] <= arr[:, 0]):
            raise ModalError(f"source {name!r}: every box row needs min < max, got {arr.tolist()}")
        _check_inside(name, arr.T, lengths, "source box")
    else:
        if arr.shape != (d,):
            raise ModalError(f"source {name!r}: a point in {d}-D has {d} coordinates, got {arr.tolist()}")
        _check_inside(name, arr[None, :], lengths, "source point")
    return kind, arr


def _cuboid_modal_model(lengths, c, rho, n_modes, zeta, sources, sensors, label, leak_time_s):
    lengths = np.asarray(lengths, dtype=float)
    d = lengths.size
    omega, idx = cuboid_modes(lengths, c, n_modes)
    V = float(np.prod(lengths))
    scale = (c / np.sqrt(V)) * _normalisation(idx)     # Psi_n = scale_n * prod cos(...)
    if not sources:
        raise ModalError("a truth model needs at least one source")
    if not sensors:
        raise ModalError("a truth model needs at least one sensor")
    cols, measures = [], []
    for name, spec in sources.items():
        kind, arr = _parse_source(name, spec, d, lengths)
        if kind == "box":
            cols.append(scale * _box_integral(arr, idx, lengths))
            measures.append(float(np.prod(arr[:, 1] - arr[:, 0])))
        else:
            cols.append(scale * _psi_at(arr[None, :], idx, lengths)[0])
            measures.append(1.0)
    G = np.stack(cols, axis=1)
    pts = []
    for name, pos in sensors.items():
        p = finite_array(pos, f"the position of sensor {name!r}", error=ModalError)
        if p.shape != (d,):
            raise ModalError(f"sensor {name!r}: a point in {d}-D has {d} coordinates, got {p.tolist()}")
        _check_inside(name, p[None, :], lengths, "sensor")
        pts.append(p)
    S = scale[None, :] * _psi_at(np.array(pts), idx, lengths)
    zero = (None if leak_time_s is None else
            cuboid_compliance(V, c, measures, len(pts), leak_time_s))
    return ModalModel(omega=omega, damping=modal_damping_matrix(omega, zeta), source_coupling=G,
                      source_names=tuple(sources), sensor_shapes=S, sensor_names=tuple(sensors),
                      rho=float(rho), c=float(c), label=label,
                      extra={"mode_indices": idx, "lengths": lengths}, compliance=zero)


def _medium(c, rho, n_modes, zeta):
    """The checked ``c`` (m/s), ``rho`` (kg/m^3), ``n_modes`` and ``zeta`` (a number >= 0 or an
    array of them) of the analytic models."""
    c = positive(c, "c (speed of sound)", "m/s", error=ModalError)
    rho = positive(rho, "rho (density)", "kg/m^3", error=ModalError)
    n_modes = positive_int(n_modes, "n_modes", error=ModalError)
    if np.ndim(zeta) == 0:
        zeta = positive(zeta, "zeta (modal damping ratio)", allow_zero=True, error=ModalError)
    else:
        zeta = finite_array(zeta, "zeta (modal damping ratio)", ndim=1, error=ModalError)
    return c, rho, n_modes, zeta


def rectangle_modal_model(lx, ly, c, rho, n_modes, zeta, sources, sensors,
                          leak_time_s=None) -> ModalModel:
    """Analytic modal model of a rigid-walled rectangle (paper appendix, 2-D).

    Parameters
    ----------
    lx, ly : float
        Side lengths, m; the room is ``[0, lx] x [0, ly]``.
    c : float
        Speed of sound, m/s.
    rho : float
        Density, kg/m^3.
    n_modes : int
        Number of non-rigid modes kept (the lowest; the paper: 51, up to about 995 Hz).
    zeta : float or (n_modes,) array_like
        Modal damping ratio(s).
    sources : dict
        name -> ``{"box": [[xmin, xmax], [ymin, ymax]]}`` (uniform unit source density over the box),
        ``{"point": [x, y]}``, or the bare box / point array.
    sensors : dict
        name -> ``[x, y]`` (microphone positions, m).
    leak_time_s : float, optional
        Include the 0 Hz (compliance) mode with this leak time constant, s (``inf``: sealed);
        exact for the rectangle (:func:`~acoustics_casadi.modal.compliance.cuboid_compliance`).
        None (the default) leaves it out.

    Returns
    -------
    ModalModel
        With ``extra["mode_indices"]`` the ``(n_x, n_y)`` of each mode.

    Examples
    --------
    The first mode is ``c / (2 lx)`` = 340 / 2.80 = 121.4 Hz:

    >>> room = rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                              {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> [round(float(f), 1) for f in room.frequencies_hz]
    [121.4, 145.3, 189.4]
    """
    lx, ly = (positive(v, k, "m", error=ModalError) for v, k in ((lx, "lx"), (ly, "ly")))
    c, rho, n_modes, zeta = _medium(c, rho, n_modes, zeta)
    return _cuboid_modal_model((lx, ly), c, rho, n_modes, zeta, sources, sensors,
                               f"analytic rectangle {lx} m x {ly} m, {n_modes} modes", leak_time_s)


def box_modal_model(lx, ly, lz, c, rho, n_modes, zeta, sources, sensors,
                    leak_time_s=None) -> ModalModel:
    """Analytic modal model of a rigid-walled box (paper appendix, Eqs. A.1-A.8, 3-D).

    Parameters
    ----------
    lx, ly, lz : float
        Side lengths, m; the room is ``[0, lx] x [0, ly] x [0, lz]``.
    c, rho, n_modes, zeta
        As for :func:`rectangle_modal_model`.
    sources : dict
        name -> ``{"box": [[xmin, xmax], [ymin, ymax], [zmin, zmax]]}``, ``{"point": [x, y, z]}``,
        or the bare box / point array.
    sensors : dict
        name -> ``[x, y, z]`` (microphone positions, m).
    leak_time_s : float, optional
        As for :func:`rectangle_modal_model`.

    Returns
    -------
    ModalModel
        With ``extra["mode_indices"]`` the ``(n_x, n_y, n_z)`` of each mode.

    Examples
    --------
    A 1.40 m x 1.17 m x 1.00 m box: its lowest modes are ``c / (2 l)`` along x, y and z:

    >>> room = box_modal_model(1.40, 1.17, 1.00, 340.0, 1.21, 3, 0.01,
    ...                        {"primary": {"point": [0.0, 0.0, 0.0]}}, {"mic": [1.3, 1.1, 0.9]})
    >>> [round(float(f), 1) for f in room.frequencies_hz]      # 340/2.80, 340/2.34, 340/2.00
    [121.4, 145.3, 170.0]
    """
    lx, ly, lz = (positive(v, k, "m", error=ModalError)
                  for v, k in ((lx, "lx"), (ly, "ly"), (lz, "lz")))
    c, rho, n_modes, zeta = _medium(c, rho, n_modes, zeta)
    return _cuboid_modal_model((lx, ly, lz), c, rho, n_modes, zeta, sources, sensors,
                               f"analytic box {lx} m x {ly} m x {lz} m, {n_modes} modes",
                               leak_time_s)


# ----------------------------------------------------------------------------- FEM truth
def fem_truth_model(mesh, c, rho, walls, sources, sensors, n_modes, zeta, method="auto",
                    f_max_hz=None, mesh_label="given mesh", leak_time_s=None,
                    **eigen_options) -> ModalModel:
    """A finer FEM of the room playing the real room (a model file's ``[truth] kind = "fem"``).

    The same medium, wall impedances, modal damping ratio and transducers as the nominal model,
    on a finer mesh (a source box takes the mesh's cells whose centroid lies in it);
    ``acoustics_casadi.run.build.build_truth`` makes the mesh from a model file.

    Parameters
    ----------
    mesh : Mesh
        The truth mesh (at least twice the nominal resolution).
    c : float
        Speed of sound, m/s.
    rho : float
        Density, kg/m^3.
    walls : dict
        Wall tag -> normal impedance, Pa*s/m (unlisted walls are rigid).
    sources : dict
        Name -> ``{"box": ...}``, ``{"point": ...}`` or ``{"region": ...}`` (m).
    sensors : dict
        Name -> ``[x, y(, z)]`` (m).
    n_modes : int
        Non-rigid modes kept (many more than the nominal model's).
    zeta : float or None
        Modal damping ratio added to the wall damping.
    method : str
        Eigensolver (``"auto"`` takes the fastest installed shift-invert factorisation on large
        meshes, see :mod:`acoustics_casadi.modal.eigensolvers`).
    f_max_hz : float, optional
        Highest frequency the truth model is used at, Hz (warns if its modes end below it).
    mesh_label : str
        How the label and ``extra["truth_mesh"]`` describe the mesh.
    leak_time_s : float, optional
        Include the 0 Hz mode with this leak time constant, s (``inf``: sealed).
    **eigen_options
        Passed to the eigensolver (e.g. ``mpi_ranks``, ``hostfile``, ``solver`` for ``"slepc"``).

    Returns
    -------
    ModalModel
        ``extra``: ``"truth_mesh"`` (``mesh_label``), ``"n_nodes"``, ``"n_cells"``,
        ``"f_top_hz"`` the frequency of its highest mode and ``"timings_s"`` (seconds spent on
        ``assembly``, ``eigen``, ``reduction``).

    Warns
    -----
    TruthModelWarning
        The truth model's highest mode lies below ``f_max_hz``: the spectra above it miss the
        room's higher modes.
    """

    clock = [time.perf_counter()]
    timings = {}

    def lap(name):
        clock.append(time.perf_counter())
        timings[name] = clock[-1] - clock[-2]

    fem = AcousticFEM(mesh, c=c, rho=rho, walls=dict(walls or {}), sources=sources,
                      sensors=sensors)
    lap("assembly")
    modes = room_modes(fem, n_modes, method=method, **eigen_options)
    lap("eigen")
    model = modal_model(fem, n_modes, zeta, modes=modes, leak_time_s=leak_time_s)
    lap("reduction")
    f_top = float(model.frequencies_hz[-1])
    if f_max_hz is not None and f_top < f_max_hz:
        warnings.warn(f"the FEM truth model's {n_modes} modes end at {f_top:.1f} Hz, below the "
                      f"spectra's f_max_hz = {f_max_hz:g} Hz: the room above it has no modes in "
                      f"the truth model; raise [truth] n_modes", TruthModelWarning, stacklevel=2)
    extra = dict(model.extra) | {"truth_mesh": mesh_label, "n_nodes": mesh.n_nodes,
                                 "n_cells": mesh.n_cells, "f_top_hz": f_top, "timings_s": timings}
    return replace(model, label=f"FEM truth ({mesh_label}): {model.label}", extra=extra)
