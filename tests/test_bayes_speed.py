"""The sampler's fast paths give the old numbers (issue 21 part 3): the compiled priors
against scipy's logpdf, every family's vectorized log-likelihood against its loglike, the
log-posterior against the one of 66cc693, posteriors within Monte-Carlo error of the old
path, vectorized predictive draws against draw-by-draw ones, and the predictive's bound."""
from __future__ import annotations

import math
import warnings

import emcee
import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce import bayes, families
from maxforce._vecprior import KERNELS, joint_log_prior

PAPER = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0)

PRIORS = [stats.norm(0.3, 2.0), stats.halfnorm(scale=5.0), stats.truncnorm(-0.5, np.inf, loc=0, scale=2),
          stats.truncnorm(-1.0, 2.0, loc=1.0, scale=0.5), stats.lognorm(s=0.5, scale=2.0),
          stats.expon(scale=3.0), stats.gamma(2.5, scale=0.4), stats.invgamma(3.0, scale=2.0),
          stats.beta(2.0, 3.0), stats.uniform(-1.0, 3.0), stats.cauchy(0.5, 2.0),
          stats.halfcauchy(scale=1.5), stats.t(4.0, loc=1.0, scale=0.7),
          stats.loguniform(0.01, 10.0)]


def _old_log_prob(fam, win, logps):
    """The log-posterior of 66cc693 (bayes._log_prob): priors one by one, then loglike."""
    def f(theta):
        theta = np.atleast_2d(theta)
        lp = np.zeros(theta.shape[0])
        for i, g in enumerate(logps):
            lp = lp + np.asarray(g(theta[:, i]), dtype=float)
        ok = np.isfinite(lp)
        out = np.full(theta.shape[0], -np.inf)
        if ok.any():
            ll = np.asarray(fam.loglike(theta[ok], win), dtype=float)
            out[ok] = np.where(np.isnan(ll), -np.inf, ll + lp[ok])
        return out
    return f


@pytest.mark.parametrize("p", PRIORS, ids=lambda p: p.dist.name)
def test_compiled_prior_is_scipys_logpdf(p):
    assert p.dist.name in KERNELS
    lo, hi = p.support()
    q = p.ppf(np.linspace(0.001, 0.999, 41))
    v = np.concatenate([q, [lo - 1.0, hi + 1.0, np.nan]])
    v = v[np.isfinite(v) | np.isnan(v)]
    got = joint_log_prior([p], [p.logpdf])(v[:, None])
    want = p.logpdf(v)
    want = np.where(np.isnan(want), -np.inf, want)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_joint_prior_sums_columns_and_keeps_callables():
    ps = [stats.norm(0, 1), stats.lognorm(s=1.0, scale=2.0), lambda v: -np.abs(v)]
    theta = np.array([[0.1, 1.0, 2.0], [-3.0, 0.5, -1.0], [0.0, -1.0, 0.0], [np.nan, 1.0, 0.0]])
    got = joint_log_prior(ps, [ps[0].logpdf, ps[1].logpdf, ps[2]])(theta)
    want = ps[0].logpdf(theta[:, 0]) + ps[1].logpdf(theta[:, 1]) - np.abs(theta[:, 2])
    want = np.where(np.isnan(want), -np.inf, want)
    np.testing.assert_allclose(got, want, rtol=1e-13)


def test_a_distribution_without_closed_form_keeps_its_logpdf():
    p = stats.skewnorm(2.0, loc=1.0)
    v = np.linspace(-2, 4, 13)
    np.testing.assert_allclose(joint_log_prior([p], [p.logpdf])(v[:, None]), p.logpdf(v),
                               rtol=1e-13)


FORMS = ["maxent", "exponential", "q-model", "radjai-roux", "blair", "weibull"]


@pytest.mark.parametrize("upper", [None, 2.5])
@pytest.mark.parametrize("name", FORMS)
def test_vectorized_loglike_is_loglike(name, upper):
    x = PAPER.rvs(300, random_state=np.random.default_rng(1))
    fam = families.get(name)
    win = fam.window(x, 0.1, upper)
    th0 = fam.theta_of(fam.fit(win), win)
    rng = np.random.default_rng(2)
    th = th0 * (1 + 0.3 * rng.standard_normal((40, th0.size)))
    th[0] = th0
    th[1, -1] = -abs(th[1, -1])    # out of the domain
    th[2, 0] = np.nan
    want = fam.loglike(th, win)
    got = fam.vectorized_loglike(win)(th)
    np.testing.assert_array_equal(np.isneginf(got), np.isneginf(want))
    fin = np.isfinite(want)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-13)


