"""Figures of a run after the paper's Figs. 10-14, in the look of :mod:`acoustics_casadi.presentation.style`.

* :meth:`FigureWriter.impulse`: ``E(t)`` after a unit impulse of the primary source, the open room
  and any number of controllers, in dB re the open room's peak (Fig. 10);
* :meth:`FigureWriter.spectrum`: energy spectra, the open room and one or several controllers
  (Figs. 11-14, and every α on one plot), dB re 1 J·s²/m (2-D) or J·s² (3-D);
* :meth:`FigureWriter.pressure`: the pressure spectrum at each microphone, one panel each, dB re
  1 (Pa·s)².

Symbols α, γ, H∞; the truth-model modes as ticks of a secondary axis at the top
(:func:`~acoustics_casadi.presentation.style.mode_axis`); a controller unstable with the truth model
appears as a note on the figure (``dropped``), never silently. Each curve is a
:class:`Curve` (label, data, colour: a controller's ``color`` in the results, the same in every
figure).

:class:`FigureWriter` draws each kind of figure on one reused matplotlib ``Figure`` with the Agg
canvas (no pyplot, fixed margins, no tight bounding box: one draw per file) and writes PNG at
200 dpi plus the other ``[report] formats``. While the layout stays the same (the x-limits, the
modes of the mode axis) the next figure of a kind keeps the axes of the last one, their ticks
and mode axis (what costs the most to make), and only its curves, texts, legend and y-limits
are new: the files are the same as drawn on new axes. :func:`impulse_figure`, :func:`spectrum_figure` and
:func:`pressure_figure` make one figure each through it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.analysis.spectra import LOG_SPAN
from acoustics_casadi.presentation.layouts import Layouts
from acoustics_casadi.presentation.style import (OPEN_COLOR, db_label, figure_style, mode_axis,
                                                 save_figure)

__all__ = ["band_lines", "Curve", "FigureWriter", "impulse_figure", "spectrum_figure",
           "pressure_figure"]

_WIDTH = 8.0
_LEFT, _RIGHT = 0.95, 0.2          # inches
_BOTTOM, _TOP = 0.55, 0.95         # inches (the top holds the mode axis, two rows, and the title)
_BESIDE = 2.45                     # inches: the right margin of the spectra, their legend and box


@dataclass(frozen=True)
class Curve:
    """One curve of a figure.

    Attributes
    ----------
    label : str
        Legend text (e.g. a controller's ``label``, "H∞, α = 0.5").
    data : ndarray
        The values (energy in J/m or J for :meth:`FigureWriter.impulse`; dB for the spectra,
        ``(n_mic, K)`` for :meth:`FigureWriter.pressure`).
    color : str
        Any matplotlib colour.
    """

    label: str
    data: np.ndarray
    color: str = "C0"


def _impulse_floor(ends_db) -> float:
    """The bottom of an impulse plot: where the slowest curve ends (rounded down to 10 dB), so
    that every curve crosses the whole axis; between −150 and −70 dB (the −60 dB line shown)."""
    ends = [e for e in ends_db if np.isfinite(e)]
    lowest_end = max(ends) if ends else -90.0
    return float(np.clip(10.0 * np.floor(lowest_end / 10.0), -150.0, -70.0))


def _note(ax, dropped, y=0.02):
    if dropped:
        ax.text(0.01, y, "\n".join(dropped), transform=ax.transAxes, ha="left", va="bottom",
                fontsize=8, color="#b00000",
                bbox=dict(facecolor="white", alpha=0.9, edgecolor="#b00000"))


def _beside(ax, box: str = ""):
    """The legend, and the metrics box under it, in the right margin (off the curves)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.015, 1.0), frameon=False, fontsize=8)
    _box_beside(ax, box)


def _box_beside(ax, box: str):
    if box:
        ax.text(1.02, 0.0, box, transform=ax.transAxes, ha="left", va="bottom", fontsize=8,
                bbox=dict(facecolor="white", alpha=0.85, edgecolor="0.8"))


def metrics_text(m) -> str:
    """The corner box of a spectrum: mode-1 reduction and the largest increases (dB, Hz).

    Parameters
    ----------
    m : BandMetrics, PrimaryResult, ControllerResult or None
        Its ``reduction_db_at_mode1``, ``max_increase_db_residual`` and, when not None,
        ``max_increase_db_any`` / ``max_increase_hz_any``.
    """
    if m is None or m.reduction_db_at_mode1 is None:
        return ""
    res = m.max_increase_db_residual
    lines = [f"mode 1: {m.reduction_db_at_mode1:.1f} dB less",
             "residual band: " + ("empty" if res is None else f"max {res:+.2f} dB")]
    if m.max_increase_db_any is not None:
        lines.append(f"anywhere: max {m.max_increase_db_any:+.2f} dB at "
                     f"{m.max_increase_hz_any:.0f} Hz")
    return "\n".join(lines)


