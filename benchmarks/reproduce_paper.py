"""The source paper's simulation reproduced: every claim of maxforce.paper beside the paper's.

    python benchmarks/reproduce_paper.py                 # reduced: N = 500, 3 legs, fine unloading steps
    python benchmarks/reproduce_paper.py --full          # N = 4000, 10 legs, the same stages
    python benchmarks/reproduce_paper.py --full --paper-stages   # the paper's stages only (the 2026-12-15 run: 20 min)
    python benchmarks/reproduce_paper.py --n 1000 --legs 4 --workers 2 --checkpoints ckpt/ --json out.json
    python benchmarks/reproduce_paper.py --sizes 250,500,1000 --legs 3   # N_s/N against N
    python benchmarks/reproduce_paper.py --judge docs/figures/paper_full.json   # rejudge a saved run
    python benchmarks/reproduce_paper.py --slip-legs 3   # N_s from a loaded P_max, as the paper counts it

Each leg is one independent packing of ``maxforce.scenes.paper()`` compressed through the
loading stages to 83.5 (the loading path) and decompressed through the unloading stages (the
paper's decompression leg), run through ``maxforce.simulate_ensemble`` on ``--workers``
local processes (or ``--scheduler ADDRESS``: a dask.distributed cluster). ``--paper-stages``
runs the paper's stages (``maxforce.paper.numbers``: loading 20, 35.4; unloading 35.4, 20, 5,
1, 0.27); by default (reduced and ``--full``) the run adds what the fixed criteria need
(``maxforce.paper.registry``):
a loading state at 5 up to N = 1000 (pressure told apart from history; at N = 4000 it is not
static from the gas in 400,000 steps) and 10 unloading stages below ``P_max = 35.4``
(:data:`REDUCED_UNLOADING`; N_s needs 8). With ``--checkpoints DIR``
every leg writes a checkpoint after each stage and an interrupted run resumes. Prints the
multipliers beside the paper's table for both paths, then every claim
(maxforce.paper.evaluate), the wall time and the machine; ``--json FILE`` writes every
number (``Reproduction.to_dict()`` and the verdicts), ``--report DIR`` a report through
``maxforce.report``, ``--figure PNG`` the figure of docs/science.md. ``--from-json FILE
--figure PNG`` redraws the figure from a saved ``--json`` without running anything;
``--judge FILE`` judges a saved ``--json`` by today's criteria (a claim whose numbers the
file lacks says so):

    python benchmarks/reproduce_paper.py --from-json docs/figures/paper_full.json --figure docs/figures/paper_full.png
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import platform
import sys
import time

import maxforce
from maxforce import paper
from maxforce.reporting import reproduction_figure


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


#: The reduced run's loading stages below the top: 5 is reached by loading (at N = 500), so a
#: low-pressure state has both histories.
REDUCED_LOADING = (5.0, 20.0, 35.4)
#: The reduced run's unloading stages: the paper's (35.4, 20, 5, 1, 0.27) and more between,
#: 10 below P_max = 35.4 (the N_s criterion needs 8).
REDUCED_UNLOADING = (35.4, 25.0, 20.0, 12.0, 8.0, 5.0, 3.0, 1.8, 1.0, 0.55, 0.27)


def judge(path: str) -> int:
    """Print every verdict of a saved ``--json`` by today's criteria."""
    with open(path) as f:
        d = json.load(f)
    print(f"{path}: N = {d['n']}, {d['legs']} legs ({d.get('date', 'undated')}); judged by today's criteria")
    for v in paper.verdicts(d):
        print(f"  [{ {True: 'holds', False: 'fails', None: 'n/a'}[v.holds]:>5}] {v.claim}: {v.measured}")
    return 0


def sizes(ns, legs, executor, paper_stages) -> list:
    """``N_s(P_min)/N`` (mean ± s.e. over legs) for each ``N`` in ``ns``: the slips per disk
    against the system size (the paper's ``N_s(N, P_max, P)`` at one ``P``)."""
    out = []
    for n in ns:
        rep = paper.reproduce(_scene(n, paper_stages), legs, executor=executor)
        sl = rep.slips
        out.append({"n": n, "legs": legs, "p_min": float(sl.pressure[-1]), "ns_per_disk": float(sl.mean[-1] / n),
                    "se": float(sl.se[-1] / n), "p_max": float(sl.pressure[0]), "wall_time": rep.wall_time})
        print(f"N = {n}: N_s({sl.pressure[-1]:.3g})/N = {sl.mean[-1] / n:.4g} ± {sl.se[-1] / n:.2g} over {legs} legs "
              f"({rep.wall_time:.0f} s wall)", flush=True)
    return out


