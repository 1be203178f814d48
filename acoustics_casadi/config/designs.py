"""The model-file tables of the design kinds, registered by name.

Each design kind of :mod:`acoustics_casadi.synthesis.designs` has its table here, registered
with :func:`design_table` under the kind's name; :class:`~acoustics_casadi.config.schema.
ModelConfig` gets one attribute per registered table (:func:`design_fields`). A table with a
default instance is always there (``[hinf]`` with no alphas designs nothing, ``[lqg]`` one
design); one registered with ``default=None`` designs only when the file has it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, model_validator

from acoustics_casadi.config import checks
from acoustics_casadi.config.base import Number, Table, _f, _tupled

__all__ = ["HinfConfig", "LQGConfig", "RateFeedbackConfig", "DESIGN_TABLES", "design_table",
           "design_fields"]

#: name -> (table class, default instance or None, description)
DESIGN_TABLES: dict = {}


def design_table(name: str, default: bool, doc: str):
    """Register a design kind's table under ``name`` (the kind's name); with ``default`` the
    table is always there with its defaults, else only when the file has it."""
    def deco(cls):
        DESIGN_TABLES[name] = (cls, cls() if default else None, doc)
        return cls
    return deco


def design_fields() -> dict:
    """The registered tables as pydantic field definitions of ``ModelConfig``."""
    out = {}
    for name, (cls, default, doc) in DESIGN_TABLES.items():
        ann = cls if default is not None else (cls | None)
        out[name] = (ann, _f(default, doc=doc))
    return out


@design_table("hinf", default=True, doc="[hinf]: H-infinity designs")
class HinfConfig(Table):
    alphas: Annotated[tuple[Annotated[Number, Field(gt=0)], ...],
                      BeforeValidator(_tupled), Field(max_length=50)] = _f(
        (), doc="weighting factors alpha, one H-infinity design each (at most 50)",
        range=(1e-8, 1e8))
    suboptimal: Number = _f(1.05, doc="design gamma / optimal gamma", ge=1, range=(1.0, 100.0))
    gamma_rtol: Number = _f(1e-3, doc="relative tolerance of the gamma search", gt=0, lt=1,
                            range=(1e-9, 0.5))
    default_alpha: Number | None = _f(None, doc="the design the model is judged by, one of "
                                                "alphas (default: the largest)", gt=0,
                                      range=(1e-8, 1e8))

    @model_validator(mode="before")
    @classmethod
    def _fill_default_alpha(cls, data: Any):
        if isinstance(data, dict) and data.get("default_alpha") is None:
            a = data.get("alphas")
            if isinstance(a, (list, tuple)) and a and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and 0 < x <= 1e300
                    for x in a):                    # (a huge integer: the range refuses it)
                data = dict(data, default_alpha=float(max(a)))
        return data

    @model_validator(mode="after")
    def _default_in_alphas(self):
        checks.default_alpha(self)
        return self


@design_table("lqg", default=True, doc="[lqg]: the LQG design")
class LQGConfig(Table):
    control_weight: Number = _f(1.0, doc="r in J = int (E + r u^2) dt", gt=0, range=(1e-10, 1e10))
    process_noise: Number = _f(1.0, doc="intensity of w2 on every state", gt=0,
                               range=(1e-10, 1e10))
    sensor_noise: Number = _f(1.0, doc="intensity of w1 on each microphone", gt=0,
                              range=(1e-10, 1e10))


@design_table("rate_feedback", default=False,
              doc="[rate_feedback]: direct collocated feedback u = -g p (Clark et al.)")
class RateFeedbackConfig(Table):
    gains: Annotated[tuple[Annotated[Number, Field(gt=0)], ...],
                     BeforeValidator(_tupled), Field(max_length=50)] = _f(
        (), doc="feedback gains g, one design each (at most 50): (1/s)/Pa on a bare room, s with "
                "[transducers] (the rate law)", range=(1e-12, 1e6))
    cutoff_hz: Number = _f(1000.0, doc="cut-off of the band-limiting low-pass", unit="Hz", gt=0,
                           range=(1.0, 1e6))
    order: Literal[1, 2] = _f(2, doc="order of the low-pass (2: Butterworth)")
