"""The warnings of a run: what a person must not miss in the results.

:func:`run_warnings` turns the typed results into a list of
:class:`~acoustics_casadi.persistence.results.RunWarning`:

``unstable_with_truth``
    The controller closed with the truth model has a pole with ``Re p >= 0``: its energy grows
    without bound, it has no metrics and its figures show the open room only.
``slow_decay``
    Its 60 dB decay time is longer than the open room's (the controller makes the room ring
    longer, e.g. by moving a pole closer to the imaginary axis).
``increase``
    The energy, or the pressure at a microphone, rises more than ``[report] max_increase_db``
    above the open room at some frequency of the band (below mode 1, between the modes or
    in the residual band, from truth mode ``n + 1`` on: ``max_increase_db_any``).

With the model file's warnings (``run_warnings(results, threshold_db, config_warnings(cfg))``,
a run: :attr:`RunSettings.file_warnings <acoustics_casadi.run.settings.RunSettings>`) also:

``missing_metric``
    A metric of a controller stable with the truth model (or the open room's decay time) that
    came out ``null``/NaN, named with its likely cause (:func:`missing_metric_warnings`).
the categories of :func:`acoustics_casadi.config.sanity.model_warnings`
    Suspicious settings of the model file (``weight_cutoff``, ``room_size``,
    ``physics_defaults``, ``humidity_range``, ``short_response``), controller ``""``
    (:func:`config_warnings`).

The run prints each one on the terminal, lists them in ``results.json["warnings"]`` and in
``report.md``; ``acoustics-casadi run --strict`` exits with 3 when there is any.
"""

from __future__ import annotations

import math

from acoustics_casadi.config.sanity import model_warnings
from acoustics_casadi.persistence.results import RunWarning

__all__ = ["run_warnings", "config_warnings", "missing_metric_warnings", "STRICT_EXIT_CODE"]

#: Exit code of ``run --strict`` when the run gave warnings.
STRICT_EXIT_CODE = 3


def _band(hz, truth_hz, residual) -> str:
    """Where ``hz`` lies: below mode 1, in the residual band (``residual``: its
    ``ResidualBand`` entry, or ``None``) or neither (no note)."""
    if hz is None or not truth_hz:
        return ""
    if hz < truth_hz[0]:
        return " (below mode 1)"
    if residual is not None and residual.f_low_hz is not None and hz >= residual.f_low_hz:
        return f" (residual band, truth mode {residual.first_mode} and above)"
    return ""


def _increase(c, what, m, threshold, truth_hz, residual=None):
    db, hz = m.max_increase_db_any, m.max_increase_hz_any
    if db is None or db <= threshold:
        return None
    return RunWarning("increase", c.name,
                      f"{c.name}: {what} rises {db:+.2f} dB over the open room at {hz:.1f} Hz"
                      f"{_band(hz, truth_hz, residual)}, more than the {threshold:g} dB of [report] "
                      f"max_increase_db")


#: The likely cause of each metric that comes out null for a stable loop.
_CAUSES = {
    "decay_time_60db_s": "the energy has not fallen 60 dB by the end of the impulse response: "
                         "lengthen [simulation] duration_s",
    "reduction_db_at_mode1": "the spectrum holds no open-loop peak of mode 1: raise [spectra] "
                             "f_max_hz above the first mode or add [spectra] n_points",
    "max_increase_db_residual": "the truth model has no mode above the nominal model's below "
                                "[spectra] f_max_hz (the residual band is empty): raise f_max_hz "
                                "or [truth] n_modes",
    "max_reduction_db_controlled": "the truth model has fewer modes than the nominal model below "
                                   "[spectra] f_max_hz: raise f_max_hz or [truth] n_modes",
    "max_increase_db_any": "the spectrum has no frequency point: raise [spectra] n_points",
    "max_increase_db_below_mode1": "no frequency point lies below the first mode: raise "
                                   "[spectra] n_points",
}


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def missing_metric_warnings(results) -> list:
    """A ``missing_metric`` warning for every metric of a controller stable with the truth model
    (and of its microphones), and for the open room's decay time, that is None or NaN.

    Parameters
    ----------
    results : RunResult

    Returns
    -------
    list of RunWarning
        One per missing metric, naming it and its likely cause (:data:`_CAUSES`).
    """
    out = []
    if _missing(getattr(results.open, "decay_time_60db_s", 0.0)):
        out.append(RunWarning("missing_metric", "open",
                              f"open room: decay_time_60db_s is null: "
                              f"{_CAUSES['decay_time_60db_s']}"))
    for c in results.controllers:
        if not c.stable_with_truth:
            continue                          # unstable_with_truth says why it has no metrics
        for key, cause in _CAUSES.items():
            if _missing(getattr(c, key, 0.0)):
                out.append(RunWarning("missing_metric", c.name,
                                      f"{c.name}: {key} is null: {cause}"))
        for mic, m in (c.microphones or {}).items():
            for key, cause in _CAUSES.items():
                if key != "decay_time_60db_s" and _missing(getattr(m, key, 0.0)):
                    out.append(RunWarning("missing_metric", c.name,
                                          f"{c.name}: microphones.{mic}.{key} is null: {cause}"))
    return out


def config_warnings(cfg) -> list:
    """The model file's suspicious settings (:func:`acoustics_casadi.config.sanity.model_warnings`)
    as RunWarnings with controller ``""``.

    Parameters
    ----------
    cfg : ModelConfig
    """
    return [RunWarning(category, "", message) for category, message in model_warnings(cfg)]


def run_warnings(results, threshold_db: float, file_warnings=None) -> list:
    """The warnings of a run (see the module docstring), in controller order.

    Parameters
    ----------
    results : RunResult
        The typed results (controllers, the open room, the truth frequencies).
    threshold_db : float
        ``[report] max_increase_db``, dB.
    file_warnings : list of RunWarning, optional
        The model file's warnings (:func:`config_warnings`): given (even empty), they come
        first and every missing metric is named (:func:`missing_metric_warnings`). Without
        them, only the warnings of the results' values (unstable, slow decay, increase).

    Returns
    -------
    list of RunWarning
    """
    out = list(file_warnings) if file_warnings is not None else []
    t_open = results.open.decay_time_60db_s
    fr = list(results.truth_frequencies_hz)
    residual = results.bands.residual if results.bands is not None else None
    for c in results.controllers:
        if not c.stable_with_truth:
            out.append(RunWarning("unstable_with_truth", c.name,
                                  f"{c.name}: UNSTABLE with the truth model (max Re p = "
                                  f"{c.max_real_pole:.3g} 1/s); no metrics, its figures show the "
                                  f"open room only"))
            continue
        t = c.decay_time_60db_s
        if t is not None and t_open is not None and t > t_open:
            out.append(RunWarning("slow_decay", c.name,
                                  f"{c.name}: decays slower than the open room (60 dB in "
                                  f"{t:.3f} s against {t_open:.3f} s; least-damped pole "
                                  f"{c.least_damped_hz:.1f} Hz, zeta = {c.least_damped_zeta:.4f})"))
        w = _increase(c, "the energy", c, threshold_db, fr, residual)
        if w is not None:
            out.append(w)
        for mic, m in (c.microphones or {}).items():
            w = _increase(c, f"the pressure at microphone {mic}", m, threshold_db, fr, residual)
            if w is not None:
                out.append(w)
    if file_warnings is not None:
        out += missing_metric_warnings(results)
    return out

