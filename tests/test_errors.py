"""What each error is: the hierarchy of ``maxforce.errors`` and the raise sites that use it.

Every error maxforce raises is a :class:`MaxforceError` subclass that also says its kind:
bad input a ``ValueError`` (lookups a ``LookupError``), non-convergence a ``RuntimeError``
and not a ``ValueError``. An AST scan of ``maxforce/`` and ``sources/`` keeps the raise
sites so: none raises the bare base class or a builtin exception.
"""
from __future__ import annotations

import ast
import importlib
import inspect
import json
import pkgutil
from pathlib import Path

import numpy as np
import pytest

import maxforce
import maxforce.errors as E
import maxforce_sources
from maxforce.contacts import Contacts, concatenate

ROOT = Path(__file__).resolve().parents[1]

# the builtin classes a raise site must not use itself (it raises the subclass it means)
BARE = {"MaxforceError", "Exception", "ValueError", "RuntimeError", "TypeError", "KeyError",
        "LookupError", "IndexError", "ArithmeticError", "ZeroDivisionError"}


def _all_error_classes():
    """Every MaxforceError subclass defined in maxforce or its sources (all modules imported)."""
    for pkg in (maxforce, maxforce_sources):
        for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            importlib.import_module(m.name)
    out, todo = set(), [E.MaxforceError]
    while todo:
        c = todo.pop()
        for s in c.__subclasses__():
            if s.__module__.split(".")[0] in ("maxforce", "maxforce_sources") and s not in out:
                out.add(s)
                todo.append(s)
    return sorted(out, key=lambda c: (c.__module__, c.__name__))


def test_base_is_an_exception_of_no_particular_kind():
    assert E.MaxforceError.__mro__ == (E.MaxforceError, Exception, BaseException, object)


@pytest.mark.parametrize("cls, kind", [
    (E.ArgumentError, ValueError), (E.FitError, ValueError), (E.SourceError, ValueError),
    (E.SceneError, ValueError), (E.NoMaxentSolution, ValueError), (E.NotNormalizable, ValueError),
    (E.DataError, ValueError), (E.UnknownSourceError, LookupError), (E.NotADriverError, LookupError),
    (E.ConvergenceError, RuntimeError),
])
def test_public_error_mro(cls, kind):
    assert cls.__mro__[:3] == (cls, E.MaxforceError, kind)
    others = {ValueError, LookupError, RuntimeError} - {kind}
    assert not any(issubclass(cls, o) for o in others), cls.__mro__


def test_convergence_is_not_bad_input():
    err = E.ConvergenceError("did not converge", what="x", iterations=7, residual=1e-3)
    with pytest.raises(RuntimeError):
        try:
            raise err
        except ValueError:  # must not be caught here
            pytest.fail("ConvergenceError caught as a ValueError")
    assert (err.what, err.iterations, err.values) == ("x", 7, {"residual": 1e-3})


@pytest.mark.parametrize("cls", _all_error_classes(), ids=lambda c: f"{c.__module__}.{c.__name__}")
def test_every_error_class_says_one_kind(cls):
    kinds = [k for k in (ValueError, LookupError, RuntimeError) if issubclass(cls, k)]
    assert len(kinds) == 1, f"{cls.__name__} is {kinds or 'of no kind'}: add ValueError, LookupError or RuntimeError"
    if cls.__module__ == "maxforce.errors":
        assert cls.__name__ in E.__all__


def _caught_here(stack, name):
    """The raise of ``name`` sits in the body of a ``try`` (in the same function) one of
    whose handlers catches it: control flow, not an error that leaves the library."""
    for node, child in zip(reversed(stack[:-1]), reversed(stack[1:])):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            return False
        if isinstance(node, ast.Try) and child in node.body:
            for h in node.handlers:
                types = h.type.elts if isinstance(h.type, ast.Tuple) else [h.type]
                if any(isinstance(t, ast.Name) and t.id == name for t in types):
                    return True
    return False


def _bare_raises(text: str, label: str = "<text>"):
    tree = ast.parse(text, label)
    found = []

    def visit(node, stack):
        stack = stack + [node]
        if isinstance(node, ast.Raise) and node.exc is not None:
            f = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", None)
            if name in BARE and not _caught_here(stack, name):
                found.append(f"{label}:{node.lineno}: raise {name}")
        for c in ast.iter_child_nodes(node):
            visit(c, stack)

    visit(tree, [])
    return found


SOURCES = sorted(p for d in ("maxforce", "sources") for p in (ROOT / d).rglob("*.py"))


def test_the_scan_sees_the_code():
    assert len(SOURCES) > 30
    assert sum(len(ast.parse(p.read_text()).body) for p in SOURCES) > 300
    # and it finds what it looks for
    assert _bare_raises("def f(x):\n    raise ValueError(x)\n") == ["<text>:2: raise ValueError"]
    assert _bare_raises("def f(x):\n    raise errors.MaxforceError(x)\n") == ["<text>:2: raise MaxforceError"]
    assert _bare_raises("def f(x):\n    try:\n        raise TypeError\n    except (TypeError, ValueError):\n"
                        "        pass\n") == []
    # a handler's own raise is not inside the try's body: it leaves
    assert _bare_raises("def f(x):\n    try:\n        g()\n    except KeyError:\n        raise KeyError(x)\n")
    # a nested function's raise is not caught by the enclosing try
    assert _bare_raises("try:\n    def g():\n        raise KeyError(1)\nexcept KeyError:\n    pass\n")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_bare_raise(path):
    assert _bare_raises(path.read_text(), str(path.relative_to(ROOT))) == [], "raise the MaxforceError subclass the error means (docs/reliability.md)"


# ------------------------------------------------------------------ the sites carry their numbers
def test_contacts_bad_argument_names_it():
    with pytest.raises(E.ArgumentError) as e:
        Contacts(fn=[1.0, 2.0], ft=[0.0, 0.5], volume=-3.0)
    assert (e.value.name, e.value.value, e.value.who) == ("volume", -3.0, "Contacts")
    assert "volume must be positive; got -3.0" in str(e.value)
    with pytest.raises(E.ArgumentError) as e:
        Contacts(fn=[1.0, 2.0], ft=[0.0, 0.5, 1.0])
    assert (e.value.name, e.value.value) == ("ft", 3)


def test_pooling_disagreeing_units_is_a_data_error():
    a = Contacts(fn=[1.0], ft=[0.1], units={"force": "N"})
    b = Contacts(fn=[2.0], ft=[0.2], units={"force": "kN"})
    with pytest.raises(E.DataError) as e:
        concatenate([a, b])
    assert e.value.reason == "mismatch"
    assert e.value.values["units"] == [{"force": "N"}, {"force": "kN"}]
    with pytest.raises(E.DataError) as e:
        Contacts(fn=[1.0], ft=[0.1]).coulomb_ratio()
    assert (e.value.reason, e.value.values["missing"]) == ("missing", ("mu",))


def test_checkpoint_header_not_an_object(tmp_path):
    from maxforce_sources.driver import checkpoint
    from maxforce.scene import Scene

    p = tmp_path / "x.ckpt"
    with open(p, "wb") as f:
        np.savez(f, __meta__=np.array(json.dumps([1, 2])))
    with pytest.raises(checkpoint.CheckpointError) as e:
        checkpoint.read(p, Scene())
    assert e.value.reason == "damaged" and "not a JSON object" in str(e.value)
    assert isinstance(e.value, ValueError)


def test_errors_module_documents_each_class():
    for name in E.__all__:
        obj = getattr(E, name)
        assert (inspect.isclass(obj) or inspect.isfunction(obj)) and obj.__doc__, name
