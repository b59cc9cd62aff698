"""scipy.stats' own generic continuous-distribution checks, run on maxent_marginal.

The check_* functions come from scipy's test suite (scipy/stats/tests), called
the way scipy's test_cont_basic and test_moments call them, on a parameter grid
that includes the hard regimes: near-exponential (lb -> 0), deep right-tail
truncation (y >> 1), a narrow Gaussian far from 0 (y << -1) and the exponential.
Left out: check_cmplx_deriv (complex-step derivatives; like 40 of scipy's own
distributions, the log-space kernels are real-only).
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import stats

ct = pytest.importorskip("scipy.stats.tests.common_tests")
cb = pytest.importorskip("scipy.stats.tests.test_continuous_basic")

from maxforce import maxent_marginal  # noqa: E402

GRID = [
    (-0.65, 0.58), (0.64, 0.11), (-2.81, 1.54), (0.1, 0.28),  # the paper's fits
    (0.97, 0.01), (1.0, 1e-8), (300.0, 0.5), (-1e3, 1e2),    # hard regimes
    (1.0, 0.0), (0.0, 1.0), (-30.0, 1.0),
]
IDS = [f"la={a:g},lb={b:g}" for a, b in GRID]
NAME = "maxent_marginal"


@pytest.mark.parametrize("arg", GRID, ids=IDS)
def test_cont_basic(arg):
    distfn = maxent_marginal
    rng = np.random.default_rng(7654565)
    rvs = distfn.rvs(*arg, size=1000, random_state=rng)
    m, v = distfn.stats(*arg)
    cb.check_sample_meanvar_(m, v, rvs, rng)
    cb.check_cdf_ppf(distfn, arg, NAME)
    cb.check_sf_isf(distfn, arg, NAME)
    cb.check_cdf_sf(distfn, arg, NAME)
    cb.check_ppf_isf(distfn, arg, NAME)
    cb.check_pdf(distfn, arg, NAME)
    cb.check_pdf_logpdf(distfn, arg, NAME)
    if distfn.pdf(0.0, *arg) > 0:
        # scipy's check drops pdf == 0 but not the (correctly finite) logpdf there
        cb.check_pdf_logpdf_at_endpoints(distfn, arg, NAME)
    else:
        assert np.isfinite(distfn.logpdf(0.0, *arg))
    cb.check_cdf_logcdf(distfn, arg, NAME)
    cb.check_sf_logsf(distfn, arg, NAME)
    cb.check_ppf_broadcast(distfn, arg, NAME)
    cb.check_distribution_rvs(lambda x, *a: distfn.cdf(x, *a), arg, 0.01, rvs)
    meths = [distfn.pdf, distfn.logpdf, distfn.cdf, distfn.logcdf, distfn.logsf]
    ct.check_named_args(distfn, float(distfn.median(*arg)), arg, (0, 1), meths)
    ct.check_random_state_property(distfn, arg)
    ct.check_pickling(distfn, arg)
    ct.check_freezing(distfn, arg)
    ct.check_entropy(distfn, arg, NAME)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if arg != (-1e3, 1e2):
            ct.check_private_entropy(distfn, arg, stats.rv_continuous)
        else:
            # scipy's generic quad over [0, inf) misses a peak of width 0.07 at x = 5
            # (it returns ~0): integrate over the peak instead
            from scipy.integrate import quad
            mu, sd = distfn.mean(*arg), distfn.std(*arg)
            h = quad(lambda x: -distfn.pdf(x, *arg) * distfn.logpdf(x, *arg),
                     mu - 30 * sd, mu + 30 * sd, epsabs=0, epsrel=1e-12)[0]
            assert distfn.entropy(*arg) == pytest.approx(h, rel=1e-10)
        ct.check_entropy_vect_scale(distfn, arg)
    cb.check_retrieving_support(distfn, arg)
    ct.check_edge_support(distfn, arg)
    ct.check_meth_dtype(distfn, arg, meths)
    ct.check_ppf_dtype(distfn, arg)
    cb.check_ppf_private(distfn, arg, NAME)


@pytest.mark.parametrize("arg", GRID, ids=IDS)
def test_moments(arg):
    distfn = maxent_marginal
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m, v, s, k = distfn.stats(*arg, moments="mvsk")
        ct.check_normalization(distfn, arg, NAME)
        ct.check_moment(distfn, arg, m, v, NAME)
        ct.check_mean_expect(distfn, arg, m, NAME)
        ct.check_var_expect(distfn, arg, m, v, NAME)
        ct.check_skew_expect(distfn, arg, m, v, s, NAME)
        ct.check_kurt_expect(distfn, arg, m, v, k, NAME)
        ct.check_munp_expect(distfn, arg, NAME)
        cb.check_loc_scale(distfn, arg, m, v, NAME)


@pytest.mark.parametrize("arg", GRID, ids=IDS)
def test_rvs_broadcast(arg):
    la = np.array([arg[0], arg[0]])[:, None]
    lb = np.array([arg[1]])
    out = maxent_marginal.rvs(la, lb, size=(2, 3), random_state=1)
    assert out.shape == (2, 3) and np.all(out >= 0)


def test_frozen_methods_broadcast():
    d = maxent_marginal([[-0.65], [0.97]], [0.58, 0.01, 0.2])  # shapes (2,1) x (3,)
    assert d.mean().shape == (2, 3)
    x = np.linspace(0, 3, 4)
    assert maxent_marginal.pdf(x[:, None], -0.65, [0.58, 0.1]).shape == (4, 2)
    lo, hi = maxent_marginal(-0.65, 0.58).interval(0.9)
    assert 0 < lo < hi
    assert maxent_marginal(-0.65, 0.58).support() == (0.0, np.inf)
    e = maxent_marginal(-0.65, 0.58).expect(lambda x: x**2)
    d0 = maxent_marginal(-0.65, 0.58)
    assert e == pytest.approx(d0.var() + d0.mean() ** 2, rel=1e-10)


@pytest.mark.parametrize("la, lb, what", [
    (1.0, -0.1, "lb must be >= 0"), (0.0, 0.0, "needs la > 0"), (-1.0, 0.0, "needs la > 0"),
    (np.nan, 1.0, "finite"),
])
def test_invalid_shapes_raise(la, lb, what):
    with pytest.raises(ValueError, match=what):
        maxent_marginal(la, lb)
    with pytest.raises(ValueError, match=what):
        maxent_marginal.pdf(1.0, la, lb)
