"""Simplicial meshes: points, P1 cells, tagged boundary facets and named cell regions.

A :class:`Mesh` holds linear triangles (2-D) or linear tetrahedra (3-D). Boundary facets (segments
in 2-D, triangles in 3-D) are grouped under wall tags (``"xmin"``, ``"walls"``, a gmsh physical
group name, ...); cell regions are named index sets (a loudspeaker's piston area, say).

Orientation convention: every cell is positively oriented, i.e. ``det[X_1 - X_0, ..., X_d - X_0]
> 0`` (counter-clockwise triangles, right-handed tetrahedra). The constructor rejects an inverted
cell (it may be a sign of a broken mesh, so it is not flipped silently); the builders produce
positive cells, and :meth:`Mesh.read` reorients negatively oriented cells of a file (gmsh and VTK
files do not all follow one convention) by swapping their first two nodes.

Units: coordinates in metres.
"""

from __future__ import annotations

import warnings
from math import factorial

import numpy as np

from acoustics_casadi.core.checks import finite_array
from acoustics_casadi.fem.errors import MeshError
from acoustics_casadi.fem.grids import box_grid, box_walls, check_dims, rectangle_grid
from acoustics_casadi.fem.mesh_checks import (check_boundary_tags, check_orientation,
                                              checked_cells, checked_facets, checked_points)
from acoustics_casadi.fem.simplices import boundary_facets, signed_measure

__all__ = ["Mesh", "UnusedNodesWarning", "boundary_facets"]


class UnusedNodesWarning(UserWarning):
    """Nodes referenced by no cell were dropped."""


def _drop_unused(points, cells, fac):
    """``(points, cells, fac)`` without the nodes no cell uses, renumbered (facets follow).

    Warns :class:`UnusedNodesWarning` (at the caller of :class:`Mesh`) when there are some.
    """
    n = points.shape[0]
    used = np.zeros(n, dtype=bool)
    used[cells.ravel()] = True
    if used.all():
        return points, cells, fac
    n_unused = int((~used).sum())
    warnings.warn(f"{n_unused} node(s) are used by no cell and were dropped "
                  f"(e.g. node {int(np.flatnonzero(~used)[0])})", UnusedNodesWarning,
                  stacklevel=3)
    new = np.cumsum(used) - 1
    for tag, f in fac.items():
        if f.size and not used[f].all():
            raise MeshError(f"boundary tag {tag!r} uses nodes that belong to no cell")
        fac[tag] = new[f]
    return points[used], new[cells], fac


#: Below this many (point, cell) pairs :meth:`Mesh.locate` tests every cell (no search tree).
_BRUTE_FORCE_PAIRS = 200_000


