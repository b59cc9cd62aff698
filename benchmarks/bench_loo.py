"""Cost and accuracy of maxforce.loo: exact PSIS-LOO against the subsampled difference
estimator, at n = 1e4, 1e5, 1e6 forces (docs/compare.md, "LOO at scale").

The data: the maxent marginal at the paper's la = -0.65, lb = 0.58 (mean force 1). The
posterior draws: ``bayes.sample("maxent", ...)`` itself (O(1) per step on the sufficient
statistics, so the sampling time is flat in n and does not dominate; it is printed), 2000
draws kept. The pointwise log-likelihood: the family's own ``pointwise`` on the observations
asked for (:func:`loglik_of`).

1. Time and peak traced memory (tracemalloc, which sees numpy's buffers; the times of this
   table are taken with it on, and the ratio to a run without it is printed) per method and n:
   ``arviz.loo`` on the full draws x n matrix (the path ``compare`` takes today, run at 1e4
   only: 1.6 GB of matrix at 1e5 and 16 GB at 1e6 on a shared 8 GB machine); ``loo``
   exact in blocks (1e4, 1e5; at 1e6 only with ``--full``, else its time extrapolated
   from 1e5 and labelled so); ``loo`` subsampled, m = 1000, with the plpd and the sis
   control variate.
2. What accuracy costs, at n = 1e4 where the exact value is known: for m = 100 ... 1000
   and both control variates, over 6 subsamples, the RMS error against exact, the mean
   reported subsampling s.e., how often the exact value lies within 2 reported s.e., and
   the time per call.
3. elpd_diff maxent - exponential on the same subsample against the exact difference.

Usage: ``python benchmarks/bench_loo.py [--full]``.
"""
from __future__ import annotations

import dataclasses
import os
import platform
import sys
import time
import tracemalloc
import warnings

import numpy as np

import arviz as az
import maxforce
from maxforce import bayes, families
from maxforce import loo as L

PAPER = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0)
DRAWS = 2000


def loglik_of(fam, win):
    """``(theta, idx) -> fam.pointwise(theta, window of x[idx])``: a window holding only the
    observations asked for (the maxent family scores its cached ``g``; the others ``x``)."""
    g = win.cache.get("g")

    def f(theta, idx):
        cache = dict(win.cache)
        if g is not None:
            cache["g"] = g[idx]
        sub = dataclasses.replace(win, x=win.x[idx], cache=cache)
        return fam.pointwise(theta, sub)
    return f


def posterior(name, x, seed):
    fam = families.get(name)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample(fam, x, seed=seed, progress=False, log_likelihood=False,
                             predictive=False, draws=DRAWS)
    t = time.perf_counter() - t0
    th = np.stack([idata.posterior[p].values for p in fam.param_names], axis=-1)
    ess = np.asarray(idata.attrs["ess_tau"], float)
    reff = min(1.0, max(float(np.mean(ess)) / (th.shape[0] * th.shape[1]), 1e-3))
    win = fam.window(x)
    return fam, win, th.reshape(-1, th.shape[-1]), reff, t


