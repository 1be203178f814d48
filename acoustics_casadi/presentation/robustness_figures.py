"""Figures of a robustness study: performance versus perturbation, Monte Carlo, small gain."""

from __future__ import annotations

import numpy as np

__all__ = ["write_figures"]

_LABELS = {"temperature": "temperature (degC)", "damping": "modal damping factor",
           "dimensions": "room dimension factor", "position": "position offset radius (m)",
           "humidity": "relative humidity (%)"}


def _sweep_figure(plt, path, name, sweep, margins):
    v = np.asarray(sweep["values"], dtype=float)
    rows = sweep["metrics"]
    red = np.array([np.nan if r["reduction_db_at_mode1"] is None else r["reduction_db_at_mode1"]
                    for r in rows])
    inc = np.array([np.nan if r["max_increase_db"] is None else r["max_increase_db"] for r in rows])
    stable = np.array(sweep["stable"], dtype=bool)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(v, red, "o-", label="mode-1 reduction (dB)")
    ax.plot(v, inc, "s--", label="largest increase, any frequency (dB)")
    if np.any(~stable):
        ax.plot(v[~stable], np.zeros((~stable).sum()), "rx", ms=10, label="unstable")
    ax.axvline(sweep["nominal"], color="0.5", lw=0.8, label="design")
    ax.set_xlabel(_LABELS.get(name, name))
    ax.set_ylabel("dB")
    bound = " (margins bounded by the search range)" if margins["bounded_by_range"] else ""
    ax.set_title(f"{name}{bound}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(folder, res) -> list:
    """Write the PNG figures of ``res`` (:func:`compute_robustness`) into ``folder``; returns
    their file names."""
    import matplotlib  # optional: matplotlib, imported only where used

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # optional: matplotlib, imported only where used

    names = []
    for name, sweep in res["sweeps"].items():
        fn = f"sweep_{name}.png"
        _sweep_figure(plt, folder / fn, name, sweep, res["margins"][name])
        names.append(fn)
    _, results = res["_samples"]
    red = [r["reduction_db_at_mode1"] for r in results if r["stable"]]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    if red:
        ax.hist(red, bins=30)
    mc = res["monte_carlo"]
    ax.set_xlabel("mode-1 reduction (dB)")
    ax.set_ylabel("samples")
    ax.set_title(f"Monte Carlo: {mc['n']} samples, {mc['n_unstable']} unstable", fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / "monte_carlo.png", dpi=110)
    plt.close(fig)
    names.append("monte_carlo.png")
    sg = res["_small_gain"]
    if sg is None:                                   # not computed (a MIMO design)
        return names
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.semilogy(sg["f_hz"], sg["abs_delta"], label="|Delta| = |P_truth - P_nom|")
    ax.semilogy(sg["f_hz"], np.maximum(sg["abs_wa"], 1e-300), label="|W_a|")
    ax.semilogy(sg["f_hz"], sg["abs_delta_T"], label="|Delta T| (small gain: < 1)")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlabel("frequency (Hz)")
    ax.set_title("small-gain check (Eqs. 5-6)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(folder / "small_gain.png", dpi=110)
    plt.close(fig)
    names.append("small_gain.png")
    return names
