"""The tables of docs/compare.md, "Is the paper's joint family the right one?".

    python benchmarks/compare_joint.py [--no-loo] [--skip-liggghts]
    python benchmarks/compare_joint.py liggghts [DIR] [N] [SEEDS] [--relax=STEPS] [--no-loo]

For each data set and pressure: the paper's Coulomb-masked joint (scored on the edge
mixture's base measure: :class:`maxforce.families.BandedJointFamily`) against the edge-atom
mixture (:class:`maxforce.families.EdgeMixtureFamily`) by :func:`maxforce.compare` (PSIS-LOO
unless ``--no-loo``, AIC/BIC, Vuong). Data: the default scene, 16 packings pooled per
pressure; the shared 2D DEM snapshots; LIGGGHTS 3.8 unloading runs (below). LOO: each posterior by :func:`maxforce.bayes.sample` with 24 walkers
and a fixed 1000 steps (burn-in and thinning from tau; enough for the elpd differences here,
which are many standard errors; not the 50-tau default, which would take hours).

The ``liggghts`` mode: the unloading protocol of ``benchmarks/liggghts_unloading.py`` (its
LIGGGHTS-equivalent scene and stages; the driver's servo gives the stage heights, LIGGGHTS is
strain-driven through them under ``nice 10``) with N = 500 disks and seeds 0, 1; each stage
is dumped ``--relax`` steps after the wall arrives (default 0: at arrival, the state of a
wall that approached its target slowly, as a servo's; a packing relaxed at a fixed wall has
almost no contact at the Coulomb limit, docs/driver.md). DIR keeps the dumps: the mode reads
them when present and runs only the missing seeds. Edge contacts: ``Ft >= mu Fn (1 - tol)``, tol = 1e-6 (simulation
output at full precision) and 1e-4 for LIGGGHTS' 6 printed digits.
"""
from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import maxforce as mf
from maxforce.families import BandedJointFamily, EdgeMixtureFamily, LogJointFamily
from maxforce.families.edge import edge_contacts

SHARED = next((p / "shared" / "data" for p in Path(__file__).resolve().parents
               if (p / "shared" / "data").is_dir()), Path("/work/shared/data"))
HEAD = ("| {label} | contacts | on edge | model | kappa | w | loglike | d_AIC | d_BIC | d_loo (se) | "
        "max Pareto k | Vuong vs joint: test, z or 2LR, p, winner |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|")


