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
# # 1. Marginal force distributions
#
# The maximum-entropy marginal of the mean-normalized force `x = F/<F>` (Akella et al.,
# "Force Distributions in Frictional Granular Media", Eq. Pnew) is
# `p1(x) = exp(-la x - lb x^2) / Z`, with `la`, `lb` fixed by `<x> = 1` and `<x^2>`.
# Here: simulate packings at a high and a low pressure, fit both force components by
# maximum likelihood, plot the fits on linear and log axes as in the paper's figures,
# check the paper's self-consistency relation (Eq. Eq1), sample the Bayesian posterior of
# the multipliers and compare with the literature's other forms.
#
# Runs as plain Python; `MAXFORCE_TUTORIAL_QUICK=1` runs a reduced version (smaller
# packings, one run, short chains). No data files are needed.

# %%
import os

import emcee
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

import maxforce as mf

QUICK = os.environ.get("MAXFORCE_TUTORIAL_QUICK") == "1"
OUT = os.environ.get("MAXFORCE_TUTORIAL_OUT")  # a folder to save the figures in (optional)

# %% [markdown]
# ## Forces at two pressures
# The paper's scene (`maxforce.scenes.paper()`: bidisperse disks, mu = 0.1, Hertz-Mindlin
# with the 0.8 mu Fn slip reset), smaller than the paper's N = 4000, compressed to
# P = 83.5 and decompressed through 20 and 1 to 0.27 (`maxforce.paper.protocol_scene`);
# contacts are read out at every stage. Independent packings (an ensemble) give more
# contacts per pressure.

# %%
scene = mf.paper.protocol_scene(n=300 if QUICK else 1000, loading=(), unloading=(20.0, 1.0, 0.27))
ens = mf.simulate_ensemble(scene, 1 if QUICK else 4)
P_HI, P_LO = 83.5, 0.27
forces = {}
for P in (P_HI, P_LO):
    snaps = [s.drop_walls() for s in ens.snapshots(P)]
    forces[P] = {"normal": np.concatenate([s.fn for s in snaps]),
                 "tangential": np.concatenate([s.ft for s in snaps])}
    print(f"P = {P:g}: {forces[P]['normal'].size} particle contacts from {len(snaps)} packing(s)")

# %% [markdown]
# ## Maximum-likelihood fits
# `fit_marginal` takes raw force magnitudes; the multipliers are those of the normalized
# model, with standard errors from the observed information. Where the data spread more
# than an exponential (coefficient of variation >= 1) no maxent marginal exists and the
# library says so (a `FitError` with the CV) instead of returning a number.

# %%
fits = {}
for P in (P_HI, P_LO):
    for comp in ("normal", "tangential"):
        f = forces[P][comp]
        try:
            fits[P, comp] = mf.fit_marginal(f[f > 0])
            r = fits[P, comp]
            print(f"P = {P:4g} {comp:10s}: la = {r.la: .3f} ± {r.stderr[0]:.3f}, "
                  f"lb = {r.lb:.3f} ± {r.stderr[1]:.3f}")
        except mf.FitError as e:
            fits[P, comp] = None
            print(f"P = {P:4g} {comp:10s}: no maxent marginal (CV = {e.values['cv']:.2f}): {e}")

LA_HI, LA_LO = fits[P_HI, "normal"].la, fits[P_LO, "normal"].la

# %% [markdown]
# The normal pdf has a maximum at `x > 0` iff `la < 0` (with `lb > 0`). The paper finds it
# at high pressure and loses it at P = 0.27 (its `la` goes from -0.99 to 0.1).

# %%
for P in (P_HI, P_LO):
    r = fits[P, "normal"]
    where = "a maximum at x > 0" if r.la < 0 < r.lb else "no maximum at x > 0"
    print(f"P = {P:g}: la = {r.la:.3f} ± {r.stderr[0]:.3f}: {where}")
fig, axes = plt.subplots(2, 2, figsize=(9, 7))
for col, P in enumerate((P_HI, P_LO)):
    fit = fits[P, "normal"]
    x = forces[P]["normal"] / fit.scale
    grid = np.linspace(0, x.max(), 300)
    model = fit.dist.pdf(grid * fit.scale) * fit.scale  # the density of x = F/<F>
    for row, log in enumerate((False, True)):
        ax = axes[row, col]
        ax.hist(x, bins=40, density=True, histtype="step", color="0.3", label="simulation")
        ax.plot(grid, model, "C0", label=f"maxent, la={fit.la:.2f}, lb={fit.lb:.2f}")
        ax.set_xlabel(r"$x_n = F_n/\langle F_n\rangle$")
        ax.set_ylabel(r"$p_1(x_n)$")
        if log:
            ax.set_yscale("log")
        ax.set_title(f"P = {P:g}" + (" (log)" if log else ""))
        ax.legend(fontsize=8)
