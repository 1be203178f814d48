"""Figures of a robustness study: performance versus perturbation, Monte Carlo, small gain.

In the look of every other figure (:mod:`acoustics_casadi.presentation.style`: its fonts, PNG at
200 dpi): each sweep's mode-1 reduction and largest increase against the perturbation, the Monte
Carlo histogram of the mode-1 reduction, and the small-gain check of Eqs. 5-6 in two panels with
one unit each (``|Δ|`` and ``|W_a|`` in the plant's units; ``|Δ T|``, dimensionless, against 1).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.presentation.style import figure_style, pyplot, save_figure

__all__ = ["write_figures"]

_LABELS = {"temperature": "temperature (°C)", "damping": "modal damping factor",
           "dimensions": "room dimension factor", "position": "position offset radius (m)",
           "humidity": "relative humidity (%)", "walls": "wall impedance factor",
           "leak": "leak time constant of the 0 Hz mode τ (s)"}
_SIZE = (7.5, 4.2)                 # inches: 1500 x 840 pixels at 200 dpi


def _sweep_figure(plt, path, name, sweep, margins):
    v = np.asarray([np.nan if x is None else x for x in sweep["values"]], dtype=float)
    if name == "leak":                      # the sealed room (inf) drawn one decade beyond the grid
        finite = v[np.isfinite(v)]
        v = np.where(np.isfinite(v), v, 10 * finite.max())
    rows = sweep["metrics"]
    red = np.array([np.nan if r["reduction_db_at_mode1"] is None else r["reduction_db_at_mode1"]
                    for r in rows])
    inc = np.array([np.nan if r["max_increase_db"] is None else r["max_increase_db"] for r in rows])
    stable = np.array(sweep["stable"], dtype=bool)
    fig, ax = plt.subplots(figsize=_SIZE)
    ax.plot(v, red, "o-", label="mode-1 reduction")
    ax.plot(v, inc, "s--", label="largest increase, any frequency")
    if np.any(~stable):
        ax.plot(v[~stable], np.zeros((~stable).sum()), "rx", ms=10, label="unstable with the truth")
    ax.axvline(sweep["nominal"], color="0.5", lw=0.8, label="design point")
    ax.set_xlabel(_LABELS.get(name, name))
    if name == "leak":
        ax.set_xscale("log")
        ax.annotate("sealed", (v[-1], 0), textcoords="offset points", xytext=(0, 8), ha="center")
    ax.set_ylabel("level change (dB)")
    bound = " (margins bounded by the search range)" if margins["bounded_by_range"] else ""
    ax.set_title(f"Robustness to {name}{bound}")
    ax.legend(loc="best")
    fig.tight_layout()
    save_figure(fig, path)


def _small_gain_figure(plt, path, sg):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(_SIZE[0], 6.0), sharex=True)
    a1.semilogy(sg["f_hz"], sg["abs_delta"], label="|Δ| = |P_truth − P_nominal|")
    a1.semilogy(sg["f_hz"], np.maximum(sg["abs_wa"], 1e-300), label="|W_a| (actuator weight)")
    a1.set_ylabel(f"|Δ|, |W_a| ({sg.get('unit', 'Pa·s')})")
    a1.set_title("Eq. 6: does W_a cover the model error Δ?")
    a1.legend(loc="best")
    a2.semilogy(sg["f_hz"], sg["abs_delta_T"], color="C2", label="|Δ T|")
    a2.axhline(1.0, color="k", lw=0.8, label="1 (the small-gain bound)")
    a2.set_ylabel("|Δ T| (dimensionless)")
    a2.set_xlabel("frequency f (Hz)")
    a2.set_title("Eq. 5: the small-gain condition |Δ T| < 1")
    a2.legend(loc="best")
    for ax in (a1, a2):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def write_figures(folder, res, results, small_gain=None) -> list:
    """Write the PNG figures of a robustness study into ``folder``; returns their file names.

    Parameters
    ----------
    folder : Path
    res : dict
        What ``robustness.json`` holds (``sweeps``, ``margins``, ``monte_carlo``).
    results : list of dict
        The Monte Carlo samples' loop metrics.
    small_gain : dict, optional
        ``f_hz`` and ``|Delta T|`` of the small-gain check (None: no figure).
    """
    plt = pyplot()
    names = []
    with figure_style():
        for name, sweep in res["sweeps"].items():
            fn = f"sweep_{name}.png"
            _sweep_figure(plt, folder / fn, name, sweep, res["margins"][name])
            names.append(fn)
        red = [r["reduction_db_at_mode1"] for r in results if r["stable"]]
        fig, ax = plt.subplots(figsize=_SIZE)
        if red:
            ax.hist(red, bins=30)
        mc = res["monte_carlo"]
        ax.set_xlabel("mode-1 reduction (dB)")
        ax.set_ylabel("samples")
        ax.set_title(f"Monte Carlo: {mc['n']} samples, {mc['n_unstable']} unstable")
        fig.tight_layout()
        save_figure(fig, folder / "monte_carlo.png")
        names.append("monte_carlo.png")
        if small_gain is not None:                       # None: not computed (a MIMO design)
            _small_gain_figure(plt, folder / "small_gain.png", small_gain)
            names.append("small_gain.png")
    return names
