"""Posterior sampling against emcee's own floor (issue 21 part 3; docs/bayes.md).

All in one process, interleaved rounds (the machine is shared; the medians of the ratios
are reported with their range):

1. Per emcee step, with the walkers ``bayes.sample`` uses (``max(16, 4 k)``):
   * **floor**: emcee's ``EnsembleSampler(vectorize=True)`` on a trivial Gaussian
     log-density ``-|theta|^2 / 2`` (k dimensions): emcee's own cost per step;
   * **new**: ``bayes.sample(form, 2000 forces, steps=S)``'s ``attrs["sampling_time"] /
     steps`` (its log-posterior: the priors' compiled closed forms, :mod:`maxforce._vecprior`,
     and the family's ``vectorized_loglike``);
   * **old**: the same ``bayes.sample`` call with the log-posterior of 66cc693 (each
     prior's scipy ``_logpdf``, then ``Family.loglike``), rebuilt here from the same pieces
     (:func:`old_log_prob`) and put in place of ``bayes._log_prob`` for the call.
   The target of issue 21: new / floor <= 2.
2. ESS per second of the stepping, before and after: ``bayes.sample(steps="auto")`` with
   the new and with the old log-posterior, same seed (``attrs["ess_tau"]``, the
   least-mixed parameter, over ``attrs["sampling_time"]``), and the whole call's wall time.
3. The posterior predictive: 200 draws x 2000 forces, ``Family.rvs`` draw by draw (the old
   path, a frozen distribution per draw) against ``Family.rvs_many``.
4. Where Blair is among the forms: its sampler table's kept degrees, error and build time
   (:func:`blair_table`).

Data: 2000 forces from the maxent marginal at the paper's la = -0.65, lb = 0.58 (mean 1),
threshold 0.1 (as benchmarks/bench_bayes.py). Usage: ``python benchmarks/bench_sampler.py
[--quick] [--all] [--forms=a,b]`` (``--all``: the ESS table for the O(n) forms too;
``--forms``: only these forms, in every table).
"""
from __future__ import annotations

import os
import platform
import sys
import time
import warnings

import numpy as np

import emcee
import maxforce
from maxforce import bayes, families

PAPER = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0)
FORMS = ("maxent", "exponential", "q-model", "radjai-roux", "weibull", "blair")


def old_log_prob(fam, win, logps):
    """The log-posterior of 66cc693's ``bayes._log_prob``: the priors one by one (the
    scipy ``_logpdf`` of each, ``bayes._fast_logpdf``), then ``fam.loglike``."""
    def f(theta):
        theta = np.atleast_2d(theta)
        lp = np.zeros(theta.shape[0])
        for i, g in enumerate(logps):
            lp = lp + np.asarray(g(theta[:, i]), dtype=float)
        ok = np.isfinite(lp)
        out = np.full(theta.shape[0], -np.inf)
        if ok.any():
            ll = np.asarray(fam.loglike(theta[ok], win), dtype=float)
            out[ok] = np.where(np.isnan(ll), -np.inf, ll + lp[ok])
        return out
    return f


def setup(name, x):
    fam = families.get(name)
    win = fam.window(x, 0.1)
    logps, pri = bayes._priors(fam, None, win)
    theta0 = fam.theta_of(fam.fit(win), win)
    k = theta0.size
    nw = max(16, 4 * k)
    nw += nw % 2
    rng = np.random.default_rng(0)
    start = theta0 * (1 + 1e-3 * rng.standard_normal((nw, k)))
    return fam, win, logps, pri, theta0, nw, start


def per_step_emcee(logp, nw, start, steps, seed=0):
    s = emcee.EnsembleSampler(nw, start.shape[1], logp, vectorize=True)
    s.random_state = np.random.RandomState(seed).get_state()
    t0 = time.perf_counter()
    s.run_mcmc(start, steps, progress=False)
    return (time.perf_counter() - t0) / steps, s


def run_sample(fam, x, old=False, **kw):
    """``(idata, wall seconds)`` of ``bayes.sample``; ``old``: with :func:`old_log_prob`."""
    new = bayes._log_prob
    if old:
        bayes._log_prob = lambda fam, win, logps, pri=None: old_log_prob(fam, win, logps)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            idata = bayes.sample(fam, x, threshold=0.1, progress=False, log_likelihood=False,
                                 predictive=False, **kw)
            return idata, time.perf_counter() - t0
    finally:
        bayes._log_prob = new


def per_step_sample(fam, x, steps, nw, old=False):
    idata, _ = run_sample(fam, x, old, steps=steps, walkers=nw, seed=1)
    return idata.attrs["sampling_time"] / idata.attrs["steps"]


def gaussian(theta):
    return -0.5 * np.sum(theta * theta, axis=1)


