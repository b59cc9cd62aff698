"""Speed of the LIGGGHTS reader against numpy.loadtxt, in one process.

Builds a dump local file of ``--rows`` contacts (default 1e6) by repeating the rows of the
shared Force Chain Finder dump ``pair4000.txt`` (real LIGGGHTS output, 13 columns of
``id pos delta force``) into one snapshot, or split into ``--snapshots`` snapshots, then times

* baseline: ``numpy.loadtxt`` of the numeric rows only (a file holding just those rows), and
* ``maxforce.load("liggghts", ...)``: header parsing, column mapping, minimum imaging and the
  decomposition of the total force into fn and ft included;

in ``--rounds`` interleaved rounds (the shared machine's load moves single timings by
10-50 %), and prints the median and range over the rounds of each time and of each ratio to
the baseline of the same round (target: <= 1.5), and the ratio of the best times. Also: the same rows written with ``%.17g``
(every field through the exact fallback), the gzip-compressed file, the first call in a
fresh process (numba's disk cache loaded), and the peak traced memory of ``iter_load`` over
the multi-snapshot file.

    python benchmarks/bench_sources.py [--rows 1000000] [--snapshots 20] [--rounds 5]
"""
from __future__ import annotations

import argparse
import gzip
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

import maxforce

HERE = Path(__file__).resolve().parent
SHARED = Path(os.environ.get("MAXFORCE_SHARED", HERE.parent.parent / "shared"))
SRC = SHARED / "data" / "liggghts_forcechainfinder_compression2d" / "pair4000.txt"
KEYWORDS = "id pos delta force"


def build(tmp: Path, rows: int, snapshots: int):
    lines = SRC.read_bytes().splitlines(keepends=True)
    head, body = lines[:9], lines[9:]
    reps = -(-rows // len(body))
    block = (body * reps)[:rows]
    numeric = tmp / "numeric.txt"
    numeric.write_bytes(b"".join(block))
    one = tmp / "dump_one.txt"
    with open(one, "wb") as f:
        h = head.copy()
        h[3] = b"%d\n" % rows
        f.writelines(h)
        f.writelines(block)
    many = tmp / "dump_many.txt"
    per = rows // snapshots
    with open(many, "wb") as f:
        for s in range(snapshots):
            h = head.copy()
            h[1] = b"%d\n" % (s * 1000)
            h[3] = b"%d\n" % per
            f.writelines(h)
            f.writelines(block[s * per:(s + 1) * per])
    gz = tmp / "dump_one.txt.gz"
    with open(one, "rb") as fi, gzip.open(gz, "wb", compresslevel=1) as fo:
        shutil.copyfileobj(fi, fo)
    # the same numbers with 17 significant digits (perturbed so that they need them)
    a = np.loadtxt(numeric)
    a[:, :6] *= 1 + 1e-13
    a[:, 9:] *= 1 + 1e-13
    numeric17 = tmp / "numeric17.txt"
    np.savetxt(numeric17, a, fmt="%.17g")
    full = tmp / "dump_17.txt"
    with open(full, "wb") as f:
        h = head.copy()
        h[3] = b"%d\n" % rows
        f.writelines(h)
        with open(numeric17, "rb") as fi:
            shutil.copyfileobj(fi, f)
    return numeric, one, many, gz, numeric17, full


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def spread(xs):
    xs = np.sort(np.asarray(xs))
    return np.median(xs), xs[0], xs[-1]


def first_call(path):
    """Wall time of import + the first load in a fresh interpreter (numba cache on disk)."""
    code = ("import time; t = time.perf_counter(); import maxforce; "
            f"maxforce.load('liggghts', {str(path)!r}, keywords={KEYWORDS!r}); "
            "print(time.perf_counter() - t)")
    t_imp = ("import time; t = time.perf_counter(); import maxforce; print(time.perf_counter() - t)")
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    a = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout)
    b = float(subprocess.run([sys.executable, "-c", t_imp], capture_output=True, text=True, env=env, check=True).stdout)
    return a, b


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--snapshots", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    if not SRC.exists():
        raise SystemExit(f"needs the shared LIGGGHTS dump {SRC}")
    load = lambda p: maxforce.load("liggghts", p, keywords=KEYWORDS)
    with tempfile.TemporaryDirectory() as d:
        numeric, one, many, gz, numeric17, full = build(Path(d), a.rows, a.snapshots)
        mb = one.stat().st_size / 1e6
        load(one)                                  # compile / load the numba cache
        T = {k: [] for k in ("np", "one", "many", "gz", "np17", "full")}
        for _ in range(a.rounds):
            t, arr = timed(lambda: np.loadtxt(numeric))
            T["np"].append(t)
            t, snaps = timed(lambda: load(one))
            T["one"].append(t)
            assert arr.shape == (a.rows, 13) and len(snaps[0]) == a.rows
            del arr, snaps
            T["many"].append(timed(lambda: load(many))[0])
            T["gz"].append(timed(lambda: load(gz))[0])
            T["np17"].append(timed(lambda: np.loadtxt(numeric17))[0])
            T["full"].append(timed(lambda: load(full))[0])
        tracemalloc.start()
        n = 0
        for s in maxforce.iter_load("liggghts", many, keywords=KEYWORDS):
            n += len(s)
            del s
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        small = Path(d) / "small.txt"
        small.write_bytes(b"".join(SRC.read_bytes().splitlines(keepends=True)[:9 + 100]).replace(b"\n555\n", b"\n100\n", 1))
        t_first, t_import = first_call(small)
    base = np.array(T["np"])
    base17 = np.array(T["np17"])
    print(f"dump local, {a.rows:,} rows x 13 columns ({mb:.0f} MB); median (range) of {a.rounds} interleaved rounds")
    print("| reading | time [s] | time / numpy.loadtxt of the same round | best / best loadtxt |")
    print("|---|---|---|---|")
    for key, label, b in (("np", "numpy.loadtxt (numeric rows only)", base),
                          ("one", "maxforce.load, 1 snapshot, decomposition included", base),
                          ("many", f"the same rows in {a.snapshots} snapshots", base),
                          ("gz", "gzip-compressed (level 1)", base),
                          ("np17", "numpy.loadtxt, rows written with %.17g", base17),
                          ("full", "maxforce.load, rows written with %.17g", base17)):
        t = np.array(T[key])
        tm, tl, th = spread(t)
        rm, rl, rh = spread(t / b)
        print(f"| {label} | {tm:.3f} ({tl:.3f}-{th:.3f}) | {rm:.2f} ({rl:.2f}-{rh:.2f}) | {tl / b.min():.2f} |")
    print(f"iter_load peak traced memory ({a.snapshots} snapshots of {a.rows // a.snapshots:,}): "
          f"{peak / 1e6:.1f} MB for a {mb:.0f} MB file")
    print(f"fresh process: import maxforce {t_import:.2f} s; import + first load of a 100-row dump "
          f"{t_first:.2f} s (numba cache loaded from disk)")
    return float(np.median(np.array(T["one"]) / base))


if __name__ == "__main__":
    main()
