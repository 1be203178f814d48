"""Energy spectra: the frequency spectrum of the total acoustic energy, open and closed loop.

The energy spectrum of a loop ``x' = A x + B w``, ``y_e = C_e x`` is::

    S(f) = |G_e(j 2 pi f)|^2 = sum_channels |C_e (j omega I - A)^{-1} B|^2

(the squared norm of the transfer from the primary source to ``y_e``; with ``|y_e|^2 = E`` it is the
energy spectral density of the response to a unit-spectrum source). Levels are
``10 log10 S`` in dB re 1 (unit: J s per (unit source strength)^2, J/m s in 2-D).

The transfer is evaluated by the package's one frequency-response engine
(:class:`acoustics_casadi.core.freqresp.FreqResp`): one eigendecomposition of ``A`` (or its Schur
form when the eigenvectors are ill-conditioned), no dense solve per frequency.

The pressure spectrum at microphone k (:func:`pressure_spectrum`) is ``|G_{p_k, w}(j 2 pi f)|^2``,
the squared transfer from the primary source to the microphone's pressure (Pa per unit source
strength, levels dB re 1 (Pa s)^2); :func:`pressure_metrics` gives the same numbers as
:func:`spectrum_metrics` for each microphone.

The frequency grid (:func:`frequency_grid`) is a uniform grid plus the damped natural frequencies
``|Im p| / 2 pi`` of the given poles, so that 0.01-damped peaks (half-power width ``2 zeta f``,
about 2.4 Hz at 121 Hz) are sampled at their tops.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from acoustics_casadi.analysis.errors import AnalysisError
from acoustics_casadi.analysis.metrics import PAPER_N_CONTROLLED, frequency_bands
from acoustics_casadi.core.freqresp import FreqResp

__all__ = ["frequency_grid", "transfer_response", "energy_spectrum", "pressure_spectrum", "to_db",
           "SpectrumMetrics", "spectrum_metrics", "band_metrics", "pressure_metrics",
           "open_loop_peak_hz"]


#: The spectra are drawn on a logarithmic frequency axis from ``f_max / LOG_SPAN`` to ``f_max``
#: (the 0 Hz mode's region below mode 1 and the modes both in view); the run's grid holds
#: log-spaced points there.
LOG_SPAN = 200.0


def to_db(s) -> np.ndarray:
    """``10 log10(s)`` (power quantity), with zeros mapped to -300 dB."""
    return 10.0 * np.log10(np.maximum(np.asarray(s, dtype=float), 1e-30))


def frequency_grid(f_max_hz: float, n_points: int, poles=(), f_min_hz: float = 0.0) -> np.ndarray:
    """Uniform grid from ``f_min`` to ``f_max`` (Hz) plus the damped natural frequencies of ``poles``.

    Parameters
    ----------
    f_max_hz : float
        Highest frequency, Hz.
    n_points : int
        Points of the uniform part.
    poles : iterable of array_like
        Pole sets (rad/s); every ``|Im p| / 2 pi`` inside the band is added.
    f_min_hz : float
        Lowest frequency, Hz.

    Returns
    -------
    (k,) ndarray
        Sorted, unique frequencies in Hz.
    """
    if not (np.isfinite(f_max_hz) and f_max_hz > f_min_hz >= 0):
        raise AnalysisError(f"need 0 <= f_min_hz < f_max_hz, got {f_min_hz}, {f_max_hz}")
    if int(n_points) != n_points or n_points < 2:
        raise AnalysisError(f"n_points must be an integer >= 2, got {n_points}")
    parts = [np.linspace(f_min_hz, f_max_hz, int(n_points))]
    for p in poles:
        fp = np.abs(np.asarray(p, dtype=complex).imag) / (2 * np.pi)
        parts.append(fp[(fp > f_min_hz) & (fp < f_max_hz)])
    f = np.unique(np.concatenate(parts))
    # drop near-duplicates (closer than 1e-9 of the band) so that the grid stays strictly increasing
    keep = np.concatenate([[True], np.diff(f) > 1e-9 * f_max_hz])
    return f[keep]


def transfer_response(A, B, C, D, f_hz, method: str = "auto", eig=None) -> np.ndarray:
    """``G(j 2 pi f) = C (j 2 pi f I - A)^{-1} B + D`` for all ``f`` (Hz).

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices (continuous time, s).
    f_hz : (K,) array_like
        Frequencies, Hz.
    method : {"auto", "eig", "schur"}
        ``eig``: one eigendecomposition; ``schur``: complex Schur form and a vectorised
        back-substitution; ``auto``: ``eig`` unless the eigenvectors are ill-conditioned
        (:class:`acoustics_casadi.core.freqresp.FreqResp`).
    eig : (lam, V), optional
        The eigendecomposition of ``A`` if already known (e.g. ``ClosedLoop.eigen``).

    Returns
    -------
    (p, m, K) complex ndarray
    """
    A = np.asarray(A, dtype=float)
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    w = 2 * np.pi * np.asarray(f_hz, dtype=float).ravel()
    return np.moveaxis(FreqResp(A, B, C, D, eig=eig, method=method)(w), 0, -1)


def energy_spectrum(loop, f_hz, input_index: int = 0, method: str = "auto") -> np.ndarray:
    """Energy spectrum ``S(f) = sum_channels |G_{y_e, w}(j 2 pi f)|^2`` of a loop (linear, not dB).

    Parameters
    ----------
    loop : ClosedLoop
        Open or closed loop (:mod:`acoustics_casadi.closedloop`).
    f_hz : (K,) array_like
        Frequencies, Hz.
    input_index : int
        Which disturbance input (column of ``loop.B``).

    Examples
    --------
    The energy spectrum of the bare room peaks at its first mode, ``c / (2 lx)`` = 121.4 Hz:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> s = energy_spectrum(ac.open_loop(ac.modal_plant(room, "primary")), [100.0, 121.4, 135.0])
    >>> int(s.argmax())
    1
    """
    G = _loop_response(loop, loop.energy_rows, [input_index], f_hz, method)
    return np.sum(np.abs(G[:, 0, :]) ** 2, axis=0)


def pressure_spectrum(loop, f_hz, sensors, input_index: int = 0,
                      method: str = "auto") -> np.ndarray:
    """Pressure spectra ``|G_{p_k, w}(j 2 pi f)|^2`` at the microphones ``sensors`` (linear, not dB).

    Parameters
    ----------
    loop : ClosedLoop
        Open or closed loop; its outputs named after the microphones are used.
    f_hz : (K,) array_like
        Frequencies, Hz.
    sensors : str or list of str
        Microphone names (outputs of ``loop``).
    input_index : int
        Which disturbance input (column of ``loop.B``).

    Returns
    -------
    (n_sensors, K) ndarray
        Pa^2 s^2 per unit source strength squared.

    Examples
    --------
    At the microphone (one row per microphone, one column per frequency), again largest at the
    first mode:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> p = pressure_spectrum(ac.open_loop(ac.modal_plant(room, "primary", sensors="mic")),
    ...                       [100.0, 121.4, 135.0], ["mic"])
    >>> p.shape, int(p.argmax())
    ((1, 3), 1)
    """
    sensors = [sensors] if isinstance(sensors, str) else list(sensors)
    names = list(loop.output_names)
    missing = [m for m in sensors if m not in names]
    if missing:
        raise AnalysisError(f"microphone(s) {missing} are not outputs of the loop {loop.label!r}; "
                            f"its outputs are {names[loop.energy_rows.stop:]}")
    rows = [names.index(m) for m in sensors]
    G = _loop_response(loop, rows, [input_index], f_hz, method)
    return np.abs(G[:, 0, :]) ** 2


def _loop_response(loop, rows, cols, f_hz, method) -> np.ndarray:
    """``(p, m, K)``: the loop from inputs ``cols`` to outputs ``rows`` without feedthrough; on
    the loop's own factorisation (``ClosedLoop.response``, built once) unless a method is forced."""
    C = loop.C[rows]
    D = np.zeros((C.shape[0], len(cols)))
    if method == "auto" and hasattr(loop, "response"):
        w = 2 * np.pi * np.asarray(f_hz, dtype=float).ravel()
        return np.moveaxis(loop.response.select(rows, cols, D=D)(w), 0, -1)
    return transfer_response(loop.A, loop.B[:, cols], C, D, f_hz, method=method,
                             eig=getattr(loop, "eigen", None))


