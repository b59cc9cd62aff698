"""The driver against LIGGGHTS 3.8 through loading *and* unloading: the table and figure of docs/driver.md.

    python benchmarks/liggghts_unloading.py [N] [SEEDS]      # default N = 300, 4 seeds

Both codes start from the same loose packing per seed. The driver runs the LIGGGHTS-equivalent
scene (:func:`equivalent_scene`: constant restitution 0.5, Coulomb test on the spring force,
sphere inertia, global damping on translation only, frictionless walls, ``slip_reset = 1``,
``kt = 1.2 kn``) through the stages of :data:`STAGES` under its servo; LIGGGHTS moves its top wall
to the height the driver reached at each stage (strain control: 8 moves, each over half the
remaining distance), relaxes there and dumps the contacts, so the codes are compared stage by
stage at equal packing fraction. The driver also runs LIGGGHTS' strain protocol itself
(``drive_like_deck``): "driver (strain)" compares the codes under one protocol, "driver (servo)"
compares the driver's servo with LIGGGHTS' strain control.

Per stage it prints, for each quantity, the driver-vs-LIGGGHTS value (median over seeds) beside
the LIGGGHTS seed-to-seed scatter (range over seed pairs or seeds): KS distance of
``xn = Fn/<Fn>`` and of ``xt = Ft/<Fn>`` (particle contacts), ``var(xn)``, the fraction of
contacts at the Coulomb limit (``Ft >= 0.999 mu Fn``), the coordination number (contacts per
disk, walls excluded) and the packing fraction; then writes ``docs/figures/driver_liggghts.png``.
The machine and the load are printed with the table.
"""
from __future__ import annotations

import itertools
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

import maxforce
from maxforce import scenes

#: loading then unloading (target pressures of the driver's stages)
STAGES = {"compress": [50.0, 100.0], "decompress": [50.0, 20.0]}
MU = 0.1
LIMIT = 0.999


def equivalent_scene(n=300, seed=0, stages=STAGES):
    """The hertz-mindlin scene LIGGGHTS' ``hertz`` + ``tangential history`` model reproduces
    (one time step for the run, P_max's, as the deck gives LIGGGHTS)."""
    return scenes.default(
        seed=seed, packing={"n": n},
        physics={"mu": MU, "wall_mu": 0.0, "kt": 1.2 * 2e5, "slip_reset": 1.0, "damping_model": "restitution",
                 "restitution": 0.5, "coulomb": "spring", "inertia": "sphere", "rotational_damping": False},
        protocol={"compress": stages["compress"], "decompress": stages["decompress"], "servo_crossings": 30.0},
        measure=["forces", "stress", "walls", "slips"], accuracy={"dt_rule": "run"})


def _stats(fn, ft, n_disks, phi):
    xn = fn / fn.mean()
    return {"xn": xn, "xt": ft / fn.mean(), "var": float(np.var(xn)), "limit": float(np.mean(ft >= LIMIT * MU * fn)),
            "z": 2.0 * fn.size / n_disks, "phi": phi}


def driver_stages(scene):
    run = maxforce.simulate(scene)
    out = []
    for snap in run.snapshots:
        o = snap.select(walls=False)
        keep = o.fn > 0
        out.append(_stats(o.fn[keep], o.ft[keep], scene.packing.n, snap.meta["phi"]))
    return run, out


def liggghts_stages(scene, heights, workdir, exe, steps=30000, segments=8):
    from maxforce_sources.driver.packing import initial_packing
    _x, r, (width, _h) = initial_packing(scene, scene.seed)
    p = scene.to_liggghts(workdir, heights=heights, steps=steps, segments=segments)
    subprocess.run([exe, "-in", p.name], cwd=workdir, check=True, capture_output=True, timeout=3600)
    out = []
    for k, h in enumerate(heights):
        pp = maxforce.load("liggghts", Path(workdir) / f"pair_{k}.txt", input_script=p)[-1]
        keep = pp.fn > 0
        out.append(_stats(pp.fn[keep], pp.ft[keep], r.size, float(np.sum(np.pi * r ** 2)) / (width * h)))
    return out


def strain_stages(scene, heights, steps=30000, segments=8):
    from maxforce_sources.driver.liggghts_deck import drive_like_deck
    out = []
    for snap in drive_like_deck(scene, heights, steps=steps, segments=segments):
        o = snap.select(walls=False)
        keep = o.fn > 0
        out.append(_stats(o.fn[keep], o.ft[keep], scene.packing.n, snap.meta["phi"]))
    return out


