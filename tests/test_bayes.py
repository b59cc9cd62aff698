"""maxforce.bayes.sample: the InferenceData it returns, convergence bookkeeping, priors, and
agreement of the posterior with the maximum-likelihood fit."""
from __future__ import annotations

import math

import arviz as az
import matplotlib
import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce import bayes
from maxforce import families as F
from maxforce import qmodel

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def maxent_run():
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=2.0).rvs(600, random_state=np.random.default_rng(7))
    idata = bayes.sample("maxent", x, threshold=0.3, seed=1, progress=False)
    return x, idata


def test_inference_data_groups(maxent_run):
    x, idata = maxent_run
    win = x[x >= 0.3]
    assert {"posterior", "log_likelihood", "posterior_predictive", "observed_data",
            "sample_stats"} <= set(idata.groups())
    post = idata.posterior
    assert {"la", "lb", "scale", "la_s", "lb_s"} <= set(post.data_vars)
    assert np.array_equal(idata.observed_data["obs"].values, win)
    ll = idata.log_likelihood["obs"]
    assert ll.shape == (post.sizes["chain"], post.sizes["draw"], win.size)
    pp = idata.posterior_predictive["obs"].values
    assert pp.shape[-1] == win.size and pp.min() >= 0.3
    assert {"lp", "acceptance_fraction"} <= set(idata.sample_stats.data_vars)
    a = idata.attrs
    assert a["n_tau"] >= 50 and a["converged"] == 1
    assert a["burn"] == math.ceil(2 * a["tau_max"]) and a["thin"] == max(1, int(0.5 * np.min(a["tau"])))
    assert 0.2 < a["acceptance_fraction"] < 0.9


def test_pointwise_log_likelihood_is_the_likelihood(maxent_run):
    x, idata = maxent_run
    fam = F.get("maxent")
    win = fam.window(x, 0.3)
    th = np.stack([idata.posterior[k].values.ravel() for k in fam.param_names], axis=-1)[:50]
    ll = idata.log_likelihood["obs"].values.reshape(-1, win.n)[:50].sum(axis=-1)
    assert np.allclose(ll, fam.loglike(th, win), rtol=1e-11)
    pri = fam.default_prior(win)
    lp = idata.sample_stats["lp"].values.ravel()[:50]
    ref = fam.loglike(th, win) + pri["la_s"].logpdf(th[:, 0]) + pri["lb_s"].logpdf(th[:, 1])
    assert np.allclose(lp, ref, rtol=1e-10)
    # reported = the fit's parametrization of the same member
    d = maxforce.maxent_marginal(float(idata.posterior["la"].values.ravel()[0]),
                                 float(idata.posterior["lb"].values.ravel()[0]),
                                 scale=float(idata.posterior["scale"].values.ravel()[0]))
    A, B = th[0, 0] / win.unit, th[0, 1] / win.unit**2
    assert d.logpdf(1.7) - d.logpdf(0.9) == pytest.approx(-A * 0.8 - B * (1.7**2 - 0.9**2), rel=1e-10)


def test_arviz_functions_work_unchanged(maxent_run):
    _, idata = maxent_run
    s = az.summary(idata, var_names=["la", "lb", "scale"])
    assert list(s.index) == ["la", "lb", "scale"]
    axes = az.plot_trace(idata, var_names=["la", "lb"])
    assert axes.shape == (2, 2)
    matplotlib.pyplot.close("all")
    res = bayes.loo(idata)
    assert np.isfinite(res.elpd_loo) and res.pareto_k.size == idata.observed_data["obs"].size
    plain = az.loo(idata)
    assert plain.elpd_loo == pytest.approx(res.elpd_loo, abs=1.0)


def test_step_cap_says_so():
    x = np.random.default_rng(1).exponential(1.0, 300)
    with pytest.warns(bayes.ConvergenceWarning, match="step cap") as rec:
        idata = bayes.sample("exponential", x, seed=1, progress=False, max_steps=150, predictive=False)
    w = rec[0].message
    assert w.steps == idata.attrs["steps"] and w.steps < 50 * float(np.max(w.tau))
    assert idata.attrs["converged"] == 0 and idata.attrs["n_tau"] < 50


def test_a_short_fixed_chain_says_it_is_short():
    """steps=10 (a couple of autocorrelation times): converged = 0 and a ConvergenceWarning
    carrying tau (the posterior sd there was half the true one while converged said 1);
    a fixed chain n_tau times long is converged."""
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(300, random_state=np.random.default_rng(3))
    with pytest.warns(bayes.ConvergenceWarning, match="autocorrelation times") as rec:
        idata = bayes.sample("maxent", x, seed=1, steps=10, progress=False, predictive=False)
    w = [r.message for r in rec if isinstance(r.message, bayes.ConvergenceWarning)][0]
    assert w.steps == 10 and w.steps < 50 * float(np.max(w.tau)) and w.needed > 10
    assert idata.attrs["converged"] == 0
    long = bayes.sample("exponential", x, seed=1, steps=3000, progress=False, predictive=False)
    assert long.attrs["n_tau"] >= 50 and long.attrs["converged"] == 1


