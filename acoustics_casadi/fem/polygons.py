"""Room outlines and element sizes: polygon checks, wall groups, the elements-per-wavelength rule.

The checks that come before any meshing (:mod:`acoustics_casadi.fem.geometry` meshes the outline
with gmsh once it has passed them).

Element size from the highest frequency of interest
---------------------------------------------------
When no element size ``h`` is given it is chosen from the highest frequency of interest
``f_max_hz`` by an elements-per-wavelength rule::

    h = c / (f_max_hz * elements_per_wavelength),   elements_per_wavelength = 10 by default.

Ten linear elements per wavelength is the usual rule of thumb for P1 acoustic finite elements; it
is a lower bound at high ``k L`` (the pollution error). For *eigenfrequencies* the relevant error
is the dispersion of the discrete wave: for P1 elements with the consistent mass matrix the 1-D
dispersion relation gives ``omega_h / omega = 1 + (k h)^2 / 24 + O((k h)^4)`` (the frequencies are
too high), i.e. about 1.6 % at ``f_max`` for 10 elements per wavelength and less, quadratically,
below it. :func:`check_resolution` warns with these numbers when a mesh is coarser than the rule.

Wall groups
-----------
Edge ``i`` of a polygon runs from vertex ``i`` to vertex ``i + 1`` (mod ``k``) in the order the
vertices are given; clockwise and counter-clockwise outlines are both accepted. ``wall_names``
is one name per edge (a name used for several edges groups them) or a dict ``{name: [edge
indices]}`` covering every edge exactly once; the default is ``"wall0" .. "wall{k-1}"``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np

from acoustics_casadi.core.checks import finite_array, positive, type_error
from acoustics_casadi.fem.errors import FEMError, SelfIntersectionError

__all__ = [
    "DEFAULT_ELEMENTS_PER_WAVELENGTH",
    "CoarseMeshWarning",
    "element_size",
    "check_resolution",
    "dispersion_error",
    "polygon_area",
    "validate_polygon",
    "wall_groups",
]

DEFAULT_ELEMENTS_PER_WAVELENGTH = 10
"""Default number of linear elements per wavelength at the highest frequency of interest."""

RESERVED_2D = ("walls",)
"""Wall names a 2-D outline may not use (added by the mesher)."""
RESERVED_3D = ("walls", "floor", "ceiling")
"""Wall names an extruded room may not use."""


class CoarseMeshWarning(UserWarning):
    """The mesh has fewer elements per wavelength than asked at the highest frequency."""


# --------------------------------------------------------------------------- element size rule
def _positive(value, name, unit):
    return positive(value, name, unit, error=FEMError)


def element_size(f_max_hz, c=343.0, elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH):
    """Element size (m) from the elements-per-wavelength rule ``h = c / (f_max * n_per_lambda)``.

    Parameters
    ----------
    f_max_hz : float
        Highest frequency of interest, Hz.
    c : float
        Speed of sound, m/s.
    elements_per_wavelength : float
        Linear elements per wavelength at ``f_max_hz`` (10: the usual P1 rule, see module doc).

    Examples
    --------
    Ten elements per wavelength ``c / f`` at 1 kHz in air at 340 m/s:

    >>> round(element_size(1000.0, c=340.0), 4)
    0.034
    """
    f = _positive(f_max_hz, "f_max_hz", "Hz")
    c = _positive(c, "c", "m/s")
    n = _positive(elements_per_wavelength, "elements_per_wavelength", "")
    return c / (f * n)


def dispersion_error(h, f_hz, c=343.0):
    """Estimated relative P1 eigenfrequency error ``(k h)^2 / 24`` at frequency ``f_hz``.

    From the 1-D dispersion relation of linear elements with consistent mass (see module doc);
    an estimate of the size of the error in 2-D and 3-D, not a bound.

    Parameters
    ----------
    h : float
        Element size, m.
    f_hz : float or array_like
        Frequency or frequencies, Hz (>= 0).
    c : float
        Speed of sound, m/s.

    Returns
    -------
    float or ndarray
        The relative error, shaped like ``f_hz``.
    """
    h = _positive(h, "h", "m")
    c = _positive(c, "c", "m/s")
    f = finite_array(f_hz, "f_hz", error=FEMError)
    if np.any(f < 0):
        raise FEMError(f"f_hz must be >= 0 Hz, got {f_hz!r}")
    kh = 2.0 * np.pi * f / c * h
    return kh**2 / 24.0


def check_resolution(mesh_h, f_max_hz, c=343.0,
                     elements_per_wavelength=DEFAULT_ELEMENTS_PER_WAVELENGTH, stacklevel=2):
    """Warn (:class:`CoarseMeshWarning`) when a mesh is too coarse for ``f_max_hz``.

    Parameters
    ----------
    mesh_h : float
        Element size of the mesh, m: the target edge length it was meshed with, or, for an
        existing mesh, its mean edge length.
    f_max_hz : float
        Highest frequency of interest (the highest retained mode), Hz.
    c : float
        Speed of sound, m/s.
    elements_per_wavelength : float
        Required linear elements per wavelength at ``f_max_hz``.
    stacklevel : int
        Passed to :func:`warnings.warn` (2: the caller of this function).

    Returns
    -------
    float
        The elements per wavelength the mesh has at ``f_max_hz`` (``c / (f_max_hz * mesh_h)``).
    """
    h = _positive(mesh_h, "mesh_h", "m")
    f = _positive(f_max_hz, "f_max_hz", "Hz")
    c = _positive(c, "c", "m/s")
    n_req = _positive(elements_per_wavelength, "elements_per_wavelength", "")
    have = c / (f * h)
    if have < n_req * (1.0 - 1e-9):
        h_req = c / (f * n_req)
        f_ok = c / (h * n_req)
        warnings.warn(
            f"mesh too coarse for {f:.4g} Hz: element size {h:.4g} m gives {have:.3g} elements "
            f"per wavelength (c = {c:.4g} m/s), {n_req:.3g} asked; estimated P1 frequency error "
            f"at {f:.4g} Hz {100 * dispersion_error(h, f, c):.2g} %. Mesh with h <= {h_req:.4g} m, "
            f"or keep modes below {f_ok:.4g} Hz.",
            CoarseMeshWarning, stacklevel=stacklevel)
    return have


def resolve_h(h, f_max_hz, c, elements_per_wavelength):
    """The element size: ``h`` (m, checked against ``f_max_hz`` when both are given) or the rule.

    Parameters
    ----------
    h : float or None
        Element size, m.
    f_max_hz : float or None
        Highest frequency of interest, Hz.
    c : float
        Speed of sound, m/s (checked even when unused).
    elements_per_wavelength : float
        Of the rule (checked even when unused).
    """
    _positive(c, "c", "m/s")
    _positive(elements_per_wavelength, "elements_per_wavelength", "")
    if h is None:
        if f_max_hz is None:
            raise FEMError("give the element size h (m) or the highest frequency of "
                           "interest f_max_hz (Hz) to choose it from")
        return element_size(f_max_hz, c, elements_per_wavelength)
    h = _positive(h, "h", "m")
    if f_max_hz is not None:
        check_resolution(h, f_max_hz, c, elements_per_wavelength, stacklevel=4)
    return h


# --------------------------------------------------------------------------- polygon validation
def polygon_area(vertices):
    """Signed shoelace area of a polygon, m^2 (> 0 for a counter-clockwise outline)."""
    v = finite_array(vertices, "vertices", ndim=2, error=FEMError)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def validate_polygon(vertices):
    """Check a polygon outline and return it as a float ``(k, 2)`` array (input order kept).

    Raises
    ------
    FEMError
        Wrong shape, NaN/inf, fewer than 3 vertices, repeated vertices, zero area.
    SelfIntersectionError
        Two edges cross, touch, or overlap; the message names them (edge ``i`` runs from vertex
        ``i`` to vertex ``i + 1``).
    """
    try:
        v = np.asarray(vertices)
    except (TypeError, ValueError) as exc:
        raise FEMError("polygon vertices must be a (k, 2) array of numbers (m)") from exc
    if v.dtype.kind not in "iuf":
        raise type_error(FEMError)(f"polygon vertices must be a (k, 2) array of numbers (m), "
                                        f"got dtype {v.dtype}")
    v = v.astype(float)
    if v.ndim != 2 or v.shape[1] != 2:
        raise FEMError(f"polygon vertices must be a (k, 2) array of x, y in m, got shape "
                       f"{v.shape}")
    k = v.shape[0]
    if k < 3:
        raise FEMError(f"a polygon needs at least 3 vertices, got {k}")
    bad = np.flatnonzero(~np.all(np.isfinite(v), axis=1))
    if bad.size:
        raise FEMError(f"polygon vertex {bad[0]} is not finite: {v[bad[0]].tolist()}")
    scale = float(np.max(np.ptp(v, axis=0)))
    tol = 1e-9 * scale
    d = np.linalg.norm(v[:, None, :] - v[None, :, :], axis=2)
    i, j = np.nonzero(np.triu(d <= tol, 1))
    if i.size:
        hint = (" (do not repeat the first vertex at the end: the outline closes itself)"
                if (i[0], j[0]) == (0, k - 1) else "")
        raise FEMError(f"polygon vertices {i[0]} and {j[0]} coincide at "
                       f"{v[i[0]].tolist()}{hint}")
    sv = np.linalg.svd(v - v.mean(axis=0), compute_uv=False)
    if not sv[1] > 1e-9 * sv[0]:
        raise FEMError(f"polygon has zero area ({polygon_area(v):.3g} m^2): its vertices "
                       f"are collinear")
    _check_simple(v, tol)
    area = polygon_area(v)
    if not abs(area) > 1e-9 * scale**2:  # pragma: no cover - a simple polygon has an area
        raise FEMError(f"polygon has zero area ({area:.3g} m^2)")
    return v


def _check_simple(v, tol):
    """Raise SelfIntersectionError if any two edges of the closed polygon meet improperly."""
    k = v.shape[0]
    p = v
    q = np.roll(v, -1, axis=0)
    e = q - p
    # adjacent edges i, i+1 share vertex i+1; they overlap when collinear and folding back
    e_next = np.roll(e, -1, axis=0)
    fold = (np.abs(_cross(e, e_next)) <= tol * (np.linalg.norm(e, axis=1)
                                                 + np.linalg.norm(e_next, axis=1))) \
        & (np.sum(e * e_next, axis=1) < 0)
    if np.any(fold):
        a = int(np.flatnonzero(fold)[0])
        b = (a + 1) % k
        raise SelfIntersectionError(
            f"polygon is self-intersecting: edge {a} (vertex {a} -> {b}) and edge {b} (vertex {b} "
            f"-> {(b + 1) % k}) overlap, the outline folds back on itself at vertex {b} "
            f"{p[b].tolist()}; remove that vertex or reorder the outline", (a, b))
    # non-adjacent pairs: closed-segment intersection test, vectorised over all pairs
    ia, ib = np.triu_indices(k, 2)
    keep = ~((ia == 0) & (ib == k - 1))
    ia, ib = ia[keep], ib[keep]
    if ia.size == 0:
        return
    p1, p2, p3, p4 = p[ia], q[ia], p[ib], q[ib]
    ea, eb = p2 - p1, p4 - p3
    la, lb = np.linalg.norm(ea, axis=1), np.linalg.norm(eb, axis=1)
    d1 = _cross(eb, p1 - p3) / lb  # signed distances of a's ends from line b
    d2 = _cross(eb, p2 - p3) / lb
    d3 = _cross(ea, p3 - p1) / la  # of b's ends from line a
    d4 = _cross(ea, p4 - p1) / la
    s1, s2, s3, s4 = (np.where(np.abs(x) <= tol, 0, np.sign(x)) for x in (d1, d2, d3, d4))
    proper = (s1 * s2 < 0) & (s3 * s4 < 0)

    def on_segment(a0, a1, pt):  # pt collinear with a0-a1: inside its bounding box?
        lo = np.minimum(a0, a1) - tol
        hi = np.maximum(a0, a1) + tol
        return np.all((pt >= lo) & (pt <= hi), axis=1)

    touch = ((s1 == 0) & on_segment(p3, p4, p1)) | ((s2 == 0) & on_segment(p3, p4, p2)) \
        | ((s3 == 0) & on_segment(p1, p2, p3)) | ((s4 == 0) & on_segment(p1, p2, p4))
    hit = np.flatnonzero(proper | touch)
    if hit.size:
        a, b = int(ia[hit[0]]), int(ib[hit[0]])
        how = "cross" if proper[hit[0]] else "touch"
        raise SelfIntersectionError(
            f"polygon is self-intersecting: edge {a} (vertex {a} -> {(a + 1) % k}, "
            f"{p[a].tolist()} -> {q[a].tolist()}) and edge {b} (vertex {b} -> {(b + 1) % k}, "
            f"{p[b].tolist()} -> {q[b].tolist()}) {how}; reorder the vertices so the outline "
            f"goes once around the room", (a, b))


def wall_groups(wall_names, k, reserved):
    """Normalise ``wall_names`` to an ordered dict name -> sorted int array of edge indices.

    Parameters
    ----------
    wall_names : list of str, dict {name: [edge indices]} or None
        One name per edge, or groups covering every edge once (see the module doc); None gives
        ``"wall0" .. "wall{k-1}"``.
    k : int
        Number of edges of the outline.
    reserved : tuple of str
        Names the caller adds itself (``RESERVED_2D`` or ``RESERVED_3D``).
    """
    if wall_names is None:
        return {f"wall{i}": np.array([i]) for i in range(k)}
    if isinstance(wall_names, Mapping):
        groups = {}
        owner = np.full(k, -1)
        for gi, (name, edges) in enumerate(wall_names.items()):
            idx = np.atleast_1d(np.asarray(edges))
            if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
                raise FEMError(f"wall group {name!r} must list integer edge indices "
                               f"0..{k - 1}, got {edges!r}")
            if np.any((idx < 0) | (idx >= k)):
                raise FEMError(f"wall group {name!r}: edge indices must be in 0..{k - 1} "
                               f"(edge i runs from vertex i to i+1), got {idx.tolist()}")
            dup = idx[owner[idx] >= 0]
            if dup.size or np.unique(idx).size != idx.size:
                e = int(dup[0]) if dup.size else int(idx[np.argmax(np.bincount(idx))])
                raise FEMError(f"edge {e} is in more than one wall group; give each edge "
                               f"exactly one name")
            owner[idx] = gi
            groups[str(name)] = np.sort(idx)
        missing = np.flatnonzero(owner < 0)
        if missing.size:
            raise FEMError(f"edges {missing.tolist()} have no wall name; every edge needs "
                           f"exactly one group")
    else:
        if isinstance(wall_names, str) or not isinstance(wall_names, Sequence):
            raise FEMError("wall_names must be one name per edge (a list of str) or a dict "
                           "{name: [edge indices]}")
        if len(wall_names) != k:
            raise FEMError(f"wall_names has {len(wall_names)} names for {k} edges: give one "
                           f"name per edge (edge i runs from vertex i to i+1)")
        names = [str(n) for n in wall_names]
        groups = {n: np.flatnonzero([m == n for m in names]) for n in dict.fromkeys(names)}
    clash = [n for n in groups if n in reserved or not n]
    if clash:
        raise FEMError(f"wall name {clash[0]!r} is reserved or empty (reserved: "
                       f"{', '.join(reserved)}); choose another name")
    return groups
