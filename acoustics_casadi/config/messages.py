"""A model file's validation errors as one line each: ``FILE, line N: key.path: message``.

pydantic's error locations (paths of table names, keys and array indices) are looked up in the
TOML text (:class:`_Lines`), so the message points at the key at fault, or at its table when the
key is missing; the messages say what was given and what is accepted (the type, the range, the
kinds of a table). :mod:`.loading` raises them.
"""

from __future__ import annotations

import re

from pydantic import ValidationError

from acoustics_casadi.config import schema
from acoustics_casadi.config.base import fmt_number, range_message, table_type
from acoustics_casadi.config.errors import ConfigError, FieldError
from acoustics_casadi.config.schema import ModelConfig

__all__: list = []          # used by .loading and .cost (their error messages)


# ----------------------------------------------------------------------------- line lookup
class _Lines:
    """Finds the line of a key in the TOML text (for error messages).

    ``where[(table..., key)]`` is the first line of each table header and each key; an array of
    tables ``[[sources]]`` gives paths ``("sources", 0, ...)``, ``("sources", 1, ...)``.
    """

    _header = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\]?")
    _key = re.compile(r"^\s*([A-Za-z0-9_.\-\"' ]+?)\s*=")

    def __init__(self, text: str):
        self.where: dict[tuple, int] = {}
        counts: dict[tuple, int] = {}
        table: tuple = ()
        for lineno, line in enumerate(text.splitlines(), start=1):
            m = self._header.match(line)
            if m:
                name = tuple(p.strip().strip("\"'") for p in m.group(2).split("."))
                if m.group(1) == "[[":
                    k = counts.get(name, 0)
                    counts[name] = k + 1
                    table = name + (k,)
                else:
                    table = name
                self.where.setdefault(table, lineno)
                continue
            m = self._key.match(line)
            if m:
                key = tuple(p.strip().strip("\"'") for p in m.group(1).split("."))
                self.where.setdefault(table + key, lineno)

    def line(self, path: tuple) -> int | None:
        """The line of ``path``, else of its nearest enclosing key or table that is in the text."""
        path = tuple(path)
        while path:
            if path in self.where:
                return self.where[path]
            path = path[:-1]
        return None


