"""The error of :mod:`acoustics_casadi.analysis`.

:class:`AnalysisError` is a controller and a plant that cannot be connected, or a perturbation,
sweep or margin that cannot be carried out as asked (an
:class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["AnalysisError"]


class AnalysisError(InputError):
    """A controller and a plant that cannot be connected, or a perturbation, sweep or analysis
    that cannot be carried out as asked."""