def measured(f):
    """``(result, seconds, peak traced MB)``."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = f()
        t = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()
    return r, t, peak


def az_full(fam, win, draws, reff):
    pw = fam.pointwise(draws, win)                      # draws x n
    idata = az.from_dict(log_likelihood={"obs": pw[None]})
    return az.loo(idata, pointwise=True, reff=reff)


def scale_table(full):
    print("\n| n | method | time (s) | peak memory (MB) | elpd_loo | se | subsampling s.e. | "
          "error vs exact |\n|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(1)
    per_col = None
    exact_at = {}
    for n in (10_000, 100_000, 1_000_000):
        x = PAPER.rvs(n, random_state=rng)
        fam, win, draws, reff, ts = posterior("maxent", x, seed=2)
        ll = loglik_of(fam, win)
        print(f"| {n:.0e} | bayes.sample (maxent, {draws.shape[0]} draws kept) | {ts:.1f} | - | "
              "- | - | - | - |")
        ex = None
        if n == 10_000:
            r, t, pk = measured(lambda: az_full(fam, win, draws, reff))
            print(f"| {n:.0e} | arviz.loo, full matrix | {t:.1f} | {pk:.0f} | "
                  f"{r.elpd_loo:.2f} | {r.se:.2f} | - | - |")
        if n <= 100_000 or full:
            ex, t, pk = measured(lambda: L.loo(ll, draws, n, observations=None, reff=reff))
            per_col = t / n
            exact_at[n] = ex
            print(f"| {n:.0e} | loo, exact in blocks | {t:.1f} | {pk:.0f} | {ex.elpd_loo:.2f} | "
                  f"{ex.se:.2f} | 0 | 0 |")
        else:
            print(f"| {n:.0e} | loo, exact in blocks | ~{per_col * n:.0f} (extrapolated: "
                  f"{1e3 * per_col:.2f} ms per observation at 1e5; not run) | - | - | - | - | - |")
        for approx in ("plpd", "sis"):
            r, t, pk = measured(lambda: L.loo(ll, draws, n, observations=1000, reff=reff,
                                              seed=3, approximation=approx))
            err = f"{r.elpd_loo - ex.elpd_loo:+.3f}" if ex is not None else "-"
            print(f"| {n:.0e} | loo, m = 1000, {approx} | {t:.1f} | {pk:.0f} | "
                  f"{r.elpd_loo:.2f} | {r.se:.2f} | {r.subsampling_SE:.3f} | {err} |")
    x = PAPER.rvs(10_000, random_state=np.random.default_rng(9))
    fam, win, draws, reff, _ = posterior("maxent", x, seed=2)
    ll = loglik_of(fam, win)
    f = lambda: L.loo(ll, draws, x.size, observations=1000, reff=reff, seed=3)  # noqa: E731
    _, t_on, _ = measured(f)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f()
    t_off = time.perf_counter() - t0
    print(f"\ntracemalloc's cost: n = 1e4, m = 1000, plpd: {t_on:.1f} s with it, {t_off:.1f} s "
          f"without (ratio {t_on / t_off:.2f})")
    return exact_at


def accuracy_table(seeds=6):
    rng = np.random.default_rng(4)
    n = 10_000
    x = PAPER.rvs(n, random_state=rng)
    fam, win, draws, reff, _ = posterior("maxent", x, seed=5)
    ll = loglik_of(fam, win)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ex = L.loo(ll, draws, n, observations=None, reff=reff)
    print(f"\nn = {n}, exact elpd_loo = {ex.elpd_loo:.3f}, se = {ex.se:.2f}; over {seeds} "
          "subsamples each:")
    print("\n| m | control variate | time per call (s) | RMS error vs exact | mean reported "
          "subsampling s.e. | exact within 2 s.e. |\n|---|---|---|---|---|---|")
    for m in (100, 250, 500, 1000):
        for approx in ("plpd", "sis"):
            errs, ses, times = [], [], []
            for s in range(seeds):
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = L.loo(ll, draws, n, observations=m, reff=reff, seed=100 + s,
                              approximation=approx)
                times.append(time.perf_counter() - t0)
                errs.append(r.elpd_loo - ex.elpd_loo)
                ses.append(r.subsampling_SE)
            errs, ses = np.array(errs), np.array(ses)
            print(f"| {m} | {approx} | {np.median(times):.2f} | {np.sqrt(np.mean(errs**2)):.4f} | "
                  f"{np.mean(ses):.4f} | {int(np.sum(np.abs(errs) < 2 * ses))}/{seeds} |")
    return x, ex, reff, draws, fam, win


def diff_table(x, ex, reff, draws, fam, win, seeds=6):
    n = x.size
    efam, ewin, edraws, ereff, _ = posterior("exponential", x, seed=6)
    ell = loglik_of(efam, ewin)
    ll = loglik_of(fam, win)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eex = L.loo(ell, edraws, n, observations=None, reff=ereff)
        exact = L.compare({"maxent": ex, "exponential": eex})
    d0 = float(exact.loc["exponential", "elpd_diff"])
    dse0 = float(exact.loc["exponential", "dse"])
    print(f"\nelpd_diff maxent - exponential, n = {n}: exact {d0:.3f}, dse {dse0:.3f} "
          f"(arviz.compare on the exact results); on the same subsample, {seeds} subsamples:")
    print("\n| m | RMS error of elpd_diff | mean subsampling s.e. of elpd_diff | mean dse | "
          "exact within 2 s.e. |\n|---|---|---|---|---|")
    for m in (250, 1000):
        errs, subs, dses = [], [], []
        for s in range(seeds):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                a = L.loo(ll, draws, n, observations=m, reff=reff, seed=200 + s)
                b = L.loo(ell, edraws, n, observations=a, reff=ereff)
                t = L.compare({"maxent": a, "exponential": b})
            errs.append(float(t.loc["exponential", "elpd_diff"]) - d0)
            subs.append(float(t.loc["exponential", "subsampling_dse"]))
            dses.append(float(t.loc["exponential", "dse"]))
        errs, subs = np.array(errs), np.array(subs)
        print(f"| {m} | {np.sqrt(np.mean(errs**2)):.4f} | {np.mean(subs):.4f} | "
              f"{np.mean(dses):.3f} | {int(np.sum(np.abs(errs) < 2 * subs))}/{seeds} |")


if __name__ == "__main__":
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, arviz {az.__version__}, load average "
          f"{os.getloadavg()[0]:.1f}")
    scale_table(full="--full" in sys.argv)
    args = accuracy_table()
    diff_table(*args)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
