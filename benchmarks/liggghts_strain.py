"""The strain protocol in the driver and in LIGGGHTS 3.8, side by side: the table of docs/driver.md.

    python benchmarks/liggghts_strain.py [N] [SEEDS] [RELAX]    # default N = 200, 2 seeds, 4000

Per seed the driver runs the LIGGGHTS-equivalent scene (``tests/test_driver_strain.py``'s
``LIG_STRAIN``: compress to P = 50, decompress to 20, ``protocol.drive = "strain"``,
``strain_step = 2e-3``); LIGGGHTS then replays it from the same loose packing: one move to the
height the driver's preparation reached, then the driver's displacements, each relaxed RELAX
steps (``write_deck(heights=..., strain_step=...)``), dumping the contacts at each stage's
crossing height. Per stage it prints, driver / LIGGGHTS (mean over seeds): particle contacts per
disk ``Z``, the Love-Weber pressure of the particle contacts alone (LIGGGHTS' pair dump has no
wall contacts), ``var(xn)``, the Coulomb-limit fraction, and the KS distance of ``xn`` between
the codes (same seed) beside LIGGGHTS' seed-to-seed KS; then the wall and CPU times.
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

import maxforce
from maxforce.ensemble import ensemble_seeds

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_driver_strain import LIG_STRAIN  # noqa: E402


def _stats(c, n, mu):
    o = c.select(walls=False)
    keep = o.fn > 0
    fn, ft = o.fn[keep], o.ft[keep]
    lw = float(np.einsum("ca,ca->", o.branch[keep, :2], o.force[keep, :2])) / 2
    return {"xn": fn / fn.mean(), "z": 2 * fn.size / n, "lw_sum": lw, "var": float(np.var(fn / fn.mean())),
            "limit": float(np.mean(ft >= 0.999 * mu * fn))}


def main(argv):
    n = int(argv[1]) if len(argv) > 1 else 200
    k = int(argv[2]) if len(argv) > 2 else 2
    relax = int(argv[3]) if len(argv) > 3 else 4000
    exe = "liggghts"
    base = LIG_STRAIN.replace(packing={"n": n})
    mu = base.physics.mu
    t0, load0 = time.time(), os.getloadavg()[0]
    rows, cpu_d, wall_l = [], [], []
    for seed in ensemble_seeds(base, k):
        sc = base.with_seed(seed)
        c0 = time.process_time()
        run = maxforce.simulate(sc)
        cpu_d.append(time.process_time() - c0)
        hs = [float(run.stages["prepare_height"][0]), *map(float, run.stages["height"])]
        with tempfile.TemporaryDirectory() as d:
            p = sc.to_liggghts(d, heights=hs, steps=relax, strain_step=sc.protocol.strain_step, speed=1.0)
            w0 = time.time()
            subprocess.run([exe, "-in", p.name], cwd=d, check=True, capture_output=True)
            wall_l.append(time.time() - w0)
            lig = [maxforce.load("liggghts", Path(d) / f"pair_{j}.txt", input_script=p)[-1] for j in range(1, len(hs))]
        area = [s.volume for s in run.snapshots]
        rows.append([(dict(_stats(a, n, mu), p=_stats(a, n, mu)["lw_sum"] / A),
                      dict(_stats(b, n, mu), p=_stats(b, n, mu)["lw_sum"] / A), int(run.stages["strain_steps"][j]))
                     for j, (a, b, A) in enumerate(zip(run.snapshots, lig, area))])
    print(f"N = {n}, {k} seeds, {relax} relaxation steps per displacement in LIGGGHTS; {platform.machine()} "
          f"{os.cpu_count()} cores, load {load0:.1f} -> {os.getloadavg()[0]:.1f}, {time.time() - t0:.0f} s; "
          f"driver CPU s {[round(c, 1) for c in cpu_d]}, LIGGGHTS wall s {[round(w) for w in wall_l]}")
    print("stage | displacements | Z | P (particle contacts) | var(xn) | Coulomb limit | KS xn driver-LIGGGHTS | KS LIGGGHTS seeds")
    for j, (phase, target) in enumerate(base.stages()):
        st = [r[j] for r in rows]
        ks = [ks_2samp(a["xn"], b["xn"]).statistic for a, b, _ in st]
        ks_l = ks_2samp(st[0][1]["xn"], st[1][1]["xn"]).statistic if len(st) > 1 else float("nan")
        m = lambda q, i: np.mean([s[i][q] for s in st])
        print(f"{phase} {target:g} | {[s[2] for s in st]} | {m('z', 0):.2f} / {m('z', 1):.2f} | "
              f"{m('p', 0):.3g} / {m('p', 1):.3g} | {m('var', 0):.3f} / {m('var', 1):.3f} | "
              f"{m('limit', 0):.3f} / {m('limit', 1):.3f} | {np.median(ks):.3f} ({min(ks):.3f}-{max(ks):.3f}) | {ks_l:.3f}")


if __name__ == "__main__":
    main(sys.argv)
