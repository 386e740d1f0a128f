"""Sphinx configuration: user guide (Markdown through myst-parser, the FMU page in plain
reStructuredText) and an API reference generated from the docstrings of fmu_pendulum and
controllers (autosummary, recursive, so new subpackages appear without editing the docs).

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (tests/test_docs.py runs it).
"""
import os
import re
import shutil
import sys

DOCS = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(DOCS))  # the checkout's packages, also without an install

project = "FEM pendulum FMU"
author = "the FEM pendulum FMU developers"
copyright = "the FEM pendulum FMU developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
templates_path = ["_templates"]

# API reference: stub pages are generated into _autosummary/ (git-ignored) at every build, from
# scratch, so a module that was moved or removed leaves no stale page behind.
shutil.rmtree(os.path.join(DOCS, "_autosummary"), ignore_errors=True)
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_preserve_defaults = True
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True   # "Attributes" sections as fields, not duplicate attribute entries
nitpicky = False

myst_heading_anchors = 3
html_theme = "alabaster"
html_static_path = []
html_title = project

# The docstrings are plain text with |x| for absolute values and norms; reStructuredText would
# read every |...| as a substitution reference (the project defines none), so a bar outside
# ``literals`` is escaped before parsing.
_LITERAL = re.compile(r"(``.*?``)")


def _escape_bars(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        lines[i] = "".join(part if part.startswith("``") else part.replace("|", r"\|")
                           for part in _LITERAL.split(line))


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
