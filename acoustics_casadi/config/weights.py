"""The ``[weights.actuator]`` and ``[weights.performance]`` tables: the weighting filters of the
paper's Eqs. 18-19.

A prototype filter (:class:`FilterConfig`: Chebyshev type I high-pass or Butterworth low-pass,
:mod:`acoustics_casadi.synthesis.weights`) for either, or, for ``W_a`` only, ``kind = "measured"``
(:class:`MeasuredWeightConfig`): a filter fitted over the additive uncertainty of the run's own
nominal and truth models (:func:`acoustics_casadi.analysis.small_gain.shaped_actuator_weight`).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Discriminator, Tag, model_validator

from acoustics_casadi.config.base import Number, Table, _f
from acoustics_casadi.config.errors import FieldError

__all__ = ["FilterConfig", "MeasuredWeightConfig", "WeightsConfig", "ActuatorWeight"]


class FilterConfig(Table):
    kind: Literal["chebyshev1_highpass", "butterworth_lowpass"] = _f(doc="filter prototype")
    order: int = _f(doc="filter order (number of states)", ge=1, range=(1, 12))
    cutoff_hz: Number = _f(doc="cut-off: pass-band edge (Chebyshev), -3 dB (Butterworth)",
                           unit="Hz", gt=0, range=(0.01, 1e6), hint="cut-offs are in Hz "
                                                                    "(0.38 kHz is 380 Hz)")
    ripple_db: Number | None = _f(None, doc="pass-band ripple (chebyshev1_highpass only)",
                                  unit="dB", gt=0, range=(0.01, 3.0))

    @model_validator(mode="after")
    def _ripple(self):
        if self.kind == "chebyshev1_highpass" and self.ripple_db is None:
            raise FieldError((), "a chebyshev1_highpass filter needs ripple_db (pass-band "
                                 "ripple, dB)")
        if self.kind != "chebyshev1_highpass" and self.ripple_db is not None:
            raise FieldError(("ripple_db",), f"ripple_db applies to chebyshev1_highpass only, "
                                             f"not to {self.kind}: remove it")
        return self


class MeasuredWeightConfig(Table):
    kind: Literal["measured"] = _f(doc="W_a only: a stable minimum-phase biproper filter fitted "
                                       "over the additive uncertainty |Delta| = |P_truth - "
                                       "P_nominal| (paper Eqs. 5-6)")
    order: int = _f(4, doc="filter order (number of states)", ge=1, range=(1, 12))
    margin: Number = _f(1.25, doc="|W_a| >= margin |Delta| on the fit grid", gt=0,
                        range=(0.01, 100.0))
    floor: Number = _f(0.01, doc="smallest |W_a| as a fraction of max |Delta|", ge=0, lt=1,
                       range=(0.0, 0.99))
    f_min_hz: Number = _f(1.0, doc="lowest frequency of the log-spaced fit grid (the highest is "
                                   "[spectra] f_max_hz)", unit="Hz", gt=0, range=(0.001, 1e5))
    n_points: int = _f(2000, doc="points of the fit grid", ge=20, range=(20, 10**6))



def _weight_kind(value):
    kind = value.get("kind") if isinstance(value, dict) else getattr(value, "kind", None)
    return "measured" if kind == "measured" else "prototype"


ActuatorWeight = Annotated[Union[Annotated[FilterConfig, Tag("prototype")],
                                 Annotated[MeasuredWeightConfig, Tag("measured")]],
                           Discriminator(_weight_kind)]


class WeightsConfig(Table):
    actuator: ActuatorWeight | None = _f(None, doc="W_a(s), the uncertainty weight on every "
                                                   "control signal (Eq. 18): a prototype filter "
                                                   "or kind = \"measured\"")
    performance: FilterConfig | None = _f(None, doc="W_s(s), on every channel of y_e, times "
                                                    "alpha (Eq. 19)")
