"""The literature's forms (maxforce.forms) against mpmath quadrature, closed forms and sampling."""
from __future__ import annotations


import mpmath as mp
import numpy as np
import pytest
from scipy import stats

from maxforce import blair, qmodel, radjai_roux

mp.mp.dps = 40


def _mp_blair(b, c, d):
    b, c, d = mp.mpf(b), mp.mpf(c), mp.mpf(d)
    f = lambda x: (1 - b * mp.exp(-c * x * x)) * mp.exp(-d * x)  # noqa: E731
    Z = mp.quad(f, [0, 1, 10, mp.inf])
    return f, Z


def _mp_rr(al, be):
    al, be = mp.mpf(al), mp.mpf(be)
    f = lambda x: x**al if x < 1 else mp.exp(be * (1 - x))  # noqa: E731
    Z = mp.quad(f, [0, 1]) + mp.quad(f, [1, mp.inf])
    return f, Z


BLAIR = [(0.8, 2.0, 1.3), (-0.5, 2.0, 1.3), (1.0, 1e-6, 1.0), (1.0, 1e-3, 2.0), (0.999, 0.01, 0.7),
         (1.0, 50.0, 0.5), (0.3, 0.02, 0.1), (1.0, 0.02, 0.1)]


@pytest.mark.parametrize("b,c,d", BLAIR)
def test_blair_against_mpmath(b, c, d):
    f, Z = _mp_blair(b, c, d)
    dist = blair(b, c, d)
    for x in (0.05, 0.7, 3.0, 25.0):
        ref = mp.log(f(mp.mpf(x)) / Z)
        assert float(dist.logpdf(x)) == pytest.approx(float(ref), rel=1e-12, abs=1e-12)
        sf = mp.quad(f, [x, x + 10, mp.inf]) / Z
        assert float(dist.logsf(x)) == pytest.approx(float(mp.log(sf)), rel=1e-11, abs=1e-12)
    for n in (1, 2, 3):
        ref = mp.quad(lambda x: x**n * f(x), [0, 1, 10, mp.inf]) / Z
        assert float(dist.moment(n)) == pytest.approx(float(ref), rel=1e-10)


def test_blair_gamma3_limit_is_stable():
    """b = 1, c -> 0: the density tends to c x^2 exp(-d x)/Z, the gamma with k = 3."""
    d = 1.7
    g = stats.gamma(3, scale=1 / d)
    x = np.array([0.01, 0.5, 2.0, 9.0])
    prev = None
    for c in (1e-6, 1e-9, 1e-12, 1e-15):
        bl = blair(1.0, c, d)
        err = np.max(np.abs(bl.logpdf(x) - g.logpdf(x)))
        # the leading corrections are O(c x^2) and O(c / d^2): they shrink with c, with no
        # cancellation noise left when c is far below double precision's 1e-16 relative to 1
        assert err < c * (x.max() ** 2 + 30 / d**2) + 1e-13
        assert np.allclose(bl.sf(x), g.sf(x), rtol=30 * c + 1e-13)
        assert bl.mean() == pytest.approx(3 / d, rel=30 * c + 1e-13)
        if prev is not None:
            assert err <= prev
        prev = err


