"""Controllers a DSP can run: order reduction, discrete time with the loop delay, second-order
sections, C code and the sampled-data verification with the truth model.

Modules: :mod:`~acoustics_casadi.implement.discretise` (ZOH, Tustin, the delay, the two design
routes), :mod:`~acoustics_casadi.implement.reduce` (balanced truncation, the lowest order),
:mod:`~acoustics_casadi.implement.sos` (the cascade), :mod:`~acoustics_casadi.implement.codegen`
(C), :mod:`~acoustics_casadi.implement.sampled` (the sampled loop),
:mod:`~acoustics_casadi.implement.design` (all of it from plain objects) and
:mod:`~acoustics_casadi.implement.export` (the export folder).
"""
