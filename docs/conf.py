"""Sphinx configuration of the parashock documentation."""

import sys
from importlib.metadata import version as _version
from pathlib import Path

# the local extensions: cli_reference, the command-line reference from the parser
sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "parashock"
author = "parashock developers"
copyright = "parashock developers"  # noqa: A001 - Sphinx's name
release = _version("parashock")
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "cli_reference",
]
autosummary_generate = True
autodoc_default_options = {"members": True}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_class_members_toctree = False
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []
nitpicky = False
