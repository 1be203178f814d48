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
    """Base of every error raised by acoustics_casadi on purpose (message: problem and fix).

    Examples
    --------
    A model file with a speed of sound outside its range is refused with one line that names
    the line, the key and the range (the command line prints it and exits with 2):

    >>> import acoustics_casadi as ac
    >>> try:
    ...     ac.load_model("models/paper2d.toml").replace(medium={"c": 1e300})
    ... except ac.AcousticsError as exc:
    ...     print(type(exc).__name__, "|", "50 ... 5000 m/s" in str(exc))
    ConfigError | True
    """


class InputError(AcousticsError, ValueError):
    """An argument, model file or mesh that cannot be used as given.

    Examples
    --------
    Also a ``ValueError``, so ``except ValueError`` keeps working; a plant without the channel
    asked for says which channels it has:

    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]}}, {"mic": [1.34, 1.11]})
    >>> try:
    ...     ac.modal_plant(room, "primary", "speaker", "mic")
    ... except ValueError as exc:
    ...     print(isinstance(exc, ac.InputError), "['primary']" in str(exc))
    True True
    """


class NumericalError(AcousticsError, RuntimeError):
    """A numerical method that failed on well-formed input (with the fallback that was tried).

    Examples
    --------
    Also a ``RuntimeError``; the message says what to change:

    >>> import acoustics_casadi as ac
    >>> exc = ac.NumericalError("the LQG regulator Riccati equation could not be solved: change "
    ...                         "[lqg] control_weight by a few orders of magnitude")
    >>> isinstance(exc, RuntimeError), isinstance(exc, ac.AcousticsError)
    (True, True)
    """


class OutputWriteError(AcousticsError, OSError):
    """A file or folder that cannot be written: full disk, read-only file system, no permission
    (the message names the path, the cause and the fix; ``errno`` is the system's)."""


class OutputBusyError(AcousticsError, RuntimeError):
    """Another process holds the lock of an output folder (it is writing that folder)."""
