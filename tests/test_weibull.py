"""The Weibull form (maxforce.families.weibull): the worked example of adding a form, tested
against scipy's own Weibull (its MLE, densities, quadrature) and by sampling."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

import maxforce
from maxforce import families as F
from maxforce.comparison import NESTED, Nesting


@pytest.fixture(scope="module")
def x():
    return stats.weibull_min(1.7, scale=2.5).rvs(3000, random_state=np.random.default_rng(11))


def test_registered_with_its_nesting():
    fam = F.get("weibull")
    assert isinstance(fam, F.WeibullFamily) and fam.param_names == ("k", "scale")
    assert "weibull" in F.available()
    assert NESTED[("exponential", "weibull")] == Nesting(1, "regular", "k = 1")
    assert maxforce.weibull is stats.weibull_min


def test_mle_is_scipys(x):
    f = F.get("weibull").fit(x)
    c, _, s = stats.weibull_min.fit(x, floc=0.0)
    assert f.converged
    np.testing.assert_allclose(f.theta, [c, s], rtol=2e-5)
    # the log-likelihood at it is scipy's density's, and at least as high as at scipy's MLE
    ll = float(np.sum(stats.weibull_min.logpdf(x, f.theta[0], scale=f.theta[1])))
    assert f.loglike == pytest.approx(ll, abs=1e-8)
    assert f.loglike >= float(np.sum(stats.weibull_min.logpdf(x, c, scale=s))) - 1e-9
    assert f.aic == pytest.approx(4 - 2 * f.loglike) and f.bic == pytest.approx(
        2 * math.log(x.size) - 2 * f.loglike)
    # stderr from the observed information: the truth within 4 of them
    assert np.all(np.abs(f.theta - [1.7, 2.5]) < 4 * f.stderr)


def test_window_density_is_normalized_and_scipys(x):
    fam = F.get("weibull")
    t, u = 0.8, 5.0
    th = np.array([1.7, 2.5])
    mass, _ = integrate.quad(lambda v: math.exp(fam.logpdf(np.array([v]), th, threshold=t,
                                                            upper=u)[0]), t, u, epsabs=0,
                             epsrel=1e-11)
    assert mass == pytest.approx(1.0, rel=1e-9)
    d = stats.weibull_min(1.7, scale=2.5)
    v = np.array([1.0, 2.0, 4.0])
    ref = d.logpdf(v) - math.log(d.cdf(u) - d.cdf(t))
    np.testing.assert_allclose(fam.logpdf(v, th, threshold=t, upper=u), ref, rtol=1e-12)
    win = fam.window(x, t, u)
    assert float(fam.loglike(th, win)) == pytest.approx(float(fam.pointwise(th, win).sum()))


def test_draws_on_the_window_follow_the_truncated_law():
    fam = F.get("weibull")
    win = fam.window(np.linspace(0.5, 6.0, 50), 1.0, 4.0)
    th = np.array([0.8, 2.0])
    y = fam.rvs(th, 4000, np.random.default_rng(3), win)
    d = stats.weibull_min(0.8, scale=2.0)
    lo, hi = d.cdf(1.0), d.cdf(4.0)
    assert y.min() >= 1.0 and y.max() < 4.0
    assert stats.kstest(y, lambda v: (d.cdf(v) - lo) / (hi - lo)).pvalue > 1e-3


def test_compare_reads_its_nesting():
    rng = np.random.default_rng(5)
    e = maxforce.compare(rng.exponential(2.0, 1500), ["exponential", "weibull"], loo=False)
    p = e.pair("exponential", "weibull")
    assert (p["test"], p["reference"], p["df"], p["point"]) == ("nested", "chi2", 1, "regular")
    w = maxforce.compare(stats.weibull_min(2.0).rvs(1500, random_state=rng),
                         ["exponential", "weibull"], loo=False)
    assert w.pair("exponential", "weibull")["winner"] == "weibull" and w.best == "weibull"
