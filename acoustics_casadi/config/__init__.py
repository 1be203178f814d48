"""Model files: TOML validated into a typed, frozen configuration (pydantic v2).

:func:`load_model` / :func:`parse_model` give a :class:`ModelConfig` or raise a one-line
:class:`ConfigError` naming the file, the line and the key; :func:`reference_markdown` writes the
reference of every key from the schema.

>>> from acoustics_casadi import config
>>> try:
...     config.parse_model('''model.name = "tiny"
... geometry = {kind = "rectangle", lx = -1.40, ly = 1.17, nx = 8, ny = 7}''')
... except ValueError as exc:                      # a ConfigError: file, line, key
...     print(exc)
<model>, line 2: geometry.lx: must be > 0, got -1.4
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ModelConfig": "acoustics_casadi.config.schema",
    "load_model": "acoustics_casadi.config.loading",
    "parse_model": "acoustics_casadi.config.loading",
    "reference_markdown": "acoustics_casadi.config.reference",
}, unlisted={"ConfigError": "acoustics_casadi.config.base"})
