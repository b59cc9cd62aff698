"""The literature's forms (maxforce.forms) against mpmath quadrature, closed forms and sampling."""
from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from scipy import stats

from maxforce import blair, maxent_marginal, qmodel, radjai_roux
from maxforce.errors import NotNormalizable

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
    assert blair.pdf(0.0, 1.0, 2.0, 1.0) == 0.0   # b = 1: the density vanishes at 0


@pytest.mark.parametrize("call,names", [
    (lambda: blair.pdf(1.0, 1.5, 1.0, 1.0), "b"), (lambda: blair(1.0, 0.0, 2.0), "c"),
    (lambda: blair(0.5, 1.0, -1.0).mean(), "d"), (lambda: blair.cdf(1.0, np.nan, 1.0, 1.0), "b"),
    (lambda: radjai_roux.pdf(0.5, -1.0, 1.0), "alpha"), (lambda: radjai_roux(0.5, 0.0), "beta"),
    (lambda: radjai_roux.sf(0.5, [0.3, -2.0], 1.0), "alpha"), (lambda: qmodel.pdf(1.0, 0.0), "k"),
    (lambda: qmodel(-1.0), "k"), (lambda: qmodel(np.inf).mean(), "k"),
    (lambda: maxent_marginal(-1.0, 0.0), "la")])
def test_invalid_shapes_raise_one_error(call, names):
    """One rule for every family (issue 22): invalid shapes raise NotNormalizable (a
    ValueError) naming them and their values, never scipy's nan."""
    with pytest.raises(NotNormalizable) as e:
        call()
    assert names in e.value.params and names in str(e.value)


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


# --- far parameters and far data (issue 22) --------------------------------------------------
class _BlairRef:
    """Blair's form at 50 digits, independent of maxforce's formulas: for ``gamma = c/d^2 <
    1e-3`` the dip expanded in c, ``int_x^inf s^n (1 - e^{-c s^2}) e^{-d s} ds = sum_j>=1
    (-1)^(j+1) c^j / j! Gamma(n + 2j + 1, d x) / d^(n+2j+1)`` (40 terms; resolves c down to
    the smallest subnormal), else the closed form ``e^{-dx}/d - sqrt(pi/(4c)) e^{y^2}
    erfc(y + sqrt(c) x)`` and quadrature for the moments."""

    def __init__(self, b, c, d):
        self.b, self.c, self.d = (mp.mpf(v) for v in (b, c, d))
        self.series = c / d**2 < 1e-3
        with mp.workdps(50):
            self.Z = self.tail(0, 0)

    def tail(self, x, n):
        """``int_x^inf s^n (1 - b e^{-c s^2}) e^{-d s} ds``."""
        b, c, d = self.b, self.c, self.d
        with mp.workdps(50):
            X = mp.mpf(x)
            expo = mp.gammainc(n + 1, d * X) / d ** (n + 1)
            if self.series:
                dip = mp.fsum((-1) ** (j + 1) * c**j / mp.factorial(j)
                              * mp.gammainc(n + 2 * j + 1, d * X) / d ** (n + 2 * j + 1)
                              for j in range(1, 41))
            elif n == 0:
                y = d / (2 * mp.sqrt(c))
                dip = mp.exp(-d * X) / d - mp.sqrt(mp.pi / (4 * c)) * mp.exp(y * y) \
                    * mp.erfc(y + mp.sqrt(c) * X)
            else:
                g = lambda s: s**n * -mp.expm1(-c * s * s) * mp.exp(-d * s)  # noqa: E731
                pts = sorted({X, X + 1 / mp.sqrt(c), X + 10 / mp.sqrt(c), X + 1 / d,
                              X + 10 / d, X + 100 / d})
                dip = mp.quad(g, pts + [mp.inf])
            return (1 - b) * expo + b * dip

    def logpdf(self, x):
        with mp.workdps(50):
            X = mp.mpf(x)
            h = (1 - self.b) - self.b * mp.expm1(-self.c * X * X)
            return mp.log(h) - self.d * X - mp.log(self.Z)

    def logsf(self, x):
        with mp.workdps(50):
            return mp.log(self.tail(x, 0) / self.Z)

    def moments(self):
        with mp.workdps(50):
            m1, m2 = self.tail(0, 1) / self.Z, self.tail(0, 2) / self.Z
            return m1, m2 - m1 * m1


