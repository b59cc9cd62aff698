"""The recovery study table of docs/compare.md.

    python benchmarks/compare_recovery.py [repetitions]     # default 100

Data from each true form (n = 2000; the maxent marginal at the paper's fit
``lambda_n = -0.65, lambda_nn = 0.58``, every other form at its maximum-likelihood
approximation to that law: :func:`maxforce.compare.paper_truths`), ranked by
:func:`maxforce.compare` on the MLE path (AIC, Vuong at alpha = 0.05) against all five forms.
"""
from __future__ import annotations

import os
import platform
import sys
import time

import numpy as np

from maxforce.compare import paper_truths, recovery


def main(reps=100):
    t0 = time.perf_counter()
    truths = paper_truths()
    for k, d in truths.items():
        print(f"- {k}: shapes {tuple(round(float(v), 4) for v in d.args)}, "
              f"scale {float(d.kwds.get('scale', 1.0)):.4f}")
    rows = recovery(truths, n=2000, repetitions=reps, seed=2026)
    print(f"\n{reps} repetitions per true form, n = 2000; {time.perf_counter() - t0:.0f} s on "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared), "
          f"Python {platform.python_version()}\n")
    print("| true form | other | Vuong names a winner | true ranked ahead (of those) | "
          "Vuong names the truth (of those) | true ranked first (all) | significant winners "
          "among pairs containing the truth |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        f = (lambda v: "-" if np.isnan(v) else f"{v:.0%}")
        fw = f"{r['false_winners']} of {r['contained_pairs'] * r['reps']}" if r[
            "contained_pairs"] else "-"
        print(f"| {r['truth']} | {r['other']} | {r['distinguishable']}/{r['reps']} | "
              f"{f(r['true_ahead'])} | {f(r['vuong_right'])} | {r['first']:.0%} | {fw} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 100))
