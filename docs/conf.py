"""Sphinx configuration of the parashock documentation."""

from importlib.metadata import version as _version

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
