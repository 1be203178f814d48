"""Figures of the controllers and their loops: ``|K|`` against ``1/|W_a|`` and the sensitivity.

* :func:`loop_responses`: the frequency responses a figure needs (``|K|``, ``1/|W_a|``, ``|S|``,
  ``|G|``) of a controller closed with the truth model;
* :func:`controller_figure`: one H∞ controller; :func:`controllers_figure`: every H∞ design of a
  run on one figure, one colour each.

Sign convention (as :mod:`acoustics_casadi.analysis.loops`): ``u = K y`` with ``y = G u + d``, so
the output sensitivity of the loop is ``S = (I - G K)^{-1}``.
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.analysis.loops import controller_matrices
from acoustics_casadi.analysis.spectra import transfer_response
from acoustics_casadi.presentation.errors import PresentationError
from acoustics_casadi.presentation.style import (ALPHA, HINF, db_label, figure_style,
                                                 fixed_margins as _fixed_margins, mode_axis,
                                                 reuse_figure as _figure)

__all__ = ["loop_responses", "controller_figure", "controllers_figure"]

#: figure size, inches; the legends sit in the right margin, off the curves
_WIDTH, _HEIGHT, _RIGHT = 9.6, 6.0, 2.3


def _sigma_max(G):
    """Largest singular value of every ``(p, m)`` slice of a ``(p, m, K)`` response."""
    if G.shape[0] == 1 and G.shape[1] == 1:
        return np.abs(G[0, 0])
    return np.linalg.svd(np.moveaxis(G, -1, 0), compute_uv=False)[:, 0]


def loop_responses(truth, controller, W_a, f_hz, plant=None) -> dict:
    """Frequency responses for :func:`controller_figure`.

    Parameters
    ----------
    truth : Plant or None
        The truth plant (``G`` from its controls to its sensors); None when ``plant`` is given.
    controller : control.StateSpace or tuple
        ``K`` with ``u = K y`` (input: the sensors, output: the controls), or its matrices
        ``(A, B, C, D)``.
    W_a : control.StateSpace or tuple
        The actuator weight (SISO, on every control channel), or its matrices.
    f_hz : (k,) array_like
        Frequencies, Hz (> 0).
    plant : (n_y, n_u, k) complex ndarray, optional
        ``G(j2πf)`` on ``f_hz`` if already computed (``truth.freqresp(f_hz)``).

    Returns
    -------
    dict
        ``"f_hz"``; ``"K"``: ``|K|`` (largest singular value); ``"inv_Wa"``: ``1/|W_a|``;
        ``"S"``: ``|(I - G K)^{-1}|`` (largest singular value), dimensionless; ``"G"``: ``|G|``.
        All linear (not dB), shape ``(k,)``; ``"G_complex"``: ``G`` itself, ``(n_y, n_u, k)``.
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    G = truth.freqresp(f) if plant is None else plant                               # (ny, nu, k)
    ny, nu = G.shape[:2]
    K = transfer_response(*controller_matrices(controller), f)                      # (nu, ny, k)
    if K.shape[:2] != (nu, ny):
        raise PresentationError(f"the controller is {K.shape[0]} x {K.shape[1]}, the loop needs "
                                f"{nu} x {ny} (controls x sensors)")
    W = transfer_response(*controller_matrices(W_a), f)[0, 0]
    GK = np.einsum("ijk,jlk->kil", G, K)                                            # (k, ny, ny)
    S = np.linalg.inv(np.eye(ny)[None] - GK)
    return {"f_hz": f, "K": _sigma_max(K), "inv_Wa": 1.0 / np.abs(W),
            "S": _sigma_max(np.moveaxis(S, 0, -1)), "G": _sigma_max(G), "G_complex": G}


def _db(x):
    return 20.0 * np.log10(np.maximum(np.asarray(x, dtype=float), 1e-300))


