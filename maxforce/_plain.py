"""Plain Python of a result (JSON-ready: dataclasses to dicts, arrays to lists, NaN and inf
to ``None``): the one conversion every ``to_dict`` uses."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["plain"]


def plain(x):
    """``x`` as plain Python: dataclass fields (``metadata["to_dict"]`` False left out),
    dicts, lists, arrays, numpy scalars; non-finite floats become ``None``."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x)
                if f.metadata.get("to_dict", True)}
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer, np.bool_)):
        return x.item()
    return x
