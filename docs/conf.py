"""Sphinx configuration: the markdown pages (myst-parser), the API reference from the docstrings
(autodoc, autosummary, numpydoc) and the gallery of docs/examples/ (sphinx-gallery).

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (CONTRIBUTING.md).
The examples run in their short form; ``FFS_EXAMPLES_LONG=1`` runs the long one.
"""
import logging
import os

import sphinx.ext.autosummary as _autosummary

import ffs

project = "ffs"
author = "the ffs developers"
copyright = "the ffs developers"
release = ffs.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "**.codeobj.json"]

# markdown: the pages stay plain markdown; anchors for the "page.md#section" links
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

# API reference
# the summaries end at the first sentence; "eq. (2.8)" and "fig. 21" do not end one
_autosummary.WELL_KNOWN_ABBREVIATIONS = (*_autosummary.WELL_KNOWN_ABBREVIATIONS, " eq.", " eqs.", " fig.", " figs.",
                                         "(eq.", "(eqs.", "(fig.", "(figs.")
autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks = set()

# gallery: every example runs (short form unless FFS_EXAMPLES_LONG=1) and its figures are kept
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"\.py$",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "abort_on_example_error": True,
    "reset_modules": ("matplotlib",),
    "capture_repr": (),
    "show_memory": False,
    "show_signature": False,
    "remove_config_comments": True,
    "min_reported_time": 1,
}
os.environ.setdefault("MPLBACKEND", "Agg")
# accessible-pygments (a dependency of furo) sets the root logger to INFO when it is imported;
# import it first and undo that, so that the libraries the examples use do not log into the build
try:
    import a11y_pygments  # noqa: F401
except ImportError:
    pass
logging.getLogger().setLevel(logging.WARNING)

html_theme = "furo"
html_title = f"ffs {release}"
html_show_sourcelink = False
html_static_path = ["_static"]
html_css_files = ["ffs.css"]


def _drop_type_docstrings(app, what, name, obj, options, lines):
    """A module constant has no docstring of its own: show the text of its page, not its type's."""
    doc = type(obj).__doc__
    if what == "data" and doc and lines and lines[0].strip() == doc.strip().splitlines()[0].strip():
        lines.clear()


def setup(app):
    app.connect("autodoc-process-docstring", _drop_type_docstrings, priority=100)
