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


def interleaved(ours, baseline, rounds=7, repeat=1):
    """``(median, low, high)`` of ``t_baseline / t_ours`` over ``rounds`` interleaved rounds
    (each the best of ``repeat`` calls): on a shared machine the load drifts, and timing the
    two side by side in every round keeps it out of the ratio."""
    ratios = sorted(best(baseline, repeat) / best(ours, repeat) for _ in range(rounds))
    return ratios[len(ratios) // 2], ratios[0], ratios[-1]
