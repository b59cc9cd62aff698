"""Speed of the LIGGGHTS reader against numpy.loadtxt, in one process.

Builds a dump local file of ``--rows`` contacts (default 1e6) by repeating the rows of the
shared Force Chain Finder dump ``pair4000.txt`` (real LIGGGHTS output, 13 columns of
``id pos delta force``) into one snapshot, or split into ``--snapshots`` snapshots, then times

* baseline: ``numpy.loadtxt`` of the numeric rows only (a file holding just those rows), and
* ``maxforce.load("liggghts", ...)``: header parsing, column mapping, minimum imaging and the
  decomposition of the total force into fn and ft included;

best of ``--repeat`` runs each, and prints the ratio (target: <= 1.5). It also reports the
peak traced memory of ``iter_load`` over the multi-snapshot file, and the gzip time.

    python benchmarks/bench_sources.py [--rows 1000000] [--snapshots 20] [--repeat 3]
"""
from __future__ import annotations

import argparse
import gzip
import os
import shutil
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
    return numeric, one, many, gz


def best(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--snapshots", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    if not SRC.exists():
        raise SystemExit(f"needs the shared LIGGGHTS dump {SRC}")
    with tempfile.TemporaryDirectory() as d:
        numeric, one, many, gz = build(Path(d), a.rows, a.snapshots)
        mb = one.stat().st_size / 1e6
        t_np, arr = best(lambda: np.loadtxt(numeric), a.repeat)
        t_mf, snaps = best(lambda: maxforce.load("liggghts", one, keywords=KEYWORDS), a.repeat)
        assert arr.shape == (a.rows, 13) and len(snaps[0]) == a.rows
        t_many, many_snaps = best(lambda: maxforce.load("liggghts", many, keywords=KEYWORDS), a.repeat)
        t_gz, _ = best(lambda: maxforce.load("liggghts", gz, keywords=KEYWORDS), 1)
        tracemalloc.start()
        n = 0
        for s in maxforce.iter_load("liggghts", many, keywords=KEYWORDS):
            n += len(s)
            del s
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    print(f"dump local, {a.rows:,} rows x 13 columns ({mb:.0f} MB), best of {a.repeat}")
    print(f"  numpy.loadtxt (numeric rows only)        {t_np:7.3f} s")
    print(f"  maxforce.load('liggghts'), 1 snapshot    {t_mf:7.3f} s   ratio {t_mf / t_np:.2f}  (target <= 1.5)")
    print(f"  maxforce.load('liggghts'), {a.snapshots} snapshots  {t_many:7.3f} s   ratio {t_many / t_np:.2f}")
    print(f"  maxforce.load('liggghts'), .gz           {t_gz:7.3f} s   ratio {t_gz / t_np:.2f}")
    print(f"  iter_load peak traced memory ({a.snapshots} snapshots of {a.rows // a.snapshots:,}): "
          f"{peak / 1e6:.1f} MB for a {mb:.0f} MB file")
    return t_mf / t_np


if __name__ == "__main__":
    main()
