"""``multipliers``: the values of a member's Lagrange multipliers, by name.

One meaning everywhere: ``dist.multipliers`` and ``fit.multipliers`` are a read-only
mapping name -> float, in the family's order (``la, lb`` for the marginal; ``ln, lnn, lt,
ltt, lc`` for the joint, the order of its sufficient statistics). Solving for multipliers
is a verb: ``maxent_marginal.solve_multipliers``, ``maxforce.joint.solve_multipliers``.
"""
from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

__all__ = ["Multipliers"]


class Multipliers(Mapping):
    """Read-only ``name -> value`` of a member's Lagrange multipliers.

    ``.keys()``, ``.values()`` and iteration follow the family's order. Equal to any mapping
    with the same items (a ``dict`` included).

    ``CoulombJoint.multipliers`` was an array until this release: using it as one
    (``np.asarray``, arithmetic, integer indexing) still works for one release with a
    ``DeprecationWarning``; use ``np.array(list(m.values()))`` (or ``dist.params[:5]``).
    """

    __slots__ = ("_d", "_who")

    def __init__(self, names, values, *, who: str = "multipliers"):
        self._d = {str(k): float(v) if np.ndim(v) == 0 else np.asarray(v, dtype=float)
                   for k, v in zip(names, values, strict=True)}
        self._who = who

    def __getitem__(self, key):
        if isinstance(key, (int, np.integer, slice)) and not isinstance(key, bool):
            self._warn_array()
            return np.array(list(self._d.values()))[key]
        return self._d[key]

    def __iter__(self):
        return iter(self._d)

    def __len__(self):
        return len(self._d)

    def __repr__(self):
        return "Multipliers(" + ", ".join(f"{k}={v!r}" for k, v in self._d.items()) + ")"

    def __reduce__(self):
        return (Multipliers, (tuple(self._d), tuple(self._d.values())), {"_who": self._who})

    def __setstate__(self, state):
        self._who = state["_who"]

    # --- the old array spelling, for one release
    def _warn_array(self):
        warnings.warn(f"{self._who} is a read-only name -> value mapping (keys {', '.join(self._d)}); using "
                      "it as an array is deprecated and stops working in the next release: use "
                      "np.array(list(multipliers.values()))", DeprecationWarning, stacklevel=3)

    def __array__(self, dtype=None, copy=None):
        self._warn_array()
        return np.array(list(self._d.values()), dtype=dtype)


def _deprecated_op(name):
    op = getattr(np.ndarray, name)

    def f(self, other):
        self._warn_array()
        return op(np.array(list(self._d.values())), other)

    f.__name__ = name
    return f


for _name in ("__add__", "__radd__", "__sub__", "__rsub__", "__mul__", "__rmul__", "__truediv__",
              "__rtruediv__", "__matmul__", "__rmatmul__"):
    setattr(Multipliers, _name, _deprecated_op(_name))
del _name
