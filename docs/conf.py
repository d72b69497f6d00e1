"""Sphinx configuration of the drmpc documentation site.

Build (from the repository root; ``pip install -e ".[docs]"`` first), then open
``docs/_build/html/index.html``::

    python -m sphinx -W --keep-going -c docs . docs/_build/html

The source directory is the repository root, restricted by ``include_patterns`` to
``docs/``, ``notebooks/*.ipynb`` and ``scenarios/README.md``, so that the notebooks and the
package README are published from where they live (no copies). myst-nb executes every
notebook at each build (``nb_execution_mode = "force"``); with ``-W`` a failing cell fails
the build, with its traceback; ``-D nb_execution_mode=off`` previews the prose without
executing. ``tests/test_docs.py`` runs this build with ``-W``: the tests execute the
notebooks through it.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))      # the packages import whether or not they are pip-installed,
os.environ["PYTHONPATH"] = os.pathsep.join(   # here and in the notebooks' kernels
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
# The notebooks' kernels inherit this environment: without MPLBACKEND they draw with
# ipykernel's inline backend, whose figures are the notebooks' outputs (with Agg, which CI
# exports for the tests, they would draw nothing). This process draws nothing and uses Agg.
os.environ.pop("MPLBACKEND", None)

import matplotlib  # noqa: E402

matplotlib.use("Agg")

import drmpc_api  # noqa: E402

project = "drmpc"
author = "the drmpc engineers"
copyright = "the drmpc engineers, MIT licence"
try:
    from importlib.metadata import version as _version

    release = _version("drmpc")
except Exception:  # not pip-installed: the site still builds
    release = ""

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
    "scenario_schema",
]

root_doc = "docs/index"
include_patterns = ["docs/**", "notebooks/*.ipynb", "scenarios/README.md"]
exclude_patterns = ["docs/_build", "docs/_templates", "docs/_ext", "docs/_extra",
                    "**/.ipynb_checkpoints",
                    ".venv", "results"]
templates_path = [str(DOCS / "_templates")]   # absolute: autosummary reads it from srcdir
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# --- MyST and notebooks ---------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "force"
nb_execution_timeout = 300          # seconds per cell: catches a hang, not a slow machine
# A failing cell is a warning that shows the cell and its traceback; -W (the README's command,
# tests/test_docs.py, CI) makes it fail the build, after reporting every failing notebook.
nb_execution_raise_on_error = False
nb_execution_show_tb = True
nb_execution_in_temp = True         # notebooks never write into notebooks/
nb_merge_streams = True

# --- API reference (docs/_ext/drmpc_api.py writes the pages) ------------------------------
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # numpydoc's Parameters/Returns carry types, units, shapes
autodoc_default_options = {"exclude-members": "model_config, model_fields, model_computed_fields"}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# A reference to an object of the project that does not resolve is a warning (an error with
# -W). References to other libraries are not checked: there is no intersphinx (no network).
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(?!(robots|learning|drmpc|scenarios)(\.|$)).*"),
    (r"py:.*", r".*(^|\.)_[^.]*(\..*)?$"),        # private bases and helpers are not documented
]

# --- HTML -----------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "drmpc"
html_static_path = []
html_extra_path = ["_extra"]          # index.html at the top of the output, to docs/index.html
html_theme_options = {
    "navigation_with_keys": False,
    "header_links_before_dropdown": 4,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False
html_copy_source = False


GUIDE_ORDER = ("formulation", "learning", "architecture", "reliability", "decisions",
               "benchmarks")
"""Order of ``docs/*.md`` in the Guide; a file not named here follows, alphabetically, and a
name without a file is skipped (``reliability.md`` may or may not exist yet)."""


def guide_pages() -> list[str]:
    """Return the Guide's pages: the ``docs/*.md`` files in :data:`GUIDE_ORDER` first."""
    present = sorted(p.stem for p in DOCS.glob("*.md") if p.stem != "index")
    ordered = [n for n in GUIDE_ORDER if n in present] + [n for n in present
                                                          if n not in GUIDE_ORDER]
    return [f"/docs/{n}" for n in ordered]


def _write_api_pages(app) -> None:
    """Write the API reference's pages from the code (before the sources are read)."""
    drmpc_api.write_stubs(DOCS / "_templates", DOCS / "reference" / drmpc_api.GENERATED)


def _fill_guide(app, docname, source) -> None:
    """Replace the ``GUIDE_PAGES`` line of the Guide's toctree by its pages."""
    if docname == "docs/guide/index":
        source[0] = source[0].replace("GUIDE_PAGES", "\n".join(guide_pages()))


def setup(app):
    """Generate the API pages, fill the Guide and resolve re-exported names."""
    app.connect("builder-inited", _write_api_pages)
    app.connect("source-read", _fill_guide)
    app.connect("missing-reference", drmpc_api.resolve_alias)
