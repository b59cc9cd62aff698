"""Driver speed and the price of accuracy (numbers quoted in docs/driver.md).

    python benchmarks/bench_driver.py throughput [N]     # hertz-mindlin particle-steps/s in a dense packing
    python benchmarks/bench_driver.py rigid [N]          # rigid time to static, with the accuracy reached
    python benchmarks/bench_driver.py accuracy           # force_tol -> wall time, residual, stress/wall agreement
    python benchmarks/bench_driver.py liggghts [N]       # LIGGGHTS on the same scene vs the driver, one process
    python benchmarks/bench_driver.py effects            # time saved by dropping measurements
    python benchmarks/bench_driver.py default            # wall time of the default scene (maxforce demo)
    python benchmarks/bench_driver.py compile            # first-call cost of the compiled kernel, cold and cached
    python benchmarks/bench_driver.py servo              # servo_crossings / ramp_crossings -> steps, undershoot
    python benchmarks/bench_driver.py servo_seeds [n]    # the default servo over n seeds: steps, undershoots
    python benchmarks/bench_driver.py stop_and_measure [n]  # a prototype move-wait-secant unloading, n seeds
    python benchmarks/bench_driver.py servo_seeds_rules [n] # servo_seeds under accuracy.dt_rule "run" and "stage"
    python benchmarks/bench_driver.py dt_rule [n]        # static states under the two dt rules vs seed scatter
    python benchmarks/bench_driver.py default_vs DIR[,DIR..] [k]  # default scene vs other checkouts, interleaved

Throughput is measured in the dense state (after compression), where each disk has ~4
contacts; the loose approach is cheaper per step. Ratios against a baseline belong in
one process: ``throughput`` also times N=300 in the same run, ``liggghts`` interleaves
rounds of both codes and prints the median and range of each and of their ratio (the
machine is shared: single timings move by 10-30 %).
"""
from __future__ import annotations

import sys
import time

import numpy as np

import maxforce
from maxforce import scenes
from maxforce_sources.driver.hertz import HertzEngine


def dense_engine(n, seed=0):
    sc = scenes.paper(packing={"n": n}, box={"phi0": 0.55}, protocol={"compress": [20.0], "decompress": []},
                      accuracy={"force_tol": 1e-2, "ke_tol": 1e-5, "pressure_tol": 1e-2})
    e = HertzEngine(sc, seed)
    e.relax(20.0, max_steps=200_000)
    return e


def throughput(n=4000, steps=2000):
    out = {}
    for nn in sorted({300, n}):
        t0 = time.perf_counter()
        e = dense_engine(nn)
        t_prep = time.perf_counter() - t0
        e.target = None
        t0 = time.perf_counter()
        e.step(steps)
        dt = time.perf_counter() - t0
        contacts = 2 * int(np.count_nonzero(e.rsum - np.linalg.norm(e.x[e.pi] - e.x[e.pj], axis=1) > 0))
        out[nn] = nn * steps / dt
        print(f"hertz-mindlin N={nn}: {out[nn]:.3g} particle-steps/s ({dt / steps * 1e3:.3f} ms/step, "
              f"{contacts / nn:.2f} contacts/disk, phi={e.packing_fraction():.3f}; preparing the dense state took {t_prep:.0f} s)")
    return out


def _spread(xs):
    xs = np.asarray(xs, float)
    return f"median {np.median(xs):.3g} (range {xs.min():.3g}-{xs.max():.3g}, {xs.size} rounds)"


