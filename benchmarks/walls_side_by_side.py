"""Flat walls against walls made of particles, through the paper's protocol at a reduced N:
the JSON behind docs/science.md, "Walls made of particles".

    nice -n 5 python benchmarks/walls_side_by_side.py [CONFIGS] [OUT]
    # CONFIGS: comma-separated drive:N:legs, default "servo:500:3,strain:200:2";
    # OUT default docs/figures/walls_side_by_side.json
    python benchmarks/walls_side_by_side.py --markdown [JSON]   # the table of docs/science.md

For each configuration and each wall (``"flat"``, then ``"particles"``, the paper's "side wall
made of particles": ``box.walls``, rows of touching grains of the small diameter moved with the
wall) it runs ``maxforce.paper.protocol_scene(n=N, drive=..., walls=...)`` (loading through
P = 20, 35.4 to 83.5, unloading through 35.4, 20, 5, 1, 0.27) as ``legs`` packings
(``simulate_ensemble``: the seeds of ``ensemble_seeds``, the same packings for both walls) and
writes, per path and pressure, pooled over the legs' particle contacts (walls left out,
``PressureGroup``): the mean state (``Contacts.meta``: ``P/kn'``, ``delta/d``, ``phi``, ``Z``), the
measured Love-Weber pressure and the wall pressure, the CVs of ``Fn`` and ``Ft``, the near-Coulomb
population (the fraction of contacts with ``Ft >= 0.95 mu Fn``), and per configuration ``N_s``
counted from ``P_max = 35.4`` on the unloading path (``slip_count_divergence``: ``N_s/N`` at the
lowest pressure and the power law's ``b``). The undershoot snapshots are left out (the demo's
rule, ``undershoots``) and counted. The JSON is rewritten after each run; the machine, the load
and the wall times go in.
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

from maxforce.ensemble import ensemble_seeds, simulate_ensemble
from maxforce.errors import MaxforceError, NotStaticWarning
from maxforce.paper.claims import group_by_pressure, slip_count_divergence
from maxforce.paper.numbers import P_MAX
from maxforce.paper.protocol import protocol_scene, split_paths, undershoots

KEYS = ("p_over_kn", "overlap", "phi", "coordination", "pressure_love_weber", "pressure_walls")
OUT = Path(__file__).resolve().parents[1] / "docs" / "figures" / "walls_side_by_side.json"
#: a contact is near the Coulomb limit when Ft >= NEAR mu Fn
NEAR = 0.95


def _cv(x):
    x = np.asarray(x, float)
    return float(np.std(x) / np.mean(x)) if x.size else None


def _rows(snaps, mu):
    rows = []
    for g in group_by_pressure(snaps):
        mine = [c for c in snaps if abs(c.pressure / g.pressure - 1) <= 0.05]   # group_by_pressure's rule
        row = {"pressure": float(g.pressure), "snapshots": g.n_snapshots, "contacts": int(g.fn.size),
               "wall_contacts": int(sum(int(np.sum(c.wall)) for c in mine)) // max(len(mine), 1)}
        for k in KEYS:
            v = [float(c.meta[k]) for c in mine if c.meta.get(k) is not None]
            row[k] = float(np.mean(v)) if v else None
        row["cv_n"], row["cv_t"] = _cv(g.fn), _cv(g.ft)
        row["near_coulomb"] = float(np.mean(g.ft >= NEAR * mu * g.fn)) if g.fn.size else None
        rows.append(row)
    return rows


def run(drive, n, legs, walls):
    scene = protocol_scene(n=n, drive=drive, walls=walls)
    t, c0 = time.time(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        ens = simulate_ensemble(scene, legs)
    wall = time.time() - t
    keep, left = undershoots(ens.runs)
    split = split_paths(ens.runs, keep=keep)
    try:
        sl = slip_count_divergence(ens, p_max=P_MAX)
        slips = {"pressure": sl.pressure.tolist(), "n_s_over_n": (sl.mean / n).tolist(),
                 "b": float(sl.power.b), "b_se": float(sl.power.b_se), "preferred": sl.preferred}
    except MaxforceError as e:
        slips = {"error": f"{type(e).__name__}: {str(e)[:160]}"}
    return {"drive": drive, "n": n, "legs": legs, "walls": walls, "seeds": ensemble_seeds(scene, legs),
            "wall_s": wall, "parent_cpu_s": time.process_time() - c0,
            "steps": [int(r.stages["steps"].sum()) for r in ens.runs],
            "not_static": [int((~r.stages["static"].astype(bool)).sum()) for r in ens.runs],
            "wall_slips": [int(r.stages["wall_slips"].sum()) for r in ens.runs],
            "undershoots_left_out": left, "slips": slips,
            "paths": {k: _rows(v, scene.physics.mu) for k, v in split.items() if v}}


def _f(v, fmt):
    return "-" if v is None else format(v, fmt)


def markdown(res) -> str:
    """The side-by-side table (state, CVs, near-Coulomb population) and N_s, as Markdown."""
    out = [f"{res['machine']}, load {res['load_start']:.1f} -> {res['load_end']:.1f}, "
           f"{res['wall_s']:.0f} s wall in all; "
           + "; ".join(f"{r['drive']} N = {r['n']} {r['walls']}: {r['legs']} legs, {r['wall_s']:.0f} s wall, "
                       f"{int(np.mean(r['steps'])):,} steps per leg, {sum(r['not_static'])} stage(s) not static, "
                       f"{r['undershoots_left_out']} undershoot snapshot(s) left out" for r in res["runs"]), "",
           "| drive, N | walls | path | P | P/kn' | phi | Z | P walls / P LW | CV Fn | CV Ft | Ft >= 0.95 mu Fn |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["runs"]:
        for path, rows in r["paths"].items():
            for w in rows:
                ratio = (w["pressure_walls"] / w["pressure_love_weber"]
                         if w["pressure_walls"] and w["pressure_love_weber"] else None)
                out.append(f"| {r['drive']}, {r['n']} | {r['walls']} | {path} | {w['pressure']:.3g} | "
                           f"{_f(w['p_over_kn'], '.3g')} | {_f(w['phi'], '.4f')} | {_f(w['coordination'], '.2f')} | "
                           f"{_f(ratio, '.4f')} | {_f(w['cv_n'], '.3f')} | {_f(w['cv_t'], '.3f')} | "
                           f"{_f(w['near_coulomb'], '.3f')} |")
    out += ["", "| drive, N | walls | N_s/N from P_max = 35.4 (P: value) | b (power law) | wall slip onsets per leg |",
            "|---|---|---|---|---|"]
    for r in res["runs"]:
        s = r["slips"]
        if "error" in s:
            out.append(f"| {r['drive']}, {r['n']} | {r['walls']} | {s['error']} | - | - |")
            continue
        ns = ", ".join(f"{p:.3g}: {v:.1f}" for p, v in zip(s["pressure"], s["n_s_over_n"]))
        out.append(f"| {r['drive']}, {r['n']} | {r['walls']} | {ns} | {s['b']:.3f} ± {s['b_se']:.3f} | "
                   f"{int(np.mean(r['wall_slips'])):,} |")
    return "\n".join(out)


def main(argv):
    if len(argv) > 1 and argv[1] == "--markdown":
        print(markdown(json.loads(Path(argv[2] if len(argv) > 2 else OUT).read_text())))
        return
    configs = [(d, int(n), int(k)) for d, n, k in
               (c.split(":") for c in (argv[1] if len(argv) > 1 else "servo:500:3,strain:200:2").split(","))]
    out = Path(argv[2]) if len(argv) > 2 else OUT
    res = {"configs": configs, "near_coulomb": NEAR,
           "machine": f"{platform.machine()} {os.cpu_count()} cores, Python {platform.python_version()}",
           "load_start": os.getloadavg()[0], "runs": []}
    t0 = time.time()
    for drive, n, legs in configs:
        for walls in ("flat", "particles"):
            res["runs"].append(run(drive, n, legs, walls))
            res["wall_s"] = time.time() - t0
            res["load_end"] = os.getloadavg()[0]
            out.write_text(json.dumps(res, indent=1, default=lambda v: None))
            print(f"{drive} N={n} {walls}: {res['runs'][-1]['wall_s']:.0f} s wall", flush=True)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv)
