"""Mesh files through meshio: reading any format it knows, writing ``.msh`` and VTK files.

:meth:`acoustics_casadi.fem.mesh.Mesh.read` and :meth:`~acoustics_casadi.fem.mesh.Mesh.write`
call :func:`read_mesh` and :func:`write_mesh`. A file that cannot be read gives one
:class:`~acoustics_casadi.fem.errors.MeshError` naming the file, the format it was parsed as,
meshio's reason and what to do; meshio's own output (it prints to stdout and stderr, and may
call ``sys.exit``) is captured, so nothing else reaches the terminal or a JSON pipe.
"""

from __future__ import annotations

import contextlib
import io
import os
import warnings
from pathlib import Path

import meshio
import numpy as np

from acoustics_casadi.fem.errors import MeshError, MeshFileNotFoundError
from acoustics_casadi.fem.mesh import Mesh, UnusedNodesWarning
from acoustics_casadi.fem.simplices import signed_measure

try:
    from meshio._helpers import reader_map  # direct readers: no print, no sys.exit
except ImportError:  # pragma: no cover - a meshio without the private table
    reader_map = {}

__all__ = ["read_mesh", "write_mesh"]

_KNOWN = ".msh (gmsh), .vtu or .vtk (VTK), .xdmf, .med, .inp (Abaqus)"


@contextlib.contextmanager
def _quiet():
    """Silence meshio: its readers print to stdout/stderr and warn."""
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
            contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        yield


def _brief(exc: BaseException) -> str:
    """meshio's reason on one short line (its type when it gives no message)."""
    text = " ".join(str(exc).split())
    if isinstance(exc, UnicodeDecodeError):
        text = "bytes that are not text in this format"
    if not text or isinstance(exc, SystemExit):
        return ""
    return text if len(text) <= 120 else text[:117] + "..."


def _formats(path: Path) -> list[str]:
    """The meshio formats the file's extension may hold (empty: an extension meshio lacks)."""
    table = getattr(meshio, "extension_to_filetypes", {})
    suffixes = "".join(path.suffixes[-2:]).lower()
    for ext in (suffixes, path.suffix.lower()):
        if ext in table:
            return list(table[ext])
    return []


def _parse(path: Path, formats: list[str]):
    """Try each reader of ``formats``; return the meshio mesh or raise one MeshError."""
    reasons = []
    for fmt in formats:
        try:
            with _quiet():
                if fmt in reader_map:
                    return reader_map[fmt](os.fspath(path))
                return meshio.read(path, file_format=fmt)
        except (Exception, SystemExit) as exc:  # meshio raises many kinds, or even exits
            reasons.append((fmt, exc))
    preferred = [r for r in reasons if _brief(r[1])] or reasons
    fmt, exc = preferred[-1]
    why = _brief(exc)
    kind = "/".join(dict.fromkeys([fmt] + [f for f, _ in reasons if f != fmt]))
    raise MeshError(
        f"mesh file {str(path)!r} could not be parsed as {path.suffix or 'a mesh'} ({kind} "
        f"format): {'meshio: ' + why if why else 'meshio found no valid mesh in it'}; check that "
        f"it is a complete file in that format (export it again, e.g. from gmsh), or convert it "
        f"to one of {_KNOWN}") from exc


def read_mesh(path) -> Mesh:
    """Read a mesh file (see :meth:`acoustics_casadi.fem.mesh.Mesh.read` for the conventions).

    Raises
    ------
    MeshFileNotFoundError
        The file does not exist (also a ``FileNotFoundError``).
    MeshError
        An empty file, an extension meshio does not know, a file meshio cannot parse, or one
        without triangles or tetrahedra.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from acoustics_casadi.fem.mesh import Mesh
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "room.msh"
    >>> Mesh.rectangle(1.40, 1.17, 6, 5).write(path)
    >>> read_mesh(path).n_nodes
    42
    """
    path = Path(path)
    if path.is_dir():
        raise MeshError(f"mesh file {str(path)!r} is a folder; give the mesh file in it")
    if not path.is_file():
        raise MeshFileNotFoundError(f"mesh file {str(path)!r} does not exist; check the path")
    formats = _formats(path)
    if not formats:
        raise MeshError(f"mesh file {str(path)!r}: the extension {path.suffix or '(none)'!r} "
                        f"is not a mesh format meshio knows; use {_KNOWN}")
    if path.stat().st_size == 0:
        raise MeshError(f"mesh file {str(path)!r} is empty (0 bytes); export the mesh again")
    m = _parse(path, formats)
    pts = np.asarray(m.points, dtype=float)
    types = {b.type for b in m.cells}
    if "tetra" in types:
        d = 3
    elif "triangle" in types:
        d = 2
    else:
        raise MeshError(f"{str(path)!r} holds no triangles or tetrahedra (cell types: "
                        f"{sorted(types) or 'none'}); only linear simplices are supported")
    if pts.shape[1] == 3 and d == 2:
        if np.ptp(pts[:, 2]) > 1e-12 * max(np.ptp(pts[:, :2]), 1.0):
            raise MeshError(f"{str(path)!r}: triangles that are not in a plane z = const "
                            f"are not a 2-D domain (surface meshes are not supported)")
        pts = pts[:, :2]
    cells, facets, regions = _groups(m, d)
    neg = signed_measure(pts, cells) < 0
    cells[neg, 0], cells[neg, 1] = cells[neg, 1].copy(), cells[neg, 0].copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnusedNodesWarning)
        try:
            return Mesh(pts, cells, facets=facets, regions=regions)
        except MeshError as exc:
            raise MeshError(f"mesh file {str(path)!r}: {exc}") from exc


