"""The base of the typed results: read access by JSON key and the JSON form of a dataclass.

:class:`_Keyed` gives every result ``result["key"]``, ``result.get("key")``, ``result.items()``
and :meth:`~_Keyed.to_json` (``dataclasses.asdict``, numpy values turned into Python ones,
NaN/inf into ``null``, :func:`optional` fields left out when ``None``, the deprecated aliases
of the band metrics added, see :mod:`acoustics_casadi.persistence.results`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import field

from acoustics_casadi.analysis.metrics import with_deprecated_aliases
from acoustics_casadi.persistence.files import json_clean

__all__ = ["optional"]


def optional(default=None):
    """A dataclass field left out of the JSON when it is ``None``."""
    return field(default=default, metadata={"optional": True})


class _Keyed:
    """Read access by JSON key (``r["name"]``, ``r.get("name")``) for scripts written against
    the former dictionaries."""

    def __getitem__(self, key):
        if key not in {f.name for f in dataclasses.fields(self)}:
            raise KeyError(key)  # the mapping protocol: get() and callers' `in` rely on KeyError
        return getattr(self, key)

    def get(self, key, default=None):
        try:
            v = self[key]
        except KeyError:
            return default
        return default if v is None else v

    def __contains__(self, key):
        return self.get(key) is not None

    def keys(self):
        return self.to_json().keys()

    def items(self):
        """``(key, JSON value)`` pairs, as in ``results.json``."""
        return self.to_json().items()

    def to_json(self) -> dict:
        """JSON-ready data (``asdict``, cleaned, optional ``None`` fields left out, the
        deprecated aliases of the band metrics added; see the module docstring)."""
        return with_deprecated_aliases(json_clean(_prune(self, dataclasses.asdict(self))))


def _prune(obj, data):
    """Drop the optional ``None`` fields of ``obj`` (and of nested results) from ``data``."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if v is None and f.metadata.get("optional"):
                continue
            out[f.name] = _prune(v, data[f.name])
        return out
    if isinstance(obj, dict):
        return {k: _prune(v, data[k]) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_prune(v, d) for v, d in zip(obj, data)]
    return data
