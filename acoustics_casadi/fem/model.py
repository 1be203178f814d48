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

Complex impedance. Time dependence ``exp(+j omega t)``, ``z = r + j x`` (``x > 0`` mass-like,
``x < 0`` spring-like), wall admittance ``beta = 1/z``. At a frequency ``omega > 0`` the boundary
term is ``j omega rho oint beta N N``, i.e. the dynamic matrix is

    K - omega D_imag + j omega D - omega^2 M,
    D = rho oint Re(1/z) N N,   D_imag = rho oint Im(1/z) N N

(:meth:`AcousticFEM.dynamic_matrix`). ``D`` is real and carries all the absorbed power
(``1/2 omega^2 rho oint Re(beta) |phi|^2``) at every frequency, so it is the time-domain damping
matrix. The reactive part ``-omega D_imag`` of a *frequency-independent* complex ``z`` is not a
real causal time-domain operator (its sign would have to flip with the sign of ``omega``); the modal
reduction evaluates it at the modes (:mod:`.walls`). ``Re z < 0`` (an active wall) and ``z = 0``
are rejected: a pressure-release wall (``p = 0``) is a Dirichlet condition, not an impedance.

The source strength ``u`` of source ``k`` is the uniform density ``q = u`` over its region
(unit 1/s) or, for a point source, ``q = u delta(x - r)`` (``F_ik = N_i(r)``).
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from acoustics_casadi.core.checks import finite_array, positive, type_error
from acoustics_casadi.fem.assembly import (assemble_facet_mass, assemble_load,
                                           assemble_mass_stiffness)
from acoustics_casadi.fem.errors import FEMError, MeshError
from acoustics_casadi.fem.mesh import Mesh

__all__ = ["AcousticFEM"]


