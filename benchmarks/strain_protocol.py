"""The paper's protocol both ways, servo and strain, at a reduced N: the table of docs/driver.md.

    python benchmarks/strain_protocol.py [N] [SEEDS] [STRAIN_STEP] [OUT]
    # default N = 400, 3 seeds, strain_step = 2.5e-4, OUT = benchmarks/strain_protocol.json

Each seed runs ``maxforce.paper.protocol_scene(n=N, drive=...)`` (loading through P = 20, 35.4
to 83.5, unloading through 35.4, 20, 5, 1, 0.27; the seeds of ``ensemble_seeds``) under the
force servo and under the strain drive (fixed displacement steps of STRAIN_STEP lengths, relaxed
to static after each, the snapshot where the Love-Weber pressure crosses the target), one run
after the other in this process (CPU time per run by ``time.process_time``). Per stage and drive
it writes the mean over seeds of the snapshot's dimensionless state (``Contacts.meta``:
``p_over_kn``, ``overlap`` = delta/d, ``phi``, ``coordination``), the measured pressure, the
fraction of particle contacts at the Coulomb limit (``Ft >= 0.999 mu Fn``) and at the slip reset
(``Ft >= 0.999 slip_reset mu Fn``), the steps, and the maxent multipliers ``(la, lb)`` of
``xn = Fn/<Fn>`` and of ``xt = Ft/<Ft>`` (each snapshot normalised by its own mean, particle
contacts pooled over the seeds, maximum likelihood: ``maxforce.fit_marginal``) with their
standard errors. The machine, the load and the wall time go into the JSON too.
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
from maxforce.ensemble import ensemble_seeds
from maxforce.errors import MaxforceError, NotStaticWarning
from maxforce.paper.protocol import protocol_scene

LIMIT = 0.999
KEYS = ("p_over_kn", "overlap", "phi", "coordination", "pressure_love_weber")


def _fit(x):
    try:
        f = maxforce.fit_marginal(x)
    except MaxforceError as e:
        return {"error": type(e).__name__}
    return {"la": float(f.la), "lb": float(f.lb), "la_se": float(f.stderr[0]), "lb_se": float(f.stderr[1]),
            "n": int(f.n)}


def run_drive(n, seeds, drive, strain_step):
    base = protocol_scene(n=n, drive=drive, protocol={"strain_step": strain_step})
    mu, reset = base.physics.mu, base.physics.slip_reset
    runs, cpu = [], []
    for s in seeds:
        t = time.process_time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotStaticWarning)
            runs.append(maxforce.simulate(base.with_seed(s)))
        cpu.append(time.process_time() - t)
    stages = []
    for k, stage in enumerate(runs[0].snapshot_stage):
        snaps = [r.snapshots[k] for r in runs]
        pp = [c.drop_walls() for c in snaps]
        xn = np.concatenate([c.fn / c.fn.mean() for c in pp])
        xt = np.concatenate([c.ft / c.ft.mean() for c in pp])
        row = {"phase": str(runs[0].stages["phase"][stage]), "target": float(runs[0].stages["target"][stage])}
        for key in KEYS:
            v = [c.meta[key] for c in snaps]
            row[key] = float(np.mean(v))
            row[key + "_range"] = [float(np.min(v)), float(np.max(v))]
        row["coulomb_limit"] = float(np.mean(np.concatenate([c.ft >= LIMIT * mu * c.fn for c in pp])))
        row["at_reset"] = float(np.mean(np.concatenate([c.ft >= LIMIT * reset * mu * c.fn for c in pp])))
        for f in ("steps", "strain_steps", "prepare_steps"):
            row[f] = [int(r.stages[f][stage]) for r in runs]
        row["static"] = [bool(r.stages["static"][stage]) for r in runs]
        row["undershoot"] = [bool(r.stages["undershoot"][stage]) for r in runs]
        row["normal"], row["tangential"] = _fit(xn), _fit(xt)
        stages.append(row)
    return {"drive": drive, "steps": [int(r.stages["steps"].sum()) for r in runs], "cpu_s": cpu, "stages": stages}


def main(argv):
    n = int(argv[1]) if len(argv) > 1 else 400
    k = int(argv[2]) if len(argv) > 2 else 3
    step = float(argv[3]) if len(argv) > 3 else 2.5e-4
    out = Path(argv[4]) if len(argv) > 4 else Path(__file__).with_name("strain_protocol.json")
    seeds = ensemble_seeds(protocol_scene(n=n), k)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    res = {"n": n, "seeds": seeds, "strain_step": step,
           "machine": f"{platform.machine()} {os.cpu_count()} cores, {platform.python_version()}",
           "drives": [run_drive(n, seeds, d, step) for d in ("servo", "strain")]}
    res["wall_s"] = time.time() - t0
    res["load"] = [load0, os.getloadavg()[0]]
    out.write_text(json.dumps(res, indent=1))
    print(f"N = {n}, seeds {seeds}, strain_step {step:g}; {res['machine']}, load {load0:.1f} -> "
          f"{res['load'][1]:.1f}, {res['wall_s']:.0f} s")
    for d in res["drives"]:
        print(f"\n{d['drive']}: steps {d['steps']}, CPU s {[round(c, 1) for c in d['cpu_s']]}")
        print("phase target | P | P/kn' | delta/d | phi | Z | limit | reset | la, lb (xn) | la, lb (xt) | steps")
        for r in d["stages"]:
            nf, tf = r["normal"], r["tangential"]
            fmt = lambda f: f"{f['la']:.2f} {f['lb']:.2f}" if "la" in f else f["error"]
            print(f"{r['phase'][:4]} {r['target']:g} | {r['pressure_love_weber']:.3g} | {r['p_over_kn']:.3g} | "
                  f"{r['overlap']:.3g} | {r['phi']:.4f} | {r['coordination']:.2f} | {r['coulomb_limit']:.3f} | "
                  f"{r['at_reset']:.3f} | {fmt(nf)} | {fmt(tf)} | {int(np.mean(r['steps']))}")
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main(sys.argv)
