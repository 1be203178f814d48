"""run: the ``run`` job in stages. A model file becomes physics objects (:mod:`.build`, the
plants in :mod:`.plants`) and the few values the later stages need (:mod:`.settings`), the
designs are made (:mod:`.designs`), closed with the truth model and measured
(:mod:`.evaluate`), summarised into a :class:`~acoustics_casadi.persistence.results.RunResult`
and written (:mod:`.outputs`);
:func:`compute_run` and :func:`run_model` do all of it.

A tiny model file (3 nominal modes, an analytic truth with 5, the default LQG design), in memory:

>>> from acoustics_casadi import config, run
>>> data = run.compute_run(config.parse_model('''model.name = "tiny"
... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
... sources = [{name = "primary", role = "primary", point = [0, 0]},
...            {name = "control", role = "control", point = [1.40, 1.17]}]
... sensors = [{name = "mic", position = [1.34, 1.11]}]
... nominal.n_modes = 3
... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
... simulation = {duration_s = 0.05, n_samples = 50}'''))
>>> [(c.name, c.stable_with_truth) for c in data.results.controllers]
[('lqg', True)]
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "compute_run": "acoustics_casadi.run.pipeline",
    "run_model": "acoustics_casadi.run.pipeline",
    "RunData": "acoustics_casadi.run.pipeline",
    "design_requests": "acoustics_casadi.run.designs",
})