def compare(n=300, seeds=(0, 1, 2, 3), steps=30000, stages=STAGES):
    """Per seed: the driver's (servo, strain) and LIGGGHTS' per-stage statistics;
    returns (labels, servo, strain, lig)."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise SystemExit("liggghts not installed (apt-get install liggghts)")
    drv, strain, lig = [], [], []
    for seed in seeds:
        sc = equivalent_scene(n, seed, stages)
        run, d = driver_stages(sc)
        from maxforce_sources.driver.packing import initial_packing
        _x, _r, (width, _h) = initial_packing(sc, seed)
        heights = [s.volume / width for s in run.snapshots]
        with tempfile.TemporaryDirectory() as tmp:
            lg = liggghts_stages(sc, heights, tmp, exe, steps)
        drv.append(d)
        strain.append(strain_stages(sc, heights, steps))
        lig.append(lg)
    labels = [f"{ph} {p:g}" for ph, p in equivalent_scene(n, 0, stages).stages()]
    return labels, drv, strain, lig


def table(labels, drv, lig):
    """Rows per stage: driver-vs-LIGGGHTS (median over seeds) and LIGGGHTS' seed scatter."""
    seeds = range(len(drv))
    pairs = list(itertools.combinations(seeds, 2))
    rows = []
    for k, lab in enumerate(labels):
        row = {"stage": lab}
        for q in ("xn", "xt"):
            cross = [ks_2samp(drv[s][k][q], lig[s][k][q]).statistic for s in seeds]
            scat = [ks_2samp(lig[a][k][q], lig[b][k][q]).statistic for a, b in pairs]
            row[f"ks_{q}"] = (float(np.median(cross)), min(scat), max(scat))
        for q in ("var", "limit", "z", "phi"):
            row[q] = (float(np.median([drv[s][k][q] for s in seeds])), min(lig[s][k][q] for s in seeds),
                      max(lig[s][k][q] for s in seeds))
        rows.append(row)
    return rows


def print_table(tables, n, nseeds, wall):
    load = os.getloadavg()[0]
    print(f"N = {n}, {nseeds} seeds, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {load:.1f}, {wall:.0f} s")
    print("| driver | stage | KS xn: driver-LIGGGHTS (LIGGGHTS seeds) | KS xt | var(xn): driver (LIGGGHTS) | "
          "Coulomb-limit fraction | coordination | packing fraction |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rows in tables.items():
        for r in rows:
            ks = [f"{r[f'ks_{q}'][0]:.3f} ({r[f'ks_{q}'][1]:.3f}-{r[f'ks_{q}'][2]:.3f})" for q in ("xn", "xt")]
            fmt = {"var": ".3f", "limit": ".3f", "z": ".2f", "phi": ".4f"}
            vals = [f"{r[q][0]:{f}} ({r[q][1]:{f}}-{r[q][2]:{f}})" for q, f in fmt.items()]
            print("| " + " | ".join([name, r["stage"]] + ks + vals) + " |")


def figure(labels, drv, strain, lig, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    x = np.arange(len(labels))
    for q, a, name in (("limit", ax[0], "fraction at the Coulomb limit"), ("var", ax[1], "var(xn)")):
        for data, c, lab in ((drv, "C0", "driver (servo)"), (strain, "C2", "driver (strain)"), (lig, "C3", "LIGGGHTS")):
            v = np.array([[s[k][q] for k in range(len(labels))] for s in data])
            a.plot(x, v.T, color=c, alpha=0.35, lw=1)
            a.plot(x, np.median(v, axis=0), color=c, lw=2, label=lab)
        a.set_xticks(x, labels, rotation=30, fontsize=8)
        a.set_title(name)
    ax[0].legend()
    k = len(labels) - 1
    grid = np.linspace(0, 4, 200)
    for data, c, lab in ((drv, "C0", "driver (servo)"), (strain, "C2", "driver (strain)"), (lig, "C3", "LIGGGHTS")):
        xn = np.concatenate([s[k]["xn"] for s in data])
        ax[2].plot(grid, np.searchsorted(np.sort(xn), grid) / xn.size, color=c, label=lab)
    ax[2].set_title(f"CDF of xn at the last stage ({labels[k]})")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(n=300, nseeds=4):
    t0 = time.perf_counter()
    labels, drv, strain, lig = compare(n, tuple(range(nseeds)))
    rows = {"servo": table(labels, drv, lig), "strain": table(labels, strain, lig)}
    print_table(rows, n, nseeds, time.perf_counter() - t0)
    out = Path(__file__).resolve().parent.parent / "docs" / "figures" / "driver_liggghts.png"
    figure(labels, drv, strain, lig, out)
    print(f"figure: {out}")
    return rows


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300, int(sys.argv[2]) if len(sys.argv) > 2 else 4)
