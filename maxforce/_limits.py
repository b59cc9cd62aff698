"""The bounds every reader keeps to (docs/reliability.md, "Bounded resources"):
:class:`ReadLimits`, set by environment variables or, for a block, :func:`limits`.
Re-exported by :mod:`maxforce.registry` and ``maxforce.sources``."""
from __future__ import annotations

import contextlib
import contextvars
import math
import os
from dataclasses import dataclass

from .errors import ArgumentError

__all__ = ["ReadLimits", "LIMIT_ENV", "read_limits", "limits"]


@dataclass(frozen=True)
class ReadLimits:
    """The bounds every reader keeps to, so that no input makes it use unbounded memory or
    time (a gzip "bomb", a file without line ends).

    Attributes
    ----------
    max_line : int
        The longest line, in bytes, a text reader takes (``MAXFORCE_MAX_LINE``; 1 MiB).
    max_bytes : int
        The most bytes a compressed file may decompress to (``MAXFORCE_MAX_BYTES``; 16 GiB).
    max_ratio : float
        The largest ratio of decompressed to compressed bytes, checked once a file has
        decompressed to more than 1 MiB (``MAXFORCE_MAX_RATIO``; 200: numeric text
        compresses a few times, zlib's limit is about 1000).
    """

    max_line: int = 1 << 20
    max_bytes: int = 16 << 30
    max_ratio: float = 200.0


#: the environment variable that sets each limit
LIMIT_ENV = {"max_line": "MAXFORCE_MAX_LINE", "max_bytes": "MAXFORCE_MAX_BYTES", "max_ratio": "MAXFORCE_MAX_RATIO"}
_RATIO_FROM = 1 << 20
_limits: contextvars.ContextVar = contextvars.ContextVar("maxforce_read_limits", default=None)


def _limit_value(name, value, where):
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not (math.isfinite(v) and v >= 1):
        raise ArgumentError(where, name, value, "a number >= 1",
                            message=f"{where}: {name} must be a number >= 1; got {value!r}")
    return int(v) if name != "max_ratio" else v


def read_limits() -> ReadLimits:
    """The limits in force: those of the innermost :func:`limits` block, else the
    environment variables of :data:`LIMIT_ENV`, else the defaults of :class:`ReadLimits`."""
    cur = _limits.get()
    if cur is not None:
        return cur
    kw = {}
    for name, env in LIMIT_ENV.items():
        if os.environ.get(env):
            kw[name] = _limit_value(name, os.environ[env], f"environment variable {env}")
    return ReadLimits(**kw)


@contextlib.contextmanager
def limits(**kw):
    """Raise (or lower) the reading limits inside a ``with`` block (iterate the snapshots of
    ``iter_load`` inside it: the readers are lazy), e.g.
    ``with maxforce.sources.limits(max_line=16 << 20): snaps = maxforce.load("table",
    "wide.csv", fn=0, ft=1)``; ``max_line``, ``max_bytes``, ``max_ratio`` as in
    :data:`LIMIT_ENV`."""
    unknown = sorted(set(kw) - set(LIMIT_ENV))
    if unknown:
        raise ArgumentError("limits", unknown[0], kw[unknown[0]], f"one of {', '.join(LIMIT_ENV)}")
    base = read_limits()
    new = ReadLimits(**{**base.__dict__, **{k: _limit_value(k, v, "limits") for k, v in kw.items()}})
    token = _limits.set(new)
    try:
        yield new
    finally:
        _limits.reset(token)


def _how_to_raise(name: str) -> str:
    return (f"raise it with the environment variable {LIMIT_ENV[name]}=<value> or, in Python, "
            f"`with maxforce.sources.limits({name}=...)`")


def _mib(n) -> str:
    return f"{n / (1 << 20):.4g} MiB"


