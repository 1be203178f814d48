"""Model files: TOML parsed and validated into a typed configuration."""

from acoustics_casadi.config.schema import ConfigError, ModelConfig, load_model, parse_model

__all__ = ["ConfigError", "ModelConfig", "load_model", "parse_model"]
