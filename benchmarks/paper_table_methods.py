"""The paper's table of multipliers, by both fitting methods (docs/marginal.md).

    python benchmarks/paper_table_methods.py                    # reduced: N = 500, 3 legs (~1 min on 2 shared cores)
    python benchmarks/paper_table_methods.py --n 4000 --legs 10 # the paper's scale (~30 min)
    python benchmarks/paper_table_methods.py --json out.json    # every number
    python benchmarks/paper_table_methods.py --from-json out.json  # reprint, run nothing

Runs the paper's protocol (``maxforce.paper.protocol_scene``, as
benchmarks/reproduce_paper.py does: compression through 20, 35.4 to 83.5, decompression
through 35.4, 20, 5, 1, 0.27), pools the snapshots of each path at each of the table's
pressures (``maxforce.paper.group_by_pressure``: walls and ``fn <= 0`` out, forces rescaled
to the group's pressure) and fits both components there by

* maximum likelihood (``fit_marginal``): unit-mean ``(la, lb)``;
* the paper's least squares on the histogram (``fit_marginal(..., method="histogram")``:
  linear bins of 0.1 on ``x = F/<F>``, the model at the bin centres), reported as fitted
  (the paper's kind: the fitted density's mean is not 1) and renormalized to unit mean.

The paper's printed ``(la, lb)`` are compared with the histogram fit as fitted, and the
printed values renormalized to unit mean (``maxforce.histfit.unit_mean_multipliers``) with
both unit-mean fits. Errors are the larger of the pooled s.e. (observed information for the
MLE, the sandwich for the histogram fit) and the snapshot-to-snapshot s.e.; a value
"agrees" (``*``) when both multipliers are within 2 s.e. plus half the last digit the paper
printed (the rule of ``maxforce.paper.verdicts``).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import os
import sys
import time

import numpy as np

from maxforce import FitError, fit_marginal, simulate_ensemble
from maxforce import paper
from maxforce.histfit import unit_mean_multipliers
from reproduce_paper import machine


def _printed(v: float) -> float:
    """Half a unit of the last digit printed (0.69 -> 0.005, 0.1 -> 0.05)."""
    txt = repr(float(v))
    return 0.5 * 10.0 ** -(len(txt.split(".")[1]) if "." in txt else 0)


def _ens(vals):
    v = np.asarray([x for x in vals if math.isfinite(x)], float)
    return float(v.std(ddof=1) / math.sqrt(v.size)) if v.size >= 2 else math.nan


def _fits(x, parts):
    """Both methods on the pooled forces ``x`` and on each snapshot's ``parts``."""
    out = {"n": int(x.size), "cv": float(x.std() / x.mean())}
    for meth in ("mle", "histogram"):
        try:
            f = fit_marginal(x, method=meth)
        except FitError as e:
            out[meth] = {"reason": str(e).split(";")[0]}
            continue
        se = f.stderr_sandwich if meth == "histogram" else f.stderr
        r = {"la": f.la, "lb": f.lb, "se": [float(se[0]), float(se[1])]}
        per = []
        for y in parts if len(parts) >= 2 else []:
            try:
                g = fit_marginal(y, method=meth)
                per.append((g.la, g.lb) + ((g.la_fit, g.lb_fit) if meth == "histogram" else ()))
            except FitError:
                pass
        per = np.array(per) if per else np.empty((0, 4 if meth == "histogram" else 2))
        r["ens_se"] = [_ens(per[:, 0]), _ens(per[:, 1])]
        if meth == "histogram":
            sf = f.stderr_fit_sandwich
            r.update(la_fit=f.la_fit, lb_fit=f.lb_fit, se_fit=[float(sf[0]), float(sf[1])],
                     ens_se_fit=[_ens(per[:, 2]), _ens(per[:, 3])], mean_x=float(f.scale / f.x_unit),
                     on_boundary=f.on_boundary)
        out[meth] = r
    return out


