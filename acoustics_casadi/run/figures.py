"""Figures of a run as PNG (matplotlib, Agg backend), after the paper's Figs. 10-14.

* :func:`impulse_figure`: ``E(t)`` after a unit impulse of the primary source, open room and each
  controller, in dB re the open room's peak (Fig. 10).
* :func:`spectrum_figure`: the energy spectrum with and without one controller, dB vs Hz, with the
  7th and 8th truth-mode frequencies marked (Figs. 11-14).
* :func:`pressure_figure`: the pressure spectrum at each microphone with and without one
  controller, one panel per microphone.

:class:`FigureWriter` draws them all on one reused matplotlib ``Figure`` with the Agg canvas
(no pyplot, no layout engine: fixed margins), which is what a run uses; the functions above make
one figure each through it. matplotlib is imported when the first figure is drawn.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FigureWriter", "impulse_figure", "spectrum_figure", "pressure_figure"]

_DPI = 110
_MARGINS = dict(left=0.11, right=0.975, bottom=0.11, top=0.92)


class FigureWriter:
    """Writes PNG figures on one reused Agg figure (see the module docstring)."""

    def __init__(self):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(8, 4.8), dpi=_DPI)
        FigureCanvasAgg(self.fig)

    def _axes(self, n: int = 1, height: float = 4.8):
        self.fig.clear()
        self.fig.set_size_inches(8, height)
        axes = self.fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
        top = (0.8 if n > 1 else 0.38) / height   # inches kept free for the titles
        self.fig.subplots_adjust(**(_MARGINS | dict(bottom=0.55 / height, top=1 - top, hspace=0.4)))
        return axes

    def _save(self, path):
        self.fig.savefig(path, dpi=_DPI)

    def impulse(self, path, t, energies: dict, title: str = "", ref: str = "open", unit: str = "J"):
        """See :func:`impulse_figure`."""
        (ax,) = self._axes()
        _draw_impulse(ax, t, energies, title, ref, unit)
        self._save(path)

    def spectrum(self, path, f, open_db, closed_db, label: str, title: str = "",
                 f_mode7: float | None = None, f_mode8: float | None = None, metrics=None):
        """See :func:`spectrum_figure`."""
        (ax,) = self._axes()
        _draw_spectrum(ax, f, open_db, closed_db, label, title, f_mode7, f_mode8, metrics)
        self._save(path)

    def pressure(self, path, f, open_db, closed_db, sensors, label: str, title: str = "",
                 f_mode7: float | None = None, f_mode8: float | None = None, metrics=None):
        """See :func:`pressure_figure`."""
        n = len(sensors)
        axes = self._axes(n, 2.2 + 2.6 * n)
        _draw_pressure(self.fig, axes, f, open_db, closed_db, sensors, label, title, f_mode7,
                       f_mode8, metrics)
        self._save(path)


def _mode_lines(ax, f_mode7, f_mode8, hi):
    for fm, txt in ((f_mode7, "7th mode"), (f_mode8, "8th mode")):
        if fm is not None:
            ax.axvline(fm, color="0.5", ls="--", lw=0.8)
            ax.text(fm, hi + 2, txt, rotation=90, va="top", ha="right", fontsize=8, color="0.35")


def _metrics_box(ax, m, fontsize, y):
    if m and m.get("reduction_db_at_mode1") is not None:
        ax.text(0.99, y, f"mode 1: {m['reduction_db_at_mode1']:.1f} dB less\n"
                         f"above mode 8: max {m['max_increase_db_above_mode8']:+.2f} dB",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=fontsize,
                bbox=dict(facecolor="white", alpha=0.8, edgecolor="0.8"))


def _draw_impulse(ax, t, energies, title, ref, unit):
    t = np.asarray(t)
    peak = (float(np.max(energies[ref])) if ref in energies
            else max(float(np.max(e)) for e in energies.values()))
    for k, (label, e) in enumerate(energies.items()):
        db = 10 * np.log10(np.maximum(np.asarray(e) / peak, 1e-30))
        ax.plot(t, db, lw=1.4 if label == ref else 1.1, color="k" if label == ref else f"C{k}",
                label=label)
    ax.axhline(-60, color="0.5", ls=":", lw=1)
    ax.text(t[-1], -59, "-60 dB", ha="right", va="bottom", fontsize=8, color="0.4")
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(-90, 5)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"total acoustic energy E(t) (dB re open-room peak {peak:.3g} {unit})")
    ax.set_title(title or "Energy after a unit impulse of the primary source", fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)


def _draw_spectrum(ax, f, open_db, closed_db, label, title, f_mode7, f_mode8, metrics):
    ax.plot(f, open_db, color="k", lw=1.0, label="without control")
    ax.plot(f, closed_db, color="C3", lw=1.0, label=label)
    lo = min(np.min(open_db), np.min(closed_db))
    hi = max(np.max(open_db), np.max(closed_db))
    _mode_lines(ax, f_mode7, f_mode8, hi)
    _metrics_box(ax, metrics, 9, 0.02)
    ax.set_xlim(f[0], f[-1])
    ax.set_ylim(max(lo, hi - 70) - 2, hi + 4)
    ax.set_xlabel("frequency f (Hz)")
    ax.set_ylabel("energy spectrum |G_e(j2πf)|² (dB re 1 SI unit)")
    ax.set_title(title or f"Energy spectrum with and without control ({label})", fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)


def _draw_pressure(fig, axes, f, open_db, closed_db, sensors, label, title, f_mode7, f_mode8,
                   metrics):
    open_db, closed_db = np.atleast_2d(open_db), np.atleast_2d(closed_db)
    for k, (ax, mic) in enumerate(zip(axes, sensors)):
        ax.plot(f, open_db[k], color="k", lw=1.0, label="without control")
        ax.plot(f, closed_db[k], color="C3", lw=1.0, label=label)
        lo = min(np.min(open_db[k]), np.min(closed_db[k]))
        hi = max(np.max(open_db[k]), np.max(closed_db[k]))
        _mode_lines(ax, f_mode7, f_mode8, hi)
        _metrics_box(ax, (metrics or {}).get(mic), 8, 0.03)
        ax.set_ylim(max(lo, hi - 80) - 2, hi + 4)
        ax.set_ylabel("|p/q|² (dB re 1 (Pa s)²)")
        ax.set_title(f"microphone {mic}", fontsize=10)
        ax.grid(True, alpha=0.3)
        if k == 0:
            ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlim(f[0], f[-1])
    axes[-1].set_xlabel("frequency f (Hz)")
    fig.suptitle(title or f"Pressure spectra at the microphones ({label})", fontsize=11)


def impulse_figure(path, t, energies: dict, title: str = "", ref: str = "open", unit: str = "J"):
    """Total acoustic energy after a unit impulse, dB re the peak of ``energies[ref]``.

    Parameters
    ----------
    path : str or Path
        PNG file to write.
    t : (k,) array_like
        Time, s.
    energies : dict
        label -> (k,) energy (``unit``).
    title : str
    ref : str
        The curve whose peak is 0 dB.
    unit : str
        ``J`` (3-D) or ``J/m`` (2-D), on the axis.
    """
    FigureWriter().impulse(path, t, energies, title, ref, unit)


def spectrum_figure(path, f, open_db, closed_db, label: str, title: str = "",
                    f_mode7: float | None = None, f_mode8: float | None = None, metrics=None):
    """Energy spectrum with and without control (dB vs Hz).

    Parameters
    ----------
    path : str or Path
        PNG file to write.
    f : (k,) array_like
        Frequency, Hz.
    open_db, closed_db : (k,) array_like
        Levels, dB.
    label : str
        Legend entry of the controlled curve.
    title : str
    f_mode7, f_mode8 : float, optional
        Truth-mode frequencies marked by dashed lines (end of the nominal band, start of the
        residual modes), Hz.
    metrics : mapping, optional
        ``reduction_db_at_mode1`` and ``max_increase_db_above_mode8`` printed in the corner.
    """
    FigureWriter().spectrum(path, f, open_db, closed_db, label, title, f_mode7, f_mode8, metrics)


def pressure_figure(path, f, open_db, closed_db, sensors, label: str, title: str = "",
                    f_mode7: float | None = None, f_mode8: float | None = None, metrics=None):
    """Pressure spectra at the microphones with and without control, one panel per microphone.

    Parameters
    ----------
    path : str or Path
        PNG file to write.
    f : (k,) array_like
        Frequency, Hz.
    open_db, closed_db : (n_mic, k) array_like
        ``|G_{p_mic, primary}|^2`` in dB re 1 (Pa s)^2, open and closed.
    sensors : list of str
        Microphone names (panel titles).
    label : str
        Legend entry of the controlled curves.
    title : str
    f_mode7, f_mode8 : float, optional
        As in :func:`spectrum_figure`.
    metrics : mapping, optional
        microphone -> mapping with ``reduction_db_at_mode1`` and ``max_increase_db_above_mode8``.
    """
    FigureWriter().pressure(path, f, open_db, closed_db, sensors, label, title, f_mode7, f_mode8,
                            metrics)
