"""core: what every layer stands on. The errors, argument checks, the air's speed of sound,
the frequency-response engine of state-space systems, BLAS thread limits, the progress display
and the lazy package faces (:func:`lazy_exports`).

>>> from acoustics_casadi import core
>>> round(float(core.speed_of_sound(20.0)), 1)        # dry air at 20 degC, m/s
343.2
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "lazy_exports": "acoustics_casadi.core.lazy",
    "speed_of_sound": "acoustics_casadi.core.air",
    "positive": "acoustics_casadi.core.checks",
    "FreqResp": "acoustics_casadi.core.freqresp",
    "blas_threads": "acoustics_casadi.core.threads",
    "Progress": "acoustics_casadi.core.progress",
})