class AcousticFEM:
    """P1 finite-element model of the acoustic wave equation on a :class:`~.mesh.Mesh`.

    Parameters
    ----------
    mesh : Mesh
    c : float
        Speed of sound, m/s (> 0).
    rho : float
        Density, kg/m^3 (> 0).
    walls : dict of str -> float or complex, optional
        Boundary tag -> normal impedance ``z`` (Pa*s/m), finite, ``Re z >= 0`` and ``z != 0``
        (``Re z = 0`` is a lossless reactive wall). Complex values use ``exp(+j omega t)``.
        Untagged or unlisted walls are rigid.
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
        Mass ``(1/c^2) int N_i N_j``, stiffness, boundary damping ``rho oint Re(1/z) N N``
        (see module doc for the sign).
    D_imag : scipy.sparse.csr_matrix (ndof, ndof)
        Reactive boundary term ``rho oint Im(1/z) N N`` (all zero for real impedances).
    walls : dict of str -> float or complex
        The checked impedances (float where real).
    F : (ndof, n_sources) ndarray
        Source loads, column ``k`` for source ``source_names[k]``.
    Cs : scipy.sparse.csr_matrix (n_sensors, ndof)
        Interpolation rows: ``phi(r_k) = Cs[k] @ phi``; pressure is ``rho Cs phi'``.
    source_names, sensor_names : tuple of str
    pattern : SparsityPattern
        CSR structure shared by M, K and D.

    Examples
    --------
    The mass matrix integrates ``1 / c^2`` over the room (its entries sum to ``area / c^2``), and a
    uniform pressure has no stiffness:

    >>> import numpy as np
    >>> from acoustics_casadi.fem.mesh import Mesh
    >>> fem = AcousticFEM(Mesh.rectangle(1.40, 1.17, 6, 5), c=340.0, rho=1.21)
    >>> bool(np.isclose(fem.M.sum(), 1.40 * 1.17 / 340.0**2))
    True
    >>> bool(np.allclose(fem.K @ np.ones(fem.ndof), 0.0))
    True
    """

    def __init__(self, mesh: Mesh, c: float = 340.0, rho: float = 1.21, walls=None, sources=None,
                 sensors=None, parallelization: str = "serial"):
        if not isinstance(mesh, Mesh):
            raise type_error(FEMError)(f"mesh must be a Mesh, got {type(mesh).__name__}; build "
                                       f"one with Mesh.rectangle, Mesh.box or Mesh.read")
        self.mesh = mesh
        self.c = positive(c, "c (speed of sound)", "m/s", error=FEMError)
        self.rho = positive(rho, "rho (density)", "kg/m^3", error=FEMError)
        M0, K, self.pattern = assemble_mass_stiffness(mesh, parallelization=parallelization)
        self.M = M0 * (1.0 / self.c ** 2)
        self.K = K
        self.walls = self._check_walls(walls or {})
        self.D = self._boundary_matrix(np.real)
        self.D_imag = self._boundary_matrix(np.imag)
        self.source_names, self.F = self._sources(sources or {})
        self.sensor_names, self.Cs = self._sensors(sensors or {})

    # ------------------------------------------------------------------ pieces
    @property
    def ndof(self) -> int:
        return self.mesh.n_nodes

    def _check_walls(self, walls):
        if not isinstance(walls, dict):
            raise type_error(FEMError)(f"walls must be a dict of boundary tag -> impedance (Pa*s/m), "
                           f"got {type(walls).__name__}")
        out = {}
        for tag, z in walls.items():
            if tag not in self.mesh.facets:
                raise FEMError(f"unknown boundary tag {tag!r}; the mesh has "
                               f"{sorted(self.mesh.facets) or 'no tagged walls'}")
            if isinstance(z, np.ndarray) and z.ndim == 0:
                z = z.item()
            if isinstance(z, (str, bytes, bool, np.bool_)) or not isinstance(z, numbers.Number):
                raise type_error(FEMError)(
                    f"impedance of wall {tag!r} must be a real or complex number in Pa*s/m, got "
                    f"{z!r} ({type(z).__name__})")
            zc = complex(z)
            if not (np.isfinite(zc.real) and np.isfinite(zc.imag)):
                raise FEMError(f"impedance of wall {tag!r} must be finite, got {z!r}; a rigid wall "
                               f"is one left out of walls")
            if zc == 0:
                raise FEMError(f"wall {tag!r}: z = 0 is a pressure-release wall (p = 0), a "
                               f"Dirichlet condition, not an impedance; it is not supported: give "
                               f"a small z > 0 (nearly pressure-release) instead")
            if zc.real < 0:
                raise FEMError(f"wall {tag!r}: impedance {z!r} has a negative real part, an active "
                               f"wall that feeds energy into the room; a passive wall needs "
                               f"Re z >= 0 (must be > 0 to absorb)")
            out[tag] = zc.real if zc.imag == 0 else zc
        return out

    def _boundary_matrix(self, part) -> sp.csr_matrix:
        """``rho oint part(1/z) N N`` over the walls (``part`` is ``np.real`` or ``np.imag``)."""
        d = self.mesh.dim
        walls = {t: float(part(1.0 / complex(z))) for t, z in self.walls.items()}
        walls = {t: b for t, b in walls.items() if b != 0.0}
        if not walls:
            return self.pattern.assemble(np.zeros((0, (d * (d + 1)) // 2)),
                                         np.zeros((0, d), np.int64), np.zeros((0, 1), np.int64))
        facets = np.vstack([self.mesh.facets[t] for t in walls])
        w = np.concatenate([np.full(len(self.mesh.facets[t]), self.rho * b)
                            for t, b in walls.items()])
        return assemble_facet_mass(self.mesh, facets, w, self.pattern)

    @property
    def reactive_walls(self) -> bool:
        """Some wall has a complex impedance (``D_imag`` is not zero)."""
        return self.D_imag.nnz > 0 and bool(np.any(self.D_imag.data != 0))

    def dynamic_matrix(self, omega: float) -> sp.csc_matrix:
        """``K - omega D_imag + j omega D - omega^2 M`` at ``omega`` rad/s (> 0), complex CSC.

        The exact frequency-domain operator of the model with frequency-independent wall
        impedances (time dependence ``exp(+j omega t)``).
        """
        w = positive(omega, "omega", "rad/s", error=FEMError)
        A = (self.K - w * self.D_imag - (w * w) * self.M).astype(complex) + (1j * w) * self.D
        return A.tocsc()

    def harmonic_response(self, frequencies_hz, source=0) -> np.ndarray:
        """Complex pressure at the sensors for a unit harmonic source, by direct sparse solves.

        Solves ``dynamic_matrix(omega) Phi = F[:, source]`` at each frequency (one sparse LU each:
        a reference for checks on small meshes, not a hot path) and returns
        ``p = rho j omega Cs Phi``.

        Parameters
        ----------
        frequencies_hz : (k,) array_like
            Frequencies, Hz, > 0.
        source : int or str
            Source column or name.

        Returns
        -------
        (n_sensors, k) complex ndarray
            Pressure amplitude, Pa per unit source strength (1/s).
        """
        f = np.atleast_1d(finite_array(frequencies_hz, "frequencies_hz", error=FEMError))
        if np.any(f <= 0):
            raise FEMError("frequencies must be finite and > 0 Hz")
        if isinstance(source, str):
            if source not in self.source_names:
                raise FEMError(f"unknown source {source!r}; the model has {list(self.source_names)}")
            source = self.source_names.index(source)
        b = self.F[:, int(source)].astype(complex)
        out = np.empty((self.Cs.shape[0], f.size), dtype=complex)
        for k, fk in enumerate(f):  # one factorisation per frequency: inherent to a direct solve
            w = 2 * np.pi * fk
            out[:, k] = (1j * w * self.rho) * (self.Cs @ sla.spsolve(self.dynamic_matrix(w), b))
        return out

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
                raise FEMError(f"source {name!r}: {exc}") from exc
            if idx.size == 0:
                b = np.asarray(val, dtype=float)
                lo, hi = m.points.min(axis=0), m.points.max(axis=0)
                if np.any(b[:, 1] < lo) or np.any(b[:, 0] > hi):
                    room = [[float(a), float(z)] for a, z in zip(lo, hi)]
                    raise FEMError(f"source {name!r}: the box {val!r} lies outside the room "
                                   f"(which spans {room} m); place it inside")
                raise FEMError(f"source {name!r}: no cell centroid lies in the box {val!r}; make "
                               f"the box larger or the mesh finer")
            return "cells", idx
        try:
            point = finite_array(val, f"the point of source {name!r}", error=FEMError)
            cell, bary = m.locate(point.reshape(1, -1))
        except MeshError as exc:
            raise FEMError(f"source {name!r}: {exc}") from exc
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
            p = finite_array(pos, f"the position of sensor {name!r}", error=FEMError).ravel()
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
                    raise FEMError(f"sensor {name!r}: {exc}") from exc
            raise
        rows = np.repeat(np.arange(len(names)), self.mesh.dim + 1)
        Cs = sp.csr_matrix((bary.ravel(), (rows, self.mesh.cells[cell].ravel())),
                           shape=(len(names), self.ndof))
        return tuple(names), Cs

    def __repr__(self):
        return (f"AcousticFEM({self.ndof} dofs, c={self.c} m/s, rho={self.rho} kg/m^3, "
                f"walls={self.walls}, sources={list(self.source_names)}, "
                f"sensors={list(self.sensor_names)})")