fig.tight_layout()
if OUT:
    fig.savefig(os.path.join(OUT, "01_normal_fits.png"), dpi=100)

# %% [markdown]
# ## The paper's self-consistency check (Eq. Eq1)
# The multipliers are functions of the normalized variance alone; recomputing them from
# the fitted model's own mean and variance must give the fitted values back.

# %%
for key, fit in fits.items():
    if fit is not None:
        sc = fit.self_consistency
        print(f"P = {key[0]:4g} {key[1]:10s}: Eq1 gives ({sc['la_eq1']:.4f}, {sc['lb_eq1']:.4f}); "
              f"max relative difference {sc['max_rel_diff']:.1e}")
SELF_CONSISTENCY = max(f.self_consistency["max_rel_diff"] for f in fits.values() if f is not None)

# %% [markdown]
# ## Bayesian posterior of the multipliers
# The likelihood depends on the data only through two sufficient statistics, so a chain
# costs the same for 1e3 or 1e6 contacts. With `maxforce.bayes` (the Bayesian layer: an
# arviz `InferenceData` with the posterior of `la`, `lb`, `scale`) the tutorial uses it;
# otherwise it samples the same posterior with emcee directly from `marginal_loglike` under
# a flat prior on the natural parameters `(a, b)`, mapped to the multipliers of the
# normalized model (`la = a m`, `lb = b m^2`, `m` the model's mean in the units of the
# statistics).

# %%
fit = fits[P_LO, "normal"]
f_lo = forces[P_LO]["normal"]
bayes = getattr(mf, "bayes", None)
if bayes is not None and hasattr(bayes, "sample"):
    METHOD = "maxforce.bayes.sample"
    idata = bayes.sample("maxent", f_lo[f_lo > 0], seed=1, progress=False)
    la_post = idata.posterior["la"].values.ravel()
    lb_post = idata.posterior["lb"].values.ravel()
else:
    METHOD = "emcee on marginal_loglike"
    st = fit.stats

    def log_prob(theta):
        return float(mf.marginal_loglike(theta[0], theta[1], st))

    rng = np.random.default_rng(1)
    nwalk, nsteps = 16, (600 if QUICK else 3000)
    start = np.asarray(fit.natural) + 1e-3 * rng.standard_normal((nwalk, 2))
    sampler = emcee.EnsembleSampler(nwalk, 2, log_prob)
    sampler.run_mcmc(start, nsteps, progress=False)
    tau = sampler.get_autocorr_time(tol=0)
    burn = int(5 * tau.max())
    draws = sampler.get_chain(discard=burn, thin=max(1, int(tau.max() / 2)), flat=True)
    m = mf.maxent_marginal(draws[:, 0], draws[:, 1]).mean()
    la_post, lb_post = draws[:, 0] * m, draws[:, 1] * m**2
    print(f"tau = {tau.round(1)}, {draws.shape[0]} draws after burn-in {burn}")
POSTERIOR = {"la": (la_post.mean(), la_post.std()), "lb": (lb_post.mean(), lb_post.std())}
print(f"{METHOD}:")
print(f"posterior la = {la_post.mean():.3f} ± {la_post.std():.3f} (MLE {fit.la:.3f} ± {fit.stderr[0]:.3f})")
print(f"posterior lb = {lb_post.mean():.3f} ± {lb_post.std():.3f} (MLE {fit.lb:.3f} ± {fit.stderr[1]:.3f})")

# %% [markdown]
# ## The literature's other forms
# On the same normal forces: the exponential (maxent with the mean alone) and the q-model's
# gamma form `k^k x^(k-1) exp(-k x)/Gamma(k)`, fitted by maximum likelihood with scipy,
# against the maxent marginal (2 parameters each besides the scale). Lower AIC is better.

# %%
AIC = {}
for P in (P_HI, P_LO):
    f = forces[P]["normal"]
    f = f[f > 0]
    fit = fits[P, "normal"]
    loc, sc = stats.expon.fit(f, floc=0)
    k, _, th = stats.gamma.fit(f, floc=0)
    AIC[P] = {"maxent": fit.aic,
              "exponential": 2 * 1 - 2 * stats.expon.logpdf(f, loc, sc).sum(),
              "q-model (gamma)": 2 * 2 - 2 * stats.gamma.logpdf(f, k, 0, th).sum()}
    best = min(AIC[P], key=AIC[P].get)
    print(f"P = {P:g}: " + ", ".join(f"{k} {v:.1f}" for k, v in AIC[P].items()) + f"  -> {best}")