def _row(label, fn, ft, mu, tol, loo):
    pos = fn > 0
    X = np.column_stack([fn[pos], np.minimum(ft[pos], mu * fn[pos])])
    ne = int(edge_contacts(X[:, 0], X[:, 1], mu, tol).sum())
    models = [BandedJointFamily(mu, tol=tol), LogJointFamily(mu, tol=tol)]
    if ne >= 3:
        models += [EdgeMixtureFamily(mu, tol=tol),
                   EdgeMixtureFamily(mu, tol=tol, interior="joint-log")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = mf.compare(X, models, loo=loo, seed=1,
                       sample_kwargs=dict(steps=1000, walkers=24))
    out = []
    for r in c.rows:
        m = c.models[r["model"]]
        names = list(m.fam.param_names)
        kap = f"{m.theta[names.index('kappa')]:.3f}" if "kappa" in names else "0"
        w = f"{m.theta[0]:.3f}" if names[0] == "w" else "0"
        if r["model"] == "joint-banded":          # the paper's joint, banded
            v = "-"
        else:
            p = c.pair("joint-banded", r["model"])
            stat = f"2LR = {-2 * p['lr']:.1f}" if p["test"] == "nested" else f"z = {-p['z']:.1f}"
            v = f"{p['test']}, {stat}, p = {p['p_value']:.2g}, {p['winner'] or '-'}"
            if r["model"] == "joint-log-edge":
                q = c.pair("joint-edge", "joint-log-edge")
                v += (f"; vs joint-edge: nested, 2LR = {-2 * q['lr']:.1f}, p = "
                      f"{q['p_value']:.2g}, {q['winner'] or '-'}")
        dl = f"{r['d_loo']:.1f} ({r['dse']:.1f})" if loo else "-"
        k = f"{r['pareto_k_max']:.2f}" if loo else "-"
        out.append(f"| {label} | {len(X)} | {ne} ({ne / len(X):.1%}) | {r['model']} | {kap} | "
                   f"{w} | {r['loglike']:.1f} | {r['d_aic']:.1f} | {r['d_bic']:.1f} | {dl} | {k} "
                   f"| {v} |")
    return "\n".join(out)


def liggghts_dumps(directory, n=500, seeds=(0,), steps=30000):
    """The LIGGGHTS unloading runs of ``liggghts_unloading.py`` (its equivalent scene and
    stages, N disks, per seed): the driver's servo gives the stage heights, LIGGGHTS is
    strain-driven through them (``nice 10``) and leaves ``pair_<k>.txt`` per stage in
    ``directory/seed<s>``. Runs only the seeds whose dumps are missing; returns
    ``{seed: [(label, Contacts), ...]}`` read back with :func:`maxforce.load`."""
    from liggghts_unloading import STAGES, equivalent_scene
    from maxforce_sources.driver.packing import initial_packing
    out = {}
    for seed in seeds:
        d = Path(directory) / f"seed{seed}"
        sc = equivalent_scene(n, seed, STAGES)
        labels = [f"{ph} {p:g}" for ph, p in sc.stages()]
        if not (d / f"pair_{len(labels) - 1}.txt").is_file():
            run = mf.simulate(sc)
            _x, _r, (width, _h) = initial_packing(sc, seed)
            heights = [s.volume / width for s in run.snapshots]
            deck = sc.to_liggghts(d, heights=heights, steps=steps, segments=8)
            subprocess.run(["nice", "-n", "10", "/usr/bin/liggghts", "-in", deck.name], cwd=d,
                           check=True, capture_output=True, timeout=7200)
        deck = d / "in.maxforce"
        out[seed] = [(lab, mf.load("liggghts", d / f"pair_{k}.txt", input_script=deck)[-1])
                     for k, lab in enumerate(labels)]
    return out


def liggghts_table(directory, n=500, seeds=(0, 1), relax=0, loo=True):
    """Print the table of the four families on the LIGGGHTS unloading snapshots."""
    t0 = time.perf_counter()
    dumps = liggghts_dumps(directory, n, seeds, steps=relax)
    t1 = time.perf_counter()
    print(f"LIGGGHTS 3.8, the scene and stages of benchmarks/liggghts_unloading.py (N = {n}, "
          f"mu = 0.1, P = 50, 100 loading, 50, 20 unloading; the top wall strain-driven to the "
          f"driver's stage heights in 8 halving moves, dumped after {relax} relaxation steps), "
          f"seeds {', '.join(map(str, seeds))}; tol = 1e-4 (6 printed digits)\n"
          + HEAD.format(label="seed, stage"))
    for seed, stages in dumps.items():
        for lab, c in stages:
            c = c.drop_walls()
            print(_row(f"{seed}, {lab}", c.fn, c.ft, 0.1, 1e-4, loo))
    print(f"\n{t1 - t0:.0f} s for the runs (or reading the dumps), "
          f"{time.perf_counter() - t1:.0f} s for the comparisons")


def main_liggghts(argv):
    """``liggghts [DIR] [N] [SEEDS] [--relax=STEPS]``: the four families on LIGGGHTS
    unloading snapshots (runs the seeds whose dumps are not in DIR yet)."""
    loo = "--no-loo" not in argv
    relax = next((int(a.split("=")[1]) for a in argv if a.startswith("--relax=")), 0)
    args = [a for a in argv[1:] if not a.startswith("--")]
    directory = Path(args[0]) if args else Path(tempfile.mkdtemp(prefix="maxforce-liggghts-"))
    n = int(args[1]) if len(args) > 1 else 500
    seeds = tuple(range(int(args[2]))) if len(args) > 2 else (0, 1)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
          f"(shared), load {os.getloadavg()[0]:.1f}, Python {platform.python_version()}; LOO: "
          f"{'on' if loo else 'off'}; dumps in {directory}\n")
    liggghts_table(directory, n, seeds, relax, loo)
    return 0


def main(argv):
    if argv and argv[0] == "liggghts":
        return main_liggghts(argv)
    loo = "--no-loo" not in argv
    t0 = time.perf_counter()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
          f"(shared), Python {platform.python_version()}; LOO: {'on' if loo else 'off'}\n")
    scene = mf.scenes.default()
    with ProcessPoolExecutor(2) as ex:
        runs = list(mf.simulate_ensemble(scene, 16, ex))
    print("default scene, 16 packings pooled per pressure (tol = 1e-6; P the target; a packing whose "
          "stage ended more than 5 % from it, an undershoot, is left out: maxforce.cli's rule)\n"
          + HEAD.format(label="P"))
    from maxforce.cli import _pool_stage
    for k, stage in enumerate(runs[0].snapshot_stage):
        target = float(runs[0].stages["target"][stage])
        snaps, left = _pool_stage([r.snapshots[k].drop_walls() for r in runs], target)
        label = f"{target:.3g}" + (f" ({len(snaps)} of {len(runs)})" if left else "")
        print(_row(label, np.concatenate([c.fn for c in snaps]),
                   np.concatenate([c.ft for c in snaps]), snaps[0].mu, 1e-6, loo))
    d = SHARED / "rigidlibrary_sim_frictional_disks_2d"
    if d.is_dir():
        print("\nshared 2D DEM snapshots (1024 disks, mu = 0.1; tol = 1e-6)\n"
              + HEAD.format(label="snapshot"))
        for p in sorted(d.glob("Contact*.dat")):
            (c,) = mf.load("table", p, names="I J nx ny fullmobi fn fts fte".split(), fn="fn",
                           ft="fts", sliding="fullmobi", mu=0.1)
            print(_row(p.stem, c.fn, c.ft, 0.1, 1e-6, loo))
    else:
        print(f"\n(no {d}: DEM table skipped)")
    if "--skip-liggghts" not in argv and shutil.which("/usr/bin/liggghts"):
        print()
        with tempfile.TemporaryDirectory() as w:
            liggghts_table(w, loo=loo)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
