"""Cost and accuracy of compare's parametric bootstrap (docs/compare.md, "The bootstrap's
cost and reuse" and "What accuracy costs").

1. Old path against new, in one process: ``comparison._bootstrap`` under the fitted
   exponential with the four other default forms refitted on every replicate, the refits
   of the old path (``reference=True``: the families' full fits, Nelder–Mead from every
   start polished by BFGS, with the observed information) and of the new one (each
   family's ``refit``); the same data sets (same seed), so the maxima can be compared
   replicate by replicate: how many agree to 1e-8 relative, and how much higher the new
   one is where not (never lower). Data: the maxent marginal at the paper's la = -0.65,
   lb = 0.58, n forces.
2. The new path's time per replicate against n (flat where the forms have sufficient
   statistics; Blair's compiled sum and Radjai–Roux's sorted profile are O(n)).
3. What accuracy costs: exponential data sets (the null of the Blair and Radjai–Roux nested
   tests, whose reference is the bootstrap), each with its own bootstrap of B replicates:
   the rejection rate at alpha = 0.05 against B, with its binomial standard error, and the
   time per comparison; the replicates run on a ``ProcessPoolExecutor`` of ``--workers``
   processes (``compare(executor=...)``).

Usage: ``python benchmarks/bench_bootstrap.py [--n 2000] [--reps 19] [--datasets 100]
[--boots 19,49,99] [--size-n 500] [--workers 2]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import maxforce  # noqa: E402
from maxforce import comparison as C  # noqa: E402
from maxforce.marginal import maxent_marginal  # noqa: E402


def machine():
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.machine()}, {os.cpu_count()} cores (shared), load {load:.1f} at the "
            f"start, Python {platform.python_version()}, {time.strftime('%Y-%m-%d')}")


def _setup(n, seed=7):
    x = np.asarray(maxent_marginal(-0.65, 0.58).rvs(n, random_state=np.random.default_rng(seed)))
    names = list(C.DEFAULT_MODELS)
    fitted = {m: C._fit_one(C._family(m), x, None, None) for m in names}
    return fitted["exponential"], [fitted[m] for m in names if m != "exponential"]


def old_vs_new(n, reps):
    S, bigs = _setup(n)
    C._bootstrap(S, bigs, 1, 1)                      # compile and warm up both
    C._bootstrap(S, bigs, 1, 1, reference=True)
    t0 = time.perf_counter()
    new = C._bootstrap(S, bigs, reps, 0)
    t_new = time.perf_counter() - t0
    t0 = time.perf_counter()
    old = C._bootstrap(S, bigs, reps, 0, reference=True)
    t_old = time.perf_counter() - t0
    print(f"\n### Old path against new (n = {n}, {reps} replicates, four forms refitted)\n")
    print(f"old (Nelder-Mead full fits): {t_old:.2f} s ({t_old / reps:.3f} s per replicate); "
          f"new (Family.refit): {t_new:.2f} s ({t_new / reps:.4f} s per replicate); "
          f"ratio old/new {t_old / t_new:.1f}\n")
    print("| form | maxima equal to 1e-8 rel. | new higher (count, largest gain in 2 LR) | "
          "new lower by > 1e-6 |")
    print("|---|---|---|---|")
    for b in new.lr2:
        d = new.lr2[b] - old.lr2[b]
        eq = np.abs(d) <= 1e-8 * np.abs(old.lr2[b]) + 1e-8
        hi = d > 1e-8 * np.abs(old.lr2[b]) + 1e-8
        print(f"| {b} | {int(eq.sum())} of {reps} | {int(hi.sum())}, "
              f"{(d[hi].max() if hi.any() else 0.0):.3g} | {int((d < -1e-6).sum())} |")


def per_n(ns, reps):
    print(f"\n### New path: seconds per replicate against n ({reps} replicates each)\n")
    print("| n | s per replicate |")
    print("|---|---|")
    for n in ns:
        S, bigs = _setup(n)
        C._bootstrap(S, bigs, 1, 1)
        t0 = time.perf_counter()
        C._bootstrap(S, bigs, reps, 0)
        print(f"| {n} | {(time.perf_counter() - t0) / reps:.4f} |", flush=True)


def size_vs_boot(n, datasets, boots, workers, alpha=0.05):
    print(f"\n### What accuracy costs: size of the nested tests under the null (exponential "
          f"data, n = {n}, {datasets} data sets, each with its own bootstrap; alpha = {alpha}; "
          f"{workers} worker processes)\n")
    print("| B | Blair: rejection rate (s.e.) | Radjai-Roux: rejection rate (s.e.) | "
          "s per comparison | p-value resolution 1/(B+1) |")
    print("|---|---|---|---|---|")
    models = ["exponential", "radjai-roux", "blair"]
    with ProcessPoolExecutor(workers) as ex:
        for B in boots:
            rng = np.random.default_rng(2026)
            rej = {"blair": 0, "radjai-roux": 0}
            t0 = time.perf_counter()
            for i in range(datasets):
                c = maxforce.compare(rng.exponential(1.0, n), models, loo=False, bootstrap=B,
                                     seed=i, executor=ex)
                for m in rej:
                    rej[m] += c.pair("exponential", m)["p_value"] < alpha
            dt = (time.perf_counter() - t0) / datasets
            cells = []
            for m in ("blair", "radjai-roux"):
                p = rej[m] / datasets
                cells.append(f"{p:.3f} ({np.sqrt(alpha * (1 - alpha) / datasets):.3f})")
            print(f"| {B} | {cells[0]} | {cells[1]} | {dt:.2f} | {1 / (B + 1):.3f} |",
                  flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=19)
    ap.add_argument("--ns", default="500,2000,8000,32000")
    ap.add_argument("--datasets", type=int, default=100)
    ap.add_argument("--boots", default="19,49,99")
    ap.add_argument("--size-n", type=int, default=500)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: old,n,size")
    a = ap.parse_args(argv)
    skip = set(filter(None, a.skip.split(",")))
    print(f"`python benchmarks/bench_bootstrap.py` ({machine()})")
    if "old" not in skip:
        old_vs_new(a.n, a.reps)
    if "n" not in skip:
        per_n([int(v) for v in a.ns.split(",")], a.reps)
    if "size" not in skip:
        size_vs_boot(a.size_n, a.datasets, [int(v) for v in a.boots.split(",")], a.workers)


if __name__ == "__main__":
    main()