def liggghts(n=4000, steps=2000, rounds=3):
    """LIGGGHTS 3.8 on the same scene and start (deck from Scene.to_liggghts), dense state:
    compress at constant speed to the driver's static height, then time `steps` steps;
    `rounds` interleaved timings of both codes (the driver from its static dense state)."""
    import re
    import shutil
    import subprocess
    import tempfile
    exe = shutil.which("liggghts")
    if exe is None:
        print("liggghts not installed (apt-get install liggghts)")
        return None
    e = dense_engine(n)
    e.target = None
    sc = e.scene.replace(physics={"kt": 1.2 * e.scene.physics.kn, "slip_reset": 1.0})
    hertz, lig = [], []
    with tempfile.TemporaryDirectory() as d:
        sc.to_liggghts(d, height=float(e.walls[1]), steps=steps, speed=1.0)
        for _ in range(rounds):
            t0 = time.perf_counter()
            e.step(steps)
            hertz.append(n * steps / (time.perf_counter() - t0))
            log = subprocess.run([exe, "-in", "in.maxforce"], cwd=d, capture_output=True, text=True, check=True).stdout
            loops = re.findall(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", log)
            t, k, na = loops[-1]
            lig.append(int(na) * int(k) / float(t))
    ratio = np.array(hertz) / np.array(lig)
    print(f"N={n} dense, particle-steps/s: liggghts {_spread(lig)}; hertz-mindlin driver {_spread(hertz)}; "
          f"driver/liggghts {_spread(ratio)} (LIGGGHTS with kt = 1.2 kn, slip_reset = 1)")
    return lig, hertz


def default(repeats=3):
    """Wall time of the default scene (what `maxforce demo` simulates), kernel cache warm."""
    sc = scenes.default()
    HertzEngine(sc, 0).step(1)             # load the compiled kernel once
    times, steps = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = maxforce.simulate(sc)
        times.append(time.perf_counter() - t0)
        steps = int(run.stages["steps"].sum())
    print(f"default scene (N = {sc.packing.n}, {len(sc.stages())} stages, {steps} steps): wall s {_spread(times)}, "
          f"static everywhere: {bool(run.stages['static'].all())}")
    return times


def servo(seeds=(0, 1)):
    """The servo's time constant and ramp against the cost and the quality of the
    decompression (default scene): total steps, static, undershoot, min P/target while
    unloading, min wall speed while unloading (>= 0: never re-compressed)."""
    import warnings
    for crossings, ramp in ((4, 0), (4, 2), (8, 0), (15, 0), (15, 2), (15, 5), (30, 0)):
        for seed in seeds:
            sc = scenes.default(seed=seed, protocol={"servo_crossings": crossings, "ramp_crossings": ramp})
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                run = maxforce.simulate(sc)
            wall = time.perf_counter() - t0
            st = run.stages
            dec = st["phase"] == "decompress"
            print(f"servo_crossings {crossings:4g} ramp {ramp:g} seed {seed}: {int(st['steps'].sum()):6d} steps "
                  f"({wall:.2f} s), static {bool(st['static'].all())}, undershoot {bool(st['undershoot'].any())}, "
                  f"min P/target unloading {st['p_min'][dec].min():.5f}, min wall speed unloading "
                  f"{st['servo_v_min'][dec].min():.2g}")


SMALL = {"packing": {"n": 120}, "protocol": {"compress": [5.0], "decompress": [2.0, 0.8]}}
#: the paper's protocol (83.5 -> 0.27) on the default scene's 300 disks
PAPER_300 = {"protocol": {"compress": [83.5], "decompress": [35.4, 20.0, 5.0, 1.0, 0.27], "decompress_steps": 0,
                          "p_min": None}}


def servo_seeds(nseeds=8, accuracy=None, which=(("default", {}), ("N=120", SMALL))):
    """The default servo over ``nseeds`` seeds of the default scene and of the N = 120 test
    scene (P = 5 -> 2 -> 0.8): total steps, decompression stages that ended below the target
    (``undershoot``), stages whose pressure crossed the target beyond the tolerance at any step
    (``p_min < 1 - pressure_tol``), the lowest ``p_min``, and whether every decompression
    stage's wall moved outward only (``servo_v_min >= 0``). ``accuracy``: a mapping merged
    into the scenes' ``accuracy`` (e.g. the ``dt_rule``); ``which``: ``(name, changes to the
    default scene)`` pairs. Returns the steps per stage, by scene."""
    import warnings
    out = {}
    for name, base in which:
        steps, under, cross, pmin, where, outward = [], 0, 0, np.inf, [], True
        for seed in range(nseeds):
            sc = scenes.default(seed=seed, **base, **({"accuracy": accuracy} if accuracy else {}))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                st = maxforce.simulate(sc).stages
            dec = st["phase"] == "decompress"
            steps.append(st["steps"].astype(int))
            bad = st["p_min"][dec] < 1 - sc.accuracy.pressure_tol
            under += int(st["undershoot"][dec].sum())
            cross += int(bad.sum())
            where += [f"seed {seed} P = {p:.3g}: p_min {q:.4f}" for p, q in zip(st["target"][dec][bad], st["p_min"][dec][bad])]
            pmin = min(pmin, float(st["p_min"][dec].min()))
            outward &= bool(np.all(st["servo_v_min"][dec] >= 0))
        tot = [int(s.sum()) for s in steps]
        per = np.mean(steps, axis=0)
        per = " ".join(f"{x:.0f}" for x in per)
        print(f"{name:7s} steps mean {np.mean(tot):8.0f} (range {min(tot)}-{max(tot)}; per stage {per}), "
              f"undershoot stages {under}, crossed beyond tol {cross} of {nseeds * int(dec.sum())}, "
              f"lowest p_min {pmin:.4f}, "
              f"servo_v_min >= 0 in every decompression stage: {outward}; {'; '.join(where)}")
        out[name] = np.array(steps)
    return out


def servo_seeds_rules(nseeds=8):
    """:func:`servo_seeds` under the old rule (one step for the run, from P_max) and the
    per-stage rule (each stage's own step), same code, same seeds; also the paper's protocol
    (83.5 -> 0.27, where the last stage's step grows most) on 300 disks."""
    which = (("default", {}), ("N=120", SMALL), ("paper protocol N=300", PAPER_300))
    for rule in ("run", "stage"):
        print(f"accuracy.dt_rule = {rule!r}:")
        servo_seeds(nseeds, {"dt_rule": rule}, which)


def _stage_statistics(run, mu, reset):
    """Per stage: ``(xn, var(xn), Coulomb-limit fraction, fraction at or above the slip
    reset level, phi)`` of the particle contacts."""
    out = []
    for snap, phi in zip(run.snapshots, run.stages["phi"]):
        c = snap.select(walls=False)
        keep = c.fn > 0
        fn, ft = c.fn[keep], c.ft[keep]
        xn = fn / fn.mean()
        out.append((xn, float(np.var(xn)), float(np.mean(ft >= 0.999 * mu * fn)),
                    float(np.mean(ft >= 0.999 * reset * mu * fn)), float(phi)))
    return out


def dt_rule(nseeds=4):
    """Do the static states move with the time-step rule? For each scene (the default, the
    N = 120 test scene, the LIGGGHTS-equivalent one of tests/test_driver_liggghts.py) and stage, over
    ``nseeds`` seeds: KS of ``xn`` between the two rules at the same seed (median, max) against
    the KS between seeds under the old rule (range over the seed pairs), and the means of
    ``var(xn)``, the Coulomb-limit fraction (``ft >= 0.999 mu fn``), the fraction at the slip reset
    level or above (``ft >= 0.999 slip_reset mu fn``: slipped and held there) and ``phi`` under each rule
    with the old rule's seed range beside them, and the paired difference (new - old, same seed:
    mean +- its standard error)."""
    import itertools
    import warnings
    from scipy.stats import ks_2samp
    warnings.filterwarnings("ignore", "ks_2samp: Exact calculation unsuccessful")
    lig = {"physics": {"kt": 2.4e5, "slip_reset": 1.0, "wall_mu": 0.0, "damping_model": "restitution",
                       "restitution": 0.5, "coulomb": "spring", "inertia": "sphere", "rotational_damping": False},
           "protocol": {"compress": [50.0, 100.0], "decompress": [50.0, 20.0], "servo_crossings": 30.0},
           "measure": ["forces", "stress", "walls"]}
    for name, base in (("default", {}), ("N=120", SMALL), ("LIGGGHTS-equivalent", lig)):
        stats = {}
        for rule in ("run", "stage"):
            for seed in range(nseeds):
                sc = scenes.default(seed=seed, **base).replace(accuracy={"dt_rule": rule})
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    run = maxforce.simulate(sc)
                stats[rule, seed] = _stage_statistics(run, sc.physics.mu, sc.physics.slip_reset)
        stages = sc.stages()
        print(f"{name} ({nseeds} seeds): stage | KS xn run vs stage, same seed: median max | KS xn between seeds "
              f"(run rule) | var(xn) run / stage [seed range] | Coulomb-limit fraction run / stage [range] | "
              f"fraction at >= slip_reset mu fn run / stage [range] | phi run / stage [range]")
        for k, (phase, p) in enumerate(stages):
            same = [ks_2samp(stats["run", s][k][0], stats["stage", s][k][0]).statistic for s in range(nseeds)]
            between = [ks_2samp(stats["run", a][k][0], stats["run", b][k][0]).statistic
                       for a, b in itertools.combinations(range(nseeds), 2)]
            cols = []
            for q in (1, 2, 3, 4):
                r = [stats["run", s][k][q] for s in range(nseeds)]
                g = [stats["stage", s][k][q] for s in range(nseeds)]
                fmt = ".4f" if q == 4 else ".3f"
                d = np.subtract(g, r)
                cols.append(f"{np.mean(r):{fmt}} / {np.mean(g):{fmt}} [{min(r):{fmt}}-{max(r):{fmt}}] "
                            f"(paired {np.mean(d):+{fmt}} +- {np.std(d, ddof=1) / np.sqrt(nseeds):{fmt}})")
            print(f"  {phase} {p:.3g} | {np.median(same):.3f} {max(same):.3f} | "
                  f"{min(between):.3f}-{max(between):.3f} | "
                  + " | ".join(cols))


_TREE_RUN = """
import importlib.util, json, os, sys, time
root = sys.argv[1]
for name, d in (("maxforce", "maxforce"), ("maxforce_sources", "sources")):
    spec = importlib.util.spec_from_file_location(name, os.path.join(root, d, "__init__.py"),
                                                  submodule_search_locations=[os.path.join(root, d)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
from maxforce import scenes
# the driver's package (sources/driver; sources/pymunk_driver before it was renamed)
pkg = "driver" if os.path.isdir(os.path.join(root, "sources", "driver")) else "pymunk_driver"
protocol = importlib.import_module(f"maxforce_sources.{pkg}.protocol")
assert protocol.__file__.startswith(root), protocol.__file__
protocol.simulate(scenes.default(packing={"n": 20}, protocol={"compress": [1.0], "decompress_steps": 0, "p_min": None}))
sc = scenes.default()
t0, c0 = time.perf_counter(), time.process_time()
run = protocol.simulate(sc)
t, c = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({"time": t, "cpu": c, "steps": int(run.stages["steps"].sum()),
                  "static": bool(run.stages["static"].all())}))
"""


def default_vs(bases, rounds=5):
    """The default scene (seed 0) with this tree's code and with the trees at ``bases`` (checkouts
    of other commits), ``rounds`` interleaved runs of each, all launched from this
    process: every run is a fresh interpreter that imports the tree's ``maxforce`` and
    ``sources`` (as ``maxforce_sources``) from its directory, loads the compiled kernel from
    that tree's numba cache with a warm-up run, then times one ``simulate`` of the default
    scene (two trees' numba modules of the same name cannot share one interpreter)."""
    import json
    import os
    import subprocess
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    trees = {"this tree": here, **{f"base {b}": os.path.abspath(b) for b in bases}}
    res = {k: [] for k in trees}
    for _ in range(rounds):
        for name, root in trees.items():
            out = subprocess.run([sys.executable, "-c", _TREE_RUN, root], cwd="/", capture_output=True,
                                 text=True, check=True).stdout
            res[name].append(json.loads(out.strip().splitlines()[-1]))
    for name in trees:
        t, c = (np.array([r[k] for r in res[name]]) for k in ("time", "cpu"))
        st = res[name][-1]
        print(f"{name:28s} default scene: wall median {np.median(t):.2f} s (range {t.min():.2f}-{t.max():.2f}), "
              f"CPU median {np.median(c):.2f} s (range {c.min():.2f}-{c.max():.2f}), {rounds} runs; "
              f"{st['steps']} steps, static everywhere {st['static']}, "
              f"{np.median(c) / st['steps'] * 1e6:.1f} CPU us/step")
    for k in ("time", "cpu"):
        ours = np.array([x[k] for x in res["this tree"]])
        for b in bases:
            r = np.array([x[k] for x in res[f"base {b}"]]) / ours
            print(f"{'wall' if k == 'time' else 'CPU'} base {b} / this tree, per round: median {np.median(r):.2f} "
                  f"(range {r.min():.2f}-{r.max():.2f})")


def _stop_and_measure(seed, keep):
    """One default-scene run whose decompression stages are driven by moves, not the servo:
    move the servo walls (in two crossing times, at most ``wall_speed``) by the displacement
    that the current secant stiffness says leaves ``keep`` of the excess pressure, wait until
    the residual and kinetic energy are within 10x the static tolerances, measure the secant
    stiffness ``-dP/dh`` of that move, repeat until static within the pressure tolerance.
    Returns (total steps, decompression stages not static in tolerance or crossing the target
    beyond it, lowest P/target at the checks)."""
    from maxforce_sources.driver import _hertz_kernel as _k
    from maxforce_sources.driver.protocol import make_engine
    sc = scenes.default(seed=seed)
    acc, tol = sc.accuracy, sc.accuracy.pressure_tol
    e = make_engine(sc)
    stages = sc.stages()
    total, bad, lowest = e.relax(stages[0][1])["steps"], 0, np.inf
    dmin = float(e.r.min() * 2)

    def relaxed(loose):
        fbar = e.mean_fn()
        ke = e.kinetic_energy() / e.n / max(fbar * dmin, 1e-300)
        return e.residual(fbar) < acc.force_tol * loose and ke < acc.ke_tol * loose

    for _, pt in stages[1:]:
        e.relax(pt, max_steps=0)                # the stage's target, no servo steps
        e._sv[_k.S_ACTIVE] = 0.0
        s0, ok, pmin = e.step_count, False, np.inf
        stiff, cross = e._servo_scales(pt)
        while e.step_count - s0 < acc.max_steps:
            p = e.control_pressure()
            if relaxed(1) and p < pt * (1 + tol):
                ok = p > pt * (1 - tol)
                break
            aim = pt * (1 + max(0.3 * tol, keep * (p / pt - 1)))
            dh = (p - aim) / stiff
            if dh > 0:
                nmove = max(1, round(max(2 * cross, dh / sc.protocol.wall_speed) / e.dt))
                for w in e.servo:
                    e.wall_v[{"top": 1, "right": 3}[w]] = dh / (nmove * e.dt)
                e.step(nmove)
                e.wall_v[:] = 0.0
            while e.step_count - s0 < acc.max_steps:
                e.step(acc.check_every)
                pmin = min(pmin, e.control_pressure() / pt)
                if relaxed(10):
                    break
            if dh > 0 and e.control_pressure() < p:
                stiff = (p - e.control_pressure()) / dh
        total += e.step_count - s0
        bad += (not ok) or pmin < 1 - tol
        lowest = min(lowest, pmin)
    return total, bad, lowest


def stop_and_measure(nseeds=8):
    """The move-wait-secant prototype of :func:`_stop_and_measure` over ``nseeds`` seeds of
    the default scene, for two fractions of the excess pressure left per move."""
    import warnings
    ndec = len(scenes.default().stages()) - 1
    for keep in (0.5, 0.8):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = [_stop_and_measure(seed, keep) for seed in range(nseeds)]
        steps = [r[0] for r in res]
        print(f"stop-and-measure keep {keep:g}: steps mean {np.mean(steps):8.0f} (range {min(steps)}-{max(steps)}), "
              f"stages not static in tol or crossing beyond it {sum(r[1] for r in res)} of {nseeds * ndec}, "
              f"lowest P/target {min(r[2] for r in res):.4f}")


def compile_cost():
    """Time to the first step in a fresh process: with an empty numba cache (compilation)
    and with the cache written by the first (loading), against the import alone."""
    import os
    import subprocess
    import tempfile
    code = ("import time; t0 = time.perf_counter(); from maxforce import scenes; "
            "from maxforce_sources.driver.hertz import HertzEngine; t1 = time.perf_counter(); "
            "e = HertzEngine(scenes.default(), 0); e.step(1); e.compute_forces(readout=True); "
            "t2 = time.perf_counter(); print(t1 - t0, t2 - t1)")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for what in ("empty cache (compile)", "cached (load)"):
            out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True,
                                 text=True, check=True).stdout
            t_imp, t_first = map(float, out.split())
            print(f"{what:22s}: import {t_imp:.2f} s, first engine + step + read-out {t_first:.2f} s")


