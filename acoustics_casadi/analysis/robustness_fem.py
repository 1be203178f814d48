"""FEM truths as factories of perturbed truths (walls, obstacles, any geometry).

:class:`FEMTruth` rebuilds a FEM of the room for each perturbation (see
:mod:`acoustics_casadi.analysis.robustness` for the keys) and reduces it to its lowest modes.
Besides the keys of the analytic truth it takes ``wall_factor`` (every wall impedance times it)
and ``obstacle``: a box ``[[xmin, xmax], ...]`` (m) of furniture, whose cells (by centroid) are
removed from the mesh; its surface is rigid.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.robustness import (T_DESIGN_DEGC, AnalysisError, _check_perturbation,
                                                  leak_of, truth_c)
from acoustics_casadi.fem.mesh import Mesh, boundary_facets
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.modes import modal_model

__all__ = ["FEMTruth", "without_box"]


def without_box(mesh: Mesh, box) -> Mesh:
    """``mesh`` without the cells whose centroid lies in ``box`` (an obstacle), nodes renumbered;
    wall facets that are no longer on the boundary are dropped, the new surface is untagged."""
    box = np.asarray(box, dtype=float)
    if box.shape != (mesh.dim, 2) or np.any(box[:, 1] <= box[:, 0]):
        raise AnalysisError(f"an obstacle is a box [[min, max]] x {mesh.dim} with min < max, got "
                              f"{box.tolist()}")
    cen = mesh.centroids
    inside = np.all((cen >= box[:, 0]) & (cen <= box[:, 1]), axis=1)
    if not inside.any():
        raise AnalysisError(f"the obstacle {box.tolist()} contains no cell of the mesh")
    if inside.all():
        raise AnalysisError("the obstacle fills the whole room")
    cells = mesh.cells[~inside]
    used = np.zeros(mesh.n_nodes, dtype=bool)
    used[cells.ravel()] = True
    new = np.cumsum(used) - 1
    bnd = {tuple(sorted(f)) for f in boundary_facets(cells).tolist()}
    facets = {}
    for tag, f in mesh.facets.items():
        keep = np.array([tuple(sorted(r)) in bnd for r in f.tolist()], dtype=bool)
        if keep.any():
            facets[tag] = new[f[keep]]
    return Mesh(mesh.points[used], new[cells], facets=facets)


@dataclass(frozen=True)
class FEMTruth:
    """A FEM truth rebuilt for every perturbation.

    Parameters
    ----------
    mesh : Mesh
        The truth's mesh at the design conditions.
    c, rho : float
        Speed of sound at ``T_design`` (m/s) and density (kg/m^3).
    walls : dict
        Boundary tag -> impedance (Pa s/m), as for :class:`~acoustics_casadi.fem.model.AcousticFEM`.
    n_modes : int
    zeta : float
        Modal damping ratio added to the walls' damping.
    sources : dict
        name -> ``{"box": ...}`` or ``{"point": ...}``.
    sensors : dict
        name -> coordinates, m.
    T_design : float
        degC.
    leak_time_s : float, optional
        The 0 Hz mode's leak time constant, s (None: no 0 Hz mode).
    """

    mesh: Mesh
    c: float
    rho: float
    walls: dict
    n_modes: int
    zeta: float
    sources: dict
    sensors: dict
    T_design: float = T_DESIGN_DEGC
    leak_time_s: float | None = None

    def describe(self) -> dict:
        h = hashlib.sha256(np.ascontiguousarray(self.mesh.points).tobytes()
                           + np.ascontiguousarray(self.mesh.cells).tobytes()).hexdigest()
        return {"kind": "fem", "mesh_sha256": h, "c": self.c, "rho": self.rho,
                "walls": {k: repr(v) for k, v in self.walls.items()}, "n_modes": self.n_modes,
                "zeta": self.zeta, "sources": self.sources, "sensors": self.sensors,
                "T_design": self.T_design, "leak_time_s": self.leak_time_s}

    def __call__(self, perturbation: dict | None = None):
        p = dict(perturbation or {})
        obstacle = p.pop("obstacle", None)
        _check_perturbation(p)
        c = truth_c(self.c, p, self.T_design)
        k = p.get("dimension_factor", 1.0)
        mesh = self.mesh
        if obstacle is not None:
            mesh = without_box(mesh, obstacle)
        if k != 1.0:
            mesh = Mesh(mesh.points * k, mesh.cells, facets=mesh.facets)
        lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
        offsets = p.get("offsets", {}) or {}
        sources = {}
        for name, spec in self.sources.items():
            d = np.asarray(offsets.get(name, np.zeros(mesh.dim)), dtype=float)
            if "box" in spec:
                b = np.asarray(spec["box"], dtype=float) * k
                d = np.clip(d, lo - b[:, 0], hi - b[:, 1])
                sources[name] = {"box": (b + d[:, None]).tolist()}
            else:
                sources[name] = {"point": np.clip(np.asarray(spec["point"]) * k + d, lo, hi).tolist()}
        sensors = {n: np.clip(np.asarray(x, dtype=float) * k + np.asarray(
            offsets.get(n, np.zeros(mesh.dim)), dtype=float), lo, hi).tolist()
            for n, x in self.sensors.items()}
        walls = {t: z * p.get("wall_factor", 1.0) for t, z in self.walls.items()}
        fem = AcousticFEM(mesh, c=c, rho=self.rho, walls=walls, sources=sources, sensors=sensors)
        zeta = self.zeta * p.get("damping_factor", 1.0)
        return modal_model(fem, self.n_modes, zeta, leak_time_s=leak_of(self, p))
