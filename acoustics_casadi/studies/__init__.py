"""studies: applications over the stages of a run. :mod:`.robustness`: the designs of a model
file against perturbed truth models (temperature, positions, damping, furniture; Monte Carlo on
Dask), ``run_robustness`` / ``compute_robustness`` (also ``acoustics_casadi.run_robustness``).
"""

from acoustics_casadi.core.lazy import lazy_exports

# run_robustness and compute_robustness join __all__ once their docstrings have Examples
__getattr__, __dir__, __all__ = lazy_exports(__name__, {})
