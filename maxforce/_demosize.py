"""The demo's ensemble sizes (private; a module of their own so that ``maxforce --help``
reads them without importing the fitting stack, :mod:`maxforce.cli`)."""
from __future__ import annotations

__all__ = ["DEMO_RUNS", "DEMO_RUNS_QUICK"]

# Packings in the demo's ensemble. Measured (benchmarks/bench_fit.py demo-size, docs/report.md):
# the pooled fit's standard error of la_n at the highest pressure is 0.22 for one packing,
# 0.095 for 4 and 0.045 for 16 (1/sqrt(packings)), and one packing's la_n (-0.88) is 14 of
# 16-packing errors from the ensemble's (-0.23): noise-dominated. 64 packings give 0.024
# (measured; the full demo's time and --quick's are in docs/report.md).
DEMO_RUNS = 64
DEMO_RUNS_QUICK = 4
