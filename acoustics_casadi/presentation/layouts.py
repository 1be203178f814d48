"""Reused figures: one Agg figure per kind of plot, its axes kept while the layout is the same.

Making axes, their ticks and a mode axis costs more than drawing the curves. The figures of a
run come in kinds (impulse, spectrum, pressure) whose figures share their layout: the same
x-limits and mode axis, only the curves, texts, legend and y-limits differ. :class:`Layouts`
keeps the last figure of each kind; asked for the same layout again, it empties the axes of
their curves, texts and legend and gives them back, else it lays out new axes.
"""

from __future__ import annotations

from acoustics_casadi.presentation.style import DPI, figure_style

__all__ = ["Layouts"]


def _new_figure(width: float, height: float):
    """A new Agg figure of the project's style (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # optional: matplotlib, imported only where used
    from matplotlib.figure import Figure  # optional: matplotlib, imported only where used

    with figure_style():
        fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _empty(ax):
    """``ax`` without its curves, texts and legend."""
    for artist in [*ax.lines, *ax.texts] + ([ax.legend_] if ax.legend_ is not None else []):
        artist.remove()


class Layouts:
    """The last figure of each kind, with its layout key (see the module docstring).

    Parameters
    ----------
    width : float
        Figure width, inches.
    margins : (float, float, float)
        Left, right and bottom margins, inches (the top one is given per layout).

    Examples
    --------
    >>> lay = Layouts(8.0, (0.95, 0.2, 0.55))
    >>> (ax,), fresh = lay.axes("spectrum", key=(1.0, 2.0))
    >>> _ = ax.plot([0, 1], [0, 1])
    >>> (again,), fresh_again = lay.axes("spectrum", key=(1.0, 2.0))
    >>> fresh, fresh_again, again is ax, len(again.lines)
    (True, False, True, 0)
    """

    def __init__(self, width: float, margins: tuple):
        self.width, self.margins = width, margins
        self._last = {}                              # kind -> (key, Figure, axes)

    def axes(self, kind: str, key, n: int = 1, height: float = 4.8, top: float = 0.95,
             right: float | None = None) -> tuple:
        """``(axes, fresh)``: ``n`` stacked axes sharing x; the last figure's of ``kind``,
        emptied, when its ``key`` is the same (``fresh`` False), else newly laid out on it.

        Parameters
        ----------
        kind : str
        key : hashable
            What the kept parts depend on (x-limits, mode axis); None: nothing kept but axes.
        n : int
            Panels.
        height, top : float
            Figure height and top margin, inches.
        right : float, optional
            A wider right margin, inches, for a legend beside the axes: the figure is widened by
            as much, so the axes keep their width (default: the margin of the layouts).
        """
        old_key, fig, axes = self._last.get(kind, (None, None, None))
        if fig is not None and old_key == key:
            for ax in axes:
                _empty(ax)
            return axes, False
        left, default_right, bottom = self.margins
        right = default_right if right is None else right
        width = self.width + right - default_right
        fig = fig if fig is not None else _new_figure(width, height)
        fig.clear()
        fig.set_size_inches(width, height)
        axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
        fig.subplots_adjust(left=left / width, right=1 - right / width,
                            bottom=bottom / height, top=1 - (top + 0.2 * (n > 1)) / height,
                            hspace=0.55)
        self._last[kind] = (key, fig, axes)
        return axes, True
