"""Speed and accuracy-cost benchmarks of the maxent marginal (issue 2, parts 5 and 6).

    python benchmarks/bench_marginal.py            # prints Markdown tables
    python benchmarks/bench_marginal.py --check    # exit 1 if a speed target is missed

Speed is reported as ratios against a baseline timed in the same process (best
of several repeats), so the numbers mean the same on any machine. Accuracy is
measured against the 400-digit mpmath references in tests/reference/.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from scipy import stats

from _timing import best, interleaved  # noqa: E402  (benchmarks/ is on sys.path when run as a script)
import maxforce as mf
from maxforce import maxent_marginal

REF = json.loads((Path(__file__).resolve().parents[1] / "tests" / "reference"
                  / "marginal_mpmath.json").read_text())


def as_truncnorm(la, lb):
    sigma = 1 / math.sqrt(2 * lb)
    mu = -la / (2 * lb)
    return stats.truncnorm(-mu / sigma, np.inf, loc=mu, scale=sigma)


def speed():
    rng = np.random.default_rng(0)
    x = rng.random(10**6) * 3
    la, lb = -0.65, 0.58
    d = maxent_marginal(la, lb)
    tn = as_truncnorm(la, lb)
    a, b, c = la, lb, float(d.log_z)
    rows = []
    t_bare = best(lambda: -a * x - b * x * x - c)
    t_ours = best(lambda: d.logpdf(x))
    t_tn = best(lambda: tn.logpdf(x))
    rows.append(("logpdf, 1e6 points / bare numpy `-a*x - b*x*x - c`", t_ours / t_bare, "<= 2"))
    rows.append(("truncnorm.logpdf / maxforce logpdf", t_tn / t_ours, ">= 5"))
    # rvs: median of 7 interleaved rounds (the ratio, with its range over the rounds)
    for (la_, lb_), what in (((la, lb), "y<0"), ((0.64, 0.11), "y>0")):
        dd, tt = maxent_marginal(la_, lb_), as_truncnorm(la_, lb_)
        med, lo, hi = interleaved(lambda: dd.rvs(10**6, random_state=1),
                                  lambda: tt.rvs(10**6, random_state=1), rounds=7)
        rows.append((f"truncnorm.rvs(1e6) / maxforce rvs(1e6), la={la_}, lb={lb_} ({what}); "
                     f"median of 7 interleaved rounds (range {lo:.1f}-{hi:.1f})", med, ">= 10"))
    t_rvs = best(lambda: d.rvs(10**6, random_state=1))
    t_tnrvs = best(lambda: tn.rvs(10**6, random_state=1), repeat=3)
    med, lo, hi = interleaved(lambda: np.random.default_rng(1).standard_normal(10**6),
                              lambda: d.rvs(10**6, random_state=1), rounds=7, repeat=3)
    rows.append((f"maxforce rvs(1e6), y<0 / numpy standard_normal(1e6); median of 7 "
                 f"interleaved rounds (range {lo:.2f}-{hi:.2f})", med, "<= 2"))
    f = d.rvs(10**6, random_state=2) * 2.0
    t_sums = best(lambda: (f.sum(), (f * f).sum()))
    t_fit = best(lambda: mf.fit_marginal(f))
    med, lo, hi = interleaved(lambda: (f.sum(), (f * f).sum()), lambda: mf.fit_marginal(f),
                              rounds=7, repeat=3)
    rows.append((f"fit_marginal(1e6) / (sum(x), sum(x*x)); median of 7 interleaved rounds "
                 f"(range {lo:.1f}-{hi:.1f})", med, "<= 10"))
    abs_rows = [("bare numpy expression, 1e6", t_bare), ("maxforce logpdf, 1e6", t_ours),
                ("truncnorm logpdf, 1e6", t_tn), ("maxforce rvs, 1e6", t_rvs),
                ("truncnorm rvs, 1e6", t_tnrvs), ("two sums, 1e6", t_sums),
                ("fit_marginal, 1e6", t_fit)]
    return rows, abs_rows


def _passes(ratio, target):
    op, v = target.split()
    return ratio <= float(v) if op == "<=" else ratio >= float(v)


def ppf_cost():
    """ppf error against mpmath and time per 1e5 quantiles, for the Newton tolerance."""
    cases = REF["cases"]
    q = np.random.default_rng(3).random(10**5)
    out = []
    for rtol, maxiter in ((4e-16, 0), (4e-16, 1), (4e-16, 2), (1e-6, 50), (1e-10, 50),
                          (4e-16, 50)):
        fam = maxent_marginal.with_tolerance(rtol, maxiter)
        err = 0.0
        for c in cases:
            d = fam(c["la"], c["lb"])
            ref = np.array([float(v) for v in c["ppf"]])
            err = max(err, float(np.max(np.abs(d.ppf(np.array(c["q"])) / ref - 1))))
        d = fam(-0.65, 0.58)
        t = best(lambda: d.ppf(q), repeat=3)
        out.append((rtol, maxiter, err, t))
    return out


def multipliers_cost():
    rows = REF["multipliers"]
    s2 = np.array([r["sigma2"] for r in rows])
    la_ref = np.array([float(r["la"]) for r in rows])
    lb_ref = np.array([float(r["lb"]) for r in rows])
    grid = np.random.default_rng(4).uniform(0.05, 0.99, 10**4)
    out = []
    for rtol in (1e-4, 1e-8, 1e-12, 1e-15):
        la = np.empty_like(s2)
        lb = np.empty_like(s2)
        for i, v in enumerate(s2):
            la[i], lb[i] = maxent_marginal.solve_multipliers(float(v), rtol=rtol)
        err = float(max(np.max(np.abs(la / la_ref - 1)),
                        np.max(np.abs(lb / lb_ref - 1)[lb_ref > 0])))
        t_scalar = best(lambda: maxent_marginal.solve_multipliers(0.5, rtol=rtol))
        t_vec = best(lambda: maxent_marginal.solve_multipliers(grid, rtol=rtol), repeat=3)
        out.append((rtol, err, t_scalar, t_vec))
    return out


def truncnorm_errors():
    cases = {(c["la"], c["lb"]): c for c in REF["cases"]}
    out = []
    with np.errstate(all="ignore"):
        c = cases[(1.0, 1e-8)]
        ref = float(c["var"])
        out.append(("var at la=1, lb=1e-8 (relative error)",
                    abs(as_truncnorm(1, 1e-8).var() / ref - 1),
                    abs(maxent_marginal(1, 1e-8).var() / ref - 1)))
        c = cases[(0.97, 0.01)]
        q = np.array(c["q"])
        ref = np.array([float(v) for v in c["ppf"]])
        out.append(("ppf at la=0.97, lb=0.01, q in [1e-12, 1) (max rel. error)",
                    float(np.max(np.abs(as_truncnorm(0.97, 0.01).ppf(q[2:]) / ref[2:] - 1))),
                    float(np.max(np.abs(maxent_marginal(0.97, 0.01).ppf(q[2:]) / ref[2:] - 1)))))
        c = cases[(-0.65, 0.58)]
        ref = float(c["entropy"])
        out.append(("entropy at la=-0.65, lb=0.58 (abs. error)",
                    abs(as_truncnorm(-0.65, 0.58).entropy() - ref),
                    abs(maxent_marginal(-0.65, 0.58).entropy() - ref)))
        q = np.array(c["q"])
        ref = np.array([float(v) for v in c["isf"]])
        out.append(("isf at sf = 1e-300 (value; exact 34.9657)",
                    float(as_truncnorm(-0.65, 0.58).isf(1e-300)),
                    float(maxent_marginal(-0.65, 0.58).isf(1e-300))))
    return out


FAR = json.loads((Path(__file__).resolve().parents[1] / "tests" / "reference"
                  / "marginal_far_mpmath.json").read_text())


def far_errors():
    """Worst error of each method over the far-regime grid (tests/reference/
    make_far_refs.py: 97 parameter sets, la -1e300..1e300 through subnormals, lb 0 and
    subnormal..1.7e308, 6-9 points each) against its mpmath references: logs absolute below
    1 in magnitude and relative above, values relative where the exact is a normal double.
    Returns ``{method: (worst error, la, lb)}``; inf/-inf must match exactly (they do, or
    the error is inf)."""
    import mpmath as mp
    tiny = 2.2250738585072014e-308
    worst = {}

    def upd(key, e, c):
        if e > worst.get(key, (-1.0,))[0]:
            worst[key] = (e, c["la"], c["lb"])

    with np.errstate(all="ignore"):
        for c in FAR["cases"]:
            d = maxent_marginal(c["la"], c["lb"])
            x = np.array(c["x"])
            for name in ("logpdf", "logsf", "logcdf"):
                got = np.asarray(getattr(d, name)(x), float)
                ref = np.array([float(v) for v in c[name]])
                inf = np.isinf(ref)
                e = np.abs(got - ref) / np.maximum(1.0, np.abs(ref))
                e = np.where(inf, np.where(got == ref, 0.0, np.inf), e)
                upd(name, float(np.max(e)), c)
                val = {"logpdf": "pdf", "logsf": "sf", "logcdf": "cdf"}[name]
                gv = np.asarray(getattr(d, val)(x), float)
                for g, r in zip(gv, c[name]):
                    rv = mp.exp(mp.mpf(r)) if r not in ("inf", "-inf") else mp.mpf(r)
                    if tiny <= rv <= 1.7976931348623157e308:
                        upd(val, abs(g - float(rv)) / float(rv), c)
            for name, got in (("mean", d.mean()), ("var", d.var()), ("std", d.std())):
                r = mp.mpf(c[{"std": "sd"}.get(name, name)])
                if mp.isinf(r):
                    upd(name, 0.0 if got == np.inf else np.inf, c)
                elif r >= tiny:
                    upd(name, abs(float(got) - float(r)) / float(r), c)
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    rows, abs_rows = speed()
    ok = True
    print("### Speed (ratios in one process)\n")
    print("| measurement | ratio | target | |\n|---|---|---|---|")
    for name, r, target in rows:
        good = _passes(r, target)
        ok &= good
        print(f"| {name} | {r:.2f} | {target} | {'ok' if good else 'MISSED'} |")
    print("\n| absolute time on this machine | s |\n|---|---|")
    for name, t in abs_rows:
        print(f"| {name} | {t:.4f} |")
    print("\n### ppf: Newton tolerance against error and time\n")
    print("| rtol | maxiter | max rel. error vs mpmath (25 cases x 8 q) | time, 1e5 quantiles (s) |")
    print("|---|---|---|---|")
    for rtol, maxiter, err, t in ppf_cost():
        print(f"| {rtol:g} | {maxiter} | {err:.1e} | {t:.4f} |")
    print("\n### multipliers(sigma2): root tolerance against error and time\n")
    print("| rtol | max rel. error vs mpmath (12 sigma2) | scalar call (ms) | 1e4 values (s) |")
    print("|---|---|---|---|")
    for rtol, err, ts, tv in multipliers_cost():
        print(f"| {rtol:g} | {err:.1e} | {ts * 1e3:.3f} | {tv:.4f} |")
    print("\n### scipy.stats.truncnorm in the hard cases\n")
    print("| quantity | truncnorm | maxforce |\n|---|---|---|")
    for name, theirs, ours in truncnorm_errors():
        print(f"| {name} | {theirs:.6g} | {ours:.6g} |")
    print("\n### The far regimes: worst error over the far grid (97 cases)\n")
    print("| method | worst error vs mpmath | at (la, lb) |\n|---|---|---|")
    for name, (e, la, lb) in far_errors().items():
        print(f"| {name} | {e:.1e} | ({la:g}, {lb:g}) |")
    if args.check and not ok:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
