"""Sphinx configuration of the drainage-model documentation.

Why Sphinx with MyST (myst-nb) rather than MkDocs: the tutorials are MyST Markdown notebooks
that myst-nb executes at build time (their outputs and plots are the page), the API reference
comes from the docstrings through autodoc, the command-line reference from the argparse parser
through sphinx-argparse, and the reference tables (scenario keys, FMU variables, SSP systems)
from small directives of our own (``docs/_ext/drainage_docs.py``) -- all in one build that
runs offline and turns every warning into an error (``-W``). The pages stay plain Markdown,
readable on a code host without the build.

Execution: the tutorials listed in ``FULL_ONLY`` are executed only with
``DRAINAGE_DOCS_EXECUTE=all`` (they cost more than CI's budget); the others on every build.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))

project = "drainage-model"
author = "drainage-model developers"
copyright = "drainage-model developers, MIT licence"  # noqa: A001 (Sphinx's name)

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
    "drainage_docs",
]

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "README.md", "**/.ipynb_checkpoints", "jupyter_execute"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

# Tutorials that only `DRAINAGE_DOCS_EXECUTE=all` executes (see docs/README.md).
FULL_ONLY = ["tutorials/ssp_libcosim.md", "tutorials/surface_forces_bounce.md"]
nb_execution_mode = "force"
nb_execution_timeout = 900
nb_execution_in_temp = True  # the tutorials write files (FMUs, CSVs): into a temporary folder
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_excludepatterns = [] if os.environ.get("DRAINAGE_DOCS_EXECUTE") == "all" \
    else FULL_ONLY
nb_merge_streams = True

autodoc_typehints = "description"
autodoc_member_order = "bysource"
autodoc_default_options = {"undoc-members": False}
napoleon_google_docstring = False
napoleon_numpy_docstring = True

html_theme = "alabaster"
html_title = "drainage-model"
html_static_path: list[str] = []
