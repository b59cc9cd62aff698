"""Checks the readers share: option values, user numbers, and "is this token a number"."""
from __future__ import annotations

import math
import numbers
import warnings

from maxforce.errors import ArgumentError

__all__ = ["isnum", "choice", "count", "friction", "positive"]


def isnum(t) -> bool:
    """Whether ``float(t)`` takes the token ``t`` (``str`` or ``bytes``)."""
    try:
        float(t)
        return True
    except ValueError:
        return False


def choice(option: str, value, allowed: tuple):
    """``value`` if it is one of ``allowed``, else a ``MaxforceError`` naming the option."""
    if not isinstance(value, str) or value not in allowed:
        raise ArgumentError("load", option, value, "one of the allowed values",
                            message=f"{option} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def count(option: str, value, *, minimum: int = 1, maximum: int = 1 << 40) -> int:
    """An integer ``minimum <= value <= maximum`` (a chunk size, a block width): loops driven
    by it then end."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not minimum <= value <= maximum:
        raise ArgumentError("load", option, value, "an integer in range",
                            message=f"{option} must be an integer from {minimum} to {maximum}; got {value!r}")
    return int(value)


def friction(value, option: str = "mu"):
    """``None`` or a finite friction coefficient ``>= 0`` as a float."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value >= 0):
        raise ArgumentError("load", option, value, "a finite number >= 0 or None",
                            message=f"{option} must be a finite number >= 0 (the friction coefficient) or None; got {value!r}")
    return float(value)


def positive(option: str, value) -> float:
    """A finite number ``> 0`` as a float (a calibration factor, a time step)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (math.isfinite(value) and value > 0):
        raise ArgumentError("load", option, value, "a finite number > 0",
                            message=f"{option} must be a finite number > 0; got {value!r}")
    return float(value)


class Repeats:
    """What ``duplicates="first"`` leaves out of one reading: rows per repeated frame (time
    step, output time), said once at the end in a :class:`~maxforce.errors.SourceWarning`
    (the frame's first snapshot has already been yielded, so its provenance cannot say it)."""

    def __init__(self, name: str, what: str = "frame"):
        self.name, self.what, self.rows = name, what, {}

    def add(self, key, rows: int):
        self.rows[key] = self.rows.get(key, 0) + int(rows)

    def warn(self, stacklevel: int = 3):
        if not self.rows:
            return
        from maxforce.errors import SourceWarning

        keys = sorted(self.rows)
        shown = ", ".join(f"{k:g}" if isinstance(k, float) else str(k) for k in keys[:10])
        warnings.warn(f"{self.name}: {sum(self.rows.values())} row(s) of {len(keys)} repeated {self.what}(s) "
                      f"left out (duplicates='first' keeps the first): {self.what}(s) {shown}"
                      + (" ..." if len(keys) > 10 else ""), SourceWarning, stacklevel=stacklevel + 1)
