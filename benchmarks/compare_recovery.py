"""The recovery study table of docs/compare.md.

    python benchmarks/compare_recovery.py [repetitions] [seed] [--no-cost]   # default 100, 2026

(``--no-cost``: skip the bootstrap's cost measurement before the study.)

Data from each true form (n = 2000; the maxent marginal at the paper's fit
``lambda_n = -0.65, lambda_nn = 0.58``, every other form at its maximum-likelihood
approximation to that law: :func:`maxforce.studies.paper_truths`), ranked by
:func:`maxforce.compare` on the MLE path (AIC, Vuong at alpha = 0.05, the bootstrap's
default 99 replicates) against all five forms. Also the cost of the bootstrap: one
``compare`` with ``bootstrap=99`` against ``bootstrap=0`` on the same data, in this process.
"""
from __future__ import annotations

import math
import os
import platform
import sys
import time

import numpy as np

from maxforce import compare
from maxforce.comparison import BOOTSTRAP
from maxforce.studies import paper_truths, recovery


def _cost(truths):
    x = np.asarray(truths["maxent"].rvs(2000, random_state=np.random.default_rng(1)))
    t = {}
    for b in (0, BOOTSTRAP, 0):
        t0 = time.perf_counter()
        c = compare(x, loo=False, bootstrap=b)
        t.setdefault(b, []).append(time.perf_counter() - t0)
    return min(t[0]), t[BOOTSTRAP][0], c


def main(reps=100, seed=2026, cost=True):
    t0 = time.perf_counter()
    truths = paper_truths()
    for k, d in truths.items():
        print(f"- {k}: shapes {tuple(round(float(v), 4) for v in d.args)}, "
              f"scale {float(d.kwds.get('scale', 1.0)):.4f}")
    if cost:
        t_off, t_on, _ = _cost(truths)
        print(f"\ncompare(x, loo=False), n = 2000, five forms: {t_off:.2f} s with bootstrap=0, "
              f"{t_on:.1f} s with bootstrap={BOOTSTRAP} ({(t_on - t_off) / BOOTSTRAP:.2f} s per "
              "replicate)")
    rows = recovery(truths, n=2000, repetitions=reps, seed=seed)
    print(f"\n{reps} repetitions per true form, n = 2000, seed {seed}; "
          f"{time.perf_counter() - t0:.0f} s on "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared), "
          f"Python {platform.python_version()}\n")
    print("| true form | other | test (reference) | Vuong names a winner | true ranked ahead "
          "(of those) | Vuong names the truth (of those) | true ranked first (all) | "
          "significant winners among pairs containing the truth | their variance test "
          "rejects | repetitions not tested (a form left out) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    f = (lambda v: "-" if np.isnan(v) else f"{v:.0%}")
    for r in rows:
        k = r["contained_tested"]
        fw = f"{r['false_winners']} of {k}" if k else "-"
        vr = f"{r['omega2_rejections']} of {k}" if k else "-"
        tested = r["reps"] - r["untested"]
        won = f"{r['distinguishable']}/{tested}"
        if r["contained_pairs"]:   # the nested test on data of the smaller form: its size
            se = math.sqrt(0.05 * 0.95 / max(tested, 1))
            won += f" (size, 5 % ± {se:.1%})"
        print(f"| {r['truth']} | {r['other']} | {r['test']} ({r['reference']}) | {won} | "
              f"{f(r['true_ahead'])} | {f(r['vuong_right'])} | {r['first']:.0%} | {fw} | "
              f"{vr} | {r['untested']} |")
    for name in truths:
        ex = next(r["excluded"] for r in rows if r["truth"] == name)
        if ex:
            print(f"\non {name} data, left out of the ranking (optimum not certified): "
                  + ", ".join(f"{m} in {k} of {reps}" for m, k in ex.items()))
    return 0


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--no-cost"]
    sys.exit(main(*(int(a) for a in args[:2]), cost="--no-cost" not in sys.argv))
