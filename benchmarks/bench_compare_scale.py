"""Model comparison at the data's scale (issue 21, "Benchmarks"; docs/compare.md, "What a comparison costs").

Ratios measured in one run (the machine is shared: the load drifts, so each ratio's two
sides are timed in the same run, and the load average is printed beside them):

(a) ``maxforce.compare(x, seed=0)`` with its defaults (the five marginal forms, PSIS-LOO,
    the bootstrap references of the Vuong tests with 99 replicates, the winner's 99-replicate
    goodness of fit) on ``--n`` forces, against what a user would write by hand for ONE
    form: an ``emcee.EnsembleSampler(vectorize=True)`` on the q-model's log-density written
    with ``scipy.stats.gamma.logpdf`` (all walkers x all forces at once), the same walkers
    and the same number of steps as compare's own q-model chain took (read from its row),
    thinned to compare's 2000 draws, then ``arviz.loo`` on the draws x n pointwise
    log-likelihood. Target: compare / by hand <= 1. Where the time goes is printed per
    stage of compare (fits, certification, LOO: sampling per form and PSIS, bootstrap,
    Vuong pairs, GOF), timed by wrapping compare's own stages.
(b) ``compare(x, models, seed=0)`` on ``--large`` forces against ``--n`` forces, each in a
    fresh process (each its own peak resident memory, :func:`rss_mb`), with tracemalloc on
    in both (it sees numpy's buffers; it slows both); by default the four forms whose
    likelihoods have sufficient statistics (:data:`SUFFICIENT`; Blair's has none: its
    sampling and bootstrap refits run on its binned moments, but its reported fit is
    Nelder-Mead on the exact sum, O(n) per evaluation: ``--models all`` includes it). ``--child N`` runs one side alone and prints its JSON. Target: <= 3, peak
    memory < 2 GB.
(c) the sampler and import ratios are benchmarks/bench_sampler.py's and
    benchmarks/bench_import.py's (docs/bayes.md, docs/getting-started.md): ``--others``
    runs them here too.

The data: the maxent marginal at the paper's la = -0.65, lb = 0.58 (mean 1), no threshold.

Usage: ``python benchmarks/bench_compare_scale.py [--n 10000] [--large 1000000]
[--skip-large] [--models all|a,b,...] [--others] [--profile FILE] [--child N]``.
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import resource
import subprocess
import sys
import time
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
LA, LB = -0.65, 0.58
#: the default forms whose likelihood has fixed-size sufficient statistics (Radjai-Roux's
#: profile: sorted cumulative sums); Blair's is a sum over the data, O(n) per evaluation
SUFFICIENT = ("exponential", "q-model", "radjai-roux", "maxent")


def forces(n, seed=1):
    import maxforce
    return maxforce.maxent_marginal(LA, LB, scale=1.0).rvs(size=n, random_state=np.random.default_rng(seed))


def rss_mb():
    """This process's peak resident memory (MB): Linux's ``VmHWM`` (reset by ``exec``: a
    child's own), else ``ru_maxrss`` (which a child started by ``subprocess`` inherits from
    its parent's peak at the fork: run from ``--large``, the children reported the parent's
    1.4 GB)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def staged_compare(x, **kw):
    """``(Comparison, seconds, stages)``: ``compare(x, seed=0, **kw)`` with its stages timed
    (compare's own functions wrapped for the call: ``{stage: seconds}``, and per model the
    sampling time of its LOO posterior)."""
    import maxforce
    from maxforce import bayes, comparison
    stages, saved = {}, {}

    def wrap(mod, name, label):
        f = getattr(mod, name)
        saved[(mod, name)] = f

        @functools.wraps(f)
        def g(*a, **k):
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                key = label(a) if callable(label) else label
                stages[key] = stages.get(key, 0.0) + time.perf_counter() - t0
        setattr(mod, name, g)

    wrap(comparison, "_fit_one", "MLE fits")
    wrap(comparison, "_certified", "certification (retries)")
    wrap(comparison, "_global", "local-maximum search")
    wrap(comparison, "_add_loo", "LOO (sampling + PSIS)")
    wrap(bayes, "sample", lambda a: f"  sampling {getattr(a[0], 'name', a[0])}")
    wrap(comparison, "_nulls", "bootstrap references")
    wrap(comparison, "_pairs", "Vuong pairs")
    wrap(comparison, "_gof_best", "goodness of fit")
    try:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = maxforce.compare(x, seed=0, **kw)
        total = time.perf_counter() - t0
    finally:
        for (mod, name), f in saved.items():
            setattr(mod, name, f)
    return c, total, stages