def step_table(x, steps, rounds, forms=FORMS):
    print(f"\n### Per step ({steps} steps, {rounds} interleaved rounds; median [min, max])\n")
    print("| form | k | walkers | floor (ms) | new (ms) | old (ms) | new / floor | old / floor | old / new |")
    print("|---|---|---|---|---|---|---|---|---|")
    out = {}
    for name in forms:
        fam, win, logps, pri, theta0, nw, start = setup(name, x)
        k = theta0.size
        per_step_sample(fam, x, 20, nw)   # compile / warm caches
        rows = []
        for r in range(rounds):
            fl, _ = per_step_emcee(gaussian, nw, np.random.default_rng(r).standard_normal((nw, k)), steps)
            nu = per_step_sample(fam, x, steps, nw)
            ol = per_step_sample(fam, x, steps, nw, old=True)
            rows.append((fl, nu, ol))
        a = np.array(rows)
        med = np.median(a, axis=0)
        rn, ro, rr = a[:, 1] / a[:, 0], a[:, 2] / a[:, 0], a[:, 2] / a[:, 1]
        fmt = lambda v: f"{np.median(v):.2f} [{v.min():.2f}, {v.max():.2f}]"  # noqa: E731
        print(f"| {name} | {k} | {nw} | {1e3 * med[0]:.2f} | {1e3 * med[1]:.2f} | "
              f"{1e3 * med[2]:.2f} | {fmt(rn)} | {fmt(ro)} | {fmt(rr)} |")
        out[name] = float(np.median(rn))
    return out


def ess_table(x, forms):
    print("\n### ESS per second (steps='auto', same seed; ESS from tau, the least-mixed "
          "parameter)\n")
    print("| form | steps new / old | tau new / old | ESS/s of the stepping new | old | new / old "
          "| wall time of the call new (s) | old (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for name in forms:
        fam = families.get(name)
        a, ta = run_sample(fam, x, seed=4)
        b, tb = run_sample(fam, x, old=True, seed=4)
        ea = min(a.attrs["ess_tau"]) / a.attrs["sampling_time"]
        eb = min(b.attrs["ess_tau"]) / b.attrs["sampling_time"]
        print(f"| {name} | {a.attrs['steps']} / {b.attrs['steps']} | {a.attrs['tau_max']:.1f} / "
              f"{b.attrs['tau_max']:.1f} | {ea:.0f} | {eb:.0f} | {ea / eb:.2f} | {ta:.2f} | "
              f"{tb:.2f} |")


def blair_table(x):
    """Blair's sampler table of its data sum (``families._blairsum.SumTable``, built by
    ``vectorized_loglike``) on the benchmark's window: kept degrees, measured error against
    the exact sum at its check points, and the build time (the MLE and observed information
    included)."""
    fam = families.get("blair")
    win = fam.window(x, 0.1)
    d = fam._data(win)
    t0 = time.perf_counter()
    tab = fam._sum_table(win, d["blair_x"], d["blair_w"])
    dt = time.perf_counter() - t0
    if tab is None:
        print("\nBlair's table: not built (every walker summed exactly)")
        return
    print(f"\nBlair's table on {win.n} forces: degrees {tab.degree}, error {tab.error:.2g} "
          f"(target {families._blairsum.SUM_TABLE_TOL:g} x {win.n}), box eps [{tab.eps_lo:.3g}, "
          f"{tab.eps_hi:.3g}], c [{tab.c_lo:.3g}, {tab.c_hi:.3g}], built in {dt:.2f} s")


def predictive_table(x, forms=FORMS):
    print("\n### Posterior predictive, 200 draws x 2000 forces (s)\n")
    print("| form | rvs draw by draw | rvs_many | ratio |")
    print("|---|---|---|---|")
    for name in forms:
        fam, win, logps, pri, theta0, nw, start = setup(name, x)
        th = theta0 * (1 + 1e-2 * np.random.default_rng(2).standard_normal((400, theta0.size)))
        th = th[fam.in_domain(th)][:200]
        rng = np.random.default_rng(3)
        t0 = time.perf_counter()
        np.stack([fam.rvs(t, win.n, rng, win) for t in th])
        t1 = time.perf_counter()
        fam.rvs_many(th, win.n, rng, win)
        t2 = time.perf_counter()
        print(f"| {name} | {t1 - t0:.3f} | {t2 - t1:.3f} | {(t1 - t0) / (t2 - t1):.1f} |")


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    only = next((a.split("=", 1)[1].split(",") for a in sys.argv if a.startswith("--forms=")),
                None)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, emcee {emcee.__version__}, load average "
          f"{os.getloadavg()[0]:.1f}")
    x = PAPER.rvs(2000, random_state=np.random.default_rng(3))
    step_table(x, 200 if quick else 500, 3 if quick else 5, only or FORMS)
    # the O(n) likelihoods (Weibull, Blair) take minutes per auto-length chain on a loaded
    # machine: in the ESS table with --all only
    ess_table(x, only or (FORMS if "--all" in sys.argv else FORMS[:4]))
    predictive_table(x, only or FORMS)
    if "blair" in (only or FORMS):
        blair_table(x)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
