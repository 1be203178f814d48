"""The error of :mod:`acoustics_casadi.cli`.

:class:`CLIError` is a command-line argument or a folder a command cannot use, such as a run
folder that lacks what the export needs (an :class:`~acoustics_casadi.core.errors.InputError`,
so also a ``ValueError``; the command line prints it as one line and exits with code 2).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["CLIError"]


class CLIError(InputError):
    """A command-line argument or a folder that a command cannot use."""
