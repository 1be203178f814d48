"""The public API: ``import acoustics_casadi as ac`` gives the names a user needs, and the
package docstring's example runs (it checks the lowest room modes of the paper's rectangle
against the analytic values c/2 sqrt((m/lx)^2 + (n/ly)^2) of a rigid rectangular room, e.g.
Kuttruff, *Room Acoustics*, chapter 3)."""

import doctest
import subprocess
import sys

import acoustics_casadi as ac


def test_every_public_name_resolves_and_is_documented():
    for name in ac.__all__:
        obj = getattr(ac, name)
        if name != "__version__":
            assert (obj.__doc__ or "").strip(), f"{name} has no docstring"


def test_unknown_name_is_an_attribute_error():
    try:
        ac.no_such_name
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("no AttributeError")


def test_package_docstring_example_runs():
    result = doctest.testmod(ac, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 10
    assert result.failed == 0


def test_import_is_light():
    """``import acoustics_casadi`` loads neither matplotlib nor the run layer (fast CLI start)."""
    code = ("import sys, acoustics_casadi; "
            "print(sorted(m for m in ('matplotlib', 'acoustics_casadi.run.pipeline', 'casadi') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
