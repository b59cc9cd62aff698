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
# # 2. Real photoelastic data
#
# Forces measured in photoelastic disk packings, read through the `pegs` and `table`
# sources, with the detection threshold in the likelihood: a photoelastic image cannot
# resolve small forces, so the fit uses only forces `>= t` with the exact truncated
# likelihood (the model is still the density on `[0, inf)`). The tangential forces of
# these sets spread more than any maximum-entropy marginal allows (CV ~ 2): the library
# says so and why.
#
# The data live in `../shared/data` of a development checkout (or `$MAXFORCE_SHARED/data`);
# without them this tutorial stops with a message. `MAXFORCE_TUTORIAL_QUICK=1` reads fewer
# frames.

# %%
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import maxforce as mf

QUICK = os.environ.get("MAXFORCE_TUTORIAL_QUICK") == "1"
OUT = os.environ.get("MAXFORCE_TUTORIAL_OUT")


def shared_data():
    env = os.environ.get("MAXFORCE_SHARED")
    here = Path(globals().get("__file__", Path.cwd() / "tutorial.py")).resolve()
    for root in ([Path(env)] if env else []) + [p / "shared" for p in here.parents[:4]]:
        if (root / "data").is_dir():
            return root / "data"
    return None


DATA = shared_data()
if DATA is None:
    SKIPPED = "../shared/data not found (only a development checkout has it; set MAXFORCE_SHARED)"
    print("skipping this tutorial:", SKIPPED)
    raise SystemExit(0)

# %% [markdown]
# ## A sheared photoelastic packing (RigidLibrary, PeGS-1 bonds files)
# 14 camera frames of ~800 disks, one row per contact (`i, j, 0, f_tangential, f_normal`).
# `load` returns one `Contacts` per file, with its provenance.

# %%
files = sorted((DATA / "rigidlibrary_square_shear_pegs1").glob("*_bonds.txt"))
frames = mf.load("pegs", files[:4] if QUICK else files)
print(f"{len(frames)} frames; first: {frames[0]}")
fn = np.concatenate([c.fn for c in frames])
ft = np.concatenate([c.ft for c in frames])
CV_N, CV_T = fn.std() / fn.mean(), ft.std() / ft.mean()
print(f"{fn.size} contacts; CV of Fn = {CV_N:.3f}, CV of Ft = {CV_T:.3f}")

# %% [markdown]
# ## The detection threshold
# Dropping the small forces and fitting the rest as if nothing was cut biases the
# multipliers; passing `threshold=t` fits the truncated likelihood instead. If the maxent
# form described the data at every force, the thresholded fits would agree with each other
# within their errors for every `t`. They do not here: above the threshold these forces are
# closer to an exponential than the full-range fit says (a misfit the threshold exposes).

# %%
mean = fn.mean()
THRESHOLD_FITS = []
for q in (0.0, 0.1, 0.2, 0.3):
    t = q * mean
    proper = mf.fit_marginal(fn, threshold=t if t > 0 else None)
    naive = mf.fit_marginal(fn[fn >= t])
    THRESHOLD_FITS.append((q, proper.la, proper.stderr[0], proper.lb, proper.stderr[1], naive.la, naive.lb))
    print(f"t = {q:.1f} <F>: n = {proper.n:5d}, threshold fit la = {proper.la: .3f} ± {proper.stderr[0]:.3f}, "
          f"lb = {proper.lb:.3f} ± {proper.stderr[1]:.3f};  cut without threshold: ({naive.la: .3f}, {naive.lb:.3f})")

# %%
fit0 = mf.fit_marginal(fn)
x = np.linspace(0, fn.max(), 300)
fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
for a, log in zip(ax, (False, True)):
    a.hist(fn, bins=50, density=True, histtype="step", color="0.3", label="photoelastic")
    a.plot(x, fit0.dist.pdf(x), "C0", label=f"maxent (la={fit0.la:.2f}, lb={fit0.lb:.2f})")
    a.set_xlabel("$F_n$ (N)")
    a.set_ylabel("pdf (1/N)")
    if log:
        a.set_yscale("log")
    a.legend(fontsize=8)
fig.tight_layout()
if OUT:
    fig.savefig(os.path.join(OUT, "02_normal.png"), dpi=100)

# %% [markdown]
# ## Tangential forces: no maximum-entropy marginal
# Every member of the family `exp(-la x - lb x^2)` is log-concave, so none has a coefficient
# of variation above 1 (the exponential, `lb = 0`, is the widest). With CV ~ 2 the fit
# raises a `FitError` whose message gives the numbers and whose attributes carry them.

# %%
try:
    mf.fit_marginal(ft)
    TANGENTIAL = "fitted"
except mf.FitError as e:
    TANGENTIAL = e.reason
    print(e)
    print("attributes:", {k: f"{v:.4g}" if isinstance(v, float) else v for k, v in e.values.items()})

# %% [markdown]
# These data also break the Coulomb condition that the joint distribution is built on:
# `Ft / Fn` goes well beyond the cell's `mu = 0.3` (up to ~2 over all frames): each image's
# force fit is made independently, so the two components carry independent errors.

# %%
OVER_COULOMB = float(np.mean(ft > 0.3 * fn))
print(f"fraction of contacts with Ft > 0.3 Fn: {OVER_COULOMB:.3f}; max Ft/Fn = {np.max(ft / fn):.2f}")

# %% [markdown]
# ## A PeGS2 output through the `pegs` and the `table` sources
# The PeGS2 test set (4 frames, 29 disks) lists each particle's own fit of every contact,
# so a contact between two disks appears twice. The `pegs` source averages the two sides
# (and keeps both in `extra`); the general `table` source reads the same file row by row.

# %%
adj = DATA / "pegs2_step09_testdata" / "Adjacency_list.txt"
pegs = mf.load("pegs", adj)
table = mf.load("table", adj, names=["frame", "id1", "id2", "ft", "fn"], fn="fn", ft="ft",
                frame="frame", i="id1", j="id2", wall_id=-1)
ROWS = {"pegs": sum(len(c) for c in pegs), "table": sum(len(c) for c in table)}
print(f"pegs: {len(pegs)} frames, {ROWS['pegs']} contacts; table: {len(table)} frames, {ROWS['table']} rows")
print("pegs provenance:", pegs[0].provenance)
NEGATIVE = int(sum(np.count_nonzero(c.negative) for c in pegs))
print(f"negative normal forces (bad fits, kept and flagged): {NEGATIVE}")
