"""Shared timing helper of the benchmark scripts (run as ``python benchmarks/bench_*.py``)."""
from __future__ import annotations

import math
import time


def best(f, repeat=7):
    """Best wall time of ``repeat`` calls of ``f()`` (seconds): the least disturbed run."""
    t = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t
