"""Argument checks shared by the public API: numbers are numbers, positive where they must be.

A string such as ``"340"`` is refused rather than converted: a model file goes through
:mod:`acoustics_casadi.config`, which validates it; a Python caller passing a string has made a
mistake that should be named, not silently absorbed.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from acoustics_casadi.core.errors import InputError

__all__ = ["ArgumentTypeError", "real_number", "positive", "positive_int", "finite_array"]


class ArgumentTypeError(InputError, TypeError):
    """An argument of the wrong type (a string for a number, ...)."""


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def real_number(value, name: str, unit: str = "") -> float:
    """``value`` as a finite float; a string, a bool, a complex or a NaN is an error naming ``name``.

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name, as the caller wrote it (used in the message).
    unit : str
        Its unit, for the message.
    """
    if isinstance(value, (str, bytes, bool, np.bool_)) or not isinstance(value, numbers.Real):
        if isinstance(value, np.ndarray) and value.ndim == 0 and np.isrealobj(value) \
                and value.dtype.kind in "fiu":
            value = value.item()
        else:
            raise ArgumentTypeError(
                f"{name} must be a real number{_unit(unit)}, got {value!r} "
                f"({type(value).__name__}); pass e.g. {name}=1.0")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {v}")
    return v


def positive(value, name: str, unit: str = "", allow_zero: bool = False) -> float:
    """``value`` as a float that is > 0 (``>= 0`` with ``allow_zero``); otherwise an error naming it.

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name (used in the message).
    unit : str
        Its unit, for the message.
    allow_zero : bool
        Accept 0.
    """
    v = real_number(value, name, unit)
    if v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be {bound}{_unit(unit)}, got {v:g}")
    return v


def positive_int(value, name: str, minimum: int = 1) -> int:
    """``value`` as an int >= ``minimum``; a float, string or bool is an error naming ``name``.

    Parameters
    ----------
    value : object
        The argument.
    name : str
        Its name (used in the message).
    minimum : int
        The smallest accepted value.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ArgumentTypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    v = int(value)
    if v < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {v}")
    return v


def finite_array(value, name: str, ndim: int | None = None, dtype=float) -> np.ndarray:
    """``value`` as a finite numpy array (strings refused); ``ndim`` checked when given.

    Parameters
    ----------
    value : array_like
        The argument.
    name : str
        Its name (used in the message).
    ndim : int, optional
        The required number of dimensions.
    dtype : numpy dtype
        The dtype of the result.
    """
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf" or arr.dtype.kind == "b":
        raise ArgumentTypeError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    arr = arr.astype(dtype)
    if ndim is not None and arr.ndim != ndim:
        raise InputError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} holds NaN or inf values")
    return arr
