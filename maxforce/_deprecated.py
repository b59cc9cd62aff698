"""Old import paths kept for one release: a module ``__getattr__`` that finds a moved name
in its new home and says so with a :class:`DeprecationWarning`."""
from __future__ import annotations

import importlib
import warnings

__all__ = ["moved"]


def moved(old, homes):
    """The ``__getattr__`` of the old module ``old``: a name is looked up in the modules
    ``homes`` (dotted names, in order) and returned with a DeprecationWarning naming the
    first that has it; any other name is an AttributeError."""
    def __getattr__(name):
        if name.startswith("__"):
            raise AttributeError(name)
        for home in homes:
            mod = importlib.import_module(home)
            if hasattr(mod, name):
                obj = getattr(mod, name)
                # a class or function: name the public module that defines it
                where = getattr(obj, "__module__", None) if callable(obj) else None
                if not (where and where.startswith("maxforce.") and not any(
                        p.startswith("_") for p in where.split(".")) and getattr(
                        importlib.import_module(where), name, None) is obj):
                    where = home
                warnings.warn(f"{old}.{name} has moved to {where}.{name}; the old path goes in "
                              "the next release", DeprecationWarning, stacklevel=2)
                return obj
        raise AttributeError(f"module {old!r} has no attribute {name!r}")
    return __getattr__
