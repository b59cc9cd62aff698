"""Sphinx configuration of the maxforce docs: MyST Markdown pages, the tutorials rendered
from their jupytext percent scripts by myst-nb, and a numpydoc API reference generated from
``maxforce.__all__``.

    python -m sphinx -W -b html docs docs/_build/html      (tests/test_docs.py does this)

The tutorials are rendered without executing them (``tests/test_tutorials.py`` executes
each in its reduced mode); ``MAXFORCE_DOCS_EXECUTE=1`` executes them during the build, in
the reduced mode (``MAXFORCE_TUTORIAL_QUICK=1``), with their figures: 53 s for the whole
build on the 2-core development machine under load, against 16 s without execution.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import maxforce  # noqa: E402

project = "maxforce"
author = "the maxforce developers"
release = version = maxforce.__version__
copyright = "the maxforce developers"

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]

# Markdown pages (.md) and the percent-format tutorials (.py, through jupytext)
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
exclude_patterns = ["_build", "conf.py", "**/.ipynb_checkpoints", "**/__pycache__"]
EXECUTE = os.environ.get("MAXFORCE_DOCS_EXECUTE") == "1"
nb_execution_mode = "force" if EXECUTE else "off"
nb_execution_timeout = 300
nb_execution_raise_on_error = True
if EXECUTE:
    os.environ["MAXFORCE_TUTORIAL_QUICK"] = "1"
    # the kernels show figures inline (an Agg backend from the environment would hide them)
    os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

# API reference: numpydoc renders the docstrings; no generated stub files
autosummary_generate = False
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"maxforce {release}"
html_static_path = []

def _api(app, docname, source):
    if docname != "api":
        return
    names = [n for n in maxforce.__all__ if not n.startswith("_")]
    mods = [n for n in names if type(getattr(maxforce, n)).__name__ == "module"]
    objs = [n for n in names if n not in mods and n != "__version__"]
    lines = ["```{eval-rst}", ".. currentmodule:: maxforce", "", ".. autosummary::", ""]
    lines += [f"   {n}" for n in objs]
    lines += [""]
    seen = set()   # an object re-exported by several modules is indexed once
    for n in objs:
        o = getattr(maxforce, n)
        kind = ("autoexception" if isinstance(o, type) and issubclass(o, BaseException)
                else "autoclass" if isinstance(o, type)
                else "autofunction" if callable(o) and not hasattr(o, "rvs") else "autodata")
        lines += [f".. {kind}:: {n}"] + (["   :no-index:"] if id(o) in seen else []) + [""]
        seen.add(id(o))
    for m in mods:
        mod = getattr(maxforce, m)
        lines += [f".. rubric:: maxforce.{m}", "", f".. automodule:: {mod.__name__}", "   :no-index:", ""]
        for k in getattr(mod, "__all__", []):
            o = getattr(mod, k)
            if not callable(o):
                continue
            kind = "autoclass" if isinstance(o, type) else "autofunction"
            if isinstance(o, type) and issubclass(o, BaseException):
                kind = "autoexception"
            lines += [f".. {kind}:: {mod.__name__}.{k}"] + (
                ["   :no-index:"] if id(o) in seen else []) + [""]
            seen.add(id(o))
    lines += ["```", ""]
    source[0] = source[0].replace("%api%", "\n".join(lines))


def setup(app):
    app.connect("source-read", _api)
