"""Sphinx configuration of smc-gym's documentation (Markdown pages through myst-parser, the furo theme).

Build: ``sphinx-build -W -b html docs docs/_build/html`` (warnings are errors; ``tests/test_docs.py`` runs it).
Needs the ``docs`` extra (``pip install -e ".[docs]"``); the API reference imports the modules it documents,
so the features it covers need their extras too (``pip install -e ".[all,docs]"``).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# This checkout's smc_gym, whatever is installed.
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_scripts"))

import gen_api_page  # noqa: E402
import gen_env_pages  # noqa: E402

import smc_gym  # noqa: E402

project = "smc-gym"
author = "smc-gym contributors"
copyright = "smc-gym contributors"
release = smc_gym.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_scripts", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3

# The API reference: docstrings in source order, type hints in the descriptions.
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

html_theme = "furo"
html_title = f"smc-gym {release}"

# One page per environment and the API reference, written from the package before Sphinx reads the sources.
gen_env_pages.write_pages()
gen_api_page.write_page()


def _env_docstring(app, what, name, obj, options, lines):
    """The environment class's docstring is Markdown (Gymnasium's sections), rendered on the
    environment pages; the API reference points there instead of parsing it as reStructuredText.
    Elsewhere (the vector env's docstring, written the same way) a ``## Title`` line becomes a rubric."""
    if what == "class" and any(line.strip() == "## Description" for line in lines):
        lines[:] = [f"A Gymnasium environment; its full reference (Gymnasium's sections: "
                    f"{', '.join(gen_env_pages.SECTIONS)}) is on the environment pages, "
                    f":doc:`/environments/index`.", ""]
        return
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        if stripped.startswith("## "):
            lines[i] = f"{line[:len(line) - len(stripped)]}.. rubric:: {stripped[3:].strip()}"


def setup(app):
    app.connect("autodoc-process-docstring", _env_docstring)