@pytest.mark.parametrize("al,be", [(-0.3, 1.7), (0.8, 3.0), (-0.999999, 0.5), (4.0, 20.0)])
def test_radjai_roux_against_mpmath(al, be):
    A, B = mp.mpf(al), mp.mpf(be)

    def integral(g, hi=mp.inf):
        """int_0^hi f(x) g(x) dx, f the unnormalized form; below 1 with x = u^(1/(alpha+1)),
        which takes the (integrable) singularity of x^alpha at 0 out of the integrand."""
        top = min(mp.mpf(hi), 1)
        lo = mp.quad(lambda u: g(u ** (1 / (A + 1))), [0, top ** (A + 1)]) / (A + 1)
        up = mp.quad(lambda x: mp.exp(B * (1 - x)) * g(x), [1, hi]) if hi > 1 else 0
        return lo + up

    Z = integral(lambda x: 1)
    dist = radjai_roux(al, be)
    for x in (1e-3, 0.4, 1.0, 2.5, 30.0):
        X = mp.mpf(x)
        ref = (A * mp.log(X) if x < 1 else B * (1 - X)) - mp.log(Z)
        assert float(dist.logpdf(x)) == pytest.approx(float(ref), rel=1e-12, abs=1e-12)
        assert float(dist.cdf(x)) == pytest.approx(float(integral(lambda t: 1, X) / Z), rel=1e-11)
    for n in (1, 2, 3):
        assert float(dist.moment(n)) == pytest.approx(float(integral(lambda x: x**n) / Z), rel=1e-11)
    logp = lambda x: (A * mp.log(x) if x < 1 else B * (1 - x)) - mp.log(Z)  # noqa: E731
    ent = -integral(logp) / Z
    assert float(dist.entropy()) == pytest.approx(float(ent), rel=1e-9, abs=1e-10)
    q = np.array([1e-9, 0.2, 0.7, 1 - 1e-9])
    x = dist.ppf(q)
    ok = x > 1e-280   # alpha -> -1: the lower quantiles are below the smallest double
    assert ok[-1] and (ok.all() or al < -0.99)
    assert np.allclose(dist.cdf(x[ok]), q[ok], rtol=1e-10)
    assert np.allclose(dist.sf(dist.isf(q[ok])), q[ok], rtol=1e-10)


def test_radjai_roux_mean_one_curve():
    al = np.array([-0.5, 0.0, 1.3])
    be = np.sqrt((al + 1) * (al + 2))
    assert np.allclose(radjai_roux.mean(al, be), 1.0, rtol=1e-14)


@pytest.mark.parametrize("k", [0.3, 1.0, 2.5, 40.0])
def test_qmodel_against_mpmath(k):
    d = qmodel(k)
    kk = mp.mpf(k)
    f = lambda x: kk**kk * x ** (kk - 1) * mp.exp(-kk * x) / mp.gamma(kk)  # noqa: E731
    for x in (0.01, 0.5, 1.0, 3.0):
        assert float(d.logpdf(x)) == pytest.approx(float(mp.log(f(mp.mpf(x)))), rel=1e-13)
        assert float(d.sf(x)) == pytest.approx(float(mp.gammainc(kk, kk * x, regularized=True)),
                                               rel=1e-11)
    m, v, s, ku = d.stats("mvsk")
    assert (m, v) == (pytest.approx(1.0), pytest.approx(1 / k))
    assert float(d.moment(3)) == pytest.approx(float(mp.quad(lambda x: x**3 * f(x), [0, 1, mp.inf])),
                                               rel=1e-10)
    assert float(d.entropy()) == pytest.approx(float(stats.gamma(k, scale=1 / k).entropy()), rel=1e-12)


def test_support_and_domain():
    assert qmodel.support(2.0) == (0.0, np.inf) and radjai_roux.support(0.5, 1.0) == (0.0, np.inf)
    assert blair.support(1.0, 1.0, 1.0) == (0.0, np.inf)
    assert np.isnan(blair.pdf(1.0, 1.5, 1.0, 1.0)) and np.isnan(radjai_roux.pdf(0.5, -1.0, 1.0))
    assert np.isnan(qmodel.pdf(1.0, 0.0))
    assert blair.pdf(0.0, 1.0, 2.0, 1.0) == 0.0   # b = 1: the density vanishes at 0


def test_qmodel_k1_is_the_exponential():
    x = np.linspace(0.1, 20.0, 11)
    assert np.allclose(qmodel(1.0).logpdf(x), stats.expon.logpdf(x), rtol=0, atol=1e-15)
    assert np.allclose(qmodel(1.0 + 1e-12).logpdf(x), stats.expon.logpdf(x), atol=1e-10)


@pytest.mark.parametrize("dist", [qmodel(2.5, scale=2.0), radjai_roux(0.4, 1.6), blair(0.8, 2.0, 1.3),
                                  blair(-0.5, 2.0, 1.3), blair(1.0, 1e-8, 1.0), blair(1.0, 30.0, 0.8)],
                         ids=["q", "rr", "blair", "blair-neg", "blair-gamma3", "blair-exp-prop"])
def test_rvs_follow_the_cdf(dist):
    x = dist.rvs(20_000, random_state=np.random.default_rng(3))
    assert stats.kstest(x, dist.cdf).pvalue > 1e-3
