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
# # 3. The joint distribution and frictional slips
#
# The paper's claims about the joint pdf of normal and tangential forces (Eq. P2,a) and
# the slips it predicts, each evaluated by a function of `maxforce.paper` on an ensemble
# of independent packings of the default scene (300 disks, mu = 0.1, compressed to P = 10
# and decompressed in 6 geometric steps to 0.5, counting slips):
#
# * `<xn xt>` is never 1, and `lc` is nonzero (with intervals);
# * `P2(0, 0; P)` grows like `1/P^2` (a fitted exponent, and whether -2 is inside);
# * the coulomb gap `Y = Ft - mu Fn` piles up at 0 as the pressure falls (Fig. probslip);
# * the cumulative slip count `N_s(P)` grows as P falls (Eq. defNs, Fig. result): a power
#   law against a logarithm.
#
# `MAXFORCE_TUTORIAL_QUICK=1`: 2 packings of 150 disks instead of 8 of 300.

# %%
import os

import matplotlib.pyplot as plt
import numpy as np

import maxforce as mf
from maxforce import paper

QUICK = os.environ.get("MAXFORCE_TUTORIAL_QUICK") == "1"
OUT = os.environ.get("MAXFORCE_TUTORIAL_OUT")

scene = mf.scenes.default(packing={"n": 150 if QUICK else 300})
ens = mf.simulate_ensemble(scene, 2 if QUICK else 8)
print(ens[0])

# %% [markdown]
# `paper.evaluate` runs every claim on the snapshots of the loading and the unloading path
# and the slip counts of the decompression legs (here `N_s` counts from the top pressure).

# %%
rep = paper.evaluate(ens, p_max=None)
un = rep.paths["unloading"]
print(un.correlation)

# %%
print(un.origin)

# %% [markdown]
# ## The coulomb gap
# `y = (Ft - mu Fn)/<Ft> <= 0`; `y = 0` is the Coulomb limit. The measured mass within 0.05
# of the limit, against what the fitted (smooth) joint predicts there.

# %%
print(un.gap)
rows = un.gap.rows
GAP_HI, GAP_LO = rows[0].density0, rows[-1].density0
fig, ax = plt.subplots(1, 2, figsize=(9, 3.5), sharey=True)
for a, r in zip(ax, (rows[0], rows[-1])):
    c = 0.5 * (r.edges[1:] + r.edges[:-1])
    a.step(c, r.hist, where="mid", color="0.3", label="simulation")
    a.plot(c, r.pdf_pred, "C0", label="fitted joint")
    a.set_xlabel(r"$y = (F_t - \mu F_n)/\langle F_t\rangle$")
    a.set_title(f"P = {r.pressure:.3g}")
    a.legend(fontsize=8)
ax[0].set_ylabel("pdf")
fig.tight_layout()
if OUT:
    fig.savefig(os.path.join(OUT, "03_gap.png"), dpi=100)

# %% [markdown]
# ## Slips during decompression
# `N_s(P)`, the slips counted from the top pressure down to P, averaged over the legs with
# its standard error; the power law `A ((Pmax/P)^b - 1)/b` against its `b -> 0` limit, the
# logarithm `A log(Pmax/P)`, fitted to the per-step increments.

# %%
s = rep.slips
print(s)
NS_GROWS = s.grows
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.errorbar(s.pressure, s.mean, yerr=s.se, fmt="o", color="0.2", label=f"{s.legs} legs, mean ± s.e.")
pp = np.geomspace(s.pressure[-1], s.pressure[0], 100)
ax.plot(pp, s.curve(pp, "logarithm"), "C0", label="logarithm")
if np.isfinite(s.power.b):
    ax.plot(pp, s.curve(pp, "power law"), "C1--", label=f"power law, b = {s.power.b:.2f}")
ax.set_xscale("log")
ax.set_xlabel("P")
ax.set_ylabel(r"$N_s(P)$")
ax.legend(fontsize=8)
fig.tight_layout()
if OUT:
    fig.savefig(os.path.join(OUT, "03_slips.png"), dpi=100)
