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

The run prints each one on the terminal, lists them in ``results.json["warnings"]`` and in
``report.md``; ``acoustics-casadi run --strict`` exits with 3 when there is any.
"""

from __future__ import annotations

from acoustics_casadi.persistence.results import RunWarning

__all__ = ["run_warnings", "STRICT_EXIT_CODE"]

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


def run_warnings(results, threshold_db: float) -> list:
    """The warnings of a run (see the module docstring), in controller order.

    Parameters
    ----------
    results : RunResult
        The typed results (controllers, the open room, the truth frequencies).
    threshold_db : float
        ``[report] max_increase_db``, dB.

    Returns
    -------
    list of RunWarning
    """
    out = []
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
    return out
