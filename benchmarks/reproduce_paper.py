"""The source paper's simulation reproduced: every claim of maxforce.paper beside the paper's.

    python benchmarks/reproduce_paper.py                 # reduced: N = 500, 3 legs (~20 s on 2 shared cores)
    python benchmarks/reproduce_paper.py --full          # N = 4000, 10 legs (~25-30 min on 2 shared cores)
    python benchmarks/reproduce_paper.py --n 1000 --legs 4 --workers 2 --checkpoints ckpt/ --json out.json

Each leg is one independent packing of ``maxforce.scenes.paper()`` compressed through
20, 35.4 to 83.5 (the loading path) and decompressed through 35.4, 20, 5, 1, 0.27 (the
paper's decompression leg), run through ``maxforce.simulate_ensemble`` on ``--workers``
local processes (or ``--scheduler ADDRESS``: a dask.distributed cluster). With
``--checkpoints DIR`` every leg writes a checkpoint after each stage and an interrupted
run resumes. Prints the multipliers beside the paper's table for both paths, then every
claim (maxforce.paper.evaluate), the wall time and the machine; ``--json FILE`` writes every
number (``Reproduction.to_dict()``), ``--report DIR`` a report through ``maxforce.report``,
``--figure PNG`` the figure of docs/science.md (N_s(P) with its band and both fitted laws, the
coulomb-gap density near 0 measured and predicted, the normal multipliers on both paths beside
the paper's, the pile-up against P). ``--from-json FILE --figure PNG`` redraws the figure from
a saved ``--json`` without running anything:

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
    a = ap.parse_args(argv)
    if a.from_json:
        if not a.figure:
            print("--from-json needs --figure PNG", file=sys.stderr)
            return 2
        with open(a.from_json) as f:
            print(f"figure: {figure(json.load(f), a.figure)}")
        return 0
    n = a.n or (4000 if a.full else 500)
    legs = a.legs or (10 if a.full else 3)
    scene = paper.protocol_scene(n=n)
    client = None
    if a.scheduler:
        from distributed import Client
        client = Client(a.scheduler)
        executor = client
    else:
        workers = a.workers or max(1, min(legs, os.cpu_count() or 1))
        executor = cf.ProcessPoolExecutor(max_workers=workers)
    try:
        rep = paper.reproduce(scene, legs, executor=executor, checkpoint_dir=a.checkpoints,
                              progress=a.progress)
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
