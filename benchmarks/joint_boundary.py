"""The tables of docs/joint.md, "Moments the family cannot attain".

    python benchmarks/joint_boundary.py            # one packing, a 16-packing ensemble, DEM data

Fits the Coulomb-masked joint to the static states of the default scene (one packing, then
16 independent packings pooled per pressure) and to the shared 2D DEM snapshots, and prints
where the likelihood maximum lies (interior or the face of the domain), the moments the
model reaches against the data's, and the mismatch in standard errors of the sample moment.
"""
from __future__ import annotations

import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import maxforce as mf
from maxforce._jointsolve import face_text

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


def _face(lam, s):
    t = face_text(lam, s)
    if t.startswith("all quadratic"):
        return "B = 0 on the whole wedge"
    if "xn axis" in t:
        return "B = 0 on the xn axis (lnn = 0)"
    if "Coulomb edge" in t:
        return "B = 0 on the Coulomb edge"
    if "both edges" in t:
        return "B = 0 at both edges"
    return "tangent at " + t.split("xt/xn = ")[1].split(",")[0]


def _row(P, fn, ft, mu):
    pos = fn > 0                                  # the joint's support is fn > 0
    fn, ft = fn[pos], ft[pos]
    t = time.perf_counter()
    F = mf.fit_joint(fn, ft, mu, on_violation="clip", boundary="allow")
    dt = time.perf_counter() - t
    xn, xt = fn / fn.mean(), ft / ft.mean()
    data = np.array(F.stats.means)[[1, 3, 4]]
    se = np.array([np.std(xn**2), np.std(xt**2), np.std(xn * xt)]) / np.sqrt(fn.size)
    q = F.multipliers
    mult = f"{q['lnn']:.3f}, {q['ltt']:.3f}, {q['lc']:.3f}"
    if F.on_boundary:
        model = F.reached[[1, 3, 4]]
        where = "boundary: " + _face(F.natural, F.stats.slope)
        z = ", ".join(f"{v:.1f}" for v in (data - model) / se)
        mod = ", ".join(f"{v:.3f}" for v in model)
    else:
        where, z, mod = "interior", "0", "= data"
    d = ", ".join(f"{v:.3f}" for v in data)
    return (f"| {P if isinstance(P, str) else f'{P:.3g}'} | {fn.size} | {d} | {where} | {mod} | {mult} | {z} | "
            f"{dt * 1e3:.0f} ms |")


HEAD = ("| P | contacts | data <xn^2>, <xt^2>, <xn xt> | maximum | model moments | "
        "lnn, ltt, lc | (data - model) / s.e. | fit time |\n|---|---|---|---|---|---|---|---|")



def main():
    warnings.simplefilter("ignore", mf.BoundaryFitWarning)
    scene = mf.scenes.default()
    run = mf.simulate(scene)
    mf.fit_joint(np.array([1.0, 2.0, 3.0] * 10), np.array([0.05, 0.1, 0.2] * 10), 0.1)  # warm-up
    print("one packing of the default scene\n" + HEAD)
    for c in run.snapshots:
        c = c.drop_walls()
        print(_row(c.pressure, c.fn, c.ft, c.mu))
    n = 16
    t = time.perf_counter()
    with ProcessPoolExecutor(2) as ex:
        runs = list(mf.simulate_ensemble(scene, n, ex))
    print(f"\n{n} packings pooled per pressure ({time.perf_counter() - t:.0f} s to simulate)\n"
          + HEAD)
    for k in range(len(runs[0].snapshots)):
        snaps = [r.snapshots[k].drop_walls() for r in runs]
        print(_row(snaps[0].pressure, np.concatenate([c.fn for c in snaps]),
                   np.concatenate([c.ft for c in snaps]), snaps[0].mu))
    d = SHARED / "rigidlibrary_sim_frictional_disks_2d"
    if not d.is_dir():
        print(f"\n(no {d}: DEM table skipped)")
        return 0
    print("\nshared 2D DEM snapshots (1024 disks, mu = 0.1); first column: the file\n"
          + "\n".join(line + end for line, end in
                      zip(HEAD.replace("| P |", "| snapshot |").split("\n"),
                          (" sliding |", "---|"))))
    for p in sorted(d.glob("Contact*.dat")):
        (c,) = mf.load("table", p, names="I J nx ny fullmobi fn fts fte".split(), fn="fn",
                       ft="fts", sliding="fullmobi", mu=0.1)
        print(_row(p.stem, c.fn, c.ft, 0.1) + f" {np.mean(c.sliding[c.fn > 0]):.1%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
