"""The leak stage of a run: every design closed with the truth across the 0 Hz mode's leak.

:func:`leak_stage` sweeps the truth plant's leak time constant
(:data:`~acoustics_casadi.analysis.leaks.LEAK_SWEEP_S`, 0.05 s to a sealed room), and returns the
``results.json["leak"]`` entry and a ``"leak"`` warning for each design stable only for some
leaks (the loop is then unsafe in a room whose leak is not the model's).
"""

from __future__ import annotations

import math

from acoustics_casadi.analysis.leaks import LEAK_SWEEP_S, leak_stability
from acoustics_casadi.persistence.leaks import LeakResult
from acoustics_casadi.persistence.results import RunWarning

__all__ = ["leak_stage"]


def _tau(t) -> str:
    return "sealed" if t is None or not math.isfinite(t) else f"{t:g} s"


def _gain(g) -> str:
    return "inf" if g is None else f"{g:+.3g}"


def leak_stage(truth_plant, designs, nominal_has_mode: bool, leak_times_s=LEAK_SWEEP_S) -> tuple:
    """``(LeakResult, warnings)``, or ``(None, [])`` when the truth has no 0 Hz mode.

    Parameters
    ----------
    truth_plant : Plant
        The truth plant of the run.
    designs : list of Design
        The run's designs.
    nominal_has_mode : bool
        The design model includes the 0 Hz mode.
    leak_times_s : sequence of float
        The sweep, s.

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> from types import SimpleNamespace
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]}, leak_time_s=1.0)
    >>> plant = ac.modal_plant(room, "primary", "control", "mic")
    >>> result, warnings = leak_stage(plant, [SimpleNamespace(name="k", controller=-1e-4)], True)
    >>> result.controllers[0].always_stable, warnings
    (True, [])
    """
    if truth_plant.leak_time_s is None:
        return None, []
    study = leak_stability(truth_plant, {d.name: d.controller for d in designs}, leak_times_s)
    result = LeakResult.of(study, nominal_has_mode)
    warnings = []
    for row in result.controllers:
        if row.always_stable:
            continue
        bad = [_tau(t) for t, ok in zip(result.sweep_s, row.stable) if not ok]
        where = ("at no leak time of the sweep" if row.stable_range_s is None else
                 f"only for leak times {_tau(row.stable_range_s[0])} to "
                 f"{_tau(row.stable_range_s[1])}")
        warnings.append(RunWarning(
            "leak", row.name,
            f"{row.name}: stable with the truth model {where}; unstable at {', '.join(bad)} "
            f"(DC loop gain {_gain(row.dc_loop_gain)} at the model's leak, u = K y, > 0 is "
            f"positive feedback): include the 0 Hz mode in the design model ([nominal] compliance_mode "
            f"= true) or measure the room's leak"))
    return result, warnings