def band_metrics(f_hz, open_db, closed_db, truth_freqs_hz, zeta: float = 0.01,
                 f_max_hz: float | None = None, n_controlled: int = PAPER_N_CONTROLLED) -> tuple:
    """``(max increase in the residual band, max reduction in the controlled band)`` (dB).

    The bands are those of :func:`acoustics_casadi.analysis.metrics.frequency_bands` (the
    residual band from truth mode ``n + 1`` to ``f_max``, the controlled band from 0 Hz to truth
    mode ``n`` times ``1 + 3 zeta``); ``open_db`` and ``closed_db`` may be ``(K,)`` or ``(m, K)``
    (one pair of numbers per row).

    Parameters
    ----------
    f_hz : (K,) array_like
        Grid, Hz.
    open_db, closed_db : (K,) or (m, K) array_like
        Levels, dB.
    truth_freqs_hz : array_like
        Natural frequencies of the truth model, Hz, ascending (needs ``n + 1`` of them).
    zeta : float
        Modal damping ratio (the controlled band's allowance).
    f_max_hz : float, optional
        Top of the residual band, Hz (default: the grid's end).
    n_controlled : int
        ``n``, the nominal model's mode count; the default, the paper's 7, only for callers
        without a nominal model.
    """
    f = np.asarray(f_hz, dtype=float)
    od = np.asarray(open_db, dtype=float)
    cd = np.asarray(closed_db, dtype=float)
    fr = np.asarray(truth_freqs_hz, dtype=float)
    if fr.size < n_controlled + 1:
        raise AnalysisError(f"the metrics of a {n_controlled}-mode nominal model need the truth "
                            f"model's mode {n_controlled + 1}; it has {fr.size} modes")
    bands = frequency_bands(fr, n_controlled, zeta, f[-1] if f_max_hz is None else f_max_hz)
    hi, lo = bands.residual(f), bands.controlled(f)
    inc = np.max(cd[..., hi] - od[..., hi], axis=-1) if np.any(hi) else np.full(od.shape[:-1], np.nan)
    red = np.max(od[..., lo] - cd[..., lo], axis=-1)
    if od.ndim == 1:
        return float(inc), float(red)
    return np.asarray(inc, dtype=float), np.asarray(red, dtype=float)


