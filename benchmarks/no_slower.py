"""The core paths timed on this tree against a baseline revision (issue 19, "Done when:
benchmarks no slower").

Each round runs one fresh Python process per tree (the baseline is ``git archive REV``
unpacked in a temporary folder, put first on ``PYTHONPATH``; ``sources/`` mapped to
``maxforce_sources`` as the install does), baseline and this tree alternating, so both see the
same load. Each process warms every path once (numba's compiled kernels, scipy's imports),
then times each path as the best of ``--repeat`` calls (the two that take seconds, the
log joint's fit and ``compare``: the best of the warm call and one more). The table gives each path's median
over the rounds on both trees and their ratio (this tree / baseline; > 1 is slower).

The paths are the public calls issue 19's restructuring touched, called as the baseline
spells them (old import paths still work): ``fit_marginal`` (MLE, 1e5 forces), the joint's
``fit_joint`` (2e4 contacts), the literature forms' fits (1e4 forces each), ``compare``
(no LOO, 19 bootstrap replicates, no GOF, 2e3 forces), ``bayes.sample`` (a fixed 300 steps,
2000 forces, no predictive), the ``<log xn>`` joint's fit, reading the shared LIGGGHTS dump,
and ``import maxforce`` in a fresh process.

Usage: ``python benchmarks/no_slower.py [--baseline c67f51a] [--rounds 3] [--repeat 3]
[--only NAME,...]``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DUMP = ROOT.parent / "shared" / "data" / "liggghts_forcechainfinder_compression2d"

PATHS = ("import", "fit_marginal 1e5", "fit_joint 2e4", "q-model fit 1e4", "weibull fit 1e4",
         "radjai-roux fit 1e4", "blair fit 1e4", "log joint fit 4e3",
         "compare 2e3 (no LOO; 19 boots)", "bayes.sample 300 steps", "load LIGGGHTS dump")

#: paths of seconds per call: best of the warm call and one more
HEAVY = ("log joint fit 4e3", "compare 2e3 (no LOO; 19 boots)")


def _child(names, repeat):
    """Run in the timed process: ``{path: best seconds}`` as JSON on stdout."""
    t0 = time.perf_counter()
    import maxforce
    t_import = time.perf_counter() - t0
    import numpy as np
    warnings.simplefilter("ignore")
    from maxforce import bayes, families
    rng = np.random.default_rng(0)
    x5 = maxforce.maxent_marginal(-0.55, 0.53).rvs(100_000, random_state=rng)
    x4, x2 = x5[:10_000], x5[:2000]
    fn = x5[:20_000]
    ft = 0.3 * fn * rng.uniform(0, 0.95, fn.size)
    dump = DUMP / "pair4000.txt"
    calls = {
        "fit_marginal 1e5": lambda: maxforce.fit_marginal(x5),
        "fit_joint 2e4": lambda: maxforce.fit_joint(fn, ft, 0.3),
        "q-model fit 1e4": lambda: families.get("q-model").fit(x4),
        "weibull fit 1e4": lambda: families.get("weibull").fit(x4),
        "radjai-roux fit 1e4": lambda: families.get("radjai-roux").fit(x4),
        "blair fit 1e4": lambda: families.get("blair").fit(x4),
        "log joint fit 4e3": lambda: families.get("joint-log").__class__(mu=0.3).fit(
            np.column_stack([fn[:4000], ft[:4000]])),
        "compare 2e3 (no LOO; 19 boots)": lambda: maxforce.compare(x2, loo=False, bootstrap=19,
                                                                   gof=0, seed=0),
        "bayes.sample 300 steps": lambda: bayes.sample("maxent", x2, steps=300, seed=0,
                                                        progress=False, predictive=False,
                                                        log_likelihood=False),
    }
    if dump.is_file():
        calls["load LIGGGHTS dump"] = lambda: maxforce.load("liggghts", str(dump))
    out = {"import": t_import, "file": maxforce.__file__}
    for name in names:
        if name not in calls:
            continue
        f = calls[name]
        t = time.perf_counter()
        f()                                   # warm: compiled kernels, lazy imports
        best = time.perf_counter() - t if name in HEAVY else float("inf")
        for _ in range(1 if name in HEAVY else repeat):
            t = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t)
        out[name] = best
    print(json.dumps(out))


def _tree(rev, where):
    """``git archive rev`` unpacked under ``where``, ``maxforce_sources`` -> ``sources``."""
    tar = Path(where) / "tree.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(tar), rev], check=True)
    dest = Path(where) / rev
    with tarfile.open(tar) as t:
        t.extractall(dest, filter="data")
    (dest / "maxforce_sources").symlink_to(dest / "sources")
    return dest


def _run(tree, names, repeat):
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                        ",".join(names), "--repeat", str(repeat)], env=env, cwd=tempfile.gettempdir(),
                       capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="c67f51a")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only")
    ap.add_argument("--child")
    a = ap.parse_args(argv)
    if a.child is not None:
        _child(a.child.split(","), a.repeat)
        return
    names = a.only.split(",") if a.only else list(PATHS)
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    print(f"# {platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"baseline {a.baseline} against {head} (+ working tree); {a.rounds} rounds, best of "
          f"{a.repeat}; load average at start {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="maxforce-baseline-") as tmp:
        trees = {"baseline": _tree(a.baseline, tmp), "this": ROOT}
        times = {k: [] for k in trees}
        for r in range(a.rounds):
            for k, tree in (trees.items() if r % 2 == 0 else reversed(list(trees.items()))):
                got = _run(tree, names, a.repeat)
                assert str(tree) in got.pop("file"), f"{k}: imported the wrong maxforce"
                times[k].append(got)
    print(f"# load average at end {os.getloadavg()[0]:.1f}")
    print(f"| path | {a.baseline} (s) | this tree (s) | ratio |")
    print("|---|---:|---:|---:|")
    for name in names:
        old = [t[name] for t in times["baseline"] if name in t]
        new = [t[name] for t in times["this"] if name in t]
        if not old or not new:
            print(f"| {name} | {'-' if not old else f'{statistics.median(old):.4g}'} | "
                  f"{'-' if not new else f'{statistics.median(new):.4g}'} | (one side lacks it) |")
            continue
        mo, mn = statistics.median(old), statistics.median(new)
        print(f"| {name} | {mo:.4g} | {mn:.4g} | {mn / mo:.2f} |")


if __name__ == "__main__":
    main()
