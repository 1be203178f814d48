"""The JSON form of the typed results (what ``results.json`` holds).

:class:`JsonForm` gives every result :meth:`~JsonForm.to_json` (``dataclasses.asdict``, numpy
values turned into Python ones, NaN/inf into ``null``, :func:`optional` fields left out when
``None``, the deprecated aliases of the band metrics added, see
:mod:`acoustics_casadi.persistence.results`). In Python a result's values are its attributes
(``result.controllers[0].gamma``); the JSON keys are the attribute names.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field

from acoustics_casadi.analysis.metrics import with_deprecated_aliases
from acoustics_casadi.persistence.files import json_clean

__all__ = ["JsonForm", "optional"]


def optional(default=None):
    """A dataclass field left out of the JSON when it is ``None``."""
    return field(default=default, metadata={"optional": True})


class JsonForm:
    """The JSON form of a result dataclass (:meth:`to_json`); its values are read as attributes.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Band(JsonForm):
    ...     f_hz: float
    ...     note: str | None = optional()
    >>> Band(float("nan")).to_json(), Band(125.0, "mode 1").to_json()
    ({'f_hz': None}, {'f_hz': 125.0, 'note': 'mode 1'})
    """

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