def effects(repeats=2):
    """What dropping a measurement saves: the default scene with and without `slips`, and
    with contacts read out at one stage only (same seed, identical remaining outputs)."""
    base = scenes.default()
    variants = {"all measured": base,
                "no slips": base.replace(measure=["forces", "stress", "walls"]),
                "walls only": base.replace(measure=["walls"])}
    times = {}
    for name, sc in variants.items():
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            maxforce.simulate(sc)
            best = min(best, time.perf_counter() - t0)
        times[name] = best
    for name, t in times.items():
        print(f"{name:14s} {t:6.2f} s  ({t / times['all measured']:.3f} of all measured)")


def rigid(n=1000):
    sc = scenes.rigid(packing={"n": n})
    t0 = time.perf_counter()
    run = maxforce.simulate(sc)
    wall = time.perf_counter() - t0
    s = run.stages
    c = run.snapshots[0]
    print(f"rigid N={n} iterations={sc.accuracy.iterations}: static={bool(s['static'][0])} in {wall:.1f} s, "
          f"{int(s['steps'][0])} steps; residual {s['residual'][0]:.2g}, "
          f"|P_stress/P_walls - 1| = {abs(c.pressure / s['pressure_walls'][0] - 1):.2g}")


def accuracy():
    """force_tol (with pressure_tol = force_tol, ke_tol scaled alike) against the cost and the
    accuracy reached on the default scene, under both time-step rules (``accuracy.dt_rule``)."""
    print("dt_rule  force_tol  wall_s  steps   max_residual  max|P_stress/P_walls-1|  static")
    for rule in ("run", "stage"):
        for tol in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4):
            sc = scenes.default(accuracy={"force_tol": tol, "pressure_tol": tol, "ke_tol": 1e-8 * tol / 1e-3,
                                          "dt_rule": rule})
            t0 = time.perf_counter()
            run = maxforce.simulate(sc)
            wall = time.perf_counter() - t0
            s = run.stages
            dev = np.max(np.abs(s["pressure_stress"] / s["pressure_walls"] - 1))
            print(f"{rule:7s}  {tol:8.0e}  {wall:6.1f}  {int(s['steps'].sum()):6d}  {s['residual'].max():.2e}      "
                  f"{dev:.2e}                 {bool(s['static'].all())}")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "throughput"
    arg = int(sys.argv[2]) if len(sys.argv) > 2 and what != "default_vs" else None
    if what == "throughput":
        throughput(arg or 4000)
    elif what == "rigid":
        rigid(arg or 1000)
    elif what == "accuracy":
        accuracy()
    elif what == "effects":
        effects()
    elif what == "liggghts":
        liggghts(arg or 4000)
    elif what == "default":
        default(arg or 3)
    elif what == "compile":
        compile_cost()
    elif what == "servo":
        servo()
    elif what == "servo_seeds":
        servo_seeds(arg or 8)
    elif what == "stop_and_measure":
        stop_and_measure(arg or 8)
    elif what == "servo_seeds_rules":
        servo_seeds_rules(arg or 8)
    elif what == "dt_rule":
        dt_rule(arg or 4)
    elif what == "default_vs":
        default_vs(sys.argv[2].split(","), int(sys.argv[3]) if len(sys.argv) > 3 else 5)
    else:
        raise SystemExit(f"unknown benchmark {what!r}; choose throughput, rigid, accuracy, liggghts, effects, "
                         "default, compile, servo, servo_seeds, stop_and_measure, servo_seeds_rules, dt_rule, "
                         "default_vs")