@pytest.mark.parametrize("b", [1.0, 0.5, -0.5])
@pytest.mark.parametrize("c", [1e-6, 1e-30, 1e-100, 1e-250, 1e-310, 5e-324])
def test_blair_small_c_against_mpmath(b, c):
    """c -> 0 (b = 1: the gamma-3 limit) exact for every c down to the smallest subnormal:
    logpdf, logsf to 1e-12 (absolute below 1), mean and variance to 1e-12 relative;
    blair(1, 1e-250, 2).pdf was inf."""
    d = 2.0
    R = _BlairRef(b, c, d)
    dist = blair(b, c, d)
    for x in (1e-40, 0.01, 1.0, 9.0, 300.0):
        assert float(dist.logpdf(x)) == pytest.approx(float(R.logpdf(x)), rel=1e-12, abs=1e-12), x
        assert float(dist.logsf(x)) == pytest.approx(float(R.logsf(x)), rel=1e-12, abs=1e-12), x
    m1, var = R.moments()
    assert float(dist.mean()) == pytest.approx(float(m1), rel=1e-12)
    assert float(dist.var()) == pytest.approx(float(var), rel=1e-11)
    assert np.isfinite(dist.pdf(1.0)) and dist.pdf(1.0) > 0
    x = dist.rvs(2000, random_state=np.random.default_rng(5))
    assert np.all(np.isfinite(x)) and stats.kstest(x, dist.cdf).pvalue > 1e-3


@pytest.mark.parametrize("b,c,d", [(0.8, 1e-20, 1e-8), (1.0, 1e10, 1e2), (0.3, 1e6, 1e-3),
                                   (-0.5, 1e-200, 1e-90), (1.0, 1e-300, 1e150)])
def test_blair_far_parameters_against_mpmath(b, c, d):
    """d is a pure scale (the shape depends on c/d^2 alone): far c and d, far data."""
    R = _BlairRef(b, c, d)
    dist = blair(b, c, d)
    m1, var = R.moments()
    assert float(dist.mean()) == pytest.approx(float(m1), rel=1e-12)
    assert float(dist.var()) == pytest.approx(float(var), rel=1e-11)
    for t in (1e-3, 0.7, 4.0, 60.0):
        x = float(t * m1)
        assert float(dist.logpdf(x)) == pytest.approx(float(R.logpdf(x)), rel=1e-12, abs=1e-12), x
        assert float(dist.logsf(x)) == pytest.approx(float(R.logsf(x)), rel=1e-12, abs=1e-12), x


@pytest.mark.parametrize("k", [1e-300, 1e-10, 0.3, 9.99, 10.0, 1e3, 1e12, 1e24, 1e100, 1e300])
def test_qmodel_logpdf_far_k_against_mpmath(k):
    """k log k - gammaln(k) by Stirling's series and k (log x - x + 1) by log1pmx: exact
    for k to 1e300, where the direct sum of terms of size k log k cancels to O(1)."""
    kk = mp.mpf(k)
    with mp.workdps(60 + max(0, int(math.log10(k)))):   # k log k cancels to O(1)
        c = kk * mp.log(kk) - mp.loggamma(kk)
        for x in (1e-300, 1e-5, 0.3, 1 - 1e-8, 1.0, 1 + 1e-13, 1.7, 1e5, 1e300):
            X = mp.mpf(x)
            ref = c + (kk - 1) * mp.log(X) - kk * X
            got = float(qmodel.logpdf(x, k))
            if abs(ref) > 1.7e308:
                assert got == -np.inf
            else:
                assert got == pytest.approx(float(ref), rel=1e-13, abs=1e-13), (k, x)


