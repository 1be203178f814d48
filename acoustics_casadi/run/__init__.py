"""run: the ``run`` job in stages. A model file becomes physics objects (:mod:`.build`), the
designs are made (:mod:`.designs`), closed with the truth model and measured
(:mod:`.evaluate`), summarised into a :class:`~acoustics_casadi.persistence.results.RunResult`
and written (:mod:`.outputs`); :func:`compute_run` and :func:`run_model` do all of it.
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "compute_run": "acoustics_casadi.run.pipeline",
    "run_model": "acoustics_casadi.run.pipeline",
    "RunData": "acoustics_casadi.run.pipeline",
    "design_requests": "acoustics_casadi.run.designs",
})
