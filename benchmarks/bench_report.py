"""A report's figures saved by worker processes against saving them one by one.

``maxforce.report`` draws each figure and writes it as PNG and SVG (two full draws; 74 % of
the demo's report phase in benchmarks/profile_demo.py). Inside a report a free worker process
(forked, :data:`maxforce.reporting._figures.WORKERS_ENV`) saves a figure while the caller draws
the next. This times ``report`` on one fixed set of results (two marginal fits with their
posteriors, a comparison of four forms, a joint fit: 8 figures, each as PNG and SVG) with 0 workers (the serial
path) against the default, interleaved rounds in one process, and prints the ratio serial /
parallel (> 1: the workers help) beside the load average. The written files are the same on
both paths (the test suite checks it: tests/test_report_parallel.py).

Usage: ``python benchmarks/bench_report.py [--rounds 5]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _timing import interleaved  # noqa: E402


def results():
    """The fixed set of results: deterministic (seeded) fits, posteriors and comparison."""
    import maxforce
    from maxforce import bayes

    rng = np.random.default_rng(8)
    j = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0)
    x = j.rvs(3000, random_state=rng)
    c = maxforce.Contacts(fn=3 * x[:, 0], ft=0.5 * x[:, 1], mu=2.0 * 0.5 / 3, pressure=3.5)
    out = {"P = 3.5 contacts": c}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for comp, f in (("normal", c.fn), ("tangential", c.ft)):
            fit = maxforce.fit_marginal(f)
            out[f"P = 3.5 {comp}"] = {"fit": fit, "component": comp, "pressure": 3.5}
            out[f"P = 3.5 {comp}, posterior"] = bayes.sample("maxent", f, seed=1, steps=400,
                                                             progress=False)
        out["P = 3.5: forms compared"] = maxforce.compare(
            c.fn, models=("exponential", "maxent", "q-model", "weibull"), loo=False,
            bootstrap=0, seed=0)
        out["P = 3.5 joint"] = maxforce.fit_joint(c.fn, c.ft, c.mu, on_violation="clip",
                                                  boundary="allow")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    import maxforce
    from maxforce.reporting import _figures

    res = results()
    tmp = tempfile.mkdtemp(prefix="maxforce-bench-report-")
    k = [0]

    def run(workers):
        def f():
            os.environ[_figures.WORKERS_ENV] = str(workers)
            k[0] += 1
            maxforce.report(res, os.path.join(tmp, f"r{k[0]}"))
        return f

    os.environ.pop(_figures.WORKERS_ENV, None)
    default = _figures._workers()
    print(f"# {platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"{default} worker(s) by default; load average {os.getloadavg()[0]:.1f}")
    if default == 0:
        print("no workers on this machine (one core, or not Linux): nothing to compare")
        return
    med, lo, hi = interleaved(run(default), run(0), rounds=a.rounds)
    n = len([p for p in os.listdir(os.path.join(tmp, "r1")) if p.endswith(".png")])
    print(f"report of {n} figures: serial / {default} worker(s) = {med:.2f} "
          f"(range {lo:.2f}-{hi:.2f} over {a.rounds} rounds); load average "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
