"""Checks the readers share: option values, user numbers, and "is this token a number"."""
from __future__ import annotations

import math
import numbers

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