def band_lines(truth_hz, n_controlled: int) -> list:
    """The band edges marked in the spectra, ``[(f_n, label), (f_{n+1}, label)]`` (Hz).

    Parameters
    ----------
    truth_hz : array_like
        Truth-model natural frequencies, Hz, ascending.
    n_controlled : int
        ``n``, the nominal model's mode count: the controlled band ends at truth mode ``n``,
        the residual band starts at truth mode ``n + 1`` (a line only for a mode the truth has).
    """
    fr, n = np.asarray(truth_hz, dtype=float).ravel(), int(n_controlled)
    out = []
    if 1 <= n <= fr.size:
        out.append((float(fr[n - 1]), f"controlled band ends (mode {n})"))
    if n < fr.size:
        out.append((float(fr[n]), f"residual band starts (mode {n + 1})"))
    return out


def _log_xlim(f) -> tuple:
    """The x-limits of a spectrum on ``f`` (Hz): from ``f_max / LOG_SPAN`` (or the first
    ``f > 0``) to ``f_max``."""
    return float(max(f[f > 0][0], f[-1] / LOG_SPAN)), float(f[-1])


def _drawn(f, first: bool) -> slice:
    """The samples of a spectrum's curves that are drawn, as on new axes: matplotlib draws of a
    long sorted line (over 1000 points) plotted on linear axes only the part inside the
    x-limits and one point beyond each end (Line2D's "subslice"). The first panel of a new
    layout is linear when its curves are plotted (the next ones share its logarithmic x-axis);
    on kept axes, logarithmic already, the same points are given here."""
    if not first or len(f) <= 1000:
        return slice(None)
    lo, hi = _log_xlim(f)
    return slice(max(int(f.searchsorted(lo, "left")) - 1, 0), int(f.searchsorted(hi, "right")) + 1)


def _spectrum_key(f, truth_hz, f_lines=()) -> tuple:
    """What a spectrum's kept axes depend on: its x-limits, the modes of its mode axis and the
    band edges whose modes it always labels."""
    modes = None if truth_hz is None else tuple(np.asarray(truth_hz, dtype=float).ravel())
    return _log_xlim(f), modes, tuple(_line_hz(fm) for fm in f_lines)


def _line_hz(fm) -> float:
    return float(fm[0] if isinstance(fm, tuple) else fm)


