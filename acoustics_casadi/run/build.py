"""Building the physics objects a model file describes, in one place.

The physics and control modules take plain parameters; these functions read a validated
:class:`acoustics_casadi.config.ModelConfig` and call them:

* :func:`build_mesh` / :func:`build_fem`: the nominal mesh and :class:`AcousticFEM`;
* :func:`build_weights`: the weighting filters ``W_a``, ``W_s`` of ``[weights]``;
* :func:`truth_mesh` / :func:`build_truth`: the model playing the real room (``[truth]``):
  analytic for a rigid rectangle or box, else a finer FEM of the same room;
* :func:`source_specs` / :func:`sensor_positions`: the transducers as those functions take them.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from acoustics_casadi.core.errors import InputError

__all__ = ["BuildError", "source_specs", "sensor_positions", "build_mesh", "build_fem",
           "build_weight", "build_weights", "truth_mesh", "build_truth"]


class BuildError(InputError):
    """A model file whose objects cannot be built (e.g. H-infinity weights not given)."""


def source_specs(cfg) -> dict:
    """Every source, name -> ``{"box": ...}``, ``{"point": ...}`` or ``{"region": ...}``."""
    return {s.name: s.spec() for s in cfg.sources}


def sensor_positions(cfg) -> dict:
    """Every microphone, name -> ``[x, y(, z)]`` (m)."""
    return {s.name: list(s.position) for s in cfg.sensors}


def _walls(cfg) -> dict:
    return dict(cfg.damping.walls)


def _file(cfg, name) -> Path:
    path = Path(name)
    return path if path.is_absolute() else Path(cfg.base_dir) / path


def build_mesh(cfg):
    """The nominal mesh of ``[geometry]`` (structured grid, gmsh outline or mesh file)."""
    from acoustics_casadi.fem.mesh import Mesh

    g = cfg.geometry
    if g.kind == "rectangle":
        return Mesh.rectangle(g.lx, g.ly, g.nx, g.ny)
    if g.kind == "box":
        return Mesh.box(g.lx, g.ly, g.lz, g.nx, g.ny, g.nz)
    if g.kind == "mesh":
        return Mesh.read(_file(cfg, g.file))
    from acoustics_casadi.fem import geometry  # gmsh, imported only for outlines

    opts = {k: getattr(g, k) for k in ("h", "f_max_hz", "elements_per_wavelength", "wall_names")
            if getattr(g, k) is not None}
    if isinstance(opts.get("wall_names"), tuple):
        opts["wall_names"] = list(opts["wall_names"])
    if g.kind == "polygon":
        return geometry.mesh_polygon(g.vertices, c=cfg.medium.c, **opts)
    return geometry.mesh_extruded_polygon(g.vertices, g.height, c=cfg.medium.c, **opts)


def build_fem(cfg, mesh=None, **kwargs):
    """The nominal :class:`~acoustics_casadi.fem.model.AcousticFEM` of a model file.

    Parameters
    ----------
    cfg : ModelConfig
        A validated model file (:func:`acoustics_casadi.config.load_model`).
    mesh : Mesh, optional
        Use this mesh instead of :func:`build_mesh` (the medium, walls and transducers stay).
    **kwargs
        Passed on to ``AcousticFEM``.
    """
    from acoustics_casadi.fem.model import AcousticFEM

    return AcousticFEM(build_mesh(cfg) if mesh is None else mesh, c=cfg.medium.c,
                       rho=cfg.medium.rho, walls=_walls(cfg), sources=source_specs(cfg),
                       sensors=sensor_positions(cfg), **kwargs)


def build_weight(filter_cfg):
    """One weighting filter of ``[weights.actuator]`` / ``[weights.performance]``."""
    from acoustics_casadi.synthesis import weights

    f = filter_cfg
    return weights.weight_filter(f.kind, f.order, f.cutoff_hz, f.ripple_db)


def build_weights(cfg):
    """``(W_a, W_s)``: the actuator and performance weights of ``[weights]`` (control.StateSpace).

    Raises
    ------
    BuildError
        A weight is not given (H-infinity designs need both).
    """
    missing = [k for k in ("actuator", "performance") if getattr(cfg.weights, k) is None]
    if missing:
        raise BuildError(f"H-infinity designs need [weights.{missing[0]}] in the model file")
    return build_weight(cfg.weights.actuator), build_weight(cfg.weights.performance)


def truth_mesh(cfg):
    """The mesh of a FEM truth model: the nominal geometry at ``[truth] refine`` x the resolution.

    * ``rectangle`` / ``box`` (structured grids): ``refine`` x the cells along every axis (the
      nominal mesh's nodes are nodes of the truth mesh);
    * ``polygon`` / ``extruded_polygon`` (gmsh): the same outline re-meshed at ``h / refine``,
      ``h`` the nominal element size (``[geometry] h`` or the elements-per-wavelength rule at
      ``f_max_hz``, :func:`acoustics_casadi.fem.geometry.element_size`), with ``[truth] mesher``;
    * ``mesh`` (a file): ``[truth] mesh_file``, a finer mesh of the same room.

    Parameters
    ----------
    cfg : ModelConfig

    Returns
    -------
    mesh : Mesh
    description : str
        One line for labels and reports ("grid 48 x 40", "gmsh, h = 0.03 m", ...).
    """
    from acoustics_casadi.fem.mesh import Mesh

    geo, r = cfg.geometry, int(cfg.truth.refine)
    if geo.kind == "rectangle":
        return (Mesh.rectangle(geo.lx, geo.ly, geo.nx * r, geo.ny * r),
                f"grid {geo.nx * r} x {geo.ny * r} (nominal x{r})")
    if geo.kind == "box":
        return (Mesh.box(geo.lx, geo.ly, geo.lz, geo.nx * r, geo.ny * r, geo.nz * r),
                f"grid {geo.nx * r} x {geo.ny * r} x {geo.nz * r} (nominal x{r})")
    if geo.kind == "mesh":
        if cfg.truth.mesh_file is None:
            raise BuildError("a FEM truth model of a mesh-file room needs [truth] mesh_file "
                             "(a finer mesh of the same room)")
        path = _file(cfg, cfg.truth.mesh_file)
        return Mesh.read(path), f"mesh file {path.name}"
    from acoustics_casadi.fem import geometry

    epw = geo.elements_per_wavelength or geometry.DEFAULT_ELEMENTS_PER_WAVELENGTH
    h_nom = geo.h if geo.h is not None else geometry.element_size(geo.f_max_hz, cfg.medium.c, epw)
    h = h_nom / r
    opts = {"h": h, "c": cfg.medium.c}
    if geo.wall_names is not None:
        opts["wall_names"] = (list(geo.wall_names) if isinstance(geo.wall_names, tuple)
                              else geo.wall_names)
    if geo.kind == "polygon":
        mesh = geometry.mesh_polygon(geo.vertices, **opts)
    else:
        mesh = geometry.mesh_extruded_polygon(geo.vertices, geo.height, mesher=cfg.truth.mesher,
                                              **opts)
    return mesh, f"gmsh re-mesh at h = {h:.4g} m (nominal h / {r})"


def _analytic_sources(cfg) -> dict:
    out = {}
    for s in cfg.sources:
        if s.region is not None:
            raise BuildError(f"source {s.name!r} is given as the mesh region {s.region!r}; the "
                             f"analytic truth model needs a box or a point: give one, or use "
                             f"[truth] kind = \"fem\"")
        out[s.name] = s.spec()
    return out


def _eigen_options(cfg, method) -> dict:
    """The options of the SLEPc eigensolver from ``[truth]`` (none for the other methods)."""
    t = cfg.truth
    if method != "slepc":
        return {}
    hostfile = None
    if t.hostfile is not None:
        hostfile = Path(t.hostfile)
        hostfile = str(hostfile if hostfile.is_absolute() else Path(cfg.base_dir) / hostfile)
    return {"mpi_ranks": int(t.mpi_ranks), "hostfile": hostfile, "solver": t.slepc_solver}


def build_truth(cfg, mesh=None, method=None):
    """The truth model asked for by a model file's ``[truth]`` table.

    Parameters
    ----------
    cfg : ModelConfig
        A validated model file (:func:`acoustics_casadi.config.load_model`).
    mesh : Mesh, optional
        FEM truth only: use this mesh instead of :func:`truth_mesh` (benchmarks, tests).
    method : str, optional
        FEM truth only: eigensolver (default ``[truth] eigensolver``).

    Returns
    -------
    ModalModel
        Sources: all sources of the file (primary and control), sensors: all microphones. A FEM
        truth model's ``extra`` holds ``truth_mesh``, ``n_nodes``, ``n_cells``, ``refine``,
        ``f_top_hz`` and ``timings_s`` (``mesh``, ``assembly``, ``eigen``, ``reduction``).

    Raises
    ------
    TruthModelError, BuildError
        Transducers or a geometry the truth model cannot take.
    """
    from acoustics_casadi.modal import truth

    t, geo, med = cfg.truth, cfg.geometry, cfg.medium
    zeta = t.modal_ratio if t.modal_ratio is not None else cfg.damping.modal_ratio
    if t.kind == "analytic":
        if geo.kind not in ("rectangle", "box") or cfg.damping.walls or zeta is None:
            raise BuildError("an analytic truth model needs a rigid rectangle or box and a modal "
                             "damping ratio: set [truth] kind = \"fem\"")
        lengths = (geo.lx, geo.ly) if geo.kind == "rectangle" else (geo.lx, geo.ly, geo.lz)
        make = truth.rectangle_modal_model if geo.kind == "rectangle" else truth.box_modal_model
        return make(*lengths, med.c, med.rho, t.n_modes, zeta, _analytic_sources(cfg),
                    sensor_positions(cfg))
    start = time.perf_counter()
    what = "given mesh"
    if mesh is None:
        mesh, what = truth_mesh(cfg)
    t_mesh = time.perf_counter() - start
    model = truth.fem_truth_model(mesh, med.c, med.rho, _walls(cfg), source_specs(cfg),
                                  sensor_positions(cfg), t.n_modes, zeta,
                                  method=method or t.eigensolver, f_max_hz=cfg.spectra.f_max_hz,
                                  mesh_label=what, **_eigen_options(cfg, method or t.eigensolver))
    extra = dict(model.extra)
    extra["refine"] = int(t.refine)
    extra["timings_s"] = {"mesh": t_mesh} | dict(extra.get("timings_s", {}))
    return dataclasses.replace(model, extra=extra)