def controller_figure(responses: dict, alpha: float, truth_hz=None, nominal_hz=None, title: str = "",
                      fig=None):
    """An H∞ controller against its weight, and the sensitivity of its loop with the truth model.

    Top: ``|K(j2πf)|`` and ``1/|W_a(j2πf)|`` in dB (the weight bounds the control effort where
    the nominal model is not trusted). Bottom: ``|S| = |1/(1 − G K)|`` of the loop with the truth
    model in dB: below 0 dB the loop attenuates, above 0 dB it amplifies. Truth-mode numbers on a
    secondary axis at the top, the nominal band shaded.

    Parameters
    ----------
    responses : dict
        From :func:`loop_responses`.
    alpha : float
        The design's α (title, legend).
    truth_hz, nominal_hz : array_like, optional
        Truth and nominal natural frequencies, Hz (markers, shading).
    title : str
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Cleared and reused.

    Returns
    -------
    matplotlib.figure.Figure
    """
    f = np.asarray(responses["f_hz"], dtype=float)
    label = f"K, {HINF} {ALPHA} = {alpha:g}"
    with figure_style():
        fig = _figure(fig, (_WIDTH, _HEIGHT))
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.semilogx(f, _db(responses["K"]), color="#1f77b4", lw=1.2, label=f"|{label}|")
        ax2.semilogx(f, _db(responses["S"]), color="#d62728", lw=1.0,
                     label="|S| = |1/(1 − G K)|, truth model")
        _finish(fig, ax1, ax2, f, responses["inv_Wa"], "sensitivity |S(j2πf)|", truth_hz,
                nominal_hz, None,
                title or f"{HINF} controller, {ALPHA} = {alpha:g}: |K|, 1/|W_a| and the "
                         f"sensitivity with the truth model")
    return fig


def _finish(fig, ax1, ax2, f, inv_wa, s_label, truth_hz, nominal_hz, legend_size, title,
            k_unit="1 1/(Pa·s)"):
    """What the one- and the many-controller figures share: ``1/|W_a|``, axis labels, the
    nominal band, legends, title, margins and the truth-mode axis."""
    ax1.semilogx(f, _db(inv_wa), color="0.3", lw=1.0, ls="--", label="1/|W_a| (actuator weight)")
    ax1.set_ylabel(db_label("|K(j2πf)|", k_unit))
    ax2.axhline(0.0, color="0.4", lw=0.8)
    ax2.set_ylabel(db_label(s_label, "1"))
    ax2.set_xlabel("frequency f (Hz)")
    ax2.set_xlim(f[0], f[-1])
    band_end = []                               # the nominal band's top: its mode is numbered
    if nominal_hz is not None and len(nominal_hz):
        top = float(np.max(nominal_hz))
        band_end = [top]
        for ax in (ax1, ax2):
            ax.axvspan(f[0], top, color="#1f77b4", alpha=0.07, lw=0,
                       label=f"nominal band (modes 1–{len(nominal_hz)})")
    for ax in (ax1, ax2):                       # in the right margin: never over a curve
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=legend_size, frameon=False)
    fig.suptitle(title)
    _fixed_margins(fig, _WIDTH, _HEIGHT, top=0.95 if truth_hz is not None else 0.55, right=_RIGHT)
    if truth_hz is not None:
        mode_axis(ax1, truth_hz, label="truth mode number", always=band_end)


def controllers_figure(items, truth_hz=None, nominal_hz=None, title: str = "", fig=None,
                       k_unit: str = "1 1/(Pa·s)"):
    """Every H∞ controller of a run on one figure: ``|K|`` against ``1/|W_a|`` (top) and the
    sensitivity ``|S|`` of each loop with the truth model (bottom), one colour per controller.

    As :func:`controller_figure` (one figure, one draw) for several designs that share the
    actuator weight ``W_a``.

    Parameters
    ----------
    items : list of (dict, float, str)
        ``(responses, alpha, colour)``: :func:`loop_responses` of each design on one frequency
        grid, its α and its colour (``ControllerResult.color``).
    truth_hz, nominal_hz : array_like, optional
        Truth and nominal natural frequencies, Hz (mode ticks, shading).
    title : str
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Cleared and reused.
    k_unit : str
        The dB reference of ``|K|``: ``"1 1/(Pa·s)"`` (pressure to source strength) or
        ``"1 V/V"`` (a controller designed with the transducers).

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = list(items)
    if not items:
        raise PresentationError("no controller to show")
    f = np.asarray(items[0][0]["f_hz"], dtype=float)
    with figure_style():
        fig = _figure(fig, (_WIDTH, _HEIGHT))
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        for r, alpha, color in items:
            ax1.semilogx(f, _db(r["K"]), color=color, lw=1.1, label=f"|K|, {HINF} {ALPHA} = {alpha:g}")
            ax2.semilogx(f, _db(r["S"]), color=color, lw=1.0, label=f"|S|, {ALPHA} = {alpha:g}")
        _finish(fig, ax1, ax2, f, items[0][0]["inv_Wa"], "sensitivity |S| = |1/(1 − G K)|",
                truth_hz, nominal_hz, 7,
                title or f"{HINF} controllers against 1/|W_a|, and the sensitivity of their "
                         f"loops with the truth model", k_unit)
    return fig
