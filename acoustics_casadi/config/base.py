"""The building blocks of the model-file schema: the strict frozen table, documented fields.

:class:`Table` refuses unknown keys, converts nothing (no string to number, no bool as a number),
accepts finite numbers only and is frozen; :func:`_f` makes a field with its description and unit
(``json_schema_extra["unit"]``) and, for numbers, the physical range a real model stays inside
(``json_schema_extra["range"]``, checked by :meth:`Table._in_range`: a value outside is refused
with ``key = value unit is outside lo-hi unit``), from which
:mod:`acoustics_casadi.config.reference` writes the reference of the keys.
"""

from __future__ import annotations

import typing
from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from acoustics_casadi.config.errors import ConfigError, FieldError

__all__ = ["table_type", "Table", "Number", "Vector", "Interval", "LENGTH_RANGE_M",
           "LENGTH_HINT", "COORD_RANGE_M", "ZETA", "fmt_number", "range_message"]

#: A modal damping ratio: 0 (undamped) ... 0.5, a loss a room never exceeds (the keyword arguments
#: of :func:`_f`).
ZETA = dict(ge=0, lt=1, range=(0.0, 0.5))


# ----------------------------------------------------------------------------- field helpers
def _tupled(value):
    """TOML arrays (lists) as tuples, recursively, so that a frozen model holds no mutable list."""
    if isinstance(value, list):
        return tuple(_tupled(v) for v in value)
    return value


def _f(default=..., *, doc: str, unit: str = "", range: tuple | None = None, hint: str = "",
       infinite: str = "", **constraints):
    """A field with its description and unit (``...``: required).

    ``range = (lo, hi)``: the physical range of a number (of every number of an array, of
    ``|z|`` of a complex value), inclusive, in ``unit``; ``hint`` is added to the message of a
    value outside it (a likely cause, e.g. millimetres typed as metres). ``infinite``: what
    ``inf`` means for this field (e.g. "a sealed room"); then ``inf`` is accepted beside the range.
    """
    extra = {"unit": unit}
    if infinite:
        extra["infinite"] = infinite
        constraints["allow_inf_nan"] = True
    if range is not None:
        extra["range"] = (range[0], range[1])
        extra["hint"] = hint
    return Field(default, description=doc, json_schema_extra=extra, **constraints)


#: Lengths of a room (sides, extents, heights, coordinates): 1 cm ... 1 km, m.
LENGTH_RANGE_M = (0.01, 1000.0)
LENGTH_HINT = "a room is measured in metres (1400 mm is 1.4 m)"
#: Coordinates of points of the room, m.
COORD_RANGE_M = (-1000.0, 1000.0)

Number = float  # strict mode: an integer is taken as a number, a bool or a string is not
Vector = Annotated[tuple[Number, ...], BeforeValidator(_tupled), Field(min_length=2, max_length=3)]
Interval = Annotated[tuple[Number, Number], BeforeValidator(_tupled)]


def fmt_number(x) -> str:
    """A number for a message: ``1e+300``, ``340``, a huge integer as ``1.2e+29``."""
    if isinstance(x, complex):
        return f"{x.real:g}{x.imag:+g}j"
    try:
        return format(x, "g")
    except OverflowError:                             # an integer too large for a float
        digits = str(abs(int(x)))
        return f"{'-' if x < 0 else ''}{digits[0]}.{digits[1:3]}e+{len(digits) - 1}"


def _numbers(value, path=()):
    """``(path, number)`` of every number inside a value (tuples and dicts walked; complex
    numbers as ``|z|``; bools, strings and None skipped)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        yield path, value
    elif isinstance(value, complex):
        yield path, abs(value)
    elif isinstance(value, tuple):
        for i, v in enumerate(value):
            yield from _numbers(v, path + (i,))
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from _numbers(v, path + (k,))


def range_message(key: str, value, unit: str, lo, hi, hint: str = "") -> str:
    """The message of a number out of its range: key, value, unit, the range and the fix (and the
    hint, if any)."""
    u = f" {unit}" if unit and unit not in ("-", "") else ""
    fix = f"; {hint}" if hint else ""
    return (f"{key} = {fmt_number(value)}{u} is outside {fmt_number(lo)} ... {fmt_number(hi)}{u}:"
            f" give a value in that range{fix}")


class Table(BaseModel):
    """One TOML table: unknown keys refused, values checked strictly (no string-to-number
    conversion, no bool as a number), finite numbers only, frozen after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False,
                              validate_default=False)

    @model_validator(mode="after")
    def _in_range(self):
        """Every number inside the physical range of its field (``_f(range=...)``)."""
        for key, field in type(self).model_fields.items():
            extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
            if "range" not in extra:
                continue
            lo, hi = extra["range"]
            for path, x in _numbers(getattr(self, key)):
                if extra.get("infinite") and x == float("inf"):
                    continue
                if not lo <= x <= hi:
                    name = key + "".join(f"[{p}]" if isinstance(p, int) else f".{p}"
                                         for p in path)
                    raise FieldError((key,) + path, range_message(
                        name, x, extra.get("unit", ""), lo, hi, extra.get("hint", "")))

        return self

    def model_copy(self, *, update=None, deep=False):
        """A copy; ``update`` is refused (it would skip validation): use
        :meth:`ModelConfig.replace`, which validates the changed model file again."""
        if update:
            raise ConfigError(f"{type(self).__name__}.model_copy(update=...) skips validation: "
                              f"use ModelConfig.replace(...), which validates the changes")
        return super().model_copy(deep=deep)


def table_type(annotation):
    """The pydantic model inside an annotation (``X | None``, ``tuple[X, ...]``,
    ``Annotated[X, ...]``), or None.

    Examples
    --------
    >>> class T(Table):
    ...     x: float = 1.0
    >>> table_type(T | None) is T, table_type(tuple[T, ...]) is T, table_type(float)
    (True, True, None)
    """
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = table_type(arg)
        if found is not None:
            return found
    return None