def pressure_metrics(f_hz, open_db, closed_db, truth_freqs_hz, open_loop, closed_loop, sensors,
                     f_mode1_hz: float, input_index: int = 0, zeta: float = 0.01,
                     f_max_hz: float | None = None,
                     n_controlled: int = PAPER_N_CONTROLLED) -> dict:
    """Per-microphone :class:`SpectrumMetrics` from the pressure spectra.

    Parameters
    ----------
    f_hz : (K,) array_like
        Grid, Hz.
    open_db, closed_db : (n_sensors, K) array_like
        Pressure levels (dB) at ``sensors``, open and closed.
    f_mode1_hz : float
        Frequency of the mode-1 comparison (the open-loop energy peak of mode 1, Hz); the
        pressures are evaluated exactly there.
    n_controlled : int
        ``n``, the nominal model's mode count (sets the bands); the default, the paper's 7,
        only for callers without a nominal model.

    Returns
    -------
    dict
        microphone -> :class:`SpectrumMetrics`.
    """
    sensors = [sensors] if isinstance(sensors, str) else list(sensors)
    inc, red = band_metrics(f_hz, np.atleast_2d(open_db), np.atleast_2d(closed_db),
                            truth_freqs_hz, zeta, f_max_hz, n_controlled)
    po = to_db(pressure_spectrum(open_loop, [f_mode1_hz], sensors, input_index))[:, 0]
    pc = to_db(pressure_spectrum(closed_loop, [f_mode1_hz], sensors, input_index))[:, 0]
    return {m: SpectrumMetrics(reduction_db_at_mode1=float(po[k] - pc[k]),
                               max_increase_db_residual=float(inc[k]),
                               max_reduction_db_controlled=float(red[k]),
                               mode1_peak_hz=float(f_mode1_hz))
            for k, m in enumerate(sensors)}


