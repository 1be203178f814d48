"""Lazy package faces: a package's public names, each imported from its module on first use.

Every ``__init__`` of the package is a face built by :func:`lazy_exports`, so that importing a
package (``import acoustics_casadi``, ``acoustics_casadi.cli.main`` for ``--help``) imports none
of its siblings, nor numpy, scipy, python-control or CasADi. This module imports nothing of the
package.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["lazy_exports"]


def lazy_exports(package: str, names: dict, unlisted: dict | None = None) -> tuple:
    """``(__getattr__, __dir__, __all__)`` of a package whose public names load on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : dict
        Public name -> ``"module"`` that defines it under that name, or ``"module:attribute"``
        when it has another name there.
    unlisted : dict, optional
        Names resolved the same way but left out of ``__all__`` and ``dir()`` (importable from
        the package for the code that does, not advertised: errors without examples).

    Returns
    -------
    tuple
        A module ``__getattr__`` that imports the module of a name on first use and keeps the
        object in the package (an unknown name is an ``AttributeError``), a ``__dir__`` that
        lists only the public names, and ``__all__`` (sorted).

    Examples
    --------
    >>> getattr_, dir_, all_ = lazy_exports("demo", {"sqrt": "math", "root": "math:sqrt"})
    >>> all_
    ['root', 'sqrt']
    >>> getattr_("root")(16.0)
    4.0
    """
    every = {**(unlisted or {}), **names}
    targets = {name: target.partition(":") for name, target in every.items()}
    public = sorted(names)

    def __getattr__(name: str):
        if name not in targets:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attribute = targets[name]
        value = getattr(importlib.import_module(module), attribute or name)
        if package in sys.modules:
            setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list:
        return list(public)

    return __getattr__, __dir__, list(public)
