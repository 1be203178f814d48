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

import contextlib
import io

import warnings
from pathlib import Path

import numpy as np
from acoustics_casadi.core.errors import InputError

__all__ = ["Mesh", "MeshError", "MeshReadError", "UnusedNodesWarning", "boundary_facets"]


class MeshError(InputError):
    """An invalid mesh or a request the mesh cannot satisfy; the message names the culprit."""


class MeshReadError(MeshError):
    """A mesh file that cannot be read or holds no usable cells."""


class UnusedNodesWarning(UserWarning):
    """Nodes referenced by no cell were dropped."""


def _signed_measure(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``det[X_1 - X_0, ...]`` per cell (d! times the signed area/volume)."""
    X = points[cells]  # (m, d+1, d)
    E = X[:, 1:, :] - X[:, :1, :]
    return np.linalg.det(E)


def _facet_keys(facets: np.ndarray) -> np.ndarray:
    """Sorted-row copy of an integer facet array (order-independent identity)."""
    return np.sort(facets, axis=1)


def _unique_rows(a: np.ndarray):
    """Unique rows of a 2-D int array: (unique, inverse, counts), rows lexicographically sorted."""
    order = np.lexsort(a.T[::-1])
    s = a[order]
    new = np.ones(len(s), dtype=bool)
    new[1:] = np.any(s[1:] != s[:-1], axis=1)
    group = np.cumsum(new) - 1
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = group
    counts = np.bincount(group)
    return s[new], inverse, counts


def _local_faces(d: int) -> np.ndarray:
    """Local node indices of the d+1 faces of a d-simplex (face i is opposite node i)."""
    return np.array([[j for j in range(d + 1) if j != i] for i in range(d + 1)])


def boundary_facets(cells: np.ndarray) -> np.ndarray:
    """Facets that belong to exactly one cell, ``(k, d)``, in the node order of that cell."""
    cells = np.asarray(cells)
    d = cells.shape[1] - 1
    faces = cells[:, _local_faces(d)].reshape(-1, d)
    _, inv, counts = _unique_rows(_facet_keys(faces))
    return faces[counts[inv] == 1]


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
    """

    def __init__(self, points, cells, facets=None, regions=None):
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] not in (2, 3):
            raise MeshError(f"points must be an (n, 2) or (n, 3) array, got shape {points.shape}")
        bad = ~np.all(np.isfinite(points), axis=1)
        if bad.any():
            idx = np.flatnonzero(bad)
            raise MeshError(f"{idx.size} node(s) have NaN or infinite coordinates, e.g. node "
                            f"{idx[0]} at {points[idx[0]].tolist()}; fix the coordinates")
        d = points.shape[1]
        cells = np.asarray(cells)
        if cells.ndim != 2 or cells.shape[1] != d + 1 or cells.shape[0] == 0:
            kind = "triangles (m, 3)" if d == 2 else "tetrahedra (m, 4)"
            raise MeshError(f"a {d}-D mesh needs at least one cell of {kind}, got cells of shape "
                            f"{cells.shape}")
        if not np.issubdtype(cells.dtype, np.integer):
            if not np.all(np.equal(np.mod(cells, 1), 0)):
                raise MeshError("cells must hold integer node indices")
        cells = cells.astype(np.int64)
        n = points.shape[0]
        if cells.min() < 0 or cells.max() >= n:
            i = int(np.flatnonzero(np.any((cells < 0) | (cells >= n), axis=1))[0])
            raise MeshError(f"cell {i} refers to node(s) {cells[i].tolist()} outside 0..{n - 1}")
        srt = np.sort(cells, axis=1)
        rep = np.any(srt[:, 1:] == srt[:, :-1], axis=1)
        if rep.any():
            i = int(np.flatnonzero(rep)[0])
            raise MeshError(f"cell {i} repeats a node ({cells[i].tolist()}): it has zero "
                            f"{'area' if d == 2 else 'volume'}; remove it")

        facets = {} if facets is None else dict(facets)
        regions = {} if regions is None else dict(regions)
        fac = {}
        for tag, f in facets.items():
            f = np.asarray(f, dtype=np.int64).reshape(-1, d) if np.size(f) else np.zeros((0, d), np.int64)
            if f.size and (f.min() < 0 or f.max() >= n):
                raise MeshError(f"boundary tag {tag!r} refers to nodes outside 0..{n - 1}")
            fac[str(tag)] = f

        # drop unused nodes
        used = np.zeros(n, dtype=bool)
        used[cells.ravel()] = True
        if not used.all():
            n_unused = int((~used).sum())
            warnings.warn(f"{n_unused} node(s) are used by no cell and were dropped "
                          f"(e.g. node {int(np.flatnonzero(~used)[0])})", UnusedNodesWarning,
                          stacklevel=2)
            new = np.cumsum(used) - 1
            for tag, f in fac.items():
                if f.size and not used[f].all():
                    raise MeshError(f"boundary tag {tag!r} uses nodes that belong to no cell")
                fac[tag] = new[f]
            points, cells = points[used], new[cells]

        self.points = np.ascontiguousarray(points)
        self.cells = np.ascontiguousarray(cells)
        self._check_orientation()

        if fac:
            bnd = boundary_facets(self.cells)
            bkeys = _facet_keys(bnd)
            for tag, f in fac.items():
                if not f.size:
                    continue
                keys = _facet_keys(f)
                allk = np.vstack([bkeys, keys])
                _, inv, _ = _unique_rows(allk)
                found = np.isin(inv[len(bkeys):], inv[:len(bkeys)])
                if not found.all():
                    j = int(np.flatnonzero(~found)[0])
                    raise MeshError(f"facet {j} {f[j].tolist()} of boundary tag {tag!r} is not a "
                                    f"boundary facet of the mesh")
        self.facets = fac
        self.regions = {}
        for name, idx in regions.items():
            self._set_region(str(name), idx)

    # ------------------------------------------------------------------ validation
    def _check_orientation(self):
        det = _signed_measure(self.points, self.cells)
        d = self.dim
        # a cell is degenerate when its measure is tiny against the cube of its own size
        X = self.points[self.cells]
        h = np.max(np.linalg.norm(X[:, 1:, :] - X[:, :1, :], axis=2), axis=1)
        tol = 1e-12 * h ** d
        zero = np.abs(det) <= tol
        what = "area" if d == 2 else "volume"
        if zero.any():
            idx = np.flatnonzero(zero)
            raise MeshError(f"{idx.size} cell(s) have zero {what}, e.g. cell {idx[0]} with nodes "
                            f"{self.cells[idx[0]].tolist()}; remove or repair them")
        inv = det < 0
        if inv.any():
            idx = np.flatnonzero(inv)
            raise MeshError(f"{idx.size} cell(s) are inverted (negatively oriented), e.g. cell "
                            f"{idx[0]} with nodes {self.cells[idx[0]].tolist()}; swap two of their "
                            f"nodes, or read the file with Mesh.read which reorients")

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
        from math import factorial
        return _signed_measure(self.points, self.cells) / factorial(self.dim)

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
        b = np.asarray(box, dtype=float)
        if b.shape != (self.dim, 2) or not np.all(np.isfinite(b)) or np.any(b[:, 1] < b[:, 0]):
            raise MeshError(f"a box on a {self.dim}-D mesh is [[min, max]] x {self.dim} with "
                            f"min <= max, got {box!r}")
        tol = 1e-9 * float(np.ptp(self.points, axis=0).max())
        c = self.centroids
        inside = np.all((c >= b[:, 0] - tol) & (c <= b[:, 1] + tol), axis=1)
        return np.flatnonzero(inside)

    def add_region_box(self, name: str, box) -> np.ndarray:
        """Define region ``name`` as the cells whose centroid lies inside ``box``.

        Returns the cell indices. Raises :class:`MeshError` when the box holds no centroid.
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
        from scipy.spatial import cKDTree

        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if pts.shape[1] != self.dim or not np.all(np.isfinite(pts)):
            raise MeshError(f"points must be finite ({self.dim},) coordinates, got {points!r}")
        if not hasattr(self, "_tree"):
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
        """
        lx, ly, nx, ny = _check_dims((lx, ly), (nx, ny))
        x = np.linspace(0.0, lx, nx + 1)
        y = np.linspace(0.0, ly, ny + 1)
        X, Y = np.meshgrid(x, y, indexing="ij")
        pts = np.column_stack([X.ravel(), Y.ravel()])
        idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        cells = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
        return cls._with_box_walls(pts, cells, np.array([lx, ly]))

    @classmethod
    def box(cls, lx, ly, lz, nx: int, ny: int, nz: int) -> "Mesh":
        """Structured tetrahedral mesh of ``[0, lx] x [0, ly] x [0, lz]``: 6 tetrahedra per brick.

        Each brick is cut along its main diagonal into the six Kuhn (Freudenthal) tetrahedra,
        which match across neighbouring bricks. Wall tags ``"xmin"``, ``"xmax"``, ``"ymin"``,
        ``"ymax"``, ``"zmin"``, ``"zmax"`` and ``"walls"``.
        """
        lx, ly, lz, nx, ny, nz = _check_dims((lx, ly, lz), (nx, ny, nz))
        g = [np.linspace(0.0, L, k + 1) for L, k in ((lx, nx), (ly, ny), (lz, nz))]
        G = np.meshgrid(*g, indexing="ij")
        pts = np.column_stack([a.ravel() for a in G])
        idx = np.arange(pts.shape[0]).reshape(nx + 1, ny + 1, nz + 1)
        corner = {}
        for ox in (0, 1):
            for oy in (0, 1):
                for oz in (0, 1):
                    corner[(ox, oy, oz)] = idx[ox:nx + ox, oy:ny + oy, oz:nz + oz].ravel()
        tets = []
        from itertools import permutations
        for perm in permutations(range(3)):
            path = [(0, 0, 0)]
            cur = [0, 0, 0]
            for ax in perm:
                cur[ax] = 1
                path.append(tuple(cur))
            # orientation of this reference tet
            P = np.array(path, dtype=float)
            if np.linalg.det(P[1:] - P[0]) < 0:
                path[1], path[2] = path[2], path[1]
            tets.append(np.column_stack([corner[p] for p in path]))
        cells = np.vstack(tets)
        return cls._with_box_walls(pts, cells, np.array([lx, ly, lz]))

    @classmethod
    def _with_box_walls(cls, pts, cells, lengths):
        bnd = boundary_facets(cells)
        c = pts[bnd].mean(axis=1)
        names = "xyz"
        facets = {}
        tol = 1e-9 * lengths.max()
        for ax in range(pts.shape[1]):
            facets[names[ax] + "min"] = bnd[np.abs(c[:, ax]) <= tol]
            facets[names[ax] + "max"] = bnd[np.abs(c[:, ax] - lengths[ax]) <= tol]
        facets["walls"] = bnd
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
        no cell (gmsh's geometry points) are dropped, silently here.

        Raises
        ------
        MeshReadError
            The file is missing, meshio cannot read it, or it holds no triangles or tetrahedra.
        """
        import meshio

        path = Path(path)
        if not path.is_file():
            raise MeshReadError(f"mesh file {str(path)!r} does not exist")
        try:
            # meshio's readers print to stdout (a blank line for binary .msh): keep stdout clean
            # for `acoustics-casadi modes --json`
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore")
                m = meshio.read(path)
        except (Exception, SystemExit) as exc:  # meshio raises many kinds, or even exits
            raise MeshReadError(f"meshio cannot read {str(path)!r} ({type(exc).__name__}: {exc}); "
                                f"use a format meshio knows (.msh, .vtu, .vtk, .xdmf, ...)") from None
        pts = np.asarray(m.points, dtype=float)
        types = {b.type for b in m.cells}
        if "tetra" in types:
            d = 3
        elif "triangle" in types:
            d = 2
        else:
            raise MeshReadError(f"{str(path)!r} holds no triangles or tetrahedra (cell types: "
                                f"{sorted(types) or 'none'}); only linear simplices are supported")
        if pts.shape[1] == 3 and d == 2:
            if np.ptp(pts[:, 2]) > 1e-12 * max(np.ptp(pts[:, :2]), 1.0):
                raise MeshReadError(f"{str(path)!r}: triangles that are not in a plane z = const "
                                    f"are not a 2-D domain (surface meshes are not supported)")
            pts = pts[:, :2]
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
        det = _signed_measure(pts, cells)
        neg = det < 0
        cells[neg, 0], cells[neg, 1] = cells[neg, 1].copy(), cells[neg, 0].copy()

        regions, facets = {}, {}
        if phys is not None:
            allt = np.concatenate([t if t is not None else np.full(len(b), -1)
                                   for t, b in zip(cell_tags, cell_blocks)])
            for tag in np.unique(allt):
                if tag < 0:
                    continue
                regions[names.get((d, int(tag)), f"group{int(tag)}")] = np.flatnonzero(allt == tag)
            if facet_blocks:
                fac = np.vstack(facet_blocks).astype(np.int64)
                ft = np.concatenate([t if t is not None else np.full(len(b), -1)
                                     for t, b in zip(facet_tags, facet_blocks)])
                for tag in np.unique(ft):
                    if tag < 0:
                        continue
                    facets[names.get((d - 1, int(tag)), f"group{int(tag)}")] = fac[ft == tag]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UnusedNodesWarning)
            return cls(pts, cells, facets=facets, regions=regions)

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

        Notes
        -----
        A gmsh file (``.msh``, binary format 2.2) also gets the wall tags and regions as physical groups,
        so ``Mesh.read(path)`` gives them back. In other formats the regions are written as the
        integer cell field ``"region"`` (0 = none, k = k-th name in sorted order) for viewing only.
        """
        import meshio

        path = Path(path)
        d = self.dim
        cell_type, facet_type = ("triangle", "line") if d == 2 else ("tetra", "triangle")
        pts = self.points if d == 3 else np.column_stack([self.points, np.zeros(self.n_nodes)])
        pdata = {}
        for k, v in (point_data or {}).items():
            v = np.asarray(v)
            if v.shape[0] != self.n_nodes:
                raise MeshError(f"point_data {k!r} has {v.shape[0]} rows, the mesh {self.n_nodes} nodes")
            pdata[k] = v
        is_msh = path.suffix.lower() == ".msh"
        if is_msh:
            # gmsh physical groups: one per region (cells in several regions keep the first),
            # one per wall tag (a facet in several tags is written once per tag).
            field_data, tag = {}, 1
            ctag = np.zeros(self.n_cells, dtype=np.int64)
            for name in sorted(self.regions):
                field_data[name] = np.array([tag, d])
                sel = self.regions[name]
                ctag[sel[ctag[sel] == 0]] = tag
                tag += 1
            if not self.regions or (ctag == 0).any():
                field_data.setdefault("domain", np.array([tag, d]))
                ctag[ctag == 0] = tag
                tag += 1
            blocks, phys = [(cell_type, self.cells)], [ctag]
            for name in sorted(self.facets):
                f = self.facets[name]
                if not len(f):
                    continue
                field_data[name] = np.array([tag, d - 1])
                blocks.append((facet_type, f))
                phys.append(np.full(len(f), tag, dtype=np.int64))
                tag += 1
            cdata = {"gmsh:physical": phys, "gmsh:geometrical": phys}
            if cell_data:
                raise MeshError("cell_data is not written to .msh files; use .vtu")
            mesh = meshio.Mesh(pts, blocks, point_data=pdata, cell_data=cdata, field_data=field_data)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                meshio.write(path, mesh, file_format="gmsh22", binary=True)
            return
        cdata = {}
        if self.regions:
            reg = np.zeros(self.n_cells, dtype=np.int64)
            for k, name in enumerate(sorted(self.regions), start=1):
                reg[self.regions[name]] = k
            cdata["region"] = [reg]
        for k, v in (cell_data or {}).items():
            v = np.asarray(v)
            if v.shape[0] != self.n_cells:
                raise MeshError(f"cell_data {k!r} has {v.shape[0]} rows, the mesh {self.n_cells} cells")
            cdata[k] = [v]
        mesh = meshio.Mesh(pts, [(cell_type, self.cells)], point_data=pdata, cell_data=cdata)
        meshio.write(path, mesh)


def _check_dims(lengths, counts):
    out = []
    for name, L in zip("xyz", lengths):
        if not (np.isfinite(L) and L > 0):
            raise MeshError(f"l{name} must be a length > 0 m, got {L!r}")
        out.append(float(L))
    for name, k in zip("xyz", counts):
        if int(k) != k or k < 1:
            raise MeshError(f"n{name} must be an integer >= 1, got {k!r}")
        out.append(int(k))
    return out