#: The loading state at 5 is reached from the gas in 50,000-58,000 steps at N = 500; at N = 4000
#: it was not static after 400,000 (docs/science.md), so above this N the loading path starts at 20.
LOW_LOADING_MAX_N = 1000


def _scene(n, paper_stages):
    if paper_stages:
        return paper.protocol_scene(n=n)
    loading = REDUCED_LOADING if n <= LOW_LOADING_MAX_N else paper.LOADING
    return paper.protocol_scene(n=n, loading=loading, unloading=REDUCED_UNLOADING)


def figure(d: dict, path: str) -> str:
    """The reproduction's figure (``maxforce.reporting.reproduction_figure``) as a PNG."""
    import matplotlib.pyplot as plt

    fig = reproduction_figure(d)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--full", action="store_true", help="the paper's scale: N = 4000, 10 legs")
    ap.add_argument("--n", type=int, default=None, help="disks per packing (default 500, --full 4000)")
    ap.add_argument("--legs", type=int, default=None, help="independent legs (default 3, --full 10)")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: one per core)")
    ap.add_argument("--scheduler", default=None, help="a dask.distributed scheduler address")
    ap.add_argument("--checkpoints", default=None, help="directory for per-leg checkpoints (resume)")
    ap.add_argument("--json", default=None, help="also write every number to this JSON file")
    ap.add_argument("--progress", action="store_true", help="a progress bar over finished legs")
    ap.add_argument("--report", default=None, help="write a report directory with maxforce.report")
    ap.add_argument("--figure", default=None, help="write the figure of docs/science.md (PNG)")
    ap.add_argument("--from-json", default=None, help="redraw --figure from a saved --json; run nothing")
    ap.add_argument("--judge", default=None, help="judge a saved --json by today's criteria; run nothing")
    ap.add_argument("--sizes", default=None, help="comma-separated N: N_s/N against N (--legs each)")
    ap.add_argument("--paper-stages", action="store_true",
                    help="the paper's stages only (loading 20, 35.4; unloading 35.4, 20, 5, 1, 0.27) instead of "
                         "the finer ones the criteria need")
    ap.add_argument("--slip-legs", type=int, default=None, metavar="K",
                    help="count N_s as the paper does, on K further legs decompressed from a *loaded* P_max "
                         "(maxforce.paper.slip_leg_scene); default: on the unloading path from 83.5")
    a = ap.parse_args(argv)
    if a.judge:
        return judge(a.judge)
    if a.from_json:
        if not a.figure:
            print("--from-json needs --figure PNG", file=sys.stderr)
            return 2
        with open(a.from_json) as f:
            print(f"figure: {figure(json.load(f), a.figure)}")
        return 0
    n = a.n or (4000 if a.full else 500)
    legs = a.legs or (10 if a.full else 3)
    scene = _scene(n, a.paper_stages)
    client = None
    if a.scheduler:
        from distributed import Client
        client = Client(a.scheduler)
        executor = client
    else:
        workers = a.workers or max(1, min(legs, os.cpu_count() or 1))
        executor = cf.ProcessPoolExecutor(max_workers=workers)
    try:
        if a.sizes:
            table = sizes([int(x) for x in a.sizes.split(",")], legs, executor, a.paper_stages)
            if a.json:
                with open(a.json, "w") as f:
                    json.dump({"machine": machine(), "date": time.strftime("%Y-%m-%d"), "sizes": table}, f, indent=1)
            return 0
        if a.slip_legs is not None and a.slip_legs < 2:
            ap.error(f"--slip-legs needs at least 2 legs (a mean and its s.e.); got {a.slip_legs}")
        rep = paper.reproduce(scene, legs, executor=executor, checkpoint_dir=a.checkpoints,
                              progress=a.progress, slip_scene=True if a.slip_legs else None,
                              slip_legs=a.slip_legs)
    finally:
        if client is not None:
            client.close()
        else:
            executor.shutdown()
    print(rep)
    print(f"\nmachine: {machine()}; {legs} legs of N = {n} in {rep.wall_time:.1f} s wall "
          f"({rep.wall_time / legs:.1f} s per leg; {time.strftime('%Y-%m-%d')})")
    # the numbers first: a failure further on must not lose a long run (its checkpoints
    # would make a rerun cheap, but its wall time would then be the resume's)
    out = rep.to_dict()
    out["machine"] = machine()
    out["date"] = time.strftime("%Y-%m-%d")
    out["verdicts"] = [v.to_dict() for v in rep.verdicts()]
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    if a.figure:
        print(f"figure: {figure(out, a.figure)}")
    if a.report:
        path = maxforce.report(rep, a.report, title=f"The paper's protocol, N = {n}, {legs} legs")
        print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
