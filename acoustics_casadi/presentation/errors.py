"""The error of :mod:`acoustics_casadi.presentation`.

:class:`PresentationError` is a figure, a report or its data that cannot be made as asked (an
:class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["PresentationError"]


class PresentationError(InputError):
    """Data, a figure or a report that cannot be drawn or written as asked."""
