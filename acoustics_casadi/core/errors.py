"""The error contract of the package.

Every error this package raises on purpose derives from :class:`AcousticsError`, and each says
what is wrong and how to mend it. The command line prints such an error as one line and exits
with code 2; any other exception is a bug and is shown with its traceback.

Most subclasses also derive from the built-in exception a Python user would expect
(``ValueError`` for bad input, ``RuntimeError`` for a solver that fails), so
``except ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = ["AcousticsError", "InputError", "NumericalError", "OutputWriteError",
           "OutputBusyError"]


class AcousticsError(Exception):
    """Base of every error raised by acoustics_casadi on purpose (message: problem and fix)."""


class InputError(AcousticsError, ValueError):
    """An argument, model file or mesh that cannot be used as given."""


class NumericalError(AcousticsError, RuntimeError):
    """A numerical method that failed on well-formed input (with the fallback that was tried)."""


class OutputWriteError(AcousticsError, OSError):
    """A file or folder that cannot be written: full disk, read-only file system, no permission
    (the message names the path, the cause and the fix; ``errno`` is the system's)."""


class OutputBusyError(AcousticsError, RuntimeError):
    """Another process holds the lock of an output folder (it is writing that folder)."""
