"""The error of :mod:`acoustics_casadi.studies`.

:class:`StudyError` is a model file or option set a study (the robustness study) cannot carry
out (an :class:`~acoustics_casadi.core.errors.InputError`, so also a ``ValueError``).
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["StudyError"]


class StudyError(InputError):
    """A model file or option set a study cannot carry out."""
