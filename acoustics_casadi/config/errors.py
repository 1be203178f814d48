"""The errors of :mod:`acoustics_casadi.config`.

:class:`ConfigError` is a model file that cannot be used (an
:class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``); the message names
the file, the line and the key. :class:`FieldError` is what a validator of the schema raises: a
``ConfigError`` (so a ``ValueError``, which pydantic collects) carrying the path of the key at
fault, from which :mod:`acoustics_casadi.config.loading` names the key and its line.
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["ConfigError", "FieldError"]


class ConfigError(InputError):
    """A model file that cannot be used; the message names the file, line and key."""


class FieldError(ConfigError):
    """A value refused by a validator; ``path`` is the key (tuple of str / int) it concerns."""

    def __init__(self, path: tuple, message: str):
        super().__init__(message)
        self.path = tuple(path)
        self.message = message
