# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 4. The same scene in LIGGGHTS
#
# `Scene.to_liggghts` writes an equivalent LIGGGHTS 3.8 input deck (Hertz-Mindlin with
# history, the walls as meshes, the constants mapped: see docs/driver.md). Here: simulate
# a scene with the driver, write the deck for the same packing strained to the height the
# driver ended at (same packing fraction), run Debian's `liggghts` when it is installed,
# read its dumps with the `liggghts` source and compare the force distributions (KS
# distance, multipliers side by side).
#
# Without `liggghts` on the PATH the deck is written and the tutorial stops with a
# message. `MAXFORCE_TUTORIAL_QUICK=1`: 150 disks and a shorter LIGGGHTS run.

# %%
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

import maxforce as mf

QUICK = os.environ.get("MAXFORCE_TUTORIAL_QUICK") == "1"
KEEP = bool(os.environ.get("MAXFORCE_TUTORIAL_OUT"))   # a folder of your own is kept; a temporary one removed at the end
WORK = Path(os.environ.get("MAXFORCE_TUTORIAL_OUT") or tempfile.mkdtemp(prefix="maxforce-liggghts-"))

# LIGGGHTS' tangential spring is kt/kn = 3(1-nu)/(2-nu) in [1, 1.5] and it caps sliding
# contacts on the cone itself: kt = 1.2 kn and slip_reset = 1 make the two codes the same model.
scene = mf.scenes.default(packing={"n": 150 if QUICK else 300}, physics={"kt": 1.2 * 2e5, "slip_reset": 1.0},
                          protocol={"compress": [50.0], "decompress": []}, measure=["forces", "stress", "walls"])
run = mf.simulate(scene)
drv = run.snapshot(50.0)
print(f"driver: {drv}; P = {drv.pressure:.4g}")

# %% [markdown]
# ## The deck
# The header of the deck records the box width `W`; the driver's final area gives the
# height to strain LIGGGHTS' top wall to.

# %%
deck = scene.to_liggghts(WORK, height=10.0, steps=10)  # first pass: read the box width
width = float(re.search(r"W = ([0-9.eE+-]+)", deck.read_text()).group(1))
height = drv.volume / width
deck = scene.to_liggghts(WORK, height=height, steps=15000 if QUICK else 30000)
print(f"deck {deck}: W = {width:.4f}, H = {height:.4f}")
print("\n".join(deck.read_text().splitlines()[:3]))

# %%
exe = shutil.which("liggghts") or shutil.which("lmp_serial")
if exe is None:
    SKIPPED = "liggghts not installed (Debian: apt-get install liggghts)"
    print("stopping here:", SKIPPED)
    raise SystemExit(0)
subprocess.run([exe, "-in", deck.name], cwd=WORK, check=True, capture_output=True, timeout=900)
lig = mf.load("liggghts", WORK / "pair.txt", input_script=deck)[-1]
print(f"LIGGGHTS: {lig}")

# %% [markdown]
# ## Side by side
# The KS distance between the two codes' normalized forces `xn = Fn/<Fn>` (particle
# contacts only), next to the multipliers of each, and the fraction of contacts at the
# Coulomb limit.

# %%
a = drv.drop_walls()
xa, xb = a.fn / a.fn.mean(), lig.fn / lig.fn.mean()
KS = ks_2samp(xa, xb).statistic
fd, fl = mf.fit_marginal(a.fn), mf.fit_marginal(lig.fn)
print(f"KS(xn) driver vs LIGGGHTS = {KS:.3f} ({xa.size} and {xb.size} contacts)")
print(f"{'':10s} {'la':>16} {'lb':>16} {'at Coulomb limit':>17}")
LIMIT = {}
for name, c, f in (("driver", a, fd), ("LIGGGHTS", lig, fl)):
    LIMIT[name] = float(np.mean(c.ft >= 0.999 * 0.1 * c.fn))
    print(f"{name:10s} {f.la:8.3f} ± {f.stderr[0]:.3f} {f.lb:8.3f} ± {f.stderr[1]:.3f} {LIMIT[name]:17.3f}")
MULTIPLIERS = {"driver": (fd.la, fd.lb, fd.stderr[0]), "liggghts": (fl.la, fl.lb, fl.stderr[0])}

# %% [markdown]
# The two codes' Coulomb-limit fractions differ by design of the runs, not of the contact
# model: the driver reaches P = 50 under its force servo, which keeps sliding contacts
# sliding (a fifth to a third of them at the limit), while LIGGGHTS strains its wall to the
# driver's height and relaxes at fixed walls, where they stick (about none at the limit). The
# near-Coulomb population is set by the drive: docs/science.md, "Servo and strain protocols
# side by side", and docs/driver.md for the same comparison at larger N.

# %%
if not KEEP:
    shutil.rmtree(WORK, ignore_errors=True)