class FigureWriter:
    """Writes the figures of a run on reused Agg figures, one per kind (see the module docstring).

    Parameters
    ----------
    formats : sequence of str
        ``[report] formats``: ``"png"`` plus any of ``"pdf"``, ``"svg"``.
    """

    def __init__(self, formats=("png",)):
        self.formats = tuple(formats)
        self._layouts = Layouts(_WIDTH, (_LEFT, _RIGHT, _BOTTOM))

    def _axes(self, kind, key, n: int = 1, height: float = 4.8, top: float = _TOP,
              right: float | None = None):
        return self._layouts.axes(kind, key, n, height, top, right)

    def _save(self, fig, stem) -> list:
        return save_figure(fig, stem, self.formats, close=False, tight=False)

    def impulse(self, stem, t, curves, title: str = "", unit: str = "J", dropped=()) -> list:
        """``E(t)`` in dB re the first curve's peak (the open room); returns the files written.

        Parameters
        ----------
        stem : str or Path
            File name without suffix.
        t : (k,) array_like
            Time, s.
        curves : list of Curve
            Energies (``unit``); the first is the reference (0 dB at its peak).
        title : str
        unit : str
            ``J`` (3-D) or ``J/m`` (2-D).
        dropped : list of str
            Notes on controllers left out (unstable with the truth model).
        """
        with figure_style():
            (ax,), _ = self._axes("impulse", None, top=0.4)   # no mode axis: the title above
            t = np.asarray(t)
            peak = float(np.max(curves[0].data))
            ends = []
            for k, c in enumerate(curves):
                db = 10 * np.log10(np.maximum(np.asarray(c.data) / peak, 1e-30))
                ax.plot(t, db, lw=1.4 if k == 0 else 1.1, color=c.color, label=c.label)
                ends.append(float(db[-1]))
            ax.axhline(-60, color="0.5", ls=":", lw=1)
            ax.text(t[0] + 0.01 * (t[-1] - t[0]), -58.5, "−60 dB", ha="left", va="bottom",
                    fontsize=8, color="0.35")
            ax.set_xlim(t[0], t[-1])
            ax.set_ylim(_impulse_floor(ends), 5)
            ax.set_xlabel("time t (s)")
            ax.set_ylabel(db_label("total acoustic energy E(t)",
                                   f"the open-room peak, {peak:.3g} {unit}"))
            ax.set_title(title or "Energy after a unit impulse of the primary source", y=1.0,
                         pad=6)
            ax.legend(loc="upper right")
            _note(ax, list(dropped))
            return self._save(ax.figure, stem)

    def _spectrum_axes(self, ax, f, curves, truth_hz, span, f_lines, fresh=True, first=True):
        drawn = _drawn(f, first)
        for k, c in enumerate(curves):
            ax.plot(f[drawn], np.asarray(c.data)[drawn], color=c.color, lw=1.0 if k else 1.1,
                    label=c.label)
        seen = f >= f[-1] / LOG_SPAN
        data = np.concatenate([np.atleast_2d(c.data)[:, seen].ravel() for c in curves])
        data = data[np.isfinite(data) & (data > -250)]
        hi, lo = float(np.max(data)), float(np.min(data))
        for k, fm in enumerate(f_lines):             # band edges: dashed, then dash-dotted
            fm, label = fm if isinstance(fm, tuple) else (fm, None)
            ax.axvline(fm, color="0.55", ls=("--", "-.")[k % 2], lw=0.7, label=label)
        if fresh:                                    # else kept: the layout's _spectrum_key
            # logarithmic in frequency, from f_max / 200: the 0 Hz mode's region below mode 1
            # and the modes above it both in view
            ax.set_xscale("log")
            ax.set_xlim(*_log_xlim(f))
            ax.xaxis.set_major_formatter(lambda x, pos: f"{x:g}")   # 10, 100, 1000 (Hz)
        ax.set_ylim(max(lo, hi - span) - 2, hi + 4)
        if fresh and truth_hz is not None and len(truth_hz):    # the band edges' numbers first
            mode_axis(ax, truth_hz, label="truth-model mode number",
                      always=[_line_hz(fm) for fm in f_lines])

    def spectrum(self, stem, f, curves, title: str = "", unit: str = "J·s²/m", truth_hz=None,
                 box: str = "", dropped=(), f_lines=()) -> list:
        """Energy spectra (dB re 1 ``unit``); returns the files written.

        Parameters
        ----------
        stem : str or Path
        f : (K,) array_like
            Frequency, Hz.
        curves : list of Curve
            Levels in dB; the open room first.
        title : str
        unit : str
            Unit of the spectrum (``style.spectrum_unit``).
        truth_hz : array_like, optional
            Truth-model natural frequencies, Hz (ticks at the top).
        box : str
            Text in the lower right corner (:func:`metrics_text`).
        dropped : list of str
            Notes on controllers left out.
        f_lines : sequence of float or of (float, str)
            Frequencies marked by thin dashed lines, Hz, with their legend entries (the band
            edges of :func:`band_lines`: truth modes ``n`` and ``n + 1``).
        """
        with figure_style():
            f = np.asarray(f)
            (ax,), fresh = self._axes("spectrum", _spectrum_key(f, truth_hz, f_lines),
                                      right=_BESIDE)
            self._spectrum_axes(ax, f, curves, truth_hz, 70, f_lines, fresh)
            ax.set_xlabel("frequency f (Hz)")
            ax.set_ylabel(db_label("energy spectrum Σ|G_e(j2πf)|²", f"1 {unit}"))
            ax.set_title(title or "Energy spectrum", y=1.0, pad=32)
            _beside(ax, box)
            _note(ax, list(dropped))
            return self._save(ax.figure, stem)

    def pressure(self, stem, f, curves, sensors, title: str = "", truth_hz=None, boxes=None,
                 dropped=(), f_lines=()) -> list:
        """Pressure spectra at the microphones, one panel each; returns the files written.

        Parameters
        ----------
        stem : str or Path
        f : (K,) array_like
            Frequency, Hz.
        curves : list of Curve
            ``(n_mic, K)`` levels in dB re 1 (Pa·s)²; the open room first.
        sensors : list of str
            Microphone names (panel titles).
        title : str
        truth_hz : array_like, optional
        boxes : dict, optional
            microphone -> corner text.
        dropped : list of str
        f_lines : sequence of float or of (float, str)
            As in :meth:`spectrum` (the legend is in the first panel).
        """
        n = len(sensors)
        with figure_style():
            f = np.asarray(f)
            axes, fresh = self._axes("pressure", (n, _spectrum_key(f, truth_hz, f_lines)), n,
                                     1.6 + 2.6 * n, right=_BESIDE)
            for k, (ax, mic) in enumerate(zip(axes, sensors)):
                rows = [Curve(c.label, np.atleast_2d(c.data)[k], c.color) for c in curves]
                self._spectrum_axes(ax, f, rows, truth_hz if k == 0 else None, 80, f_lines,
                                    fresh, first=k == 0)
                ax.set_ylabel(db_label("|p/q|²", "1 (Pa·s)²"))
                ax.set_title(f"microphone {mic}", y=1.0, pad=32 if k == 0 else 4)
                if k == 0:
                    _beside(ax, (boxes or {}).get(mic, ""))
                    _note(ax, list(dropped))
                else:                                # the legend once, each panel's own box
                    _box_beside(ax, (boxes or {}).get(mic, ""))
            axes[-1].set_xlabel("frequency f (Hz)")
            ax.figure.suptitle(title or "Pressure spectra at the microphones", fontsize=10)
            return self._save(ax.figure, stem)


