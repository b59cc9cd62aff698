"""Sphinx configuration of the maxforce docs: MyST Markdown pages, the tutorials rendered
from their jupytext percent scripts by myst-nb and executed, and a numpydoc API reference
generated from ``maxforce.__all__``.

    python -m sphinx -W -b html docs docs/_build/html      (tests/test_docs.py does this)

The tutorials are executed during the build, in their reduced mode
(``MAXFORCE_TUTORIAL_QUICK=1``, set here unless the environment sets it), so their pages show
the printed results and the figures. Execution is cached (myst-nb's ``cache`` mode, a
jupyter-cache under ``docs/_build/.jupyter_cache/``, or ``$MAXFORCE_DOCS_CACHE``): a rebuild
re-executes only a tutorial whose code changed. The cache folder is named for the mode and a
hash of the library's source (``maxforce/``, ``sources/``), so a change of the code
re-executes every tutorial rather than showing outputs of an older version. A cell that
raises fails the build, and so does a cell that runs longer than ``nb_execution_timeout``
(300 s per cell in the reduced mode).

Environment:

``MAXFORCE_DOCS_EXECUTE``
    ``cache`` (the default), ``force`` (execute every tutorial, no cache) or ``off`` (render
    the code only: the fast build for editing prose).
``MAXFORCE_DOCS_TUTORIALS``
    execute only these tutorials (comma-separated names or numbers, e.g. ``02``); the others
    are rendered without outputs, each with a note saying so.
``MAXFORCE_TUTORIAL_QUICK``
    ``1`` (the default here): the reduced tutorials; ``0`` runs them at full size (its own
    cache folder; raise the timeout with ``MAXFORCE_DOCS_TIMEOUT``, seconds per cell).

A tutorial whose inputs are absent is rendered without executing it, and the build says so:
``02_experiments`` without the shared data (``../shared/data`` of a development checkout, or
``$MAXFORCE_SHARED/data``), ``04_liggghts`` without the ``liggghts`` program.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import os
import re
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from sphinx.util import logging as _logging  # noqa: E402

logger = _logging.getLogger(__name__)


def _version() -> str:
    """The installed distribution's version (maxforce itself is imported where it is read)."""
    try:
        return importlib.metadata.version("maxforce")
    except importlib.metadata.PackageNotFoundError:
        import maxforce
        return maxforce.__version__

project = "maxforce"
author = "the maxforce developers"
release = version = _version()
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

# Executing the tutorials (myst-nb): see the module docstring.
_MODES = {"1": "cache", "0": "off", "cache": "cache", "force": "force", "off": "off"}
_mode = os.environ.get("MAXFORCE_DOCS_EXECUTE", "cache").strip().lower()
if _mode not in _MODES:
    raise ValueError(f"MAXFORCE_DOCS_EXECUTE={_mode!r}: use one of cache, force, off")
nb_execution_mode = _MODES[_mode]
QUICK = os.environ.setdefault("MAXFORCE_TUTORIAL_QUICK", "1") == "1"
nb_execution_timeout = int(os.environ.get("MAXFORCE_DOCS_TIMEOUT", 300 if QUICK else 3600))
nb_execution_raise_on_error = True
nb_execution_show_tb = True
# the kernels show figures inline (an Agg backend from the environment would hide them)
os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"


def _source_hash() -> str:
    """A hash of the library's source files: the cache folder's name changes with the code."""
    h = hashlib.sha256()
    for pkg in ("maxforce", "sources"):
        for f in sorted((HERE.parent / pkg).rglob("*.py")):
            h.update(str(f.relative_to(HERE.parent)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


_CACHE_ROOT = Path(os.environ.get("MAXFORCE_DOCS_CACHE") or HERE / "_build" / ".jupyter_cache")
nb_execution_cache_path = str(_CACHE_ROOT / f"{'quick' if QUICK else 'full'}-{_source_hash()}")
if nb_execution_mode == "cache" and _CACHE_ROOT.is_dir():   # this mode's caches of older code
    for _old in _CACHE_ROOT.glob(f"{'quick' if QUICK else 'full'}-*"):
        if (str(_old) != nb_execution_cache_path and re.fullmatch(r"(quick|full)-[0-9a-f]{12}", _old.name)
                and (_old / "global.db").is_file()):
            shutil.rmtree(_old, ignore_errors=True)


def _shared_data() -> Path | None:
    """The shared data folder as tutorials/02_experiments.py finds it."""
    env = os.environ.get("MAXFORCE_SHARED")
    for root in ([Path(env)] if env else []) + [p / "shared" for p in HERE.parents[:3]]:
        if (root / "data").is_dir():
            return root
    return None


_shared = _shared_data()
if _shared is not None:
    os.environ["MAXFORCE_SHARED"] = str(_shared)   # the kernel looks where the build looked
NOT_EXECUTED = {}   # tutorial -> why it is rendered without outputs
if _shared is None:
    NOT_EXECUTED["02_experiments"] = "the shared data (`../shared/data`, or `$MAXFORCE_SHARED/data`) were not found"
if not (shutil.which("liggghts") or shutil.which("lmp_serial")):
    NOT_EXECUTED["04_liggghts"] = "the `liggghts` program is not installed (Debian: `apt-get install liggghts`)"
_only = os.environ.get("MAXFORCE_DOCS_TUTORIALS", "").strip()
if _only:   # execute these tutorials only (names or numbers, comma-separated)
    _want = {w.strip() for w in _only.split(",") if w.strip()}
    for _t in sorted((HERE / "tutorials").glob("[0-9]*.py")):
        if _t.stem not in _want and _t.stem.split("_")[0] not in _want:
            NOT_EXECUTED.setdefault(_t.stem, f"`MAXFORCE_DOCS_TUTORIALS={_only}` executes only those")
nb_execution_excludepatterns = [f"tutorials/{name}.py" for name in NOT_EXECUTED]

myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

# API reference: numpydoc renders the docstrings; no generated stub files
autosummary_generate = False
autodoc_default_options = {"members": False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_theme_options = {"page_width": "1180px", "body_max_width": "none"}   # fits a 1280 px window
html_title = f"maxforce {release}"
html_static_path = ["_static"]
html_css_files = ["maxforce.css"]   # code and cell outputs wrap long lines

def _api(app, docname, source):
    if docname != "api":
        return
    import maxforce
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


def _say_not_executed(app):
    for name, why in NOT_EXECUTED.items():
        logger.info(f"tutorials/{name}: rendered without executing it: {why}")


def _note_not_executed(app, docname, source):
    """A tutorial page says at its top (before its first code cell) how it was run: not at
    all, and why; or in the reduced mode, whose numbers carry larger errors than a full run's."""
    if not docname.startswith("tutorials/") or "\n# %%\n" not in source[0]:
        return
    why = NOT_EXECUTED.get(docname.removeprefix("tutorials/"))
    if why is not None:
        text = f"This page was built without running its code: {why}."
    elif nb_execution_mode != "off" and QUICK:
        text = ("The outputs below are from the reduced run (`MAXFORCE_TUTORIAL_QUICK=1`, what it "
                "reduces is said above): smaller samples, so larger errors than a full run's "
                "(`python tutorials/<name>.py` runs it in full).")
    else:
        return
    note = f"\n# %% [markdown]\n# ```{{note}}\n# {text}\n# ```\n"
    i = source[0].index("\n# %%\n")
    source[0] = source[0][:i] + note + source[0][i:]


def setup(app):
    app.connect("source-read", _api)
    app.connect("source-read", _note_not_executed)
    app.connect("builder-inited", _say_not_executed)