def by_hand(x, walkers, steps, draws=2000, seed=0):
    """What a user writes for one form: emcee on scipy's gamma log-density (the q-model,
    ``k`` and ``scale`` in log coordinates, flat priors on them), ``walkers`` x ``steps``,
    thinned to about ``draws`` draws, then ``arviz.loo`` on the pointwise matrix."""
    import arviz as az
    import emcee
    from scipy import stats
    t0 = time.perf_counter()
    m, v = x.mean(), x.var()
    start0 = np.log([m * m / v, v / m])

    def logp(th):
        k, s = np.exp(th[:, 0]), np.exp(th[:, 1])
        return stats.gamma.logpdf(x[None, :], k[:, None], scale=s[:, None]).sum(axis=1)

    rng = np.random.default_rng(seed)
    p0 = start0 + 1e-3 * rng.standard_normal((walkers, 2))
    s = emcee.EnsembleSampler(walkers, 2, logp, vectorize=True)
    s.run_mcmc(p0, steps, progress=False)
    chain = s.get_chain(discard=steps // 5)
    thin = max(1, chain.shape[0] * walkers // draws)
    th = chain[::thin].reshape(-1, 2)
    k, sc = np.exp(th[:, 0]), np.exp(th[:, 1])
    ll = stats.gamma.logpdf(x[None, :], k[:, None], scale=sc[:, None])
    idata = az.from_dict(posterior={"k": k[None], "scale": sc[None]},
                         log_likelihood={"obs": ll[None]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lo = az.loo(idata)
    return time.perf_counter() - t0, float(lo.elpd_loo), th.shape[0]


def child(n, trace, models=None):
    """One compare in this (fresh) process: JSON of time, stages, peaks, the ranking."""
    import tracemalloc
    x = forces(n)
    _warm()
    base = rss_mb()
    if trace:
        tracemalloc.start()
    c, total, stages = staged_compare(x, **({"models": models} if models else {}))
    peak = tracemalloc.get_traced_memory()[1] / 2**20 if trace else None
    print(json.dumps(dict(n=n, seconds=total, stages=stages, traced_peak_mb=peak,
                          rss_peak_mb=rss_mb(), rss_before_mb=base,
                          ranking=c.ranking, best=c.best,
                          loo_observations=c.rows[0].get("loo_observations"),
                          steps={r["model"]: r.get("steps") for r in c.rows})))


def _warm():
    """Compile and import outside the timed call (numba's cached kernels, scipy, arviz)."""
    import maxforce
    y = forces(600, seed=9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        maxforce.compare(y, seed=0, bootstrap=19, gof=19,
                         sample_kwargs=dict(steps=200, max_steps=200))


def run_child(n, trace=True, models=None):
    cmd = [sys.executable, os.path.abspath(__file__), "--child", str(n)] + (
        [] if trace else ["--no-trace"]) + (["--models", ",".join(models)] if models else [])
    load0 = os.getloadavg()[0]
    p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if p.returncode:
        raise RuntimeError(f"child n={n} failed ({p.returncode}): {p.stderr[-2000:]}")
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["load"] = (load0, os.getloadavg()[0])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--large", type=int, default=1_000_000)
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--others", action="store_true")
    ap.add_argument("--profile")
    ap.add_argument("--child", type=int)
    ap.add_argument("--no-trace", action="store_true")
    ap.add_argument("--models", default=",".join(SUFFICIENT),
                    help="the forms of (b) (default: the four with sufficient statistics; "
                         "'all': the five defaults)")
    a = ap.parse_args(argv)
    models = None if a.models == "all" else a.models.split(",")
    if a.child:
        return child(a.child, not a.no_trace, models)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"load average at start {os.getloadavg()[0]:.1f}")
    x = forces(a.n)
    _warm()
    # (a) compare against the by-hand single form
    load = [os.getloadavg()[0]]
    if a.profile:
        import cProfile
        pr = cProfile.Profile()
        pr.enable()
    c, t_cmp, stages = staged_compare(x)
    if a.profile:
        pr.disable()
        pr.dump_stats(a.profile)
    load.append(os.getloadavg()[0])
    row = {r["model"]: r for r in c.rows}
    q = row["q-model"]
    walkers = 16          # bayes.sample's max(16, 4 k) for k = 2
    t_hand, elpd_hand, kept = by_hand(x, walkers, int(q["steps"]))
    load.append(os.getloadavg()[0])
    print(f"\n(a) n = {a.n}: compare (5 forms, LOO, bootstrap 99, GOF 99) {t_cmp:.1f} s; "
          f"by hand (emcee + scipy gamma logpdf + az.loo, q-model, {walkers} walkers x "
          f"{int(q['steps'])} steps as compare's q-model chain, {kept} draws) {t_hand:.1f} s; "
          f"ratio {t_cmp / t_hand:.2f} (target <= 1); load average {min(load):.1f}-{max(load):.1f}")
    print(f"    q-model elpd_loo: compare {q['elpd_loo']:.2f}, by hand {elpd_hand:.2f}; "
          f"best {c.best}; chains (steps): " + ", ".join(f"{r['model']} {r['steps']}" for r in c.rows))
    print("\n| stage of compare | seconds | share |\n|---|---|---|")
    for k, v in stages.items():
        print(f"| {k} | {v:.1f} | {v / t_cmp:.0%} |")
    # (b) scale
    if not a.skip_large:
        small = run_child(a.n, models=models)
        large = run_child(a.large, models=models)
        print(f"\n(b) compare of {', '.join(models or ['the five defaults'])} with LOO, "
              f"fresh processes, tracemalloc on: n = {a.n}: "
              f"{small['seconds']:.1f} s, n = {a.large}: {large['seconds']:.1f} s; ratio "
              f"{large['seconds'] / small['seconds']:.2f} (target <= 3); peak traced "
              f"{small['traced_peak_mb']:.0f} / {large['traced_peak_mb']:.0f} MB, peak resident "
              f"{small['rss_peak_mb']:.0f} / {large['rss_peak_mb']:.0f} MB (target < 2048); "
              f"load {small['load']} / {large['load']}")
        print("\n| stage | n = %d (s) | n = %d (s) |\n|---|---|---|" % (a.n, a.large))
        for k in large["stages"]:
            print(f"| {k} | {small['stages'].get(k, 0):.1f} | {large['stages'][k]:.1f} |")
        print(json.dumps(dict(small=small, large=large)))
    if a.others:
        for script, extra in (("bench_sampler.py", ["--quick"]), ("bench_import.py", ["5"])):
            print(f"\n(c) {script}")
            sys.stdout.flush()
            subprocess.run([sys.executable, os.path.join(HERE, script), *extra], check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
