"""Acoustic finite-element model: sparse M, K, D, source loads and pressure sensor rows.

Weak form of the wave equation for the velocity potential ``phi`` (paper Eq. 11-12)::

    lap(phi) - phi_tt / c^2 = -q   in Omega,      p = rho phi_t,   v = -grad(phi)

Sign convention of the boundary term. ``n`` is the outward unit normal and ``z = p / v_n`` the
normal impedance of a wall, ``v_n = v . n = -dphi/dn`` (the velocity into the wall). Then
``dphi/dn = -v_n = -p / z = -(rho / z) phi_t`` and Green's formula gives

    M phi'' + D phi' + K phi = F u

    M_ij = (1/c^2) int N_i N_j dV,   K_ij = int grad N_i . grad N_j dV,
    D_ij = rho oint (1/z) N_i N_j dS,  F_ik = int_{Omega_k} N_i dV

so a passive wall (Re z > 0) makes ``D`` positive semidefinite and the energy decays. (The paper's
Eq. 12 writes ``D = -rho oint (1/z) ...``, which corresponds to the opposite sign of ``z``; with
the convention above no minus sign appears.) A wall without a given impedance is rigid (``v_n = 0``).

The source strength ``u`` of source ``k`` is the uniform density ``q = u`` over its region
(unit 1/s) or, for a point source, ``q = u delta(x - r)`` (``F_ik = N_i(r)``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .assembly import SparsityPattern, assemble_facet_mass, assemble_load, assemble_mass_stiffness
from .mesh import Mesh, MeshError

__all__ = ["AcousticFEM", "FEMError"]


class FEMError(ValueError):
    """Invalid physical parameters, tags, sources or sensors of an acoustic FEM model."""


def _positive(name, value, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FEMError(f"{name} must be a number in {unit}, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise FEMError(f"{name} must be finite and > 0 {unit}, got {value!r}")
    return v


class AcousticFEM:
    """P1 finite-element model of the acoustic wave equation on a :class:`~.mesh.Mesh`.

    Parameters
    ----------
    mesh : Mesh
    c : float
        Speed of sound, m/s (> 0).
    rho : float
        Density, kg/m^3 (> 0).
    walls : dict of str -> float, optional
        Boundary tag -> normal impedance ``z`` (Pa*s/m), real and > 0 (a complex value with zero
        imaginary part is accepted). Untagged or unlisted walls are rigid.
    sources : dict of str -> region name | box | {"point": [...]} | {"box": ...} | {"region": ...}
        Source regions of uniform unit strength (a box selects the cells whose centroid lies in it),
        or point sources.
    sensors : dict of str -> (d,) coordinates
        Pressure microphones; rows of :attr:`Cs` interpolate the P1 field at the point
        (barycentric weights, not snapped to a node).
    parallelization : {"serial", "thread"}
        How the mapped CasADi kernels run.

    Attributes
    ----------
    M, K, D : scipy.sparse.csr_matrix (ndof, ndof)
        Mass ``(1/c^2) int N_i N_j``, stiffness, boundary damping (see module doc for the sign).
    F : (ndof, n_sources) ndarray
        Source loads, column ``k`` for source ``source_names[k]``.
    Cs : scipy.sparse.csr_matrix (n_sensors, ndof)
        Interpolation rows: ``phi(r_k) = Cs[k] @ phi``; pressure is ``rho Cs phi'``.
    source_names, sensor_names : tuple of str
    pattern : SparsityPattern
        CSR structure shared by M, K and D.
    """

    def __init__(self, mesh: Mesh, c: float = 340.0, rho: float = 1.21, walls=None, sources=None,
                 sensors=None, parallelization: str = "serial"):
        if not isinstance(mesh, Mesh):
            raise FEMError(f"mesh must be a Mesh, got {type(mesh).__name__}")
        self.mesh = mesh
        self.c = _positive("c (speed of sound)", c, "m/s")
        self.rho = _positive("rho (density)", rho, "kg/m^3")
        M0, K, self.pattern = assemble_mass_stiffness(mesh, parallelization=parallelization)
        self.M = M0 * (1.0 / self.c ** 2)
        self.K = K
        self.walls = self._check_walls(walls or {})
        self.D = self._damping()
        self.source_names, self.F = self._sources(sources or {})
        self.sensor_names, self.Cs = self._sensors(sensors or {})

    # ------------------------------------------------------------------ pieces
    @property
    def ndof(self) -> int:
        return self.mesh.n_nodes

    def _check_walls(self, walls):
        out = {}
        for tag, z in dict(walls).items():
            if tag not in self.mesh.facets:
                raise FEMError(f"unknown boundary tag {tag!r}; the mesh has "
                               f"{sorted(self.mesh.facets) or 'no tagged walls'}")
            zc = complex(z)
            if zc.imag != 0:
                raise FEMError(f"wall {tag!r}: complex impedance {z!r} is not supported yet (only "
                               f"real z > 0, a resistive wall); drop the imaginary part")
            out[tag] = _positive(f"impedance of wall {tag!r}", zc.real, "Pa*s/m")
        return out

    def _damping(self) -> sp.csr_matrix:
        d = self.mesh.dim
        if not self.walls:
            return self.pattern.assemble(np.zeros((0, (d * (d + 1)) // 2)),
                                         np.zeros((0, d), np.int64), np.zeros((0, 1), np.int64))
        facets = np.vstack([self.mesh.facets[t] for t in self.walls])
        w = np.concatenate([np.full(len(self.mesh.facets[t]), self.rho / z)
                            for t, z in self.walls.items()])
        return assemble_facet_mass(self.mesh, facets, w, self.pattern)

    def _source_cells(self, name, spec):
        m = self.mesh
        if isinstance(spec, dict):
            if len(spec) != 1 or next(iter(spec)) not in ("point", "box", "region"):
                raise FEMError(f"source {name!r}: give exactly one of 'point', 'box', 'region', "
                               f"got {spec!r}")
            kind, val = next(iter(spec.items()))
        elif isinstance(spec, str):
            kind, val = "region", spec
        else:
            kind, val = "box", spec
        if kind == "region":
            if val not in m.regions:
                raise FEMError(f"source {name!r}: unknown region {val!r}; the mesh has "
                               f"{sorted(m.regions) or 'no regions'}")
            return "cells", m.regions[val]
        if kind == "box":
            try:
                idx = m.cells_in_box(val)
            except MeshError as exc:
                raise FEMError(f"source {name!r}: {exc}") from None
            if idx.size == 0:
                raise FEMError(f"source {name!r}: no cell centroid lies in the box {val!r}; make "
                               f"the box larger or the mesh finer")
            return "cells", idx
        try:
            cell, bary = m.locate(np.asarray(val, dtype=float).reshape(1, -1))
        except (MeshError, ValueError) as exc:
            raise FEMError(f"source {name!r}: {exc}") from None
        return "point", (cell, bary)

    def _sources(self, sources):
        names, cols = [], []
        for name, spec in dict(sources).items():
            kind, data = self._source_cells(name, spec)
            if kind == "cells":
                cols.append(assemble_load(self.mesh, data))
            else:
                cell, bary = data
                f = np.zeros(self.ndof)
                np.add.at(f, self.mesh.cells[cell[0]], bary[0])
                cols.append(f)
            names.append(str(name))
        F = np.column_stack(cols) if cols else np.zeros((self.ndof, 0))
        return tuple(names), F

    def _sensors(self, sensors):
        names = [str(k) for k in dict(sensors)]
        if not names:
            return (), sp.csr_matrix((0, self.ndof))
        pts = []
        for name, pos in dict(sensors).items():
            p = np.asarray(pos, dtype=float).ravel()
            if p.size != self.mesh.dim:
                raise FEMError(f"sensor {name!r}: position {pos!r} needs {self.mesh.dim} coordinates")
            pts.append(p)
        pts = np.array(pts)
        try:
            cell, bary = self.mesh.locate(pts)
        except MeshError:
            for name, p in zip(names, pts):  # name the culprit
                try:
                    self.mesh.locate(p)
                except MeshError as exc:
                    raise FEMError(f"sensor {name!r}: {exc}") from None
            raise
        rows = np.repeat(np.arange(len(names)), self.mesh.dim + 1)
        Cs = sp.csr_matrix((bary.ravel(), (rows, self.mesh.cells[cell].ravel())),
                           shape=(len(names), self.ndof))
        return tuple(names), Cs

    # ------------------------------------------------------------------ modes
    def modes(self, n: int, sigma: float | None = None, method: str | None = None):
        """The ``n`` lowest non-rigid room modes (see :func:`.modal.compute_modes`)."""
        from .modal import compute_modes
        return compute_modes(self, n, sigma=sigma, method=method)

    def modal_model(self, n: int, zeta=None, modes=None):
        """Reduced :class:`~.modal_model.ModalModel` of the ``n`` lowest non-rigid modes.

        Parameters
        ----------
        n : int
        zeta : float or (n,) array_like, optional
            Modal damping ratio(s): damping ``diag(2 zeta omega)``. Without it the projection
            ``Psi^T D Psi`` of the wall damping (kept full).
        modes : ModeSet, optional
            Reuse already computed modes (at least ``n`` of them).
        """
        from .modal import reduce_to_modal_model
        if modes is None:
            modes = self.modes(n)
        return reduce_to_modal_model(self, modes, n, zeta)

    # ------------------------------------------------------------------ config
    @classmethod
    def from_config(cls, cfg, **kwargs) -> "AcousticFEM":
        """Build the model of a parsed model file (:func:`.config.load_model`)."""
        g = cfg.geometry
        if g.kind == "rectangle":
            mesh = Mesh.rectangle(g.lx, g.ly, g.nx, g.ny)
        elif g.kind == "box":
            mesh = Mesh.box(g.lx, g.ly, g.lz, g.nx, g.ny, g.nz)
        elif g.kind == "mesh":
            path = Path(g.file)
            if not path.is_absolute():
                base = getattr(cfg, "base_dir", None) or Path.cwd()
                path = Path(base) / path
            mesh = Mesh.read(path)
        elif g.kind in ("polygon", "extruded_polygon"):
            from . import geometry  # meshed with gmsh (another module)
            opts = {k: getattr(g, k) for k in ("h", "f_max_hz", "elements_per_wavelength",
                                                 "wall_names") if getattr(g, k, None) is not None}
            if g.kind == "polygon":
                mesh = geometry.mesh_polygon(g.vertices, c=cfg.medium.c, **opts)
            else:
                mesh = geometry.mesh_extruded_polygon(g.vertices, g.height, c=cfg.medium.c, **opts)
        else:
            raise FEMError(f"unknown geometry kind {g.kind!r}")
        sources = {}
        for s in cfg.sources:
            if s.box is not None:
                sources[s.name] = {"box": s.box}
            elif s.point is not None:
                sources[s.name] = {"point": s.point}
            else:
                sources[s.name] = {"region": s.region}
        sensors = {s.name: s.position for s in cfg.sensors}
        walls = dict(cfg.damping.walls or {})
        return cls(mesh, c=cfg.medium.c, rho=cfg.medium.rho, walls=walls, sources=sources,
                   sensors=sensors, **kwargs)

    def __repr__(self):
        return (f"AcousticFEM({self.ndof} dofs, c={self.c} m/s, rho={self.rho} kg/m^3, "
                f"walls={self.walls}, sources={list(self.source_names)}, "
                f"sensors={list(self.sensor_names)})")