@pytest.mark.parametrize("name", FORMS + ["joint"])
def test_log_posterior_is_the_old_one(name):
    if name == "joint":
        fam = families.JointFamily(mu=2.0)
        x = maxforce.coulomb_joint(0.8, 0.6, 0.5, 0.4, 0.3, 2.0).rvs(400, random_state=5)
        win = fam.window(x)
    else:
        fam = families.get(name)
        x = PAPER.rvs(300, random_state=np.random.default_rng(3))
        win = fam.window(x, 0.1)
    logps, pri = bayes._priors(fam, None, win)
    th0 = fam.theta_of(fam.fit(win), win)
    th = th0 * (1 + 0.2 * np.random.default_rng(4).standard_normal((60, th0.size)))
    want = _old_log_prob(fam, win, logps)(th)
    got = bayes._log_prob(fam, win, logps, pri)(th)
    np.testing.assert_array_equal(np.isneginf(got), np.isneginf(want))
    fin = np.isfinite(want)
    assert fin.sum() > 10
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12)


@pytest.mark.parametrize("name", ["maxent", pytest.param("q-model", marks=pytest.mark.slow)])
def test_posterior_agrees_with_the_old_path(name):
    """Means and sds of bayes.sample against emcee on the old log-posterior, each from
    ~500 effective draws: the means agree within 5 MC standard errors of their
    difference, the sds within 20 %."""
    x = PAPER.rvs(1000, random_state=np.random.default_rng(6))
    fam = families.get(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample(fam, x, threshold=0.1, seed=7, steps=1200, progress=False,
                             log_likelihood=False, predictive=False)
    new = np.stack([idata.posterior[p].values.ravel() for p in fam.param_names], axis=-1)
    ess_new = np.asarray(idata.attrs["ess_tau"])
    win = fam.window(x, 0.1)
    logps, _ = bayes._priors(fam, None, win)
    k = len(fam.param_names)
    nw = idata.attrs["walkers"]
    th0 = np.asarray(idata.attrs["mle"])
    s = emcee.EnsembleSampler(nw, k, _old_log_prob(fam, win, logps), vectorize=True)
    s.random_state = np.random.RandomState(8).get_state()
    s.run_mcmc(th0 * (1 + 1e-3 * np.random.default_rng(9).standard_normal((nw, k))), 1200,
               progress=False)
    tau = emcee.autocorr.integrated_time(s.get_chain(), tol=0, quiet=True)
    old = s.get_chain(discard=int(3 * tau.max()), flat=True)
    ess_old = old.shape[0] / tau
    sd = old.std(axis=0)
    se = sd * np.sqrt(1 / ess_new + 1 / ess_old)
    assert np.all(np.abs(new.mean(axis=0) - old.mean(axis=0)) < 5 * se)
    assert np.all(np.abs(new.std(axis=0) / sd - 1) < 0.2)


@pytest.mark.parametrize("upper", [None, 2.5])
@pytest.mark.parametrize("name", FORMS)
def test_rvs_many_draws_the_law_of_rvs(name, upper):
    """rvs_many at 30 rows against rvs row by row: in the window, of the right shape, and
    the same law (two-sample KS per row pooled into one p-value, Fisher's method)."""
    x = PAPER.rvs(300, random_state=np.random.default_rng(10))
    fam = families.get(name)
    win = fam.window(x, 0.1, upper)
    th0 = fam.theta_of(fam.fit(win), win)
    th = th0 * (1 + 0.05 * np.random.default_rng(11).standard_normal((60, th0.size)))
    th = th[fam.in_domain(th)][:30]
    rng = np.random.default_rng(12)
    many = fam.rvs_many(th, 400, rng, win)
    assert many.shape == (30, 400)
    assert many.min() >= 0.1 and (upper is None or many.max() < upper)
    ps = [stats.ks_2samp(many[j], fam.rvs(th[j], 400, rng, win)).pvalue for j in range(30)]
    assert stats.combine_pvalues(ps).pvalue > 1e-3


def test_predictive_is_bounded_and_says_so(monkeypatch):
    x = PAPER.rvs(400, random_state=np.random.default_rng(13))
    monkeypatch.setattr(bayes, "PREDICTIVE_MAX", 400 * 2 * 7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample("exponential", x, seed=1, steps=300, chains=2, progress=False)
    pp = idata.posterior_predictive["obs"]
    assert pp.shape == (2, 7, 400)
    assert len(idata.attrs["predictive_draws"]) == 7
    monkeypatch.setattr(bayes, "PREDICTIVE_MAX", 399)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample("exponential", x, seed=1, steps=300, progress=False)
    assert "posterior_predictive" not in idata.groups()
    assert "PREDICTIVE_MAX" in idata.attrs["predictive_off"]


def test_default_predictive_draws_and_its_law():
    """200 draws per chain; the predictive of the maxent posterior reproduces the data's
    mean (the posterior-mean data set within 4 standard errors of the observed mean)."""
    x = PAPER.rvs(800, random_state=np.random.default_rng(14))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample("maxent", x, seed=2, steps=600, progress=False)
    pp = idata.posterior_predictive["obs"].values
    assert pp.shape == (1, bayes.PREDICTIVE_DRAWS, 800)
    means = pp.mean(axis=-1).ravel()
    assert abs(means.mean() - x.mean()) < 4 * x.std() / math.sqrt(800)


@pytest.mark.parametrize("threshold", [None, 0.1])
@pytest.mark.parametrize("name", ["weibull", "blair"])
def test_vectorized_loglike_on_binned_moments_is_loglike(name, threshold):
    """On a window of statistics (the binned moments a cluster reduces), the O(n) forms'
    compiled log-density sums over the bins' nodes as :meth:`binned_loglike` does: the same
    numbers to rounding, -inf outside the domain."""
    fam = families.get(name)
    x = PAPER.rvs(5000, random_state=np.random.default_rng(7))
    win = fam.window_from_stats(fam.stats_of(x, threshold))
    assert not win.complete
    th0 = fam.theta_of(fam.fit(fam.window(x, threshold)), win)
    th = th0 * (1 + 0.2 * np.random.default_rng(8).standard_normal((30, th0.size)))
    th[1, -1] = -abs(th[1, -1])
    want = fam.loglike(th, win)
    got = fam.vectorized_loglike(win)(th)
    np.testing.assert_array_equal(np.isneginf(got), np.isneginf(want))
    fin = np.isfinite(want)
    assert fin.sum() > 10      # (Blair's b near 1: perturbed rows beyond b = 1 are -inf)
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12)


def test_weibull_rows_is_the_sum_by_numpy():
    """The compiled Weibull data sum against numpy's formula term for term, weighted and not,
    at shapes from 0.3 to 8 and scales over four decades."""
    from maxforce.families._weibullsum import weibull_rows

    rng = np.random.default_rng(9)
    x = rng.weibull(1.7, 700) * 3.0
    w = rng.uniform(0.5, 2.0, 700)
    k = np.array([0.3, 1.0, 1.7, 8.0])
    ls = np.log(np.array([0.03, 1.0, 3.0, 300.0]))
    lv = np.log(x)[None, :] - ls[:, None]
    want = ((k[:, None] - 1.0) * lv - np.exp(k[:, None] * lv))
    np.testing.assert_allclose(weibull_rows(np.log(x), k, ls), want.sum(axis=1), rtol=1e-13)
    np.testing.assert_allclose(weibull_rows(np.log(x), k, ls, w), (w * want).sum(axis=1),
                               rtol=1e-13)


@pytest.mark.parametrize("weighted", [False, True])
def test_weibull_log_moment_is_log_sum_exp(weighted):
    """The sampler's Chebyshev interpolant of ``log sum w x^k`` against scipy's logsumexp
    at 2001 shapes across its interval (a factor of 4), within its own measured error and
    the target 1e-13; the interval's ends are its own, outside them the caller sums."""
    from scipy.special import logsumexp

    from maxforce.families._weibullsum import LOG_MOMENT_TOL, LogMoment

    rng = np.random.default_rng(11)
    lx = np.log(rng.weibull(1.4, 3000) * 2.0)
    w = rng.uniform(0.5, 2.0, lx.size) if weighted else None
    lm = LogMoment(lx, w, 0.7, 2.8)
    assert lm.coef is not None and lm.error <= LOG_MOMENT_TOL
    k = np.linspace(0.7, 2.8, 2001)
    want = logsumexp(k[:, None] * lx[None, :], axis=1, b=w)
    np.testing.assert_allclose(lm(k), want, rtol=0, atol=2 * LOG_MOMENT_TOL)
    assert lm.inside(np.array([0.69, 0.7, 2.8, 2.81])).tolist() == [False, True, True, False]


def test_weibull_log_moment_refuses_when_the_check_fails():
    """A target the interpolant cannot meet leaves it empty (coef None): every walker is
    then summed exactly, and the log-density is still loglike's."""
    from maxforce.families._weibullsum import LogMoment

    lx = np.log(np.random.default_rng(12).weibull(1.4, 500))
    lm = LogMoment(lx, None, 0.7, 2.8, tol=1e-30)
    assert lm.coef is None and not lm.inside(np.array([1.0])).any()
