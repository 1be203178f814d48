"""studies: applications over the stages of a run. ``robustness``: the designs of a model file
against perturbed truth models (temperature, positions, damping, furniture; Monte Carlo on Dask)."""
