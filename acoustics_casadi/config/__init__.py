"""Model files: TOML validated into a typed, frozen configuration (pydantic v2).

:func:`load_model` / :func:`parse_model` give a :class:`ModelConfig` or raise a one-line
:class:`ConfigError` naming the file, the line and the key; :func:`reference_markdown` writes the
reference of every key from the schema.
"""

from acoustics_casadi.config.loading import load_model, parse_model
from acoustics_casadi.config.reference import reference_markdown
from acoustics_casadi.config.schema import ConfigError, ModelConfig

__all__ = ["ConfigError", "ModelConfig", "load_model", "parse_model", "reference_markdown"]
