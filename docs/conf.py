"""Sphinx configuration: API reference from the numpydoc docstrings, the markdown pages by MyST,
and the model-file and results-file references generated from the code (``_ext/refgen.py``,
committed as ``reference/*.md`` by ``python scripts/make_references.py``; the build warns, an
error under ``-W``, when they are out of date).

Build (warnings are errors)::

    pip install -e '.[docs]'
    sphinx-build -W -b html docs docs/_build/html
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))          # the package from this checkout
sys.path.insert(0, str(HERE / "_ext"))

from acoustics_casadi.core.version import __version__  # noqa: E402

project = "acoustics_casadi"
author = "acoustics_casadi contributors"
copyright = "acoustics_casadi contributors"
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "myst_parser",
    "refgen",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path = []

# --- API pages: autosummary writes one page per module into api/_autosummary at build time
autosummary_generate = True
autosummary_imported_members = False
# a package's re-exports (its __all__) are documented once, in the module that defines them
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports = ["sksparse"]           # the optional CHOLMOD binding

# numpydoc-style docstrings (Parameters, Returns, Attributes ...) through napoleon
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True
napoleon_preprocess_types = False

# --- markdown pages
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# --- what -W turns into errors and why some of it is switched off
# Cross-references to types named in docstrings ("array_like", "(n, n) ndarray", "ModalModel",
# "control.StateSpace") are prose, not targets: nitpicky mode would flag every one.
nitpicky = False
suppress_warnings = [
    # (docutils warnings stay errors: docstrings put formulas in ``literals`` or "::" blocks)
    # napoleon makes every word of a parameter's type a cross-reference: "(A, B, C, D)" or "ny"
    # then match attributes of several classes (ClosedLoop.A, GeneralizedPlant.A, ...)
    "ref.python",
]

html_theme = "alabaster"
html_title = f"acoustics_casadi {version}"
html_static_path = []
html_theme_options = {"description": "Active feedback control of sound fields: FEM, room modes, H∞",
                      "fixed_sidebar": True, "page_width": "1240px", "body_max_width": "none"}