def impulse_figure(path, t, energies: dict, title: str = "", ref: str = "open", unit: str = "J",
                   formats=("png",)) -> list:
    """Total acoustic energy after a unit impulse, dB re the peak of ``energies[ref]``.

    Parameters
    ----------
    path : str or Path
        File to write (the suffix is replaced by each of ``formats``).
    t : (k,) array_like
        Time, s.
    energies : dict
        label -> (k,) energy (``unit``).
    title : str
    ref : str
        The curve whose peak is 0 dB (drawn first, in black).
    unit : str
        ``J`` (3-D) or ``J/m`` (2-D), on the axis.
    formats : sequence of str
        ``png`` plus any of ``pdf``, ``svg``.
    """
    first = [ref] if ref in energies else list(energies)[:1]
    curves = [Curve(n, energies[n], OPEN_COLOR if n == ref else "C0") for n in first]
    curves += [Curve(n, e, f"C{k}") for k, (n, e) in enumerate(energies.items()) if n not in first]
    return FigureWriter(formats).impulse(path, t, curves, title, unit)


def spectrum_figure(path, f, open_db, closed_db, label: str, title: str = "", truth_hz=None,
                    metrics=None, unit: str = "J·s²/m", formats=("png",)) -> list:
    """Energy spectrum with and without one controller (dB vs Hz).

    Parameters
    ----------
    path : str or Path
        File to write (the suffix is replaced by each of ``formats``).
    f : (k,) array_like
        Frequency, Hz.
    open_db, closed_db : (k,) array_like
        Levels, dB re 1 ``unit``.
    label : str
        Legend entry of the controlled curve.
    title : str
    truth_hz : array_like, optional
        Truth-model natural frequencies (ticks on the top axis), Hz.
    metrics : BandMetrics, optional
        For the corner box (:func:`metrics_text`).
    unit : str
    formats : sequence of str
    """
    curves = [Curve("open room", open_db, OPEN_COLOR), Curve(label, closed_db, "C3")]
    return FigureWriter(formats).spectrum(path, f, curves, title, unit, truth_hz,
                                          metrics_text(metrics))


def pressure_figure(path, f, open_db, closed_db, sensors, label: str, title: str = "",
                    truth_hz=None, metrics=None, formats=("png",)) -> list:
    """Pressure spectra at the microphones with and without control, one panel per microphone.

    Parameters
    ----------
    path : str or Path
        File to write (the suffix is replaced by each of ``formats``).
    f : (k,) array_like
        Frequency, Hz.
    open_db, closed_db : (n_mic, k) array_like
        ``|G_{p_mic, primary}|^2`` in dB re 1 (Pa s)^2, open and closed.
    sensors : list of str
        Microphone names (panel titles).
    label : str
        Legend entry of the controlled curves.
    title : str
    truth_hz : array_like, optional
    metrics : dict, optional
        microphone -> :class:`~acoustics_casadi.persistence.bands.BandMetrics` for
        :func:`metrics_text`.
    formats : sequence of str
    """
    curves = [Curve("open room", open_db, OPEN_COLOR), Curve(label, closed_db, "C3")]
    boxes = {m: metrics_text(v) for m, v in (metrics or {}).items()}
    return FigureWriter(formats).pressure(path, f, curves, sensors, title, truth_hz, boxes)
