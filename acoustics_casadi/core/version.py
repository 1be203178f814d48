"""The package version (one place; ``acoustics_casadi.__version__`` re-exports it)."""

__version__ = "0.1.0"
