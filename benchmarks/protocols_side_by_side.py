"""The servo and the strain protocol through ``maxforce.paper`` at a reduced N, side by side:
the JSON behind docs/science.md, "Servo and strain protocols side by side".

    nice -n 5 python benchmarks/protocols_side_by_side.py [N] [LEGS] [STRAIN_STEP] [OUT]
    # default N = 300, 2 legs per drive, strain_step = 1e-3, OUT = docs/figures/protocols_side_by_side.json
    python benchmarks/protocols_side_by_side.py --markdown [JSON]   # the tables of docs/science.md
    nice -n 5 python benchmarks/protocols_side_by_side.py --slip-legs [N] [LEGS] [DRIVE] [OUT]
    # N_s from a loaded maximum: maxforce.paper.slip_leg_scene (default N = 300, 4 legs, servo,
    # OUT = docs/figures/slip_legs.json), judged by the N_s criterion

For each drive (``"servo"``, then ``"strain"``) it runs ``maxforce.paper.protocol_scene(n=N,
drive=...)`` (loading through P = 20, 35.4 to 83.5, unloading through 35.4, 20, 5, 1, 0.27) as
LEGS independent packings (``simulate_ensemble``, the seeds of ``ensemble_seeds``: the same
packings under both drives), evaluates every claim (``maxforce.paper.evaluate``, the demo's
undershoot rule, 19 bootstrap replicates of the ``lc = 0`` test) and writes, per path and
pressure: the mean over legs of the snapshots' dimensionless state (``Contacts.meta``:
``p_over_kn`` = P/kn', ``overlap`` = delta/d, ``phi``, ``coordination`` Z), the measured
Love-Weber pressure, the marginal multipliers ``(la, lb)`` of Fn and Ft (particle contacts pooled
over the legs, each snapshot rescaled to the group pressure) by maximum likelihood and by the
paper's least squares on the linear histogram of width 0.1 (``fit_marginal(method=...)``), and the
verdicts. The JSON is rewritten after each drive; the machine, the load and the wall time go in.
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import maxforce
from maxforce.ensemble import ensemble_seeds, simulate_ensemble
from maxforce.errors import MaxforceError, NotStaticWarning
from maxforce.paper import evaluate
from maxforce.paper.claims import group_by_pressure
from maxforce.paper.claims import slip_count_divergence
from maxforce.paper.protocol import protocol_scene, slip_leg_scene, split_paths, undershoots
from maxforce.paper.registry import verdicts

KEYS = ("p_over_kn", "overlap", "phi", "coordination", "pressure_love_weber")
OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "protocols_side_by_side.json"


def _fit(x, method):
    try:
        f = maxforce.fit_marginal(x, method=method)
    except MaxforceError as e:
        return {"error": type(e).__name__, "why": str(e).split(";")[0][:160]}
    se = np.asarray(f.stderr, float)
    return {"la": float(f.la), "lb": float(f.lb), "la_se": float(se[0]), "lb_se": float(se[1]), "n": int(x.size),
            "on_boundary": bool(getattr(f, "on_boundary", False))}


def _rows(snaps):
    rows = []
    for g in group_by_pressure(snaps):
        mine = [c for c in snaps if abs(c.meta["target_pressure"] / g.pressure - 1) <= 0.05]
        row = {"pressure": float(g.pressure), "snapshots": g.n_snapshots}
        for k in KEYS:
            v = [float(c.meta[k]) for c in mine if k in c.meta]
            row[k] = float(np.mean(v)) if v else None
        for comp, x in (("normal", g.fn), ("tangential", g.ft)):
            row[comp] = {m: _fit(np.asarray(x, float), m) for m in ("mle", "histogram")}
        rows.append(row)
    return rows


def run_drive(n, legs, drive, step):
    scene = protocol_scene(n=n, drive=drive, protocol={"strain_step": step})
    t = time.time()
    c0 = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        ens = simulate_ensemble(scene, legs)
    wall = time.time() - t
    rep = evaluate(ens, scene=scene, wall_time=wall)
    keep, left = undershoots(ens.runs)
    split = split_paths(ens.runs, keep=keep)
    return {"drive": drive, "wall_s": wall, "parent_cpu_s": time.process_time() - c0,
            "steps": [int(r.stages["steps"].sum()) for r in ens.runs],
            "undershoots_left_out": left,
            "paths": {k: _rows(v) for k, v in split.items() if v},
            "verdicts": [{"key": v.key, "claim": v.claim, "holds": v.holds, "measured": v.measured}
                         for v in rep.verdicts()]}


def _ab(f):
    if "la" not in f:
        return "none"
    # the histogram fit is bounded at lb = 0 (the exponential): there its s.e. is not certified
    return f"{f['la']:.2f}, {f['lb']:.2f}" + (" (b)" if f["lb"] < 1e-6 else "")


def markdown(res) -> str:
    """The state and multiplier table and the verdicts of the two drives, as Markdown."""
    out = [f"N = {res['n']}, {res['legs']} legs per drive (seeds {res['seeds']}), strain_step = "
           f"{res['strain_step']:g}; {res['machine']}, load {res['load_start']:.1f} -> {res['load_end']:.1f}, "
           f"{res['wall_s']:.0f} s wall in all"
           + "".join(f"; {d['drive']} {d['wall_s']:.0f} s wall, {int(np.mean(d['steps'])):,} steps per leg, "
                     f"{d['undershoots_left_out']} undershoot snapshot(s) left out" for d in res["drives"]), "",
           "| drive | path | P | P/kn' | delta/d | phi | Z | Fn: MLE | Fn: histogram | Ft: MLE | Ft: histogram |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in res["drives"]:
        for path, rows in d["paths"].items():
            for r in rows:
                out.append(f"| {d['drive']} | {path} | {r['pressure']:.3g} | {r['p_over_kn']:.3g} | "
                           f"{r['overlap']:.3g} | {r['phi']:.4f} | {r['coordination']:.2f} | "
                           + " | ".join(_ab(r[c][m]) for c in ("normal", "tangential") for m in ("mle", "histogram"))
                           + " |")
    out += ["", "| claim | " + " | ".join(d["drive"] for d in res["drives"]) + " |",
            "|---|" + "---|" * len(res["drives"])]
    word = {True: "holds", False: "fails", None: "n/a"}
    for k in range(len(res["drives"][0]["verdicts"])):
        vs = [d["verdicts"][k] for d in res["drives"]]
        out.append(f"| {vs[0]['key']}: {vs[0]['claim']} | "
                   + " | ".join(f"**{word[v['holds']]}**: {v['measured'][:110]}" for v in vs) + " |")
    return "\n".join(out)


def slip_legs(argv):
    """N_s on legs from the loaded maximum P_max = 35.4 (slip_leg_scene), the N_s verdict."""
    n = int(argv[0]) if argv else 300
    legs = int(argv[1]) if len(argv) > 1 else 4
    drive = argv[2] if len(argv) > 2 else "servo"
    out = Path(argv[3]) if len(argv) > 3 else OUT.with_name("slip_legs.json")
    scene = slip_leg_scene(n=n, drive=drive)
    t, load0 = time.time(), os.getloadavg()[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        ens = simulate_ensemble(scene, legs)
    wall = time.time() - t
    sl = slip_count_divergence(ens)
    v = [x for x in verdicts({"n": n, "slips": sl.to_dict(), "paths": {}}) if x.key == "slips"][0]
    res = {"n": n, "legs": legs, "drive": drive, "stages": list(scene.stage_pressures()),
           "seeds": ensemble_seeds(scene, legs), "wall_s": wall, "load": [load0, os.getloadavg()[0]],
           "machine": f"{platform.machine()} {os.cpu_count()} cores, Python {platform.python_version()}",
           "steps": [int(r.stages["steps"].sum()) for r in ens.runs],
           "not_static": [int((~r.stages["static"].astype(bool)).sum()) for r in ens.runs],
           "slips": sl.to_dict(), "verdict": {"holds": v.holds, "measured": v.measured}}
    out.write_text(json.dumps(res, indent=1, default=lambda x: None))
    print(sl, "\n", v.holds, v.measured, f"\n{wall:.0f} s wall; wrote {out}")


def main(argv):
    if len(argv) > 1 and argv[1] == "--slip-legs":
        return slip_legs(argv[2:])
    if len(argv) > 1 and argv[1] == "--markdown":
        print(markdown(json.loads(Path(argv[2] if len(argv) > 2 else OUT).read_text())))
        return
    n = int(argv[1]) if len(argv) > 1 else 300
    legs = int(argv[2]) if len(argv) > 2 else 2
    step = float(argv[3]) if len(argv) > 3 else 1e-3
    out = Path(argv[4]) if len(argv) > 4 else OUT
    res = {"n": n, "legs": legs, "strain_step": step, "seeds": ensemble_seeds(protocol_scene(n=n), legs),
           "machine": f"{platform.machine()} {os.cpu_count()} cores, Python {platform.python_version()}",
           "load_start": os.getloadavg()[0], "drives": []}
    t0 = time.time()
    for d in ("servo", "strain"):
        res["drives"].append(run_drive(n, legs, d, step))
        res["wall_s"] = time.time() - t0
        res["load_end"] = os.getloadavg()[0]
        out.write_text(json.dumps(res, indent=1, default=lambda v: None))
        print(f"{d}: {res['drives'][-1]['wall_s']:.0f} s wall", flush=True)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv)
