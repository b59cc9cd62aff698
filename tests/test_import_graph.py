"""The core's import graph has no loop, counting imports inside functions (the rule of the
project's loop finder): a family's base imports no family, families never their consumers."""
from __future__ import annotations

import ast
import importlib
import warnings
from pathlib import Path

import pytest

import maxforce

ROOT = Path(maxforce.__file__).resolve().parent


def _modules():
    mods = {}
    for p in ROOT.rglob("*.py"):
        rel = p.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts)
        mods[name[: -len(".__init__")] if name.endswith(".__init__") else name] = p
    return mods


def import_graph():
    """``{module: set of maxforce modules it imports}``, import-time and in-function, with
    ``from pkg import sub`` counted as an edge to the submodule and the top package
    ``maxforce`` left out as a target (every module's parent)."""
    mods = _modules()
    g = {m: set() for m in mods}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                    base = ".".join(parts + ([base] if base else []))
                for a in node.names:
                    t = f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                    if t in mods and t not in (m, "maxforce"):
                        g[m].add(t)
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in mods and a.name != m:
                        g[m].add(a.name)
    return g


def cycles(g):
    """The strongly connected components of more than one module."""
    def reach(a):
        st, r = [a], set()
        while st:
            for w in g[st.pop()]:
                if w not in r:
                    r.add(w)
                    st.append(w)
        return r
    R = {m: reach(m) for m in g}
    out, seen = [], set()
    for m in sorted(g):
        if m not in seen:
            comp = sorted(x for x in g if x == m or (x in R[m] and m in R[x]))
            if len(comp) > 1:
                out.append(comp)
                seen.update(comp)
    return out


def test_no_import_loop():
    assert cycles(import_graph()) == []


def test_the_finder_finds_a_loop():
    # the same finder on a graph with a loop through an in-function import
    g = import_graph()
    g["maxforce.families.base"].add("maxforce.bayes")
    found = cycles(g)
    assert found and "maxforce.bayes" in found[0] and "maxforce.families.base" in found[0]


def test_the_base_imports_no_family_and_families_no_consumer():
    g = import_graph()
    fams = {m for m in g if m.startswith("maxforce.families")}
    # the base may use private leaf helpers (e.g. ._optimize: they import no family module)
    leaf = {m for m in fams if m.rsplit(".", 1)[-1].startswith("_")
            and not {t for t in g[m] if t.startswith("maxforce.families")}}
    assert not {t for t in g["maxforce.families.base"] if t.startswith("maxforce.families")} - leaf
    assert "maxforce.families._optimize" in leaf and "maxforce.families.maxent" not in leaf
    consumers = {"maxforce.bayes", "maxforce.comparison", "maxforce.studies",
                 "maxforce.reporting", "maxforce.mapreduce", "maxforce.cli"}
    for m in fams:
        assert not g[m] & consumers, (m, g[m] & consumers)


@pytest.mark.parametrize("old, name, home", [
    ("maxforce.forms", "qmodel", "maxforce.families.qmodel"),
    ("maxforce.forms", "BlairFamily", "maxforce.families.blair"),
    ("maxforce.forms", "exponential", "maxforce.families.exponential"),
    ("maxforce.jointext", "EdgeMixtureFamily", "maxforce.families.edge"),
    ("maxforce.jointext", "BandedJointFamily", "maxforce.families.banded"),
    ("maxforce.jointext", "LogJointFamily", "maxforce.families.logjoint"),
    ("maxforce.logjoint", "normalizable_margin", "maxforce.families.logjoint"),
    ("maxforce.compare", "NESTED", "maxforce.comparison"),
    ("maxforce.compare", "paper_truths", "maxforce.studies"),
])
def test_old_paths_work_for_one_release_with_a_warning(old, name, home):
    mod = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=f"{old}.{name} has moved to {home}"):
        obj = getattr(mod, name)
    assert obj is getattr(importlib.import_module(home), name)
    with pytest.raises(AttributeError):
        getattr(mod, "no_such_name")


def test_the_compare_function_keeps_its_name():
    import maxforce.compare  # noqa: F401  (the deprecated module path: no warning to import it)
    with pytest.warns(DeprecationWarning):
        from maxforce.compare import NESTED as old
    assert old is maxforce.comparison.NESTED
    assert callable(maxforce.compare) and maxforce.compare is maxforce.comparison.compare
