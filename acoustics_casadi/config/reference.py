"""The reference of every model-file key, generated from the schema (:mod:`.schema`).

:func:`reference_markdown` gives one markdown table row per key: the TOML table, the key, its
TOML type, unit, default, the allowed range or values and its description, so the documentation
cannot drift from what :func:`acoustics_casadi.config.load_model` accepts.
"""

from __future__ import annotations

import types
import typing
from typing import Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from acoustics_casadi.config import schema
from acoustics_casadi.config.base import fmt_number, table_type

__all__ = ["reference_rows", "reference_markdown"]

_HEADER = ("table", "key", "type", "unit", "default", "allowed", "description")


def _args(annotation):
    return [a for a in typing.get_args(annotation) if a is not type(None)]


def _is_optional(annotation) -> bool:
    return (typing.get_origin(annotation) in (Union, types.UnionType)
            and type(None) in typing.get_args(annotation))


def _unwrap(annotation):
    """``Annotated[X, ...]`` -> ``(X, [metadata])``."""
    meta = []
    while typing.get_origin(annotation) is typing.Annotated:
        meta += list(annotation.__metadata__)
        annotation = typing.get_args(annotation)[0]
    return annotation, meta


def _type(annotation) -> str:
    annotation, meta = _unwrap(annotation)
    for m in meta:
        extra = getattr(m, "json_schema_extra", None)
        if isinstance(extra, dict) and "toml_type" in extra:
            return extra["toml_type"]
    origin = typing.get_origin(annotation)
    if origin in (Union, types.UnionType):
        return " or ".join(dict.fromkeys(_type(a) for a in _args(annotation)))
    if origin is Literal:
        values = typing.get_args(annotation)
        return "integer" if all(isinstance(v, int) and not isinstance(v, bool) for v in values) \
            else "string"
    if origin is tuple:
        inner = [a for a in typing.get_args(annotation) if a is not Ellipsis]
        if inner and all(_type(a) == "number" for a in inner) and Ellipsis not in \
                typing.get_args(annotation):
            return f"[{', '.join('number' for _ in inner)}]"
        return f"array of {_type(inner[0])}" if inner else "array"
    if origin is dict:
        return f"table of {_type(typing.get_args(annotation)[1])}"
    return {str: "string", int: "integer", float: "number", bool: "boolean",
            complex: "number or [re, im]"}.get(annotation, getattr(annotation, "__name__", "?"))


_OPS = ((at.Gt, "gt", ">"), (at.Ge, "ge", ">="), (at.Lt, "lt", "<"), (at.Le, "le", "<="))


def _constraints(meta, prefix="", text=False) -> list[str]:
    out = []
    flat = []
    for m in meta:  # Field(...) inside Annotated keeps its constraints in .metadata
        flat += list(m.metadata) if isinstance(m, FieldInfo) else [m]
    for m in flat:
        if text and isinstance(m, at.MinLen) and m.min_length == 1:
            out.append("non-empty")
            continue
        for cls, attr, op in _OPS:
            if isinstance(m, cls):
                out.append(f"{prefix}{op} {getattr(m, attr):g}")
        if isinstance(m, at.MinLen):
            out.append(f"{prefix}at least {_items(m.min_length)}")
        if isinstance(m, at.MaxLen):
            out.append(f"{prefix}at most {_items(m.max_length)}")
    return out


def _items(n: int) -> str:
    return "1 item" if n == 1 else f"{n} items"


