"""Figures that show the set-up and the design, beside the paper's Figs. 10-14.

Each function takes plain objects (a :class:`~acoustics_casadi.fem.mesh.Mesh`, arrays, a
controller state space), draws into one figure (a ``fig`` passed in is cleared and reused) and
returns it; :func:`acoustics_casadi.presentation.style.save_figure` writes it (PNG at 200 dpi, PDF, SVG).

* :func:`geometry_figure`: the room with its walls, source regions, loudspeakers and microphones
  (2-D: the mesh and its outline; 3-D: three orthogonal views).
* :func:`mode_shapes_figure`: the nominal mode shapes, all of them by default (2-D: filled
  contour maps on the mesh with the nodal lines; 3-D: on the boundary facets).
* :func:`frequencies_figure`: nominal against truth-model natural frequencies, and their
  relative difference.
* :func:`controller_figure`: the Bode magnitude of an H∞ controller with ``1/|W_a|`` and the
  sensitivity of its loop with the truth model; :func:`controllers_figure` the same for every
  H∞ design of a run on one figure; :func:`loop_responses` computes the curves (these three
  live in :mod:`acoustics_casadi.presentation.figures_loop`).

Sign convention (as :mod:`acoustics_casadi.analysis.loops`): ``u = K y`` with ``y = G u + d``, so
the output sensitivity of the loop is ``S = (I - G K)^{-1}`` (``1/(1 - G K)`` for one loudspeaker
and one microphone).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.presentation.errors import PresentationError
from acoustics_casadi.presentation.figures_loop import (controller_figure, controllers_figure,
                                                        loop_responses)
from acoustics_casadi.presentation.style import (figure_style, fixed_margins as _fixed_margins,
                                                 reuse_figure as _figure)

__all__ = ["geometry_figure", "mode_shapes_figure", "frequencies_figure", "controller_figure",
           "controllers_figure",
           "loop_responses", "resolve_sources", "ROLE_COLORS"]

#: Colours of the transducers by role (the same in every figure).
ROLE_COLORS = {"primary": "#d62728", "control": "#1f77b4", "microphone": "#2ca02c"}
_WALL_COLORS = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")


def resolve_sources(mesh, sources) -> dict:
    """Where each source acts on ``mesh``: cell indices or a point.

    Parameters
    ----------
    mesh : Mesh
        The nominal mesh.
    sources : dict
        ``name -> {"role": "primary" | "control", and one of "cells", "box", "region", "point"}``
        (the ``[[sources]]`` of a model file: ``{s.name: {"role": s.role} | s.spec()}``).

    Returns
    -------
    dict
        ``name -> {"role", "cells"}`` (an int array) or ``name -> {"role", "point"}`` (an array).
    """
    out = {}
    for name, spec in dict(sources).items():
        role = spec.get("role", "primary")
        if "cells" in spec:
            out[name] = {"role": role, "cells": np.asarray(spec["cells"], dtype=np.int64)}
        elif "box" in spec:
            out[name] = {"role": role, "cells": mesh.cells_in_box(spec["box"])}
        elif "region" in spec:
            if spec["region"] not in mesh.regions:
                raise PresentationError(f"source {name!r}: the mesh has no region "
                                        f"{spec['region']!r} (it has {sorted(mesh.regions)})")
            out[name] = {"role": role, "cells": np.asarray(mesh.regions[spec["region"]])}
        elif "point" in spec:
            out[name] = {"role": role, "point": np.asarray(spec["point"], dtype=float)}
        else:
            raise PresentationError(f"source {name!r} needs one of cells, box, region, point")
    return out


def _wall_label(tag, walls):
    z = (walls or {}).get(tag)
    if z is None:
        return f"wall {tag!r}"
    z = complex(z[0], z[1]) if isinstance(z, (list, tuple)) else complex(z)
    zs = f"{z.real:.4g}" if z.imag == 0 else f"{z.real:.4g} {'+' if z.imag >= 0 else '−'} j{abs(z.imag):.4g}"
    return f"wall {tag!r}: z = {zs} Pa·s/m"


def geometry_figure(mesh, sources, sensors, walls=None, title: str = "", fig=None):
    """The room: mesh, outline, walls with an impedance, sources, loudspeakers and microphones.

    Parameters
    ----------
    mesh : Mesh
        The nominal mesh (2-D or 3-D).
    sources : dict
        See :func:`resolve_sources`.
    sensors : dict
        ``name -> position`` (m).
    walls : dict, optional
        ``tag -> z`` (normal impedance, Pa·s/m): these walls are drawn in colour and labelled.
    title : str
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Cleared and reused.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from acoustics_casadi.fem.mesh import Mesh
    >>> fig = geometry_figure(Mesh.rectangle(1.40, 1.17, 6, 5), {"primary": {"point": [0.0, 0.0]}},
    ...                       {"mic": [1.34, 1.11]}, title="the room")
    >>> len(fig.axes) >= 1, fig.get_suptitle()
    (True, 'the room')
    """
    src = resolve_sources(mesh, sources)
    sensors = {k: np.asarray(v, dtype=float) for k, v in dict(sensors).items()}
    with figure_style():
        if mesh.dim == 2:
            ext = np.ptp(mesh.points, axis=0)
            fig = _figure(fig, (8.0, min(8.0, 1.2 + 4.6 * ext[1] / ext[0])))
            ax = fig.add_subplot(1, 1, 1)
            _geometry_2d(ax, mesh, src, sensors, walls)
        else:
            fig = _figure(fig, (12.0, 4.6))
            views = (((0, 1), "top view (x–y)"), ((0, 2), "front view (x–z)"), ((1, 2), "side view (y–z)"))
            for k, (axes_idx, name) in enumerate(views):
                ax = fig.add_subplot(1, 3, k + 1)
                _geometry_projection(ax, mesh, src, sensors, walls, axes_idx, legend=(k == 2))
                ax.set_title(name)
        fig.suptitle(title or "Room, sources, loudspeakers and microphones")
        fig.tight_layout()
    return fig


def _role_label(name, role):
    return f"{name}: {'loudspeaker' if role == 'control' else 'primary source'}"


def _geometry_2d(ax, mesh, src, sensors, walls):
    from matplotlib.collections import LineCollection, PolyCollection  # optional: matplotlib, imported only where used
    from matplotlib.lines import Line2D  # optional: matplotlib, imported only where used
    from matplotlib.patches import Patch  # optional: matplotlib, imported only where used

    x, y = mesh.points[:, 0], mesh.points[:, 1]
    ax.triplot(x, y, mesh.cells, color="0.85", lw=0.3)
    bf = mesh.boundary_facets()
    ax.add_collection(LineCollection(mesh.points[bf], colors="k", linewidths=1.4))
    handles = [Line2D([], [], color="k", lw=1.4, label="rigid wall")]
    for k, tag in enumerate(sorted(t for t in (walls or {}) if t in mesh.facets)):
        col = _WALL_COLORS[k % len(_WALL_COLORS)]
        ax.add_collection(LineCollection(mesh.points[mesh.facets[tag]], colors=col, linewidths=4.0))
        handles.append(Line2D([], [], color=col, lw=4.0, label=_wall_label(tag, walls)))
    for name, s in src.items():
        col = ROLE_COLORS.get(s["role"], "0.5")
        if "cells" in s:
            ax.add_collection(PolyCollection(mesh.points[mesh.cells[s["cells"]]], facecolors=col,
                                             edgecolors=col, linewidths=0.3, alpha=0.75))
            handles.append(Patch(facecolor=col, alpha=0.75, label=_role_label(name, s["role"])))
        else:
            ax.plot(*s["point"][:2], marker="*", ms=14, color=col, ls="none")
            handles.append(Line2D([], [], marker="*", ms=12, color=col, ls="none",
                                  label=_role_label(name, s["role"])))
    if sensors:
        P = np.array(list(sensors.values()))
        ax.plot(P[:, 0], P[:, 1], marker="o", ms=7, mfc="white", mec=ROLE_COLORS["microphone"],
                mew=2, ls="none")
        for name, p in sensors.items():
            ax.annotate(name, p[:2], xytext=(7, -12), textcoords="offset points", fontsize=8,
                        color=ROLE_COLORS["microphone"],
                        bbox=dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none", alpha=0.8))
        handles.append(Line2D([], [], marker="o", ms=7, mfc="white", mec=ROLE_COLORS["microphone"],
                              mew=2, ls="none", label="microphone"))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(False)
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)


def _geometry_projection(ax, mesh, src, sensors, walls, axes_idx, legend):
    from matplotlib.collections import LineCollection  # optional: matplotlib, imported only where used
    from matplotlib.lines import Line2D  # optional: matplotlib, imported only where used

    i, j = axes_idx
    names = "xyz"
    bf = mesh.boundary_facets()
    edges = np.unique(np.sort(np.concatenate([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [0, 2]]]), axis=1), axis=0)
    P = mesh.points[:, [i, j]]
    ax.add_collection(LineCollection(P[edges], colors="0.75", linewidths=0.25))
    handles = [Line2D([], [], color="0.75", lw=1, label="boundary mesh")]
    for k, tag in enumerate(sorted(t for t in (walls or {}) if t in mesh.facets)):
        col = _WALL_COLORS[k % len(_WALL_COLORS)]
        f = mesh.facets[tag]
        e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [0, 2]]]), axis=1), axis=0)
        ax.add_collection(LineCollection(P[e], colors=col, linewidths=0.8))
        handles.append(Line2D([], [], color=col, lw=2, label=_wall_label(tag, walls)))
    cen = mesh.centroids
    for name, s in src.items():
        col = ROLE_COLORS.get(s["role"], "0.5")
        pts = cen[s["cells"]][:, [i, j]] if "cells" in s else s["point"][[i, j]][None, :]
        ax.plot(pts[:, 0], pts[:, 1], ls="none", marker="s" if "cells" in s else "*",
                ms=3 if "cells" in s else 12, color=col, alpha=0.8)
        handles.append(Line2D([], [], marker="s", ls="none", color=col, label=_role_label(name, s["role"])))
    if sensors:
        Q = np.array(list(sensors.values()))
        ax.plot(Q[:, i], Q[:, j], marker="o", ms=7, mfc="white", mec=ROLE_COLORS["microphone"],
                mew=2, ls="none")
        handles.append(Line2D([], [], marker="o", ms=7, mfc="white", mec=ROLE_COLORS["microphone"],
                              mew=2, ls="none", label="microphone"))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"{names[i]} (m)")
    ax.set_ylabel(f"{names[j]} (m)")
    ax.grid(False)
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)


def mode_shapes_figure(mesh, shapes, frequencies_hz, n: int | None = None, title: str = "", fig=None):
    """The first ``n`` mode shapes (default: every shape given), normalised to a peak of 1.

    Parameters
    ----------
    mesh : Mesh
        The mesh the shapes live on (their rows are its nodes).
    shapes : (n_nodes, m) array_like
        Mode shapes (e.g. :attr:`acoustics_casadi.modal.modes.ModeSet.shapes`, mass-normalised;
        only their form is shown).
    frequencies_hz : (m,) array_like
        Natural frequencies, Hz (panel titles).
    n : int, optional
        Number of modes shown (at most ``m``; default all ``m``: the nominal model's modes).
    title : str
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Cleared and reused.

    Returns
    -------
    matplotlib.figure.Figure
    """
    shapes = np.asarray(shapes, dtype=float)
    if shapes.ndim != 2 or shapes.shape[0] != mesh.n_nodes:
        raise PresentationError(f"shapes must be (n_nodes = {mesh.n_nodes}, m), got {shapes.shape}")
    f = np.asarray(frequencies_hz, dtype=float).ravel()
    n = min(shapes.shape[1] if n is None else int(n), shapes.shape[1], f.size)
    if n < 1:
        raise PresentationError("no mode shape to show")
    V = shapes[:, :n] / np.max(np.abs(shapes[:, :n]), axis=0)
    cols = min(3 if n <= 6 or n == 9 else 4, n)      # 7 or 8 modes: two rows of four
    rows = -(-n // cols)
    with figure_style():
        if mesh.dim == 2:
            fig, cs = _mode_panels_2d(fig, mesh, V, f, n, rows, cols)
        else:
            fig, cs = _mode_panels_3d(fig, mesh, V, f, n, rows, cols)
        default = ("Nominal mode shapes on the walls" if mesh.dim == 3
                   else "Nominal mode shapes (nodal lines black)")
        fig.suptitle(title or default)
        fig.tight_layout(rect=(0, 0, 0.9, 1))
        cax = fig.add_axes((0.915, 0.15, 0.015, 0.7))
        cb = fig.colorbar(cs, cax=cax, ticks=[-1, -0.5, 0, 0.5, 1])
        cb.set_label("potential φ / max|φ| (normalised)")
    return fig


def _mode_panels_2d(fig, mesh, V, f, n, rows, cols):
    """``(fig, contour set)``: the first ``n`` normalised shapes ``V`` of a 2-D mesh, filled
    contours with the nodal lines black."""
    levels = np.linspace(-1.0, 1.0, 21)
    ext = np.ptp(mesh.points, axis=0)
    w = 3.6
    fig = _figure(fig, (cols * w + 0.8, rows * w * ext[1] / ext[0] + 1.0))
    x, y = mesh.points[:, 0], mesh.points[:, 1]
    for k in range(n):
        ax = fig.add_subplot(rows, cols, k + 1)
        cs = ax.tricontourf(x, y, mesh.cells, V[:, k], levels=levels, cmap="RdBu_r")
        ax.tricontour(x, y, mesh.cells, V[:, k], levels=[0.0], colors="k", linewidths=0.6)
        _outline_2d(ax, mesh)
        ax.set_aspect("equal")
        ax.set_title(f"mode {k + 1}: {f[k]:.1f} Hz")
        # three ticks per axis (fewer artists to draw)
        ax.set_xticks(np.linspace(x.min(), x.max(), 3))
        ax.set_yticks(np.linspace(y.min(), y.max(), 3))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(False)
    return fig, cs


def _mode_panels_3d(fig, mesh, V, f, n, rows, cols):
    """``(fig, scalar mappable)``: the first ``n`` normalised shapes ``V`` of a 3-D mesh on its
    boundary facets."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # optional: matplotlib, imported only where used
    from matplotlib import colormaps  # optional: matplotlib, imported only where used
    from matplotlib.cm import ScalarMappable  # optional: matplotlib, imported only where used
    from matplotlib.colors import Normalize  # optional: matplotlib, imported only where used

    fig = _figure(fig, (cols * 4.0 + 0.8, rows * 3.6 + 0.8))
    bf = mesh.boundary_facets()
    tri = mesh.points[bf]
    norm, cmap = Normalize(-1.0, 1.0), colormaps["RdBu_r"]
    lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
    for k in range(n):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        # rasterized: thousands of facets stay a picture, not vectors, in PDF/SVG
        ax.add_collection3d(Poly3DCollection(tri, facecolors=cmap(norm(V[bf, k].mean(axis=1))),
                                             edgecolors="none", rasterized=True))
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.view_init(elev=25, azim=-60)
        ax.set_title(f"mode {k + 1}: {f[k]:.1f} Hz")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    return fig, ScalarMappable(norm=norm, cmap=cmap)


def _outline_2d(ax, mesh):
    from matplotlib.collections import LineCollection  # optional: matplotlib, imported only where used

    ax.add_collection(LineCollection(mesh.points[mesh.boundary_facets()], colors="k", linewidths=1.0))


def frequencies_figure(nominal_hz, truth_hz, title: str = "", fig=None):
    """Nominal (reduced FEM) against truth-model natural frequencies.

    Top: frequency against mode number for both models. Bottom: the relative difference
    ``(f_nominal - f_truth) / f_truth`` of the modes the nominal model keeps, in percent.

    Parameters
    ----------
    nominal_hz : (n,) array_like
        Natural frequencies of the nominal model, Hz.
    truth_hz : (m,) array_like
        Natural frequencies of the truth model, Hz.
    title : str
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Cleared and reused.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    The nominal modes against the truth's (here the same two, and a third only the truth has):

    >>> fig = frequencies_figure([121.4, 145.3], [121.4, 145.3, 189.4], title="modes")
    >>> len(fig.axes), fig.get_suptitle()
    (2, 'modes')
    """
    fn = np.asarray(nominal_hz, dtype=float).ravel()
    ft = np.asarray(truth_hz, dtype=float).ravel()
    k = min(fn.size, ft.size)
    with figure_style():
        fig = _figure(fig, (7.0, 5.6))
        ax1, ax2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
        ax1.plot(np.arange(1, ft.size + 1), ft, ls="none", marker="o", mfc="none", ms=5, color="0.3",
                 label=f"truth model ({ft.size} modes)")
        ax1.plot(np.arange(1, fn.size + 1), fn, ls="none", marker="x", ms=6, color="#1f77b4",
                 label=f"nominal model ({fn.size} modes)")
        ax1.axvspan(0.5, fn.size + 0.5, color="#1f77b4", alpha=0.08, lw=0)
        ax1.set_ylabel("natural frequency f (Hz)")
        ax1.legend(loc="upper left")
        rel = 100.0 * (fn[:k] - ft[:k]) / ft[:k]
        ax2.axhline(0.0, color="0.5", lw=0.8)
        ax2.plot(np.arange(1, k + 1), rel, marker="x", color="#1f77b4", lw=0.8)
        ax2.set_xlabel("mode number")
        ax2.set_ylabel("f_nom / f_truth − 1 (%)")
        ax2.set_xlim(0.5, max(ft.size, fn.size) + 0.5)
        fig.suptitle(title or "Natural frequencies: nominal against truth model")
        _fixed_margins(fig, 7.0, 5.6, top=0.55)
    return fig
