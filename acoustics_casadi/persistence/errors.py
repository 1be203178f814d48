"""The error of :mod:`acoustics_casadi.persistence`.

:class:`PersistenceError` is a results file or folder that cannot be read or written as asked
(an :class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["PersistenceError"]


class PersistenceError(InputError):
    """Results, a results file or folder that cannot be read or written as given."""
