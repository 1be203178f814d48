"""The errors of :mod:`acoustics_casadi.plant`: one class for the subpackage and the one a user
catches on purpose.

:class:`PlantError` is a plant whose matrices and channels do not fit together, an energy weight
or transducer that cannot be used, a plant too large for the form asked (an
:class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["PlantError", "SignalError"]


class PlantError(InputError):
    """Matrices and channels of a plant that do not fit together, an energy weight that is not
    symmetric positive semidefinite, a plant too large for the dense form asked for, or
    transducer parameters or a coupling that cannot be used."""


class SignalError(PlantError, KeyError):
    """A channel name or role that the plant does not have (also a ``KeyError``)."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