def _allowed(field) -> str:
    annotation, meta = _unwrap(field.annotation)
    text = _type(field.annotation) == "string"
    parts = _constraints(list(field.metadata) + meta, text=text)
    extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
    if "range" in extra:                      # the physical range (Table._in_range checks it)
        lo, hi = extra["range"]
        parts.append(f"{fmt_number(lo)} ... {fmt_number(hi)}")
    if extra.get("infinite"):
        parts.append(f"inf ({extra['infinite']})")

    for a in _args(annotation) if _is_optional(annotation) else [annotation]:
        a, m = _unwrap(a)
        parts += _constraints(m, text=text)
        if typing.get_origin(a) is Literal:
            parts.append(" \\| ".join(str(v) for v in typing.get_args(a)))
        if typing.get_origin(a) is tuple:
            for inner in typing.get_args(a):
                if inner is not Ellipsis:
                    parts += _constraints(_unwrap(inner)[1], "each ")
    return "; ".join(dict.fromkeys(parts))


def _default(field) -> str:
    if field.default is PydanticUndefined:
        return "required"
    value = field.default
    if value is None:
        return "none"
    if isinstance(value, BaseModel):
        return "(table defaults)"
    if isinstance(value, tuple):
        return "[]" if not value else str(list(value))
    if isinstance(value, dict):
        return "{}" if not value else str(value)
    if isinstance(value, str):
        return f'"{value}"'
    return f"{value:g}" if isinstance(value, float) else str(value)


def _rows_of(cls, table: str) -> list[tuple]:
    rows = []
    for key, field in cls.model_fields.items():
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        rows.append((table, key, _type(field.annotation), extra.get("unit") or "-", _default(field),
                     _allowed(field), field.description or ""))
    return rows


def reference_rows() -> list[tuple]:
    """Every key of a model file: ``(table, key, type, unit, default, allowed, description)``."""
    rows = _rows_of(schema.ModelSection, "[model]")
    for kind, cls in schema._GEOMETRIES.items():
        rows += _rows_of(cls, f'[geometry] kind = "{kind}"')
    for name, field in schema.ModelConfig.model_fields.items():
        if name in ("model", "geometry"):
            continue
        cls = table_type(field.annotation)
        if cls is schema.WeightsConfig:
            for sub in cls.model_fields:
                rows += _rows_of(schema.FilterConfig, f"[weights.{sub}]")
            rows += _rows_of(schema.MeasuredWeightConfig, '[weights.actuator] kind = "measured"')
        elif name in ("sources", "sensors"):
            rows += _rows_of(cls, f"[[{name}]]")
        else:
            rows += _rows_of(cls, f"[{name}]")
            for sub, f in cls.model_fields.items():      # sub-tables, e.g. [transducers.microphone]
                inner = table_type(f.annotation)
                if inner is not None:
                    rows += _rows_of(inner, _sub_label(name, sub, f.annotation))
    return rows


def _sub_label(name: str, sub: str, annotation) -> str:
    """``[t.sub]``, ``[t.sub.<name>]`` for a table of tables, ``[[t.sub]]`` for an array of them."""
    annotation = _unwrap(annotation)[0]
    for a in _args(annotation) if _is_optional(annotation) else [annotation]:
        origin = typing.get_origin(_unwrap(a)[0])
        if origin is dict:
            return f"[{name}.{sub}.<name>]"
        if origin is tuple:
            return f"[[{name}.{sub}]]"
    return f"[{name}.{sub}]"


def reference_markdown() -> str:
    """The reference of the model-file keys as one markdown table (units SI, frequencies Hz).

    Returns
    -------
    str
        A header row, the separator and one row per key; ``|`` inside cells is escaped.

    Examples
    --------
    One row per key, with its unit and range:

    >>> text = reference_markdown()
    >>> text.splitlines()[0]
    '| table | key | type | unit | default | allowed | description |'
    >>> '| [geometry] kind = "rectangle" | lx | number | m |' in text
    True
    """
    def cell(text):
        return str(text).replace("|", "\\|").replace("\\\\|", "\\|")

    lines = ["| " + " | ".join(_HEADER) + " |", "|" + "---|" * len(_HEADER)]
    for row in reference_rows():
        lines.append("| " + " | ".join(cell(c) for c in row) + " |")
    return "\n".join(lines) + "\n"
