"""The error of :mod:`acoustics_casadi.implement`.

:class:`ImplementError` is a controller that cannot be put on a DSP as asked: a sample rate,
latency or discretisation method, a reduction order, a reduced controller that destabilises the
truth model, a controller that is not a SISO cascade of sections, an export folder that is taken
(an :class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["ImplementError"]


class ImplementError(InputError):
    """A controller, an order, a sample rate or latency, or an output folder the implementation
    (reduction, discretisation, sections, export) cannot use; the message says what to change."""
