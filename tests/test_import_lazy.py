"""``import maxforce`` is lazy (PEP 562) and ``maxforce --help`` imports none of the heavy
dependencies (issue 21 part 4); every public name still resolves, from any first import."""
from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("scipy.stats", "arviz", "matplotlib", "numba", "emcee")


def _fresh(code):
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.mark.parametrize("argv", [["--help"], ["fit", "--help"], ["demo", "--help"]])
def test_help_imports_no_heavy_dependency(argv):
    out = _fresh(f"""
import sys, contextlib, io
from maxforce.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    try:
        main({argv!r})
    except SystemExit as e:
        assert e.code == 0, e.code
assert "usage: maxforce" in buf.getvalue()
print(",".join(m for m in {HEAVY!r} if m in sys.modules))
""")
    assert out.strip() == ""


def test_import_maxforce_loads_only_its_errors():
    out = _fresh("import sys, maxforce; print(sorted(m for m in sys.modules if m.startswith("
                 "('maxforce', 'scipy', 'numpy'))))")
    mods = eval(out)
    assert "numpy" not in mods and not any(m.startswith("scipy") for m in mods)
    assert set(mods) <= {"maxforce", "maxforce.errors", "maxforce.compare", "maxforce._deprecated"}


def test_every_public_name_resolves_to_its_module_object():
    out = _fresh("""
import importlib, maxforce
for name in maxforce.__all__:
    obj = getattr(maxforce, name)
    if name in maxforce._LAZY:
        mod, attr = maxforce._LAZY[name]
        want = importlib.import_module(mod)
        assert obj is (want if attr is None else getattr(want, attr)), name
ns = {}
exec("from maxforce import *", ns)
assert set(maxforce.__all__) <= set(ns), set(maxforce.__all__) - set(ns)
assert set(maxforce.__all__) <= set(dir(maxforce))
print("ok")
""")
    assert out.strip() == "ok"


def test_compare_stays_the_function_after_the_deprecated_module_path():
    out = _fresh("""
import warnings, maxforce
import maxforce.compare
warnings.simplefilter("ignore")
from maxforce.compare import recovery
print(callable(maxforce.compare), type(maxforce.compare).__name__)
""")
    assert out.split() == ["True", "function"]


def test_submodules_are_attributes_and_unknown_names_raise():
    out = _fresh("""
import maxforce
print(maxforce.marginal.__name__, maxforce.registry.__name__)
try:
    maxforce.no_such_thing
except AttributeError as e:
    print("AttributeError")
""")
    assert out.split() == ["maxforce.marginal", "maxforce.registry", "AttributeError"]


@pytest.mark.parametrize("first", ["maxforce.fitting", "maxforce.jointfit"] + [
    pytest.param(m, marks=pytest.mark.slow) for m in
    ("maxforce.paper", "maxforce.grouping", "maxforce.bayes", "maxforce.workflows",
     "maxforce.families.joint", "maxforce.histfit")])
def test_any_module_can_be_imported_first(first):
    """The families and the fits import each other: whichever comes first, both load and
    a fit works."""
    out = _fresh(f"""
import importlib
importlib.import_module({first!r})
import numpy as np
from maxforce.fitting import fit_marginal
x = np.random.default_rng(0).exponential(size=500)
f = fit_marginal(x)
h = fit_marginal(x, method="histogram")   # the method registers itself on first use
print(type(f).__name__, type(h).__name__)
""")
    assert out.split()[0] == "MarginalFit" and out.split()[1]
