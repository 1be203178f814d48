"""The building blocks of the model-file schema: the strict frozen table, documented fields.

:class:`Table` refuses unknown keys, converts nothing (no string to number, no bool as a number),
accepts finite numbers only and is frozen; :func:`_f` makes a field with its description and unit
(``json_schema_extra["unit"]``), from which :mod:`acoustics_casadi.config.reference` writes the
reference of the keys.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from acoustics_casadi.core.errors import InputError

__all__ = ["ConfigError", "Table", "Number", "Vector", "Interval"]


class ConfigError(InputError):
    """A model file that cannot be used; the message names the file, line and key."""


# ----------------------------------------------------------------------------- field helpers
def _tupled(value):
    """TOML arrays (lists) as tuples, recursively, so that a frozen model holds no mutable list."""
    if isinstance(value, list):
        return tuple(_tupled(v) for v in value)
    return value


def _f(default=..., *, doc: str, unit: str = "", **constraints):
    """A field with its description and unit (``...``: required)."""
    return Field(default, description=doc, json_schema_extra={"unit": unit}, **constraints)


Number = float  # strict mode: an integer is taken as a number, a bool or a string is not
Vector = Annotated[tuple[Number, ...], BeforeValidator(_tupled), Field(min_length=2, max_length=3)]
Interval = Annotated[tuple[Number, Number], BeforeValidator(_tupled)]


class Table(BaseModel):
    """One TOML table: unknown keys refused, values checked strictly (no string-to-number
    conversion, no bool as a number), finite numbers only, frozen after validation."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False,
                              validate_default=False)

    def model_copy(self, *, update=None, deep=False):
        """A copy; ``update`` is refused (it would skip validation): use
        :meth:`ModelConfig.replace`, which validates the changed model file again."""
        if update:
            raise ConfigError(f"{type(self).__name__}.model_copy(update=...) skips validation: "
                              f"use ModelConfig.replace(...), which validates the changes")
        return super().model_copy(deep=deep)

