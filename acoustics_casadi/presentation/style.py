"""The look of every figure: symbols, units, dB references, colours, file formats, mode markers.

One place decides how a figure reads, so that every figure of a run (and of a paper made from it)
agrees:

* symbols as Unicode, which matplotlib's default font (DejaVu Sans) draws: ``α``, ``γ``, ``H∞``
  (:data:`ALPHA`, :data:`GAMMA`, :data:`HINF`); each design's label and colour come with its
  results (``ControllerResult.label`` / ``.color``, from its design kind's registration);
* units written out, with the reference of every dB value stated: :func:`energy_unit` (``J/m``
  in 2-D, per metre of depth; ``J`` in 3-D), :func:`spectrum_unit`, :func:`db_label`
  (``"E(t) (dB re 1 J/m)"``);
* one colour per controller, the same in every figure of a run (its ``color`` in the results);
* PNG at 200 dpi plus any of PDF and SVG (:func:`save_figure`, the ``formats`` list);
* mode frequencies as ticks on a secondary x-axis at the top, numbered in two staggered rows
  where the labels have room, so they never overlap each other or the curves (:func:`mode_axis`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ALPHA", "GAMMA", "HINF", "DPI", "FORMATS", "OPEN_COLOR", "energy_unit", "spectrum_unit", "db_label", "save_figure", "figure_bytes",
           "mode_axis", "figure_style", "pyplot", "reuse_figure", "fixed_margins"]

ALPHA = "α"
GAMMA = "γ"
HINF = "H∞"
DPI = 200
FORMATS = ("png", "pdf", "svg")
OPEN_COLOR = "black"

_RC = {
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "svg.fonttype": "none",       # text stays text in SVG
    "pdf.fonttype": 42,           # TrueType in PDF (editable, embeddable)
}


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend unless another backend was chosen already."""
    import matplotlib

    if "matplotlib.pyplot" not in __import__("sys").modules:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def figure_style():
    """A context manager with the project's rcParams (fonts, grid, 200 dpi, tight bounding box).

    Use as ``with figure_style(): fig = ...; save_figure(fig, ...)``.
    """
    import matplotlib

    return matplotlib.rc_context(_RC)


