"""``results.json["leak"]``: the room's 0 Hz mode, its leak and each design's stability across it.

Written when the truth model has the 0 Hz (compliance) mode (``[truth] compliance_mode``, on by
default). ``sweep_s`` lists the leak time constants the loops were closed at, from a leaky room
to a sealed one; JSON has no infinity, so the sealed room (``tau = inf``) is written ``null``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["LeakDesign", "LeakResult"]


def _json_tau(t):
    return None if t is None or not math.isfinite(t) else float(t)


@dataclass
class LeakDesign:
    """One design across the leak sweep.

    Attributes
    ----------
    name : str
        The controller's name.
    dc_loop_gain : float or None
        ``L(0) = K(0) G(0)`` with the truth at the model's leak time, sign convention ``u = K y``:
        positive is positive feedback at DC (null for a sealed room, where ``G(0)`` is infinite).
    stable : list of bool
        Stable with the truth model at each leak time of ``sweep_s``.
    max_real_pole : list of float
        The largest real part of the closed-loop poles at each leak time, 1/s.
    stable_range_s : list
        ``[tau_min, tau_max]``, s: the stretch of the sweep around the model's leak time where the
        loop is stable (``null`` as ``tau_max``: up to the sealed room); null if stable nowhere.
    always_stable : bool
        Stable at every leak time of the sweep.

    Examples
    --------
    >>> LeakDesign("k", -1.5, [True], [-2.0], [0.05, None], True).always_stable
    True
    """

    name: str
    dc_loop_gain: float | None
    stable: list
    max_real_pole: list
    stable_range_s: list | None
    always_stable: bool


@dataclass
class LeakResult:
    """The leak of the room's 0 Hz mode and the designs' stability across it.

    Attributes
    ----------
    leak_time_s : float or None
        ``[damping] leak_time_s``, the leak's time constant of the models, s (null: sealed).
    nominal_has_mode : bool
        The design model includes the 0 Hz mode (``[nominal] compliance_mode``).
    sweep_s : list
        The leak time constants of the sweep, s (null: sealed).
    controllers : list of LeakDesign
        One per design.

    Examples
    --------
    >>> from acoustics_casadi.analysis.leaks import LeakStability
    >>> study = LeakStability((0.1, math.inf), 1.0, {"k": (True, False)}, {"k": (-1.0, 0.5)},
    ...                       {"k": 2.0})
    >>> r = LeakResult.of(study, True)
    >>> r.sweep_s, r.controllers[0].stable_range_s
    ([0.1, None], [0.1, 0.1])
    """

    leak_time_s: float | None
    nominal_has_mode: bool
    sweep_s: list
    controllers: list = field(default_factory=list)

    @classmethod
    def of(cls, study, nominal_has_mode: bool) -> "LeakResult":
        """From an :class:`~acoustics_casadi.analysis.leaks.LeakStability`."""
        rows = []
        for name in study.stable:
            rng = study.stable_range(name)
            gain = study.dc_loop_gain[name]
            rows.append(LeakDesign(
                name=name, dc_loop_gain=gain if math.isfinite(gain) else None,
                stable=list(study.stable[name]), max_real_pole=list(study.max_real[name]),
                stable_range_s=None if rng is None else [_json_tau(rng[0]), _json_tau(rng[1])],
                always_stable=study.always_stable(name)))
        return cls(leak_time_s=_json_tau(study.model_leak_time_s),
                   nominal_has_mode=bool(nominal_has_mode),
                   sweep_s=[_json_tau(t) for t in study.leak_times_s], controllers=rows)
