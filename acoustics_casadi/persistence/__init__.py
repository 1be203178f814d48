"""persistence: the typed results of a run (:class:`RunResult`, what ``results.json`` holds,
one :class:`ControllerResult` per design) and the files they go to (JSON/CSV writers, the
results-folder marker, the atomic output folder).

The band edges of ``results.json`` for a model with 3 nominal modes (the residual band starts
at truth mode 4), typed and as JSON:

>>> from acoustics_casadi import persistence
>>> from acoustics_casadi.analysis.metrics import frequency_bands
>>> edges = persistence.BandEdges.of(frequency_bands([121.4, 145.3, 189.4, 242.9], 3), 1000.0)
>>> edges.residual.first_mode, edges.to_json()["residual"]
(4, {'first_mode': 4, 'f_low_hz': 242.9, 'f_high_hz': 1000.0})
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "RunResult": "acoustics_casadi.persistence.results",
    "ControllerResult": "acoustics_casadi.persistence.results",
    "BandEdges": "acoustics_casadi.persistence.bands",
})
