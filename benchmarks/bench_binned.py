"""Binned moments for the forms without sufficient statistics (Blair, Weibull): cost against
n, accuracy against the knob, and the bootstrap's reference law (docs/compare.md, "Binned
moments for Blair and Weibull").

1. Cost against n, in one process: a refit (``Family.mle``: BFGS from the warm start) of a
   data set of n forces on the exact O(n) sum and on the window's binned moments
   (``Family.binned_view``), and one log-likelihood evaluation each; the binned refit's time
   includes building the moments (one O(n) pass per replicate, which drawing the replicate
   costs anyway). Ratios exact / binned.
2. Accuracy against the knob (degree K, bins per octave P): the error of the binned
   log-likelihood against the exact sum at the exact refit's parameters (per observation and
   in total), the largest relative difference of the binned refit's parameters from the
   exact refit's (both BFGS from the true parameters), the nodes an evaluation visits and its
   time, on one data set of n forces.
3. The reference law: compare's parametric bootstrap of Blair against the exponential
   (``comparison._bootstrap``) with the binned refits and with the exact ones forced
   (``BINNED_MIN_RATIO = inf``), the same replicates: the largest difference of 2 LR
   replicate by replicate.

Usage: ``python benchmarks/bench_binned.py [--ns 2000,10000,100000,1000000] [--n-knob 100000]
[--n-boot 10000] [--reps 9] [--quick] [--only cost|knob|reference]``.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from _timing import best  # noqa: E402  (benchmarks/ is on sys.path when run as a script)
from maxforce.families import _sums, get  # noqa: E402
from maxforce.families._sums import BinnedSums, interpolation_bound  # noqa: E402
from maxforce.families.base import Window, refit_quasi_newton  # noqa: E402

TRUTH = {"blair": np.array([0.8, 2.0, 1.5]), "weibull": np.array([1.5, 1.0])}


def machine():
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.machine()}, {os.cpu_count()} cores (shared), load {load:.1f} at the "
            f"start, Python {platform.python_version()}, {time.strftime('%Y-%m-%d')}")


def _view(win, s):
    return Window(x=np.empty(0), threshold=win.threshold, upper=win.upper, unit=win.unit,
                  n_excluded=win.n_excluded, cache={"sums": s}, count=win.n)


def cost(ns, rng):
    print("1. cost against n (best of 3; exact / binned)")
    print(f"{'form':8s} {'n':>8s} {'nodes':>6s} {'refit exact s':>14s} {'refit binned s':>15s}"
          f" {'ratio':>7s} {'eval exact ms':>14s} {'eval binned ms':>15s} {'ratio':>7s}")
    for name, th0 in TRUTH.items():
        fam = get(name)
        for n in ns:
            x = fam.rvs(th0, n, rng, fam.template_window())
            win = fam.window(x)
            start = [th0 * 1.05]
            fam.mle(win, start)                       # warm up (numba, caches)

            def binned():
                w = fam.window(x)                     # a fresh window: the moments built too
                s = BinnedSums._inside(w.x, w.threshold, w.upper, 0)
                return refit_quasi_newton(fam, _view(w, s), start + fam._starts(w))
            t_e = best(lambda: refit_quasi_newton(fam, win, start + fam._starts(win)), 1 if n > 2e5 else 3)
            t_b = best(binned, 3)
            s = fam.sums(win)
            v = _view(win, s)
            e_e = best(lambda: fam.loglike(th0, win), 5)
            e_b = best(lambda: fam.loglike(th0, v), 5)
            print(f"{name:8s} {n:8d} {s.nodes_count:6d} {t_e:14.3f} {t_b:15.3f} {t_e / t_b:7.1f}"
                  f" {1e3 * e_e:14.3f} {1e3 * e_b:15.3f} {e_e / e_b:7.1f}")


def knob(n, rng):
    print(f"\n2. accuracy against the knob (n = {n}; error of log L at the exact fit)")
    print(f"{'form':8s} {'K':>2s} {'P':>3s} {'nodes':>6s} {'bound/obs':>10s} {'|err|/obs':>10s}"
          f" {'|err| total':>12s} {'refit rel diff':>15s} {'eval ms':>8s}")
    for name, th0 in TRUTH.items():
        fam = get(name)
        x = fam.rvs(th0, n, rng, fam.template_window())
        win = fam.window(x)
        th_e = refit_quasi_newton(fam, win, [th0])
        exact = float(fam.loglike(th_e, win))
        for K, P in ((1, 32), (2, 16), (2, 32), (3, 16), (3, 32), (4, 32), (5, 32)):
            s = BinnedSums.of(x, degree=K, per_octave=P)
            v = _view(win, s)
            err = float(fam.loglike(th_e, v)) - exact
            th_b = refit_quasi_newton(fam, v, [th0])      # from the truth, as th_e was
            rel = float(np.max(np.abs(th_b / th_e - 1.0)))
            t = best(lambda: fam.loglike(th_e, v), 5)
            print(f"{name:8s} {K:2d} {P:3d} {s.nodes_count:6d} {interpolation_bound(K, P):10.1e}"
                  f" {abs(err) / n:10.1e} {abs(err):12.2e} {rel:15.1e} {1e3 * t:8.3f}")


def reference(n, reps, rng):
    from maxforce import comparison as C
    print(f"\n3. the bootstrap's reference law: Blair against the exponential, n = {n}, "
          f"{reps} replicates")
    x = rng.exponential(1.0, n)
    S = C._fit_one(C._family("exponential"), x, None, None)
    big = C._fit_one(C._family("blair"), x, None, None)
    t = time.perf_counter()
    binned = C._bootstrap(S, [big], reps, 11)
    t_b = time.perf_counter() - t
    old = _sums.BINNED_MIN_RATIO
    _sums.BINNED_MIN_RATIO = math.inf
    try:
        t = time.perf_counter()
        exact = C._bootstrap(S, [big], reps, 11)
        t_e = time.perf_counter() - t
    finally:
        _sums.BINNED_MIN_RATIO = old
    a, b = np.asarray(binned.lr2["blair"], dtype=float), np.asarray(exact.lr2["blair"], dtype=float)
    print(f"2 LR exact:  {np.array2string(b, precision=4)}")
    print(f"2 LR binned: {np.array2string(a, precision=4)}")
    print(f"largest |difference| {float(np.max(np.abs(a - b))):.2e}; time exact {t_e:.2f} s, "
          f"binned {t_b:.2f} s, ratio {t_e / t_b:.1f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ns", default="2000,10000,100000,1000000")
    p.add_argument("--n-knob", type=int, default=100000)
    p.add_argument("--n-boot", type=int, default=10000)
    p.add_argument("--reps", type=int, default=9)
    p.add_argument("--quick", action="store_true", help="n up to 1e5, 3 replicates")
    p.add_argument("--only", choices=("cost", "knob", "reference"), help="one part only")
    a = p.parse_args(argv)
    ns = [int(v) for v in a.ns.split(",")]
    if a.quick:
        ns, a.reps = [v for v in ns if v <= 100000], 3
    print(machine())
    rng = np.random.default_rng(2026)
    if a.only in (None, "cost"):
        cost(ns, rng)
    if a.only in (None, "knob"):
        knob(a.n_knob, rng)
    if a.only in (None, "reference"):
        reference(a.n_boot, a.reps, rng)


if __name__ == "__main__":
    main()
