"""The ``[robustness]`` table: the options of ``acoustics-casadi robustness`` (every key optional).

Ranges are ``[lo, hi]``; a ``*_search`` range is the wider one the robust-stability margin is
bisected in and must hold the design point (20 degC, factor 1, radius 0). The same class is the
options object of :func:`acoustics_casadi.studies.robustness.compute_robustness`
(``RobustnessOptions``); :meth:`RobustnessConfig.replace` changes keys and validates again.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator, Field, ValidationError, model_validator

from acoustics_casadi.config.base import COORD_RANGE_M, Interval, Number, Table, _f, _tupled
from acoustics_casadi.config.errors import ConfigError, FieldError
from acoustics_casadi.core.air import T_DESIGN_DEGC

__all__ = ["RobustnessConfig", "T_DESIGN_DEGC"]


#: Temperatures above absolute zero, degC; factors (of damping, dimensions, walls) up to 1000.
_TEMP = (-273.0, 1000.0)
_FACTOR = (0.0, 1000.0)

_Names = Annotated[tuple[Annotated[str, Field(min_length=1)], ...], BeforeValidator(_tupled),
                   Field(min_length=1)]
_Box = Annotated[tuple[Interval, ...], BeforeValidator(_tupled), Field(min_length=2, max_length=3)]
_Boxes = Annotated[tuple[_Box, ...], BeforeValidator(_tupled), Field(min_length=1)]


class RobustnessConfig(Table):
    alpha: Number | None = _f(None, doc="the design studied (default: [hinf] default_alpha)", gt=0,
                    range=(1e-8, 1e8))
    n_values: int = _f(11, doc="points of every one-parameter sweep", ge=2, range=(2, 1000))
    n_points: int = _f(1000, doc="uniform spectrum points per sample (pole frequencies added)",
                       ge=10, range=(10, 10**6))
    temperature_degC: Interval = _f((-10.0, 40.0), doc="temperature sweep", unit="degC",
                    range=_TEMP)
    temperature_search_degC: Interval = _f((-200.0, 200.0), doc="temperature margin search range",
                                           unit="degC", range=_TEMP)
    temperature_tol_degC: Number = _f(0.25, doc="temperature margin tolerance", unit="degC", gt=0,
                    range=(1e-6, 100.0))
    humidity_pct: Interval | None = _f(None, doc="relative humidity sweep at the design "
                                                 "temperature, within [0, 100] (the design in dry "
                                                 "air); none: no humidity sweep", unit="%",
                    range=(0.0, 100.0))
    humidity_tol_pct: Number = _f(1.0, doc="humidity margin tolerance", unit="%", gt=0,
                    range=(1e-6, 100.0))
    damping_factor: Interval = _f((0.5, 2.0), doc="modal damping factor sweep (geometric)",
                                  unit="-",
                    range=_FACTOR)
    damping_search: Interval = _f((0.05, 20.0), doc="damping margin search range", unit="-",
                    range=_FACTOR)
    damping_tol: Number = _f(0.01, doc="damping margin tolerance", unit="-", gt=0,
                    range=(1e-9, 10.0))
    dimension_factor: Interval = _f((0.98, 1.02), doc="room dimension factor sweep", unit="-",
                    range=_FACTOR)
    dimension_search: Interval = _f((0.8, 1.2), doc="dimension margin search range", unit="-",
                    range=_FACTOR)
    dimension_tol: Number = _f(0.001, doc="dimension margin tolerance", unit="-", gt=0,
                    range=(1e-9, 10.0))
    wall_factor: Interval = _f((0.5, 1.5), doc="wall impedance factor sweep (FEM truths with "
                                               "impedance walls only)", unit="-", range=_FACTOR)
    wall_search: Interval = _f((0.05, 20.0), doc="wall margin search range", unit="-",
                    range=_FACTOR)
    wall_tol: Number = _f(0.01, doc="wall margin tolerance", unit="-", gt=0, range=(1e-9, 10.0))
    position_radius_m: Number = _f(0.05, doc="largest transducer displacement of the position "
                                             "sweep", unit="m", gt=0, range=(1e-6, 1000.0))
    position_search_m: Number = _f(1.0, doc="position margin search range (0 to this)", unit="m",
                                   gt=0, range=(1e-6, 1000.0))
    position_tol_m: Number = _f(0.002, doc="position margin tolerance", unit="m", gt=0,
                    range=(1e-9, 1000.0))
    n_directions: int = _f(8, doc="random directions per displacement (the worst counts)", ge=1,
                    range=(1, 10000))
    moved: _Names | None = _f(None, doc="the transducers that move (default: the control sources "
                                        "and the microphones)")
    obstacles: _Boxes | None = _f(None, doc="FEM truths: boxes of furniture [[xmin, xmax], [ymin, "
                                            "ymax](, [zmin, zmax])], each put into the room alone "
                                            "(its cells removed, rigid surfaces)", unit="m",
                    range=COORD_RANGE_M)
    samples: int = _f(200, doc="Monte Carlo samples", ge=1, range=(1, 10**6))
    seed: int = _f(20240611, doc="seed of the random directions and the Monte Carlo", ge=0,
                    range=(0, 2**63 - 1))
    mc_temperature_degC: Interval = _f((10.0, 30.0), doc="Monte Carlo temperature range",
                                       unit="degC", range=_TEMP)
    mc_position_radius_m: Number = _f(0.05, doc="Monte Carlo displacement radius", unit="m", ge=0,
                    range=(0.0, 1000.0))
    mc_damping_factor: Interval = _f((0.7, 1.4), doc="Monte Carlo damping factor range", unit="-",
                    range=_FACTOR)

    @model_validator(mode="after")
    def _ranges(self):
        for key in type(self).model_fields:
            value = getattr(self, key)
            if isinstance(value, tuple) and len(value) == 2 and key not in ("moved", "obstacles"):
                lo, hi = value
                if not lo < hi:
                    raise FieldError((key,), f"{key} = {list(value)}: give [lo, hi] with lo < hi")
        for key, design in (("temperature_search_degC", T_DESIGN_DEGC), ("damping_search", 1.0),
                            ("dimension_search", 1.0), ("wall_search", 1.0)):
            lo, hi = getattr(self, key)
            if not lo < design < hi:
                raise FieldError((key,), f"{key} = [{lo:g}, {hi:g}] must hold the design point "
                                         f"{design:g} (the margin is searched either side of it)")
        for key in ("damping_factor", "damping_search", "wall_factor", "wall_search",
                    "dimension_factor", "dimension_search", "mc_damping_factor"):
            if getattr(self, key)[0] <= 0:
                raise FieldError((key,), f"{key} = {list(getattr(self, key))}: factors must be > 0")
        for i, box in enumerate(self.obstacles or ()):
            if any(not lo < hi for lo, hi in box):
                raise FieldError(("obstacles", i), f"obstacle {i + 1} {[list(b) for b in box]}: "
                                                   f"every interval [min, max] needs min < max")
        h = self.humidity_pct
        if h is not None and not 0.0 <= h[0] < h[1] <= 100.0:
            raise FieldError(("humidity_pct",), f"humidity_pct = {list(h)}: give [lo, hi] with "
                                                f"0 <= lo < hi <= 100 (percent relative humidity)")
        if self.temperature_search_degC[0] <= -273.15:
            raise FieldError(("temperature_search_degC",), "temperatures must lie above absolute "
                                                           "zero (-273.15 degC)")
        return self

    @classmethod
    def from_mapping(cls, data) -> "RobustnessConfig":
        """Options from a ``[robustness]`` mapping (``None``: the defaults); unknown keys and bad
        values raise :class:`~acoustics_casadi.config.errors.ConfigError` naming the key."""
        if data is None:
            return cls()
        if isinstance(data, cls):
            return data

        try:
            return cls.model_validate({k: _tupled(v) for k, v in dict(data).items()})
        except ValidationError as exc:
            known = ", ".join(cls.model_fields)
            msgs = []
            for e in exc.errors():
                key = ".".join(str(p) for p in e["loc"]) or "[robustness]"
                text = e["msg"]
                if e["type"] == "extra_forbidden":
                    text = f"unknown key; allowed: {known}"
                msgs.append(f"[robustness] {key}: {text}")
            raise ConfigError("; ".join(msgs)) from None

    def replace(self, **changes) -> "RobustnessConfig":
        """A copy with ``changes``, validated again."""
        return type(self).from_mapping(self.model_dump() | changes)
