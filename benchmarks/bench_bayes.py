"""Cost of maxforce.bayes.sample: O(1) likelihood, ESS per second per form, accuracy vs time.

1. The maxent marginal's posterior sampled to 50 tau on 1e3 and on 1e6 contacts: after the
   one pass that makes the sufficient statistics the likelihood does not depend on n, so the
   sampling time (and the time per step) stays within 2x (ratio in one process).
2. ESS per second (ESS from tau, the least-mixed parameter) for every form on the same
   2000 forces (drawn from the maxent marginal at the paper's la = -0.65, lb = 0.58).
3. Accuracy against time for the sampler: chains of 5 ... 100 tau on 1e4 forces; the error of
   the posterior mean of ``la`` against a long reference run (4 ensembles x 200 tau), in
   units of the posterior sd, and the wall time.

Usage: ``python benchmarks/bench_bayes.py`` (prints the tables of docs/bayes.md).
"""
from __future__ import annotations

import os
import platform
import time
import warnings

import numpy as np

import maxforce
from maxforce import bayes

PAPER = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0)


def quiet_sample(*a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return bayes.sample(*a, progress=False, log_likelihood=False, predictive=False, **k)


def o1_table():
    rng = np.random.default_rng(1)
    print("\n| contacts | steps | tau | sampling time (s) | per step (ms) | one pass + fit (s) |\n|---|---|---|---|---|---|")
    res = {}
    quiet_sample("maxent", PAPER.rvs(1000, random_state=rng), seed=0, steps=200)  # warm-up
    for n in (1_000, 1_000_000):
        x = PAPER.rvs(n, random_state=rng)
        t0 = time.perf_counter()
        idata = quiet_sample("maxent", x, threshold=0.1, seed=2)
        total = time.perf_counter() - t0
        a = idata.attrs
        res[n] = a["sampling_time"], a["sampling_time"] / a["steps"]
        print(f"| {n:.0e} | {a['steps']} | {a['tau_max']:.1f} | {a['sampling_time']:.2f} | "
              f"{1e3 * res[n][1]:.3f} | {total - a['sampling_time']:.2f} |")
    r = res[1_000_000][0] / res[1_000][0]
    rs = res[1_000_000][1] / res[1_000][1]
    print(f"\nratio 1e6 / 1e3: sampling time {r:.2f}, per step {rs:.2f} (target <= 2)")


def ess_table():
    x = PAPER.rvs(2000, random_state=np.random.default_rng(3))
    print("\n| form | parameters | steps | tau (steps) | min ESS | sampling time (s) | ESS / s |\n|---|---|---|---|---|---|---|")
    for name in ("exponential", "maxent", "q-model", "radjai-roux", "blair"):
        idata = quiet_sample(name, x, threshold=0.1, seed=4)
        a = idata.attrs
        ess = min(a["ess_tau"])
        print(f"| {name} | {', '.join(a['parameters'])} | {a['steps']} | {a['tau_max']:.1f} | "
              f"{ess:.0f} | {a['sampling_time']:.2f} | {ess / a['sampling_time']:.0f} |")
    d = maxforce.coulomb_joint(0.8, 0.6, 0.5, 0.4, 0.3, 2.0)
    xy = d.rvs(2000, random_state=5)
    idata = quiet_sample(maxforce.families.JointFamily(mu=2.0), xy, seed=4)
    a = idata.attrs
    ess = min(a["ess_tau"])
    print(f"| joint (mu = 2) | 5 multipliers | {a['steps']} | {a['tau_max']:.1f} | {ess:.0f} | "
          f"{a['sampling_time']:.2f} | {ess / a['sampling_time']:.0f} |")


def accuracy_table():
    x = PAPER.rvs(10_000, random_state=np.random.default_rng(6))
    ref = quiet_sample("maxent", x, seed=7, chains=4, n_tau=200)
    mu, sd = float(ref.posterior["la"].mean()), float(ref.posterior["la"].std())
    tau = ref.attrs["tau_max"]
    print(f"\nreference: 4 ensembles x {ref.attrs['n_tau']:.0f} tau; la = {mu:.5f} +- {sd:.5f} "
          f"(posterior sd), tau = {tau:.1f} steps")
    print("\n| chain length (tau) | steps | wall time (s) | RMS error of E[la] / sd over 8 runs | of sd(la) / sd |\n|---|---|---|---|---|")
    for m in (5, 10, 25, 50, 100):
        steps = int(m * tau)
        errs, serr, times = [], [], []
        for s in range(8):
            t0 = time.perf_counter()
            idata = quiet_sample("maxent", x, seed=100 + s, steps=max(steps, 10))
            times.append(time.perf_counter() - t0)
            la = idata.posterior["la"].values
            errs.append((la.mean() - mu) / sd)
            serr.append((la.std() - sd) / sd)
        print(f"| {m} | {steps} | {np.median(times):.2f} | {np.sqrt(np.mean(np.square(errs))):.3f} | "
              f"{np.sqrt(np.mean(np.square(serr))):.3f} |")


if __name__ == "__main__":
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.1f}")
    o1_table()
    ess_table()
    accuracy_table()