def test_qmodel_loglike_tiny_spread_against_mpmath():
    """Forces spread by 1e-12 (k ~ 1e24): the log-likelihood at the fit is the mpmath sum
    (was 8.4e8 against -3.3e7: the sufficient statistics sum x, sum log x cancelled)."""
    from maxforce import families
    fam = families.get("q-model")
    y = 1 + 1e-12 * np.random.default_rng(1).standard_normal(300)
    f = fam.fit(y)
    assert np.all(np.isfinite(f.theta)) and f.theta[0] > 1e20
    k, s = (mp.mpf(v) for v in f.theta)
    with mp.workdps(200):
        ref = sum(k * mp.log(k) - mp.loggamma(k) + (k - 1) * mp.log(mp.mpf(v) / s)
                  - k * mp.mpf(v) / s - mp.log(s) for v in y)
    assert f.loglike == pytest.approx(float(ref), rel=1e-12)


def _unit_check(name, x, e, rtol):
    from maxforce import families
    fam = families.get(name)
    f0, f1 = fam.fit(x), fam.fit(x * 10.0**e)
    th1 = np.array(f1.theta, dtype=float)
    if fam.scaled:
        th1[-1] /= 10.0**e
    assert np.all(np.isfinite(th1)), th1
    if f0.converged:
        np.testing.assert_allclose(th1, f0.theta, rtol=rtol)
    else:
        # a fit on the boundary of the domain (Blair's on gamma data: b -> 1, c -> 0, the
        # Hessian singular) has a direction in which the likelihood is flat to the optimizer's
        # tolerance (c at 1e-13 or 7e-14 alike): the unit invariance there is of the fitted
        # law, the same density at every observation, and of the identified parameters
        np.testing.assert_allclose(th1[f0.stderr > 0], f0.theta[f0.stderr > 0], rtol=rtol)
        lp0 = f0.dist.logpdf(x)
        lp1 = f1.dist.logpdf(x * 10.0**e) + e * np.log(10.0)
        np.testing.assert_allclose(lp1, lp0, rtol=rtol, atol=rtol)
    assert f1.loglike + x.size * e * np.log(10.0) == pytest.approx(f0.loglike, rel=1e-9, abs=1e-9)
    assert f1.converged == f0.converged
    assert f1.unit == pytest.approx(f0.unit * 10.0**e, rel=1e-12)


_X_Q = qmodel(2.5).rvs(400, random_state=np.random.default_rng(11))


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=4, deadline=None)
@given(st.integers(-300, 300))
def test_form_fits_unit_invariant(e):
    """The exponential and q-model fits of forces scaled by 10^e (e = -300..300): the same
    parameters to the optimizer's tolerance, the log-likelihood shifted by -n e log 10 (a
    density in force units), the same convergence verdict (k was nan at 1e200)."""
    for name in ("exponential", "q-model"):
        _unit_check(name, _X_Q, e, 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["radjai-roux", "blair"])
@pytest.mark.parametrize("e", [-300, -150, 200, 300])
def test_form_fits_unit_invariant_slow(name, e):
    _unit_check(name, _X_Q, e, 1e-5)


@pytest.mark.parametrize("k", [0.3, 1.0, 2.5, 40.0, 1e4])
def test_qmodel_tails_beyond_underflow_against_mpmath(k):
    """log sf and log cdf where the regularized incomplete gammas underflow (Legendre's
    continued fraction above, the power series below): finite and right to 1e-12 (they were
    -inf), and where they do not, scipy's values."""
    for x in (1e-200, 1e-30, 1e-5, 0.5, 2.0, 30.0, 300.0, 3e4, 1e8):
        with mp.workdps(60):
            K, X = mp.mpf(k), mp.mpf(x)
            rs = mp.log(mp.gammainc(K, K * X, mp.inf, regularized=True))
            rc = mp.log(mp.gammainc(K, 0, K * X, regularized=True))
        assert float(qmodel.logsf(x, k)) == pytest.approx(float(rs), rel=1e-12, abs=1e-12), x
        assert float(qmodel.logcdf(x, k)) == pytest.approx(float(rc), rel=1e-12, abs=1e-12), x
