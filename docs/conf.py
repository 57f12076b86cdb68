"""Sphinx configuration of the API reference (autodoc + napoleon, numpydoc-style docstrings).

Build it with ``python docs/build.py`` (warnings are errors).
"""

from __future__ import annotations

import milp_uav

project = "milp-uav"
author = "milp-uav developers"
release = milp_uav.__version__
version = release
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
exclude_patterns = ["_build"]
html_theme = "alabaster"
