"""persistence: the typed results of a run (:class:`RunResult`, what ``results.json`` holds,
one :class:`ControllerResult` per design) and the files they go to (JSON/CSV writers, the
results-folder marker, the atomic output folder).

>>> from acoustics_casadi import persistence
>>> "controllers" in persistence.RunResult.__dataclass_fields__
True
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "RunResult": "acoustics_casadi.persistence.results",
    "ControllerResult": "acoustics_casadi.persistence.results",
    "BandEdges": "acoustics_casadi.persistence.bands",
})
