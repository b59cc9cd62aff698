"""The paper's histogram fit against maximum likelihood: bias, variance, coverage (docs/marginal.md).

    python benchmarks/histfit_study.py                  # 200 replicates, N = 2000, 4000, 10000, 30000
    python benchmarks/histfit_study.py --quick          # 40 replicates, N = 2000, 30000 (a smoke run)
    python benchmarks/histfit_study.py --json out.json  # every number

At each point of the paper's table (``maxforce.paper.PAPER_TABLE``: normal and tangential at
P = 83.5, 20, 0.27) the truth is the printed density renormalized to unit mean
(``maxforce.histfit.unit_mean_multipliers``: the only member of the family a unit-mean fit
can converge to). ``--reps`` samples of N forces are drawn from it and each is fitted by

* ``mle``: ``fit_marginal`` (moment matching; s.e. from the observed information);
* ``hist``: ``fit_marginal(..., method="histogram")``, the paper's method (linear bins of
  0.1, the model at the bin centres); s.e. from the Jacobian (curve_fit's ``s^2 (J^T J)^-1``)
  and the sandwich (the histogram's multinomial covariance);
* ``hist-avg``: the same with the model's bin means (``evaluate="average"``: no binning bias);

and, on ``--boot-reps`` of the N = ``--boot-n`` samples, the histogram fit's bootstrap s.e.
(``--boot`` resamples). Reported per point, N and method: the bias of the unit-mean
``(la, lb)`` (mean - truth), its standard deviation, the coverage of the nominal 95% interval
``est ± 1.96 s.e.`` for each kind of s.e., and the relative efficiency
``Var(mle) / Var(hist)``. For the histogram fit also the mean of the fitted density on the
axis ``x = F/<F>`` (the paper's printed fits are not unit-mean: their means are 0.976-1.015).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from maxforce import FitError, fit_marginal, maxent_marginal
from maxforce.histfit import unit_mean_multipliers
from maxforce.paper import PAPER_TABLE

try:
    from reproduce_paper import machine
except ImportError:                               # run from elsewhere
    import os
    import platform

    def machine() -> str:
        return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, " \
               f"Python {platform.python_version()}"

Z95 = 1.959963984540054


def points():
    for P, comps in PAPER_TABLE.items():
        for comp, (la, lb) in comps.items():
            la1, lb1, m = unit_mean_multipliers(la, lb)
            yield dict(P=P, comp=comp, printed=(la, lb), truth=(float(la1), float(lb1)), m_printed=float(m))


def replicate(d, n, rng, boot=0):
    x = d.rvs(n, random_state=rng)
    h = fit_marginal(x, method="histogram", bootstrap=boot, random_state=rng if boot else None)
    try:
        m = fit_marginal(x)
    except FitError as e:         # near the exponential a sample can have CV >= 1: no MLE
        return dict(fail=e.reason, hist=(h.la, h.lb))
    a = fit_marginal(x, method="histogram", evaluate="average")
    row = dict(mle=(m.la, m.lb), mle_se=tuple(m.stderr[:2]),
               hist=(h.la, h.lb), hist_fit=(h.la_fit, h.lb_fit), hist_se=tuple(h.stderr[:2]),
               hist_se_sw=tuple(h.stderr_sandwich[:2]), hist_m=float(h.scale / h.x_unit),
               hist_boundary=h.on_boundary,
               avg=(a.la, a.lb), avg_se_sw=tuple(a.stderr_sandwich[:2]))
    if boot:
        row["hist_se_boot"] = tuple(h.stderr_bootstrap[:2])
    return row


def summarize(rows, truth):
    """Over the replicates where the MLE exists (paired: both methods on the same samples)."""
    tr = np.array(truth)
    n_all = len(rows)
    h_all = np.array([r["hist"] for r in rows])
    rows = [r for r in rows if "fail" not in r]
    out = {"mle_failed": n_all - len(rows),
           "hist_all": {"bias": (h_all.mean(axis=0) - tr).tolist(), "sd": h_all.std(axis=0, ddof=1).tolist()}}

    def est(key):
        return np.array([r[key] for r in rows])

    def cover(e, se):
        return (np.abs(e - tr) <= Z95 * se).mean(axis=0).tolist()

    for meth, ses in (("mle", ("mle_se",)), ("hist", ("hist_se", "hist_se_sw", "hist_se_boot")),
                      ("avg", ("avg_se_sw",))):
        e = est(meth)
        s = {"bias": (e.mean(axis=0) - tr).tolist(), "sd": e.std(axis=0, ddof=1).tolist(),
             "bias_se": (e.std(axis=0, ddof=1) / math.sqrt(len(rows))).tolist(),
             "rmse": np.sqrt(((e - tr) ** 2).mean(axis=0)).tolist()}
        for k in ses:
            if k in rows[0]:
                s["cover_" + k] = cover(e, est(k))
                s["mean_" + k] = est(k).mean(axis=0).tolist()
        out[meth] = s
    f = est("hist_fit")
    out["hist_fit"] = {"bias": (f.mean(axis=0) - tr).tolist(), "sd": f.std(axis=0, ddof=1).tolist()}
    hm = est("hist_m")
    out["hist_mean"] = {"mean": float(hm.mean()), "sd": float(hm.std(ddof=1))}
    out["hist_boundary"] = int(est("hist_boundary").sum())
    out["efficiency"] = (np.array(out["mle"]["sd"]) ** 2 / np.array(out["hist"]["sd"]) ** 2).tolist()
    out["efficiency_avg"] = (np.array(out["mle"]["sd"]) ** 2 / np.array(out["avg"]["sd"]) ** 2).tolist()
    return out


def run(ns, reps, boot, boot_reps, boot_n, seed=20261223):
    res = []
    for k, pt in enumerate(points()):
        d = maxent_marginal(*pt["truth"])
        for n in ns:
            rng = np.random.default_rng([seed, k, n])
            t0 = time.perf_counter()
            rows = [replicate(d, n, rng) for _ in range(reps)]
            s = summarize(rows, pt["truth"])
            if boot and n == boot_n:
                brng = np.random.default_rng([seed, k, n, 1])
                brows = [replicate(d, n, brng, boot) for _ in range(boot_reps)]
                bs = summarize(brows, pt["truth"])["hist"]
                s["boot"] = {"reps": boot_reps, "resamples": boot,
                             "cover_hist_se_boot": bs["cover_hist_se_boot"],
                             "mean_hist_se_boot": bs["mean_hist_se_boot"]}
            res.append(dict(pt, n=n, reps=reps, seconds=time.perf_counter() - t0, **s))
            print(f"  P = {pt['P']:g} {pt['comp']:>10} N = {n:6d}: {time.perf_counter() - t0:.1f} s",
                  file=sys.stderr)
    return res


def _f(v, d=3):
    return f"{v:+.{d}f}" if v != 0 else f"{0:.{d}f}"


def markdown(res) -> str:
    lines = ["| P | comp | truth (la, lb) | N | bias la: mle / hist / hist-avg | bias lb: mle / hist / hist-avg "
             "| sd la: mle / hist | sd lb: mle / hist | efficiency la, lb | hist mean of x | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res:
        lines.append(
            f"| {r['P']:g} | {r['comp']} | ({r['truth'][0]:.3f}, {r['truth'][1]:.3f}) | {r['n']} "
            f"| {_f(r['mle']['bias'][0])} / {_f(r['hist']['bias'][0])} / {_f(r['avg']['bias'][0])} "
            f"| {_f(r['mle']['bias'][1])} / {_f(r['hist']['bias'][1])} / {_f(r['avg']['bias'][1])} "
            f"| {r['mle']['sd'][0]:.3f} / {r['hist']['sd'][0]:.3f} | {r['mle']['sd'][1]:.3f} / {r['hist']['sd'][1]:.3f} "
            f"| {r['efficiency'][0]:.2f}, {r['efficiency'][1]:.2f} "
            f"| {r['hist_mean']['mean']:.4f} ± {r['hist_mean']['sd']:.4f} |"
            + (f" no MLE in {r['mle_failed']} of {r['reps']} (CV >= 1); hist over all {r['reps']}: bias "
               f"{_f(r['hist_all']['bias'][0])}, {_f(r['hist_all']['bias'][1])}, sd {r['hist_all']['sd'][0]:.3f}, "
               f"{r['hist_all']['sd'][1]:.3f} |" if r['mle_failed'] else " |"))
    lines += ["", "Coverage of the nominal 95% interval (la, lb):", "",
              "| P | comp | N | mle (observed information) | hist (Jacobian, curve_fit's) | hist (sandwich) "
              "| hist-avg (sandwich) | hist (bootstrap) |",
              "|---|---|---|---|---|---|---|---|"]
    for r in res:
        b = r.get("boot")
        bt = (f"{b['cover_hist_se_boot'][0]:.2f}, {b['cover_hist_se_boot'][1]:.2f} ({b['reps']} reps)"
              if b else "")
        c = r["hist"]
        lines.append(f"| {r['P']:g} | {r['comp']} | {r['n']} "
                     f"| {r['mle']['cover_mle_se'][0]:.2f}, {r['mle']['cover_mle_se'][1]:.2f} "
                     f"| {c['cover_hist_se'][0]:.2f}, {c['cover_hist_se'][1]:.2f} "
                     f"| {c['cover_hist_se_sw'][0]:.2f}, {c['cover_hist_se_sw'][1]:.2f} "
                     f"| {r['avg']['cover_avg_se_sw'][0]:.2f}, {r['avg']['cover_avg_se_sw'][1]:.2f} | {bt} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="40 replicates at N = 2000, 30000")
    ap.add_argument("--reps", type=int, default=None, help="replicates per point and N (default 200)")
    ap.add_argument("--n", type=int, nargs="+", default=None, help="sample sizes (default 2000 4000 10000 30000)")
    ap.add_argument("--boot", type=int, default=50, help="bootstrap resamples (0: no bootstrap coverage)")
    ap.add_argument("--boot-reps", type=int, default=30, help="replicates with a bootstrap")
    ap.add_argument("--boot-n", type=int, default=4000, help="the N of the bootstrap coverage")
    ap.add_argument("--json", default=None, help="write every number to this JSON file")
    ap.add_argument("--from-json", nargs="+", default=None,
                    help="print the tables of saved --json runs (merged, by point and N); run nothing")
    a = ap.parse_args(argv)
    if a.from_json:
        res, notes = [], []
        for path in a.from_json:
            with open(path) as f:
                d = json.load(f)
            res += d["results"]
            notes.append(f"{path}: {d['note']}")
        order = {(pt["P"], pt["comp"]): k for k, pt in enumerate(points())}
        res.sort(key=lambda r: (order[(r["P"], r["comp"])], r["n"]))
        print(markdown(res))
        print("\n" + "\n".join(notes))
        return 0
    ns = a.n or ([2000, 30000] if a.quick else [2000, 4000, 10000, 30000])
    reps = a.reps or (40 if a.quick else 200)
    boot_reps = 10 if a.quick else a.boot_reps
    t0 = time.perf_counter()
    res = run(ns, reps, a.boot, boot_reps, a.boot_n if a.boot_n in ns else ns[0])
    wall = time.perf_counter() - t0
    print(markdown(res))
    note = (f"{reps} replicates per point and N = {', '.join(map(str, ns))}; bootstrap: "
            + (f"{boot_reps} replicates of {a.boot} resamples at N = {a.boot_n if a.boot_n in ns else ns[0]}"
               if a.boot else "none")
            + f"; {wall:.0f} s wall on {machine()} ({time.strftime('%Y-%m-%d')})")
    print("\n" + note)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(results=res, wall=wall, note=note, machine=machine(),
                           date=time.strftime("%Y-%m-%d")), f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