def _groups(m, d: int):
    """Cells of dimension ``d``, facets per wall tag and cell regions of a meshio mesh."""
    cell_type, facet_type = ("triangle", "line") if d == 2 else ("tetra", "triangle")
    names = {}
    for name, data in (m.field_data or {}).items():
        data = np.atleast_1d(data)
        if data.size >= 2:
            names[(int(data[1]), int(data[0]))] = name  # (dim, tag) -> name
    phys = m.cell_data.get("gmsh:physical")
    cell_blocks, cell_tags, facet_blocks, facet_tags = [], [], [], []
    for i, block in enumerate(m.cells):
        tags = None if phys is None else np.asarray(phys[i]).ravel()
        if block.type == cell_type:
            cell_blocks.append(block.data)
            cell_tags.append(tags)
        elif block.type == facet_type:
            facet_blocks.append(block.data)
            facet_tags.append(tags)
    cells = np.vstack(cell_blocks).astype(np.int64)
    regions, facets = {}, {}
    if phys is not None:
        allt = np.concatenate([t if t is not None else np.full(len(b), -1)
                               for t, b in zip(cell_tags, cell_blocks)])
        for tag in np.unique(allt):
            if tag >= 0:
                regions[names.get((d, int(tag)), f"group{int(tag)}")] = np.flatnonzero(allt == tag)
        if facet_blocks:
            fac = np.vstack(facet_blocks).astype(np.int64)
            ft = np.concatenate([t if t is not None else np.full(len(b), -1)
                                 for t, b in zip(facet_tags, facet_blocks)])
            for tag in np.unique(ft):
                if tag >= 0:
                    facets[names.get((d - 1, int(tag)), f"group{int(tag)}")] = fac[ft == tag]
    return cells, facets, regions


def write_mesh(mesh: Mesh, path, point_data=None, cell_data=None) -> None:
    """Write ``mesh`` (see :meth:`acoustics_casadi.fem.mesh.Mesh.write`).

    Parameters
    ----------
    mesh : Mesh
        The mesh.
    path : str or Path
        Output file; the format follows the extension.
    point_data : dict of str -> (n_nodes,) or (n_nodes, k) array, optional
        Nodal fields.
    cell_data : dict of str -> (n_cells,) array, optional
        Cell fields (not for ``.msh``).
    """
    path = Path(path)
    if path.suffix.lower() != ".msh" and not _formats(path):
        raise MeshError(f"cannot write {str(path)!r}: the extension "
                        f"{path.suffix or '(none)'!r} is not a mesh format meshio knows; "
                        f"use .vtu (ParaView) or .msh (gmsh)")
    if not path.parent.is_dir():
        raise MeshError(f"cannot write {str(path)!r}: the folder {str(path.parent)!r} does "
                        f"not exist; create it first")
    d = mesh.dim
    cell_type, facet_type = ("triangle", "line") if d == 2 else ("tetra", "triangle")
    pts = mesh.points if d == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_nodes)])
    pdata = {}
    for k, v in (point_data or {}).items():
        v = np.asarray(v)
        if v.shape[0] != mesh.n_nodes:
            raise MeshError(f"point_data {k!r} has {v.shape[0]} rows, the mesh {mesh.n_nodes} "
                            f"nodes")
        pdata[k] = v
    if path.suffix.lower() == ".msh":
        if cell_data:
            raise MeshError("cell_data is not written to .msh files; use .vtu")
        blocks, cdata, field_data = _physical_groups(mesh, cell_type, facet_type)
        out = meshio.Mesh(pts, blocks, point_data=pdata, cell_data=cdata, field_data=field_data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _write(path, out, file_format="gmsh22", binary=True)
        return
    cdata = {}
    if mesh.regions:
        reg = np.zeros(mesh.n_cells, dtype=np.int64)
        for k, name in enumerate(sorted(mesh.regions), start=1):
            reg[mesh.regions[name]] = k
        cdata["region"] = [reg]
    for k, v in (cell_data or {}).items():
        v = np.asarray(v)
        if v.shape[0] != mesh.n_cells:
            raise MeshError(f"cell_data {k!r} has {v.shape[0]} rows, the mesh {mesh.n_cells} cells")
        cdata[k] = [v]
    _write(path, meshio.Mesh(pts, [(cell_type, mesh.cells)], point_data=pdata,
                             cell_data=cdata))


def _write(path: Path, out, **kwargs) -> None:
    """``meshio.write``, an operating-system error (no permission, disk full) as MeshError."""
    try:
        meshio.write(path, out, **kwargs)
    except OSError as exc:
        raise MeshError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from exc


def _physical_groups(mesh: Mesh, cell_type: str, facet_type: str):
    """gmsh physical groups: one per region (a cell in several keeps the first), one per wall."""
    d = mesh.dim
    field_data, tag = {}, 1
    ctag = np.zeros(mesh.n_cells, dtype=np.int64)
    for name in sorted(mesh.regions):
        field_data[name] = np.array([tag, d])
        sel = mesh.regions[name]
        ctag[sel[ctag[sel] == 0]] = tag
        tag += 1
    if not mesh.regions or (ctag == 0).any():
        field_data.setdefault("domain", np.array([tag, d]))
        ctag[ctag == 0] = tag
        tag += 1
    blocks, phys = [(cell_type, mesh.cells)], [ctag]
    for name in sorted(mesh.facets):
        f = mesh.facets[name]
        if not len(f):
            continue
        field_data[name] = np.array([tag, d - 1])
        blocks.append((facet_type, f))
        phys.append(np.full(len(f), tag, dtype=np.int64))
        tag += 1
    return blocks, {"gmsh:physical": phys, "gmsh:geometrical": phys}, field_data
