"""fit_marginal: efficiency (Cramer-Rao), truncated likelihoods, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from maxforce import FitError, fit_marginal, maxent_marginal, marginal_loglike


def unit_mean(la, lb):
    s = float(maxent_marginal(la, lb).mean())
    return la * s, lb * s * s


@pytest.mark.parametrize("la, lb, threshold", [(-0.65, 0.58, None), (0.64, 0.11, None),
                                               (-0.65, 0.58, 0.4)])
def test_efficiency_cramer_rao(la, lb, threshold):
    """Spread of repeated fits = the Cramer-Rao bound (inverse Fisher information) within 10%.

    400 repeats: the sample sd of a standard deviation has ~3.5% relative error,
    so 10% is about 3 of those.
    """
    la, lb = unit_mean(la, lb)
    d = maxent_marginal(la, lb, scale=2.0)
    rng = np.random.default_rng(11)
    n, reps = 2000, 400
    est = []
    for _ in range(reps):
        f = fit_marginal(d.rvs(n, random_state=rng), threshold=threshold)
        est.append((f.la, f.lb, f.scale))
    est = np.array(est)
    # Cramer-Rao from the fitted covariance at the true parameters: refit a huge sample
    big = fit_marginal(d.rvs(400_000, random_state=rng), threshold=threshold)
    cr_sd = big.stderr * math.sqrt(400_000 / n)
    # (the huge-sample fit sits at the truth to ~0.3%: its information is the true one)
    sd = est.std(axis=0, ddof=1)
    np.testing.assert_allclose(sd, cr_sd, rtol=0.10)
    # and unbiased within 4 standard errors of the mean of the fits
    assert np.all(np.abs(est.mean(axis=0) - [la, lb, 2.0]) < 4 * sd / math.sqrt(reps) + 2e-3)


def test_fisher_information_against_numerical_hessian():
    rng = np.random.default_rng(3)
    f = fit_marginal(maxent_marginal(-0.65, 0.58, scale=1.5).rvs(5000, random_state=rng))
    a, b = f.natural
    st = f.stats

    def nll(p):
        return -float(marginal_loglike(p[0], p[1], st))

    h = 1e-4
    H = np.zeros((2, 2))
    p0 = np.array([a, b])
    for i in range(2):
        for j in range(2):
            e_i, e_j = np.eye(2)[i] * h, np.eye(2)[j] * h
            H[i, j] = (nll(p0 + e_i + e_j) - nll(p0 + e_i - e_j) - nll(p0 - e_i + e_j)
                       + nll(p0 - e_i - e_j)) / (4 * h * h)
    from maxforce.fitting import _window_cov
    np.testing.assert_allclose(H, st.n * _window_cov(a, b, st), rtol=1e-5)


def test_mle_is_the_likelihood_maximum():
    rng = np.random.default_rng(5)
    x = maxent_marginal(0.3, 0.4, scale=2.0).rvs(3000, random_state=rng)
    for kw in ({}, {"threshold": 0.5}, {"threshold": 0.5, "upper": 6.0}, {"upper": 5.0}):
        f = fit_marginal(x, **kw)
        st = f.stats
        res = optimize.minimize(lambda p: -float(marginal_loglike(p[0], p[1], st)),
                                f.natural, method="Nelder-Mead",
                                options=dict(xatol=1e-10, fatol=1e-12))
        assert -res.fun <= f.loglike + 1e-7, kw
        assert f.converged
        # the loglike is the log of a normalized density of the data used
        keep = (x >= kw.get("threshold", 0)) & (x < kw.get("upper", np.inf))
        lo, hi = kw.get("threshold", 0.0), kw.get("upper", np.inf)
        mass = integrate.quad(f.dist.pdf, lo, hi)[0]
        direct = float(np.sum(f.dist.logpdf(x[keep]))) - keep.sum() * math.log(mass)
        assert f.loglike == pytest.approx(direct, rel=1e-9)


def test_threshold_recovers_the_untruncated_model():
    la, lb = unit_mean(-0.65, 0.58)
    d = maxent_marginal(la, lb, scale=3.0)
    x = d.rvs(200_000, random_state=np.random.default_rng(8))
    f = fit_marginal(x, threshold=1.5)  # cuts ~25% of the data
    assert f.n_excluded == np.sum(x < 1.5)
    for got, true, se in zip((f.la, f.lb, f.scale), (la, lb, 3.0), f.stderr):
        assert abs(got - true) < 4 * se
    # the naive fit of the thresholded data is far off
    naive = fit_marginal(x[x >= 1.5])
    assert abs(naive.scale - 3.0) > 20 * f.stderr[2]


def test_result_fields_and_self_consistency():
    x = maxent_marginal(0.64, 0.11).rvs(1000, random_state=1)
    f = fit_marginal(x)
    assert f.cov.shape == (3, 3) and np.allclose(f.cov, f.cov.T)
    assert f.n == 1000 and f.aic == pytest.approx(4 - 2 * f.loglike)
    assert f.bic == pytest.approx(2 * math.log(1000) - 2 * f.loglike)
    assert f.self_consistency["max_rel_diff"] < 1e-10
    assert float(f.dist.mean()) == pytest.approx(f.scale, rel=1e-12)
    assert "la" in str(f)


def test_zeros_allowed():
    x = np.r_[np.zeros(10), maxent_marginal(-0.65, 0.58).rvs(500, random_state=2)]
    assert fit_marginal(x).n == 510


@pytest.mark.parametrize("data, reason", [
    ([1.0, np.nan, 2.0, 3.0], "nonfinite"),
    ([1.0, np.inf, 2.0, 3.0], "nonfinite"),
    ([1.0, -0.5, 2.0, 3.0], "negative"),
    ([1.0, 2.0], "too_few"),
    ([2.0, 2.0, 2.0, 2.0], "constant"),
])
def test_bad_input(data, reason):
    with pytest.raises(FitError) as e:
        fit_marginal(data)
    assert e.value.reason == reason


def test_cv_too_large_names_the_exponential():
    rng = np.random.default_rng(0)
    x = rng.lognormal(0, 1.2, 2000)  # CV ~ 1.9, like photoelastic tangential forces
    with pytest.raises(FitError, match="exponential") as e:
        fit_marginal(x)
    assert e.value.reason == "cv_too_large" and e.value.values["cv"] > 1
    # with a threshold the condition is on the spread above it
    with pytest.raises(FitError, match=r"\(mean - 0.5\)\*\*2") as e:
        fit_marginal(x, threshold=0.5)
    assert e.value.values["threshold"] == 0.5