def open_loop_peak_hz(open_loop, f_mode_hz: float, f_next_hz: float | None = None,
                      n: int = 801) -> float:
    """Frequency (Hz) of the open-loop energy peak of the mode at ``f_mode_hz``.

    Searched on a dense local grid of ``n`` points within ``+-5 %`` of the mode (and below halfway
    to the next mode, ``f_next_hz``).
    """
    lo, hi = 0.95 * f_mode_hz, 1.05 * f_mode_hz
    if f_next_hz is not None and f_next_hz > f_mode_hz:
        hi = min(hi, 0.5 * (f_mode_hz + f_next_hz))
    f = np.linspace(lo, hi, n)
    return float(f[np.argmax(energy_spectrum(open_loop, f))])


@dataclass(frozen=True)
class SpectrumMetrics:
    """The numbers of ``results.json`` taken from the energy spectra (dB).

    Attributes
    ----------
    reduction_db_at_mode1 : float
        Open minus closed level at the open-loop peak of mode 1 (positive: less energy).
    max_increase_db_residual : float
        Largest (closed minus open) level in the residual band, from truth mode ``n + 1``'s
        frequency to ``f_max`` (``n`` the nominal model's mode count).
    max_reduction_db_controlled : float
        Largest (open minus closed) level in the controlled band, from 0 Hz to truth mode
        ``n``'s frequency times ``1 + 3 zeta`` (so that the mode-``n`` peak is inside).
    mode1_peak_hz : float
    """

    reduction_db_at_mode1: float
    max_increase_db_residual: float
    max_reduction_db_controlled: float
    mode1_peak_hz: float


def spectrum_metrics(f_hz, open_db, closed_db, truth_freqs_hz, open_loop, closed_loop,
                     zeta: float = 0.01, f_max_hz: float | None = None,
                     input_index: int = 0,
                     n_controlled: int = PAPER_N_CONTROLLED) -> SpectrumMetrics:
    """Compute the :class:`SpectrumMetrics` of one controller.

    Parameters
    ----------
    f_hz, open_db, closed_db : (K,) array_like
        Grid (Hz) and the open and closed-loop levels (dB) on it.
    truth_freqs_hz : array_like
        Natural frequencies of the truth model, Hz, ascending (needs ``n + 1``).
    open_loop, closed_loop : ClosedLoop
        For the level at the exact mode-1 peak.
    zeta : float
        Modal damping ratio (sets the controlled band's top).
    f_max_hz : float, optional
        Upper end of the residual band (default: the grid's end).
    input_index : int
        The primary source (column of the loops' ``B``) the spectra belong to.
    n_controlled : int
        ``n``, the nominal model's mode count: the controlled band ends at truth mode ``n``, the
        residual band starts at mode ``n + 1``. The default, the paper's 7, only for callers
        without a nominal model.
    """
    fr = np.asarray(truth_freqs_hz, dtype=float)
    inc, red = band_metrics(f_hz, open_db, closed_db, fr, zeta, f_max_hz, n_controlled)
    ol = _single_input(open_loop, input_index)
    f1 = open_loop_peak_hz(ol, fr[0], fr[1])
    red1 = float(to_db(energy_spectrum(ol, [f1]))[0]
                 - to_db(energy_spectrum(closed_loop, [f1], input_index=input_index))[0])
    return SpectrumMetrics(reduction_db_at_mode1=red1, max_increase_db_residual=inc,
                           max_reduction_db_controlled=red, mode1_peak_hz=f1)


def _single_input(loop, input_index):
    """``loop`` with only the disturbance column ``input_index`` (a view for the peak search)."""
    if loop.B.shape[1] == 1:
        return loop

    return replace(loop, B=loop.B[:, [input_index]], D=loop.D[:, [input_index]],
                   input_names=(loop.input_names[input_index],))