def table(snaps_by_path) -> list:
    rows = []
    for P, comps in paper.PAPER_TABLE.items():
        for path, snaps in snaps_by_path.items():
            groups = [g for g in paper.group_by_pressure(snaps) if abs(g.pressure / P - 1) <= 0.05]
            if not groups:
                continue
            g = groups[0]
            for comp, (la, lb) in comps.items():
                k = 0 if comp == "normal" else 1
                x = g.fn if k == 0 else g.ft
                la1, lb1, m = unit_mean_multipliers(la, lb)
                rows.append(dict(P=P, pressure=g.pressure, comp=comp, path=path, snapshots=g.n_snapshots,
                                 printed=[la, lb], unit_mean=[float(la1), float(lb1)], printed_mean=float(m),
                                 **_fits(x, [p[k] for p in g.parts])))
    return rows


def _larger(se, ens):
    return [max(s, e if math.isfinite(e) else 0.0) for s, e in zip(se, ens)]


def _cell(la, lb, se, ref, tol_ref):
    ok = all(abs(v - r) <= 2 * s + t for v, r, s, t in zip((la, lb), ref, se, tol_ref))
    return f"({la:.2f} ± {se[0]:.2f}, {lb:.2f} ± {se[1]:.2f}){' *' if ok else ''}"


def markdown(rows) -> str:
    out = ["| P | comp | path (n) | paper printed | paper unit-mean | histogram fit, as fitted "
           "| histogram fit, unit-mean | MLE (unit-mean) |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tol = [_printed(v) for v in r["printed"]]
        h, m = r["histogram"], r["mle"]
        if "reason" in h:
            hf = hu = f"none: {h['reason']}"
        else:
            hf = _cell(h["la_fit"], h["lb_fit"], _larger(h["se_fit"], h["ens_se_fit"]), r["printed"], tol)
            hf += f" [mean {h['mean_x']:.3f}]" + (" (on lb = 0)" if h["on_boundary"] else "")
            hu = _cell(h["la"], h["lb"], _larger(h["se"], h["ens_se"]), r["unit_mean"], tol)
        mm = (f"no MLE: CV {r['cv']:.3f}" if "reason" in m
              else _cell(m["la"], m["lb"], _larger(m["se"], m["ens_se"]), r["unit_mean"], tol))
        out.append(f"| {r['P']:g} | {r['comp']} | {r['path']} ({r['n']}) "
                   f"| ({r['printed'][0]}, {r['printed'][1]}) [mean {r['printed_mean']:.3f}] "
                   f"| ({r['unit_mean'][0]:.3f}, {r['unit_mean'][1]:.3f}) | {hf} | {hu} | {mm} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=500, help="disks per packing (default 500)")
    ap.add_argument("--legs", type=int, default=3, help="independent legs (default 3)")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: one per core)")
    ap.add_argument("--checkpoints", default=None, help="directory for per-leg checkpoints (resume)")
    ap.add_argument("--json", default=None, help="write every number to this JSON file")
    ap.add_argument("--from-json", default=None, help="print the table of a saved --json; run nothing")
    a = ap.parse_args(argv)
    if a.from_json:
        with open(a.from_json) as f:
            d = json.load(f)
        print(markdown(d["rows"]))
        print("\n" + d["note"])
        return 0
    scene = paper.protocol_scene(n=a.n)
    workers = a.workers or max(1, min(a.legs, os.cpu_count() or 1))
    t0 = time.perf_counter()
    with cf.ProcessPoolExecutor(max_workers=workers) as ex:
        ens = simulate_ensemble(scene, a.legs, ex, checkpoint_dir=a.checkpoints)
    sim = time.perf_counter() - t0
    rows = table(paper.split_paths(ens))
    print(markdown(rows))
    note = (f"the paper's protocol, N = {a.n}, {a.legs} legs: simulated in {sim:.0f} s, fitted in "
            f"{time.perf_counter() - t0 - sim:.0f} s on {machine()} ({time.strftime('%Y-%m-%d')}); "
            "± the larger of pooled and snapshot-to-snapshot s.e.; * within 2 s.e. plus half the "
            "printed last digit of the paper's value in the same kind (as fitted: printed; unit-mean: "
            "unit-mean)")
    print("\n" + note)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(rows=rows, note=note, n=a.n, legs=a.legs), f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
