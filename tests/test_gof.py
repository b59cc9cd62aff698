"""maxforce.gof: the parametric-bootstrap goodness-of-fit test (refitted per replicate):
its statistic against scipy, its null law against Stephens' table, its size (uniform p-values
under the null) and its power."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import maxforce.families as F
from maxforce.errors import ArgumentError
from maxforce.gof import _log_pit, edf_statistic, gof


def _pvalues(family, theta, n, datasets, replicates, seed, threshold=None):
    fam = F.get(family).comparable()
    rng = np.random.default_rng(seed)
    tw = fam.template_window(threshold)
    return np.array([gof(fam, fam.rvs(np.asarray(theta, float), n, rng, tw), threshold,
                         replicates=replicates, seed=k).p_value for k in range(datasets)])


def test_statistics_match_scipy_against_a_fixed_law():
    # with the fitted law given, A^2 and D are scipy's for that law (the PIT is the window cdf)
    x = np.random.default_rng(0).exponential(2.0, 300)
    fam = F.get("exponential")
    win = fam.window(x)
    lu, l1 = _log_pit(fam, np.array([2.0]), win)
    ks = stats.kstest(x, stats.expon(scale=2.0).cdf).statistic
    assert edf_statistic(lu, l1, "ks") == pytest.approx(ks, rel=1e-12)
    u = np.sort(stats.expon(scale=2.0).cdf(x))
    i = np.arange(1, x.size + 1)
    a2 = -x.size - np.mean((2 * i - 1) * (np.log(u) + np.log1p(-u[::-1])))
    assert edf_statistic(lu, l1, "ad") == pytest.approx(a2, rel=1e-12)


def test_window_pit_is_the_renormalized_cdf():
    x = np.random.default_rng(1).gamma(2.0, 1.0, 400)
    fam = F.get("q-model")
    win = fam.window(x, 0.5, 6.0)
    th = fam.theta_of(fam.fit(win), win)
    d = fam.dist(th, win)
    ref = (d.sf(0.5) - d.sf(np.sort(win.x))) / (d.sf(0.5) - d.sf(6.0))
    lu, l1 = _log_pit(fam, th, win)
    assert np.allclose(np.exp(lu), ref, rtol=1e-12, atol=1e-15)
    assert np.allclose(np.exp(l1), 1 - ref, rtol=1e-10, atol=1e-15)


def test_null_law_matches_stephens_exponential_table():
    # exponential with its scale estimated: the modified A^2 (1 + 0.6/n) has upper 10 % and 5 %
    # points 1.062 and 1.321 (Stephens 1974; D'Agostino and Stephens 1986, Table 4.14); the
    # refitted replicates are that law (399 replicates: their quantiles to ~8 %)
    n = 100
    x = np.random.default_rng(2).exponential(1.0, n)
    g = gof("exponential", x, replicates=399, seed=3)
    null = g.null[np.isfinite(g.null)] * (1 + 0.6 / n)
    assert g.failed == 0
    assert np.quantile(null, 0.90) == pytest.approx(1.062, rel=0.15)
    assert np.quantile(null, 0.95) == pytest.approx(1.321, rel=0.15)


def test_size_small():
    # under the null the p-values are uniform on {1/20, ..., 1}: P(p <= 5/20) = 1/4 exactly
    p = _pvalues("exponential", [1.0], 40, 40, 19, seed=4)
    assert abs(np.mean(p <= 0.25) - 0.25) < 4 * math.sqrt(0.25 * 0.75 / p.size)
    assert abs(np.mean(p) - 0.525) < 4 * math.sqrt((400 - 1) / 12 / 400 / p.size)


@pytest.mark.slow
@pytest.mark.parametrize("family, theta, threshold", [("exponential", [1.0], None),
                                                     ("maxent", [0.5, 0.5], 0.2)])
def test_size(family, theta, threshold):
    # 400 data sets, 39 replicates each: the 40 levels grouped by 5, chi-square uniformity
    p = _pvalues(family, theta, 80, 400, 39, seed=5, threshold=threshold)
    levels = np.rint(p * 40).astype(int) - 1
    counts = np.bincount(levels // 5, minlength=8)
    assert stats.chisquare(counts).pvalue > 1e-3, counts


def test_power():
    rng = np.random.default_rng(6)
    half_normal = np.abs(rng.normal(size=300))
    g = gof("exponential", half_normal, replicates=39)
    assert g.p_value == pytest.approx(1 / 40) and g.rejects()
    # a heavy tail the maxent marginal cannot have (its fit is on the face lb = 0)
    heavy = rng.weibull(0.5, 300)
    assert gof("maxent", heavy, replicates=39).rejects(0.05)
    # the right form is not rejected there
    assert not gof("weibull", heavy, replicates=39).rejects(0.05)


def test_bad_arguments():
    x = np.random.default_rng(7).exponential(1.0, 50)
    with pytest.raises(ArgumentError, match="statistic"):
        gof("exponential", x, statistic="cvm")
    with pytest.raises(ArgumentError, match="replicates"):
        gof("exponential", x, replicates=5)
    with pytest.raises(ArgumentError, match="marginal form"):
        gof("joint", x)


def test_executor_gives_the_same_null_law():
    """The replicates' refits on an executor (a process pool) give the serial null draws bit
    for bit: the data sets are drawn here in order; a failed refit is counted either way."""
    from concurrent.futures import ProcessPoolExecutor

    x = np.random.default_rng(8).weibull(1.3, 400)
    serial = gof("q-model", x, replicates=19, seed=3)
    with ProcessPoolExecutor(2) as pool:
        par = gof("q-model", x, replicates=19, seed=3, executor=pool)
    np.testing.assert_array_equal(par.null, serial.null)
    assert (par.value, par.p_value, par.failed) == (serial.value, serial.p_value, serial.failed)