def test_priors_are_checked_and_replaceable():
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(400, random_state=np.random.default_rng(2))
    with pytest.raises(bayes.PriorError, match="leaves the domain") as e:
        bayes.sample("maxent", x, prior={"lb_s": stats.norm(0.5, 1.0)}, progress=False)
    assert e.value.name == "lb_s" and e.value.domain == (0.0, math.inf)
    with pytest.raises(bayes.PriorError, match="not parameters"):
        bayes.sample("q-model", x, prior={"alpha": stats.norm()}, progress=False)
    # a callable log-density replaces the default: a tight one pins the parameter
    idata = bayes.sample("q-model", x, prior={"k": lambda k: stats.norm(5.0, 0.01).logpdf(k)},
                         steps=600, seed=3, progress=False, predictive=False)
    k = idata.posterior["k"].values
    # the data (k near 2.4) pull the mean by gradient / prior precision, ~0.015
    assert abs(k.mean() - 5.0) < 0.03 and k.std() < 0.012


def test_independent_chains_give_r_hat():
    x = qmodel(2.0, scale=1.5).rvs(500, random_state=np.random.default_rng(4))
    idata = bayes.sample("q-model", x, chains=3, steps=1000, seed=5, progress=False,
                         predictive=False)
    assert idata.posterior.sizes["chain"] == 3
    assert float(az.rhat(idata)["k"]) < 1.02
    assert len(idata.attrs["tau"]) == 3


@pytest.mark.parametrize("name,gen", [
    ("maxent", lambda r, n: maxforce.maxent_marginal(-0.65, 0.58, scale=2.0).rvs(n, random_state=r)),
    ("q-model", lambda r, n: qmodel(2.5, scale=2.0).rvs(n, random_state=r)),
])
def test_posterior_agrees_with_the_mle(name, gen):
    """Many data, a broad prior: posterior mean within one posterior sd of the MLE and the
    posterior sd within 10% of the MLE's standard error (Bernstein-von Mises)."""
    x = gen(np.random.default_rng(8), 20_000)
    fit = F.get(name).fit(x, threshold=0.2)
    idata = bayes.sample(name, x, threshold=0.2, seed=9, progress=False, predictive=False,
                         log_likelihood=False)
    names = ("la", "lb", "scale") if name == "maxent" else ("k", "scale")
    for i, k in enumerate(names):
        draws = idata.posterior[k].values.ravel()
        mle = fit.values[i] if name != "maxent" else getattr(fit, k)
        se = fit.stderr[i]
        assert abs(draws.mean() - mle) < draws.std(), k
        assert draws.std() == pytest.approx(se, rel=0.10), k


def test_contacts_and_the_joint():
    d = maxforce.coulomb_joint(0.8, 0.6, 0.5, 0.4, 0.3, 2.0)
    xy = d.rvs(400, random_state=3)
    c = maxforce.Contacts(fn=xy[:, 0] * 2.0, ft=xy[:, 1], mu=1.0)
    idata = bayes.sample("joint", [c], seed=4, progress=False)
    fit = maxforce.fit_joint(c.fn, c.ft, 1.0)
    post = idata.posterior
    assert set(fit.names) <= set(post.data_vars)
    for k in ("ln", "lnn", "slope", "mean_fn"):
        assert abs(float(post[k].mean()) - fit.params[k]) < 1.5 * float(post[k].std())
    pp = idata.posterior_predictive["obs"].values
    assert pp.shape[-2:] == (400, 2) and np.all(pp[..., 1] <= pp[..., 0] * 1.0 + 1e-12)
    # the marginal forms read the normal forces of the same Contacts
    i2 = bayes.sample("exponential", c, steps=300, seed=1, progress=False, predictive=False)
    assert np.array_equal(i2.observed_data["obs"].values, c.fn)


def test_draws_caps_the_kept_draws_not_the_chain():
    """``draws=`` thins the kept draws (the size of the pointwise log-likelihood) while tau,
    and so the ESS, still come from the whole chain."""
    rng = np.random.default_rng(11)
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(1500, random_state=rng)
    full = maxforce.bayes.sample("maxent", x, progress=False, seed=3, predictive=False)
    few = maxforce.bayes.sample("maxent", x, progress=False, seed=3, predictive=False, draws=300)
    assert few.posterior.sizes["draw"] <= 300 < full.posterior.sizes["draw"]
    assert few.attrs["tau"] == full.attrs["tau"] and few.attrs["ess_tau"] == full.attrs["ess_tau"]
    assert few.log_likelihood["obs"].shape[-1] == x.size
    with pytest.raises(maxforce.errors.ArgumentError, match="draws"):
        maxforce.bayes.sample("maxent", x, progress=False, seed=3, draws=0)
