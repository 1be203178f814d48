"""The ``acoustics-casadi`` command line."""

from acoustics_casadi.cli.main import main

__all__ = ["main"]
