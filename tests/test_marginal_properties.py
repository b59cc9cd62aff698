"""Hypothesis property tests of maxent_marginal over every regime.

Parameters are drawn as (y, lb) with la = 2 y sqrt(lb): y from deep inside
(y = -30, a narrow Gaussian far from 0) to far outside (y = 1e5, the
near-exponential), lb over fourteen decades.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate

from maxforce import maxent_marginal

ys = st.one_of(st.floats(-30, 5), st.floats(5, 1e5))
lbs = st.floats(-10, 4).map(lambda e: 10.0**e)
params = st.tuples(ys, lbs).map(lambda t: (2 * t[0] * math.sqrt(t[1]), t[1]))
SETTINGS = settings(max_examples=60, deadline=None)


def _scale(la, lb):
    d = maxent_marginal(la, lb)
    return d, float(d.mean()), float(d.std())


@SETTINGS
@given(params, st.lists(st.floats(0, 40), min_size=2, max_size=30))
def test_pdf_nonnegative_cdf_monotone(p, us):
    d, m, s = _scale(*p)
    x = np.sort(np.maximum(m + s * (np.array(us) - 8.0), 0.0))
    assert np.all(d.pdf(x) >= 0)
    c = d.cdf(x)
    assert np.all(np.diff(c) >= -1e-15 * c[1:])
    sf = d.sf(x)
    np.testing.assert_allclose(c + sf, 1.0, rtol=0, atol=2e-15)


@SETTINGS
@given(params, st.floats(1e-12, 1 - 1e-12))
def test_ppf_inverts_cdf(p, q):
    d, m, s = _scale(*p)
    x = d.ppf(q)
    assert x >= 0
    if q <= 0.5:
        assert d.cdf(x) == pytest.approx(q, rel=1e-10)
    else:
        assert d.sf(x) == pytest.approx(1 - q, rel=1e-8)
    # and the other way round: ppf(cdf(x)) == x
    assert float(d.ppf(d.cdf(x))) == pytest.approx(x, rel=1e-9, abs=1e-300)


@SETTINGS
@given(params)
def test_normalized(p):
    d, m, s = _scale(*p)
    lo = max(m - 40 * s, 0.0)
    pts = [v for v in (m - 3 * s, m, m + 3 * s) if lo < v]
    tot = integrate.quad(d.pdf, lo, m + 60 * s, points=pts or None, epsabs=0,
                         epsrel=1e-12, limit=200)[0]
    assert tot == pytest.approx(1.0, rel=1e-9)


@SETTINGS
@given(st.one_of(st.floats(1e-8, 0.999), st.floats(0.999, 1 - 1e-9)))
def test_multipliers_give_the_moments(s2):
    la, lb = maxent_marginal.solve_multipliers(s2)
    d = maxent_marginal(la, lb)
    assert float(d.mean()) == pytest.approx(1.0, rel=1e-12)
    assert float(d.var()) == pytest.approx(s2, rel=1e-10)


def test_multipliers_vectorized_and_limits():
    la, lb = maxent_marginal.solve_multipliers(np.array([0.2, 0.5, 1.0]))
    assert la.shape == (3,) and (la[2], lb[2]) == (1.0, 0.0)
    for bad in (0.0, -0.1, 1.0 + 1e-12, 2.0, np.nan):
        with pytest.raises(ValueError, match="no maxent density") as e:
            maxent_marginal.solve_multipliers(bad)
        assert e.value.sigma2 is not None


def test_from_moments():
    d = maxent_marginal.from_moments(3.0, 4.5)
    assert float(d.mean()) == pytest.approx(3.0, rel=1e-13)
    assert float(d.var()) == pytest.approx(4.5, rel=1e-12)
    with pytest.raises(ValueError, match="no maxent density"):
        maxent_marginal.from_moments(1.0, 1.5)


def test_exponential_limit_is_exact():
    e = maxent_marginal(2.0, 0.0)
    x = np.array([0.0, 0.3, 5.0, 300.0])
    np.testing.assert_array_equal(e.logpdf(x), np.log(2.0) - 2.0 * x)
    np.testing.assert_array_equal(e.logsf(x), -2.0 * x)
    assert (e.mean(), e.var()) == (0.5, 0.25)
    # and lb -> 0 approaches it continuously
    for lb in (1e-6, 1e-9, 1e-12):
        assert float(maxent_marginal(2.0, lb).var()) == pytest.approx(0.25, rel=20 * lb)


def test_accuracy_knob_survives_freezing_and_costs_accuracy():
    import pickle

    q = np.array([1e-9, 0.2, 0.7, 1 - 1e-9])
    exact = maxent_marginal(0.97, 0.01).ppf(q)
    rough = maxent_marginal.with_tolerance(maxiter=0)(0.97, 0.01)
    assert rough.dist.maxiter == 0 and pickle.loads(pickle.dumps(rough)).dist.maxiter == 0
    err0 = np.max(np.abs(rough.ppf(q) / exact - 1))
    err2 = np.max(np.abs(maxent_marginal.with_tolerance(maxiter=2)(0.97, 0.01).ppf(q) / exact - 1))
    assert err0 > 1e-4 and err2 < err0 * 1e-3
    with pytest.raises(ValueError):
        maxent_marginal.with_tolerance(rtol=0)


def test_rvs_with_per_element_parameters_follows_each_law():
    """Vectorized sampling over parameter arrays: each column passes a KS test."""
    from scipy import stats

    la = np.array([-0.65, 0.97, 300.0, -30.0, 1.0])
    lb = np.array([0.58, 0.01, 0.5, 1.0, 0.0])
    x = maxent_marginal.rvs(la, lb, size=(4000, 5), random_state=np.random.default_rng(9))
    for k in range(5):
        p = stats.kstest(x[:, k], maxent_marginal(la[k], lb[k]).cdf).pvalue
        assert p > 1e-4, (la[k], lb[k], p)
