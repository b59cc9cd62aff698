"""Plain Python of a result (JSON-ready: dataclasses to dicts, arrays to lists, NaN and inf
to ``None``): the one conversion every ``to_dict``, ``results.json`` and the contacts'
provenance use."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

__all__ = ["plain", "NONFINITE"]

#: what :func:`plain` makes of a NaN or infinite float: ``"none"`` ``None`` (JSON ``null``),
#: ``"text"`` its name (``"nan"``, ``"inf"``, ``"-inf"``: the report's ``results.json``,
#: which tells them apart), ``"keep"`` the float itself (``json.dumps`` writes ``NaN``)
NONFINITE = ("none", "text", "keep")


def plain(x, *, nonfinite="none", other=None):
    """``x`` as plain Python: dataclass fields (``metadata["to_dict"]`` False left out),
    mappings (keys as text), lists and tuples, arrays, numpy scalars; a non-finite float as
    ``nonfinite`` says (:data:`NONFINITE`); any other object ``other(x)`` (``None``: as
    given). Booleans stay booleans, integers integers."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: plain(getattr(x, f.name), nonfinite=nonfinite, other=other)
                for f in dataclasses.fields(x) if f.metadata.get("to_dict", True)}
    if isinstance(x, Mapping):
        return {str(k): plain(v, nonfinite=nonfinite, other=other) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v, nonfinite=nonfinite, other=other) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist(), nonfinite=nonfinite, other=other)
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        if math.isfinite(v) or nonfinite == "keep":
            return v
        return str(v) if nonfinite == "text" else None
    if isinstance(x, (int, np.integer)):
        return int(x)
    if x is None or isinstance(x, str) or other is None:
        return x
    return other(x)