# ----------------------------------------------------------------------------- messages
def _dotted(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _table_label(path) -> str:
    if not path:
        return "the model file"
    if isinstance(path[-1], int):
        return f"[[{_dotted(path[:-1])}]] #{path[-1] + 1}"
    return f"[{_dotted(path)}]"


def _model_at(path):
    """The schema class of the table at ``path`` (a location with tags stripped), or None."""
    cls = ModelConfig
    for p in path:
        if isinstance(p, int):
            continue
        field = cls.model_fields.get(p) if isinstance(cls, type) else None
        if field is None:
            return None
        cls = table_type(field.annotation)
    return cls


def _short(value, limit: int = 60) -> str:
    """``repr(value)``, a huge integer as ``1.23e+29``, cut to ``limit`` characters."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        return fmt_number(value)
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _got(value) -> str:
    return f"got {type(value).__name__} {_short(value)}" if not isinstance(value, dict) \
        else "got a table"


_TYPES = {"float_type": "a number", "int_type": "an integer", "string_type": "a string",
          "bool_type": "true or false", "tuple_type": "an array", "list_type": "an array",
          "dict_type": "a table", "model_type": "a table", "model_attributes_type": "a table",
          "int_from_float": "an integer", "complex_type": "a number or [re, im]"}
_OPS = {"greater_than": (">", "gt"), "greater_than_equal": (">=", "ge"),
        "less_than": ("<", "lt"), "less_than_equal": ("<=", "le")}


def _describe(err: dict, loc: tuple, cls_at, tag: str | None) -> tuple[tuple, str]:
    """``(path, message)`` of one pydantic error at location ``loc`` (tags stripped)."""
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind == "value_error" and isinstance(ctx.get("error"), FieldError):
        fe = ctx["error"]
        return loc + fe.path, fe.message
    found = _describe_table(kind, ctx, loc, cls_at, tag)
    if found is None:
        found = _describe_value(kind, ctx, value, loc, cls_at)
    if found is not None:
        return found
    if kind == "value_error":
        return loc, str(ctx.get("error", err["msg"]))
    return loc, err["msg"]


def _describe_table(kind: str, ctx: dict, loc: tuple, cls_at, tag: str | None):
    """``(path, message)`` of an error in a table's make-up (a key unknown or missing, an
    unknown geometry kind), or None for another kind of error."""
    key = loc[-1] if loc else None
    if kind == "extra_forbidden":
        parent = loc[:-1]
        cls = cls_at(parent)
        allowed = ", ".join(cls.model_fields) if cls is not None else ""
        if not parent:
            return loc, f"unknown table or key {key!r}; allowed: {allowed}"
        if parent == ("weights",):
            return loc, f"unknown table [weights.{key}]; allowed: {allowed}"
        for_kind = f" (kind = \"{tag}\")" if tag and parent == ("geometry",) else ""
        return loc, (f"unknown key {key!r} in {_table_label(parent)}{for_kind}; allowed keys: "
                     f"{allowed}")
    if kind == "missing":
        cls = cls_at(loc[:-1])
        field = cls.model_fields.get(key) if cls is not None else None
        if len(loc) == 1 and cls is ModelConfig:
            return loc, f"the model file needs a [{key}] table"
        doc = f" ({field.description})" if field is not None and field.description else ""
        for_kind = f" of kind \"{tag}\"" if tag and loc[:-1] == ("geometry",) else ""
        return loc, f"{_table_label(loc[:-1])}{for_kind} needs the key {key!r}{doc}"
    if kind == "union_tag_invalid":
        return loc + ("kind",), (f"unknown geometry kind {ctx.get('tag')!r}; use one of "
                                 f"{', '.join(schema.GEOMETRY_KINDS)}")
    if kind == "union_tag_not_found":
        return loc, (f"[geometry] needs the key 'kind' ({' | '.join(schema.GEOMETRY_KINDS)})")
    return None


def _describe_value(kind: str, ctx: dict, value, loc: tuple, cls_at):
    """``(path, message)`` of an error in one value (its type, range, length or choice), or
    None for another kind of error."""
    key = loc[-1] if loc else None
    if kind == "float_type" and isinstance(value, int) and not isinstance(value, bool):
        cls = cls_at(loc[:-1]) if isinstance(key, str) else None
        field = cls.model_fields.get(key) if cls is not None else None
        extra = field.json_schema_extra if field is not None else None
        if isinstance(extra, dict) and "range" in extra:
            return loc, range_message(key, value, extra.get("unit", ""), *extra["range"],
                                      extra.get("hint", ""))
        return loc, (f"{fmt_number(value)} is too large for a number (an integer of "
                     f"{len(str(abs(value)))} digits)")

    if kind in _TYPES:
        return loc, f"must be {_TYPES[kind]}, {_got(value)}"
    if kind in _OPS:
        op, name = _OPS[kind]
        return loc, f"must be {op} {ctx.get(name):g}, got {_short(value)}"
    if kind == "string_too_short":
        return loc, "must not be empty"
    if kind == "finite_number":
        return loc, f"must be a finite number, got {_short(value)}"
    if kind == "literal_error":
        expected = ctx.get("expected")
        if loc == ("weights", "actuator", "kind"):                # the union's other member
            expected = expected.replace(" or ", ", ") + " or 'measured'"
        return loc, f"must be {expected}, got {_short(value)}"

    if kind in ("too_short", "too_long"):
        n = ctx.get("actual_length")
        want = (f"at most {ctx.get('max_length')}" if kind == "too_long" else
                f"at least {ctx.get('min_length')}")
        if isinstance(key, str) and key in ("position", "point"):
            return loc, f"needs 2 (x, y) or 3 (x, y, z) coordinates, got {n}"
        return loc, f"needs {want} items, got {n}"
    return None


_WEIGHT_TAGS = ("prototype", "measured")


def _strip_tags(loc: tuple) -> tuple[tuple, str | None]:
    """Drop the union tags pydantic puts in locations (``geometry.rectangle.lx``,
    ``weights.actuator.measured.order``)."""
    if len(loc) >= 2 and loc[0] == "geometry" and loc[1] in schema.GEOMETRY_KINDS:
        return ("geometry",) + tuple(loc[2:]), loc[1]
    if len(loc) >= 3 and tuple(loc[:2]) == ("weights", "actuator") and loc[2] in _WEIGHT_TAGS:
        return ("weights", "actuator") + tuple(loc[3:]), loc[2]
    return tuple(loc), None


def _config_error(exc: ValidationError, lines: _Lines, source: str,
                  changed: set | None = None) -> ConfigError:
    """One line for the first problem (in file order) of a validation error."""
    found = []
    for err in exc.errors(include_url=False):
        loc, tag = _strip_tags(err["loc"])

        def cls_at(path, tag=tag):
            if path == ("geometry",) and tag is not None:
                return schema._GEOMETRIES[tag]
            if path == ("weights", "actuator") and tag == "measured":
                return schema.MeasuredWeightConfig
            return _model_at(path)

        path, message = _describe(err, loc, cls_at, tag)
        line = None
        if not (changed and any(path[:len(c)] == c for c in changed)):
            line = lines.line(path)
        # a wrong kind explains the table's other problems (keys of another kind): it goes first
        first = 0 if path and path[-1] == "kind" else 1
        found.append(((first, line if line is not None else 10**9), line, path, message))
    found.sort(key=lambda f: f[0])
    _, line, path, message = found[0]
    where = source + (f", line {line}" if line is not None else "")
    more = f" (and {len(found) - 1} more problem{'s' * (len(found) > 2)})" if len(found) > 1 else ""
    label = f"{_dotted(path)}: " if path else ""
    return ConfigError(f"{where}: {label}{message}{more}")


# ----------------------------------------------------------------------------- entry points