class Mesh:
    """A simplicial P1 mesh with tagged boundary facets and named cell regions.

    Parameters
    ----------
    points : (n, d) array_like of float
        Node coordinates in metres, ``d`` = 2 or 3.
    cells : (m, d + 1) array_like of int
        Triangles (2-D) or tetrahedra (3-D), positively oriented (see module doc).
    facets : dict of str -> (k, d) array_like of int, optional
        Wall tag -> boundary facets (node indices). Each facet must be a boundary facet of the mesh.
    regions : dict of str -> array_like of int, optional
        Region name -> cell indices.

    Raises
    ------
    MeshError
        NaN/inf coordinates, wrong shapes, node indices out of range, an inverted or zero-measure
        cell (its index is named), a facet that is not on the boundary, an empty or out-of-range
        region.

    Warns
    -----
    UnusedNodesWarning
        Nodes used by no cell are dropped and the rest renumbered (facets follow).

    Examples
    --------
    The paper's rectangle on a coarse grid: ``(6 + 1) (5 + 1)`` nodes, two triangles per cell:

    >>> mesh = Mesh.rectangle(1.40, 1.17, 6, 5)
    >>> mesh
    Mesh(42 nodes, 60 triangles, walls ['walls', 'xmax', 'xmin', 'ymax', 'ymin'], regions [])
    >>> round(float(mesh.cell_measures.sum()), 3)          # the area 1.40 x 1.17, m^2
    1.638
    """

    def __init__(self, points, cells, facets=None, regions=None):
        points = checked_points(points)
        n, d = points.shape
        cells = checked_cells(cells, n, d)
        fac = checked_facets(facets, n, d)
        regions = {} if regions is None else dict(regions)
        points, cells, fac = _drop_unused(points, cells, fac)
        self.points = np.ascontiguousarray(points)
        self.cells = np.ascontiguousarray(cells)
        self._check_orientation()
        check_boundary_tags(self.cells, fac)
        self.facets = fac
        self.regions = {}
        for name, idx in regions.items():
            self._set_region(str(name), idx)

    # ------------------------------------------------------------------ validation
    def _check_orientation(self):
        check_orientation(self.points, self.cells)

    def _set_region(self, name, idx):
        idx = np.unique(np.asarray(idx, dtype=np.int64).ravel())
        if idx.size == 0:
            raise MeshError(f"region {name!r} holds no cell")
        if idx[0] < 0 or idx[-1] >= self.n_cells:
            raise MeshError(f"region {name!r} refers to cells outside 0..{self.n_cells - 1}")
        self.regions[name] = idx

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        """Spatial dimension, 2 or 3."""
        return self.points.shape[1]

    @property
    def n_nodes(self) -> int:
        return self.points.shape[0]

    @property
    def n_cells(self) -> int:
        return self.cells.shape[0]

    @property
    def cell_measures(self) -> np.ndarray:
        """Area (2-D) or volume (3-D) of each cell, m^2 or m^3."""
        return signed_measure(self.points, self.cells) / factorial(self.dim)

    @property
    def measure(self) -> float:
        """Total area or volume of the domain."""
        return float(self.cell_measures.sum())

    @property
    def centroids(self) -> np.ndarray:
        return self.points[self.cells].mean(axis=1)

    def edge_lengths(self) -> np.ndarray:
        """Lengths of all cell edges (with repeats), m."""
        d = self.dim
        i, j = np.triu_indices(d + 1, 1)
        X = self.points[self.cells]
        return np.linalg.norm(X[:, i, :] - X[:, j, :], axis=2).ravel()

    @property
    def h_max(self) -> float:
        """Longest edge, m."""
        return float(self.edge_lengths().max())

    def boundary_facets(self) -> np.ndarray:
        """All boundary facets ``(k, d)`` (tagged or not)."""
        return boundary_facets(self.cells)

    def __repr__(self):
        kind = "triangles" if self.dim == 2 else "tetrahedra"
        return (f"Mesh({self.n_nodes} nodes, {self.n_cells} {kind}, walls {sorted(self.facets)}, "
                f"regions {sorted(self.regions)})")

    # ------------------------------------------------------------------ regions
    def cells_in_box(self, box) -> np.ndarray:
        """Indices of the cells whose centroid lies in ``box`` (closed, bounds +- 1e-9 of extent).

        Parameters
        ----------
        box : [[xmin, xmax], [ymin, ymax](, [zmin, zmax])]
            Bounds in metres.
        """
        b = finite_array(box, "box", error=MeshError)
        if b.shape != (self.dim, 2) or np.any(b[:, 1] < b[:, 0]):
            raise MeshError(f"a box on a {self.dim}-D mesh is [[min, max]] x {self.dim} with "
                            f"min <= max, got {box!r}")
        tol = 1e-9 * float(np.ptp(self.points, axis=0).max())
        c = self.centroids
        inside = np.all((c >= b[:, 0] - tol) & (c <= b[:, 1] + tol), axis=1)
        return np.flatnonzero(inside)

    def add_region_box(self, name: str, box) -> np.ndarray:
        """Define region ``name`` as the cells whose centroid lies inside ``box``.

        Returns the cell indices. Raises :class:`MeshError` when the box holds no centroid.

        Parameters
        ----------
        name : str
            The region name.
        box : [[xmin, xmax], [ymin, ymax](, [zmin, zmax])]
            Bounds in metres.
        """
        idx = self.cells_in_box(box)
        if idx.size == 0:
            raise MeshError(f"region {name!r}: no cell centroid lies in the box {box!r}; make the "
                            f"box larger or the mesh finer")
        self._set_region(name, idx)
        return self.regions[name]

    # ------------------------------------------------------------------ point location
    def _affine_inverse(self):
        if not hasattr(self, "_ainv"):
            X = self.points[self.cells]
            E = np.transpose(X[:, 1:, :] - X[:, :1, :], (0, 2, 1))  # (m, d, d), columns edges
            self._ainv = (np.linalg.inv(E), X[:, 0, :])
        return self._ainv

    def _barycentric(self, pts, cell_idx):
        Einv, X0 = self._affine_inverse()
        lam = np.einsum("...ij,...j->...i", Einv[cell_idx], pts - X0[cell_idx])
        return np.concatenate([1.0 - lam.sum(axis=-1, keepdims=True), lam], axis=-1)

    def locate(self, points, tol: float = 1e-10):
        """Cells containing ``points`` and their barycentric coordinates.

        Parameters
        ----------
        points : (p, d) or (d,) array_like
            Coordinates in metres.
        tol : float
            Barycentric tolerance: a point at most ``tol`` outside a cell counts as inside.

        Returns
        -------
        cells : (p,) int ndarray
        bary : (p, d + 1) ndarray
            Barycentric coordinates (= the P1 shape functions at the point), summing to 1.

        Raises
        ------
        MeshError
            For a point outside the domain (its coordinates are named).
        """
        pts = np.atleast_2d(finite_array(points, "points", error=MeshError))
        if pts.ndim != 2 or pts.shape[1] != self.dim:
            raise MeshError(f"points must be finite ({self.dim},) coordinates, got {points!r}")
        if len(pts) * self.n_cells <= _BRUTE_FORCE_PAIRS:  # small meshes: every cell at once
            cand = np.broadcast_to(np.arange(self.n_cells), (len(pts), self.n_cells))
        else:  # candidates: the cells with the nearest centroids
            if not hasattr(self, "_tree"):
                from scipy.spatial import cKDTree  # deferred: heavy (scipy.spatial), large meshes only
                self._tree = cKDTree(self.centroids)
            k = min(32, self.n_cells)
            _, cand = self._tree.query(pts, k=k)
            cand = np.asarray(cand).reshape(len(pts), k)
        lam = self._barycentric(pts[:, None, :], cand)  # (p, k, d+1)
        best = np.argmax(lam.min(axis=2), axis=1)
        rows = np.arange(len(pts))
        cell = cand[rows, best]
        bary = lam[rows, best]
        miss = bary.min(axis=1) < -tol
        for i in np.flatnonzero(miss):  # rare: brute force over all cells, vectorised
            lam_all = self._barycentric(pts[i][None, :], np.arange(self.n_cells))
            j = int(np.argmax(lam_all.min(axis=1)))
            if lam_all[j].min() < -tol:
                raise MeshError(f"point {pts[i].tolist()} lies outside the mesh domain; move it "
                                f"inside (the domain spans {self.points.min(0).tolist()} .. "
                                f"{self.points.max(0).tolist()})")
            cell[i], bary[i] = j, lam_all[j]
        return cell, bary

    # ------------------------------------------------------------------ builders
    @classmethod
    def rectangle(cls, lx: float, ly: float, nx: int, ny: int) -> "Mesh":
        """Structured mesh of ``[0, lx] x [0, ly]``: ``nx x ny`` rectangles, each split in two.

        The diagonal of every rectangle runs from its lower-left to its upper-right corner.
        Wall tags ``"xmin"``, ``"xmax"``, ``"ymin"``, ``"ymax"`` and ``"walls"`` (all of them).
        ``rectangle(1.40, 1.17, 24, 20)`` is the paper's mesh: 960 triangles, 525 nodes.

        Parameters
        ----------
        lx, ly : float
            Side lengths, m (> 0).
        nx, ny : int
            Rectangles along x and y (>= 1).
        """
        lx, ly, nx, ny = check_dims((lx, ly), (nx, ny))
        pts, cells = rectangle_grid(lx, ly, nx, ny)
        return cls._with_box_walls(pts, cells, np.array([lx, ly]))

    @classmethod
    def box(cls, lx, ly, lz, nx: int, ny: int, nz: int) -> "Mesh":
        """Structured tetrahedral mesh of ``[0, lx] x [0, ly] x [0, lz]``: 6 tetrahedra per brick.

        Each brick is cut along its main diagonal into the six Kuhn (Freudenthal) tetrahedra,
        which match across neighbouring bricks. Wall tags ``"xmin"``, ``"xmax"``, ``"ymin"``,
        ``"ymax"``, ``"zmin"``, ``"zmax"`` and ``"walls"``.

        Parameters
        ----------
        lx, ly, lz : float
            Side lengths, m (> 0).
        nx, ny, nz : int
            Bricks along x, y and z (>= 1).
        """
        lx, ly, lz, nx, ny, nz = check_dims((lx, ly, lz), (nx, ny, nz))
        pts, cells = box_grid(lx, ly, lz, nx, ny, nz)
        return cls._with_box_walls(pts, cells, np.array([lx, ly, lz]))

    @classmethod
    def _with_box_walls(cls, pts, cells, lengths):
        facets = box_walls(pts, cells, lengths)
        m = cls.__new__(cls)  # the builders' cells are valid by construction: skip facet checks
        m.points, m.cells = np.ascontiguousarray(pts), np.ascontiguousarray(cells, dtype=np.int64)
        m._check_orientation()
        m.facets, m.regions = facets, {}
        return m

    # ------------------------------------------------------------------ I/O
    @classmethod
    def read(cls, path) -> "Mesh":
        """Read any mesh file meshio reads (gmsh ``.msh``, VTK/VTU, XDMF, ...).

        The domain cells are the triangles of a 2-D mesh (all z equal) or the tetrahedra of a
        3-D mesh. gmsh physical groups become names: groups of facets (lines in 2-D, triangles in
        3-D) become wall tags of :attr:`facets`, groups of cells become :attr:`regions`. Without
        names (no ``$PhysicalNames``) a group is called ``"group<tag>"``. Cells that are
        negatively oriented in the file are reoriented (first two nodes swapped). Nodes used by
        no cell (gmsh's geometry points) are dropped, silently here. meshio's own messages are
        captured: nothing is printed.

        Parameters
        ----------
        path : str or Path
            The mesh file.

        Raises
        ------
        MeshFileNotFoundError
            The file does not exist (a ``FileNotFoundError`` too).
        MeshError
            The file is empty, its extension is not a format meshio knows, meshio cannot parse
            it, or it holds no triangles or tetrahedra; one line naming the file and the fix.
        """
        from acoustics_casadi.fem.mesh_io import read_mesh  # cycle: fem.mesh <-> fem.mesh_io
        return read_mesh(path)

    def write(self, path, point_data=None, cell_data=None):
        """Write the mesh (and nodal fields, e.g. mode shapes) with meshio.

        Parameters
        ----------
        path : str or Path
            Output file; the format follows the extension (``.vtu`` opens in ParaView).
        point_data : dict of str -> (n_nodes,) or (n_nodes, k) array, optional
            Nodal fields.
        cell_data : dict of str -> (n_cells,) array, optional
            Cell fields.

        Raises
        ------
        MeshError
            An extension meshio does not know, a folder that does not exist, an OS error.

        Notes
        -----
        A gmsh file (``.msh``, binary format 2.2) also gets the wall tags and regions as physical
        groups, so ``Mesh.read(path)`` gives them back. In other formats the regions are written
        as the integer cell field ``"region"`` (0 = none, k = k-th name in sorted order) for
        viewing only.
        """
        from acoustics_casadi.fem.mesh_io import write_mesh  # cycle: fem.mesh <-> fem.mesh_io
        write_mesh(self, path, point_data=point_data, cell_data=cell_data)
