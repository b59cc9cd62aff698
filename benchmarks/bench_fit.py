"""``maxforce fit`` speed, map-reduce scaling, and the demo's ensemble size.

    python benchmarks/bench_fit.py speed [--rows 1000000] [--rounds 5] [--baseline REV]
        a --rows LIGGGHTS dump local (the shared Force Chain Finder rows of pair4000.txt
        repeated): reading it alone (maxforce.load) against ``maxforce fit`` on it (read,
        marginal MLE, report with figures), median of interleaved rounds; target ratio <= 3.
        With --baseline, every round also runs ``maxforce fit`` with the report's figure
        module (maxforce/reporting/_figures.py) of git revision REV swapped in, in the same
        process, so before and after see the same load.
    python benchmarks/bench_fit.py cli [--rows 1000000] [--rounds 5]
        the same as commands, each a new Python process (its imports inside the time):
        ``python -c "import maxforce; maxforce.load(...)"`` against ``maxforce fit``.
    python benchmarks/bench_fit.py scaling [--files 16] [--rows 100000]
        map-reduce of --files dumps on a dask LocalCluster of 1 and of 2 worker processes:
        contacts per second (the cluster's start-up not counted).
    python benchmarks/bench_fit.py demo-size [--runs 1 4 16]
        the default scene simulated as ensembles of --runs packings: the standard error of
        la_n and lb_n of the pooled fit at the highest and lowest pressure (how the demo's
        ensemble size was chosen).

Every run prints the machine it ran on.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import maxforce

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("MAXFORCE_SHARED", HERE.parent.parent / "shared"))
SRC = SHARED / "data" / "liggghts_forcechainfinder_compression2d" / "pair4000.txt"
OPTS = {"keywords": "id pos delta force"}


def machine():
    return (f"{platform.node()}: {platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}")


def build(path: Path, rows: int, step: int = 0):
    lines = SRC.read_bytes().splitlines(keepends=True)
    head, body = lines[:9], lines[9:]
    block = (body * -(-rows // len(body)))[:rows]
    head[1] = b"%d\n" % step
    head[3] = b"%d\n" % rows
    with open(path, "wb") as f:
        f.writelines(head)
        f.writelines(block)
    return path


def figures_at(rev):
    """maxforce/reporting/_figures.py as it was at git revision ``rev``, as a module."""
    src = subprocess.run(["git", "show", f"{rev}:maxforce/reporting/_figures.py"], cwd=HERE,
                         check=True, capture_output=True, text=True).stdout
    spec = importlib.util.spec_from_loader("maxforce.reporting._figures_baseline", loader=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "maxforce.reporting"
    exec(compile(src, f"{rev}:maxforce/reporting/_figures.py", "exec"), mod.__dict__)
    return mod


def speed(a):
    import matplotlib

    import maxforce.reporting as rep
    from maxforce.cli import fit_files

    rc = matplotlib.rcParams.copy()   # each figure module sets its own on top of these
    variants = {"after": rep.figs}
    if a.baseline:
        variants = {"before": figures_at(a.baseline), **variants}
    with tempfile.TemporaryDirectory() as tmp:
        dump = build(Path(tmp) / "dump.txt", a.rows)
        maxforce.load("liggghts", dump, **OPTS, mu=0.5)  # compile and cache first

        def fit(name, out):
            matplotlib.rcParams.update(rc)
            rep.figs = variants[name]
            try:
                t0 = time.perf_counter()
                res, _ = fit_files([str(dump)], options=OPTS, mu=0.5, out=out, progress=False,
                                   quiet=True)
                t1 = time.perf_counter()
                maxforce.report(res, Path(str(out) + "-again"))
                return t1 - t0, time.perf_counter() - t1
            finally:
                rep.figs = variants["after"]

        for name in variants:   # warm up: imports, font cache
            fit(name, Path(tmp) / f"warm-{name}")
        reads, fits, reps = [], {v: [] for v in variants}, {v: [] for v in variants}
        for k in range(a.rounds):
            t0 = time.perf_counter()
            maxforce.load("liggghts", dump, **OPTS, mu=0.5)
            reads.append(time.perf_counter() - t0)
            for name in (variants if k % 2 == 0 else list(variants)[::-1]):
                f, p = fit(name, Path(tmp) / f"{name}{k}")
                fits[name].append(f)
                reps[name].append(p)
        print(machine())
        r = statistics.median(reads)
        print(f"{a.rows} rows, {a.rounds} interleaved rounds: read {r:.2f} s (median; "
              f"{min(reads):.2f}-{max(reads):.2f})")
        for name in variants:
            f, p = statistics.median(fits[name]), statistics.median(reps[name])
            ratios = [y / x for x, y in zip(reads, fits[name])]
            label = f"{name} ({a.baseline})" if name == "before" else name
            print(f"  {label}: maxforce fit {f:.2f} s (report alone {p:.2f} s); fit / read = "
                  f"{statistics.median(ratios):.2f} median (per round "
                  f"{', '.join(f'{x:.2f}' for x in ratios)})")


def cli(a):
    exe = Path(sys.executable)
    with tempfile.TemporaryDirectory() as tmp:
        dump = build(Path(tmp) / "dump.txt", a.rows)
        read = [str(exe), "-c", "import maxforce; maxforce.load('liggghts', "
                f"{str(dump)!r}, keywords={OPTS['keywords']!r}, mu=0.5)"]
        imp = [str(exe), "-c", "import maxforce"]
        fit = [str(exe.parent / "maxforce"), "fit", str(dump), "--mu", "0.5", "--option",
               f"keywords={OPTS['keywords']}"]
        times = {"import maxforce": [], "read": [], "maxforce fit": []}

        def run(name, cmd):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, cwd=tmp)
            times[name].append(time.perf_counter() - t0)

        run("read", read)   # numba's cache and the font cache written
        run("maxforce fit", fit + ["--out", str(Path(tmp) / "warm")])
        times = {k: [] for k in times}
        for k in range(a.rounds):
            run("import maxforce", imp)
            run("read", read)
            run("maxforce fit", fit + ["--out", str(Path(tmp) / f"r{k}")])
        print(machine())
        med = {k: statistics.median(v) for k, v in times.items()}
        ratios = [f / r for r, f in zip(times["read"], times["maxforce fit"])]
        print(f"{a.rows} rows, new process each, {a.rounds} interleaved rounds (median): "
              f"python -c 'import maxforce' {med['import maxforce']:.2f} s, read "
              f"{med['read']:.2f} s, maxforce fit {med['maxforce fit']:.2f} s; fit / read = "
              f"{statistics.median(ratios):.2f} (per round {', '.join(f'{x:.2f}' for x in ratios)})")


def scaling(a):
    from distributed import Client, LocalCluster

    from maxforce.mapreduce import map_reduce, merge_all

    with tempfile.TemporaryDirectory() as tmp:
        files = [str(build(Path(tmp) / f"dump{k}.txt", a.rows, k)) for k in range(a.files)]
        total = a.files * a.rows
        print(machine())
        out = {}
        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=":0") as cl, Client(cl) as client:
                map_reduce("liggghts", files[:workers], options=OPTS, client=client)  # warm up
                t0 = time.perf_counter()
                summ = map_reduce("liggghts", files, options=OPTS, client=client)
                dt = time.perf_counter() - t0
            out[workers] = merge_all(summ)[0]
            print(f"{workers} worker(s): {total} contacts in {dt:.2f} s = {total / dt:,.0f} "
                  "contacts/s")
        same = out[1].mean == out[2].mean and out[1].m2 == out[2].m2
        print(f"merged statistics identical for 1 and 2 workers: {same}")


def demo_size(a):
    from maxforce import scenes
    from maxforce.cli import scene_demo

    print(machine())
    for runs in a.runs:
        t0 = time.perf_counter()
        ens, table = scene_demo(scenes.default(), out=None, quiet=True, runs=runs)
        dt = time.perf_counter() - t0
        cells = []
        for r in (table[0], table[-1]):
            f = r["normal"]
            cells.append(f"P={r['pressure']:.3g}: la_n {f.la:.3f} ± {f.stderr[0]:.3f}, "
                         f"lb_n {f.lb:.3f} ± {f.stderr[1]:.3f}" if not isinstance(f, Exception)
                         else f"P={r['pressure']:.3g}: ({f.reason})")
        print(f"{runs:3d} packing(s), {dt:6.1f} s: " + "; ".join(cells))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="mode", required=True)
    s = sub.add_parser("speed")
    s.add_argument("--rows", type=int, default=1_000_000)
    s.add_argument("--rounds", type=int, default=5)
    s.add_argument("--baseline", metavar="REV",
                   help="also time the report's figures of git revision REV (e.g. bf00e49)")
    s.set_defaults(func=speed)
    m = sub.add_parser("cli")
    m.add_argument("--rows", type=int, default=1_000_000)
    m.add_argument("--rounds", type=int, default=5)
    m.set_defaults(func=cli)
    c = sub.add_parser("scaling")
    c.add_argument("--files", type=int, default=16)
    c.add_argument("--rows", type=int, default=100_000)
    c.set_defaults(func=scaling)
    d = sub.add_parser("demo-size")
    d.add_argument("--runs", type=int, nargs="+", default=[1, 4, 16])
    d.set_defaults(func=demo_size)
    a = ap.parse_args(argv)
    if not SRC.is_file() and a.mode != "demo-size":
        sys.exit(f"needs the shared dump {SRC} (set MAXFORCE_SHARED)")
    a.func(a)


if __name__ == "__main__":
    main()
