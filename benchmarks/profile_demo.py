"""Where the full demo's report phases spend their time (issue 21: the demo in about a minute).

Simulates the demo's ensemble once (``scenes.default()``, :data:`maxforce.workflows.DEMO_RUNS`
packings; pickled to ``--ensemble``, reused when it is there), then runs the demo's fits and
its report phases (posteriors, forms compared, report) under cProfile, printing the phase
lines of ``maxforce demo`` and the functions with the most cumulative time.

Usage: ``python benchmarks/profile_demo.py OUT_DIR [--ensemble FILE] [--prof FILE]``.
"""
from __future__ import annotations

import argparse
import cProfile
import os
import pickle
import pstats
import time
import warnings

from maxforce import scenes, workflows
from maxforce.ensemble import simulate_ensemble
from maxforce.errors import NotStaticWarning


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--ensemble", default="demo-ensemble.pkl")
    ap.add_argument("--prof", default="demo-report.prof")
    a = ap.parse_args(argv)
    print(f"load average at start {os.getloadavg()[0]:.1f}")
    if not os.path.exists(a.ensemble):
        scene = scenes.default()
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotStaticWarning)
            ens = simulate_ensemble(scene, workflows.DEMO_RUNS, None)
        print(f"simulation {time.perf_counter() - t0:.1f} s", flush=True)
        with open(a.ensemble, "wb") as f:
            pickle.dump((scene, ens), f)
    with open(a.ensemble, "rb") as f:
        scene, ens = pickle.load(f)
    t0 = time.perf_counter()
    table, grouping = workflows._scene_table(scene, ens)
    print(f"fits {time.perf_counter() - t0:.1f} s", flush=True)
    pr = cProfile.Profile()
    pr.enable()
    workflows._scene_report(scene, ens, table, a.out, False, False, grouping,
                            workflows._Phases(False))
    pr.disable()
    pr.dump_stats(a.prof)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    pstats.Stats(pr).sort_stats("cumulative").print_stats(60)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