def energy_unit(dim: int) -> str:
    """Unit of the total acoustic energy: ``"J/m"`` in 2-D (per metre of depth), ``"J"`` in 3-D.

    Parameters
    ----------
    dim : int
        Spatial dimension of the room, 2 or 3.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return "J/m" if dim == 2 else "J"


def spectrum_unit(dim: int) -> str:
    """Unit of the energy spectrum ``Σ|G_e(j2πf)|²`` per unit source strength (1/s).

    ``|y_e|² = E`` is an energy (J/m or J) and the source strength has the unit 1/s, so the
    spectrum is in J·s²/m (2-D) or J·s² (3-D).

    Parameters
    ----------
    dim : int
        Spatial dimension of the room, 2 or 3.
    """
    return "J·s²/m" if dim == 2 else "J·s²"


def db_label(quantity: str, reference: str) -> str:
    """An axis label of a level with its dB reference stated: ``"E(t) (dB re 1 J/m)"``.

    Parameters
    ----------
    quantity : str
        What is plotted, e.g. ``"total acoustic energy E(t)"``.
    reference : str
        The reference value with its unit, e.g. ``"1 J/m"`` or ``"the open-room peak"``.
    """
    return f"{quantity} (dB re {reference})"


def _formats(formats) -> list:
    """``formats`` lower-cased without dots, checked against :data:`FORMATS`."""
    formats = [str(f).lower().lstrip(".") for f in formats]
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ValueError(f"unknown figure format(s) {bad}; use any of {list(FORMATS)}")
    return formats


def _savefig(fig, target, fmt, dpi, tight):
    """``fig.savefig`` in the project's style into ``target`` (a path or a binary file)."""
    import matplotlib

    extra = {"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}
    with figure_style(), matplotlib.rc_context({"savefig.bbox": "tight" if tight else "standard"}):
        fig.savefig(target, dpi=dpi, format=fmt, metadata=_metadata(fmt), **extra)


def save_figure(fig, stem, formats=("png",), dpi: int = DPI, close: bool = True,
                tight: bool = True) -> list:
    """Write ``fig`` as ``stem.png`` (at ``dpi``) and any other of ``formats``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : str or Path
        The file name without suffix (a suffix given is replaced).
    formats : sequence of str
        Any of ``"png"``, ``"pdf"``, ``"svg"`` (the ``[report] formats`` list of a model file).
    dpi : int
        Resolution of raster output, dots per inch (200 by default).
    close : bool
        Close the figure afterwards (free its memory; a pyplot figure only).
    tight : bool
        Crop to the drawn content (one more draw per file); ``False`` keeps the figure's own
        margins (a figure laid out with fixed margins).

    Returns
    -------
    list of Path
        The files written, in the order of ``formats``.
    """
    formats = _formats(formats)
    stem = Path(stem)
    if stem.suffix.lower().lstrip(".") in FORMATS:
        stem = stem.with_suffix("")
    paths = []
    for f in formats:
        p = stem.with_name(stem.name + "." + f)
        _savefig(fig, p, f, dpi, tight)
        paths.append(p)
    if close:
        pyplot().close(fig)
    return paths


def figure_bytes(fig, name: str, formats=("png",), dpi: int = DPI, tight: bool = True) -> dict:
    """The files :func:`save_figure` would write for ``fig``, in memory: file name -> bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    name : str
        The file name without suffix.
    formats, dpi, tight
        As in :func:`save_figure` (the figure is not closed).

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> files = figure_bytes(Figure(figsize=(2, 1)), "empty", ("png", "svg"))
    >>> list(files), files["empty.png"][:4]
    (['empty.png', 'empty.svg'], b'\\x89PNG')
    """
    import io

    out = {}
    for f in _formats(formats):
        buf = io.BytesIO()
        _savefig(fig, buf, f, dpi, tight)
        out[f"{name}.{f}"] = buf.getvalue()
    return out


def _metadata(fmt):
    # no creation dates: the same figure gives the same file
    if fmt == "png":
        return {"Software": None}
    if fmt == "pdf":
        return {"CreationDate": None, "ModDate": None, "Producer": None}
    if fmt == "svg":
        return {"Date": None}
    return None


def mode_axis(ax, freqs_hz, label: str = "mode", min_gap_pt: float = 11.0, first: int = 1,
              rows: int = 2, always=()):
    """Mark mode frequencies as ticks of a secondary x-axis at the top of ``ax``.

    Every mode inside the current x-limits gets a tick and, where there is room, its mode number.
    The labels take up to ``rows`` staggered rows: a label goes into the first row where it is
    at least ``min_gap_pt`` points from every label already there, so labels never overlap and
    crowded modes are still numbered (the other ticks stay unlabelled). The modes nearest the
    frequencies ``always`` (the band edges a figure marks) are placed first, so their numbers
    are never the ones left out. Set the x-limits and the layout before calling.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (frequency in Hz on its x-axis).
    freqs_hz : array_like
        Mode frequencies, Hz (ascending).
    label : str
        Label of the secondary axis.
    min_gap_pt : float
        Smallest distance between labels in one row, points (1/72 inch).
    first : int
        Number of the first mode in ``freqs_hz``.
    rows : int
        Rows of labels (1: one row).
    always : sequence of float
        Frequencies, Hz, whose nearest mode is labelled whatever its neighbours.

    Returns
    -------
    matplotlib.axes.Axes
        The secondary axis.

    Examples
    --------
    On a logarithmic axis from 5 Hz to 1 kHz, paper2d's truth modes 5, 6 and 7 (283.0, 290.6 and
    314.9 Hz) lie closer than a label is wide; the 7th, where the controlled band ends, keeps its
    number when asked:

    >>> from matplotlib.figure import Figure
    >>> ax = Figure(figsize=(8, 3), dpi=200).subplots()
    >>> ax.set_xscale("log")
    >>> _ = ax.set_xlim(5, 1000)
    >>> hz = [121.4, 145.3, 189.4, 242.9, 283.0, 290.6, 314.9, 364.3]
    >>> labels = lambda sec: [t.get_text().strip() for t in sec.xaxis.get_majorticklabels()]
    >>> labels(mode_axis(ax, hz, rows=1))
    ['1', '2', '3', '4', '5', '8']
    >>> labels(mode_axis(ax, hz, rows=1, always=[314.9, 364.3]))
    ['1', '2', '3', '4', '7', '8']
    """
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullFormatter

    f = np.asarray(freqs_hz, dtype=float).ravel()
    numbers = np.arange(first, first + f.size)
    lo, hi = sorted(ax.get_xlim())
    inside = (f >= lo) & (f <= hi)
    f, numbers = f[inside], numbers[inside]
    sec = ax.secondary_xaxis("top")
    # positions in points through the axes' own transform (linear or logarithmic x)
    y0 = ax.get_ylim()[0]
    x_pt = ax.transData.transform(np.column_stack([f, np.full_like(f, y0)]))[:, 0] * 72.0 / ax.figure.dpi
    row = np.full(f.size, -1)
    placed = [[] for _ in range(max(int(rows), 1))]     # label positions of each row, points
    first_ones = {int(np.argmin(np.abs(f - a))) for a in always} if f.size else set()
    for k in [*sorted(first_ones), *(k for k in range(f.size) if k not in first_ones)]:
        for r, xs in enumerate(placed):   # greedy over the (few) modes, not over data points
            if all(abs(x_pt[k] - x) >= min_gap_pt for x in xs):
                row[k] = r
                xs.append(x_pt[k])
                break
    keep = row >= 0
    # a second row is the label with an empty line under it: one line higher on a top axis
    texts = [str(n) + "\n" * int(r) for n, r in zip(numbers[keep], row[keep])]
    sec.xaxis.set_major_locator(FixedLocator(f[keep]))
    sec.xaxis.set_major_formatter(FixedFormatter(texts))
    sec.xaxis.set_minor_locator(FixedLocator(f[~keep]))
    sec.xaxis.set_minor_formatter(NullFormatter())
    sec.tick_params(axis="x", which="major", length=4, labelsize=7, pad=1)
    sec.tick_params(axis="x", which="minor", length=2.5)
    for t in sec.xaxis.get_majorticklabels():
        t.set_linespacing(1.0)
    sec.set_xlabel(label, fontsize=8, labelpad=2)
    return sec


def reuse_figure(fig, figsize):
    """``fig`` cleared and resized to ``figsize`` (inches), or a new pyplot figure if ``None``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or None
    figsize : (float, float)
        Width and height, inches.
    """
    if fig is None:
        return pyplot().figure(figsize=figsize)
    fig.clf()
    fig.set_size_inches(*figsize)
    return fig


def fixed_margins(fig, width, height, top, left=0.85, right=0.2, bottom=0.55):
    """Margins in inches (no layout engine: one draw per file instead of three).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    width, height : float
        The figure's size, inches.
    top, left, right, bottom : float
        Margins, inches.
    """
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, hspace=0.3)
