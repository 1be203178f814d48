"""The docstring examples of every module run, not only those of the public names.

test_public_api.py runs the examples of each public name; the modules hold many more (on their
private helpers, their methods, the module docstrings), and those are documentation too: one had
drifted unseen (``Plant.with_leak`` showed ``0.0`` where the code prints ``-0.0``). Here every
module's examples run, those the public-name test runs excepted.
"""

import doctest
import importlib
import pkgutil

import pytest

import acoustics_casadi as ac
from test_public_api import PUBLIC, _resolve

MODULES = sorted(m.name for m in pkgutil.walk_packages(ac.__path__, "acoustics_casadi."))
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _public_docstrings() -> set:
    """The doctest names (``module.qualname``) whose examples test_public_api.py runs."""
    names = set()
    for n in PUBLIC:
        obj = _resolve(n)
        if hasattr(obj, "__module__") and hasattr(obj, "__qualname__"):
            names.add(f"{obj.__module__}.{obj.__qualname__}")
    return names


RUN_ELSEWHERE = _public_docstrings()


@pytest.mark.parametrize("name", MODULES)
def test_the_examples_of_every_module_run(name):
    try:
        module = importlib.import_module(name)
    except ImportError as exc:            # an optional library (mpi4py, petsc4py) is missing
        if (exc.name or "").startswith("acoustics_casadi"):
            raise
        pytest.skip(f"{name} needs {exc.name}")
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in doctest.DocTestFinder().find(module, name):
        if test.examples and test.name not in RUN_ELSEWHERE:
            runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} example(s) of {name} print something else"
