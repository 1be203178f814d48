"""The errors of :mod:`acoustics_casadi.modal`: one class for the subpackage and the few a user
catches on purpose.

:class:`ModalError` is bad input to a modal model, an eigensolver, a factorisation backend or a
truth model (an :class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``); a
solver that fails on well-formed input raises
:class:`~acoustics_casadi.core.errors.NumericalError`.
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["ModalError", "UnknownNameError", "SlepcUnavailableError"]


class ModalError(InputError):
    """Arrays of a modal model that do not fit together, a request for modes the model cannot give
    (too many, a disconnected mesh, ...), bad input to an eigensolver, a factorisation backend
    that is unknown or not installed, or a truth model that cannot be built."""


class UnknownNameError(ModalError, KeyError):
    """A source or sensor name the modal model does not have (also a ``KeyError``)."""

    def __str__(self):  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SlepcUnavailableError(ModalError):
    """mpiexec or a Python with slepc4py is missing."""
