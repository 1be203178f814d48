"""The error of :mod:`acoustics_casadi.run`.

:class:`RunError` is a model file whose run cannot be carried out: objects that cannot be built
from it, designs it lacks what for (sources, weights, ...) (an
:class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["RunError"]


class RunError(InputError):
    """A model file that the run cannot carry out (its objects cannot be built, it lacks sources,
    weights, ...); the message says what to add or change."""
