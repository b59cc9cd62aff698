"""One additive statistics type per family (issue 19 part 2): the statistics of a split
sample summed are those of the whole; a fit from statistics is the fit from the data; the
binned moments of the forms without sufficient statistics sum log f within their stated
bound (against the exact O(n) sum and closed-form polynomials)."""
import math

import numpy as np
import pytest

import maxforce.mapreduce as mr
from maxforce.errors import ArgumentError, DataError
from maxforce.families import Window, get
from maxforce.families.base import refit_quasi_newton
from maxforce.families._sums import (BinnedSums, MarginalSums, interpolation_bound, merge)
from maxforce.families.qmodel import QModelSums

RNG = np.random.default_rng(20261223)
X = RNG.gamma(2.5, 1.3, 6000)


def _split(x, k=7):
    cuts = np.sort(RNG.choice(np.arange(1, x.size), k - 1, replace=False))
    return np.split(x, cuts)


def test_the_families_declare_their_statistics():
    assert get("maxent").stats_type is MarginalSums
    assert get("exponential").stats_type is MarginalSums
    assert get("q-model").stats_type is QModelSums
    assert get("blair").stats_type is BinnedSums and not get("blair").stats_exact
    assert get("weibull").stats_type is BinnedSums and not get("weibull").stats_exact
    assert get("radjai-roux").stats_type is None
    # the map-reduce's statistics are the maxent family's own
    assert mr.MarginalSums is MarginalSums


@pytest.mark.parametrize("threshold, upper", [(None, None), (0.7, None), (0.4, 6.0)])
def test_split_statistics_sum_to_the_whole(threshold, upper):
    for T, fields in ((MarginalSums, "n mean m2 rel_m2 n_excluded"),
                      (QModelSums, "n mean S1 sumlog m2 n_excluded"),
                      (BinnedSums, "n mean m2 rel_m2 n_excluded")):
        whole = T.of(X, threshold=threshold, upper=upper)
        parts = merge([T.of(p, threshold=threshold, upper=upper) for p in _split(X)])
        for f in fields.split():
            assert getattr(parts, f) == pytest.approx(getattr(whole, f), rel=1e-12, abs=1e-9), (T, f)
    q = QModelSums.of(X, threshold=threshold, upper=upper)
    qp = merge([QModelSums.of(p, threshold=threshold, upper=upper) for p in _split(X)])
    assert abs(qp.U - q.U) < 1e-9            # sum (x - m)/m, 0 up to rounding
    b = BinnedSums.of(X, threshold=threshold, upper=upper)
    bp = merge([BinnedSums.of(p, threshold=threshold, upper=upper) for p in _split(X)])
    assert bp.hist.offset == b.hist.offset
    np.testing.assert_array_equal(bp.hist.counts, b.hist.counts)
    np.testing.assert_allclose(bp.W, b.W, rtol=0, atol=1e-9)
    # the basis sums to one: each bin's weights total its count
    np.testing.assert_allclose(b.W.sum(axis=1), b.hist.counts, rtol=1e-12, atol=1e-9)


def test_qmodel_sums_about_the_mean_are_exact_for_any_scale():
    # sum L(x/s) = S1 + n L(m/s) + (1 - m/s) U against the direct sum
    q = merge([QModelSums.of(p) for p in _split(X)])
    for s in (0.3, 3.2, 40.0):
        r = q.mean / s
        direct = np.sum(np.log(X / s) - X / s + 1.0)
        assert q.S1 + q.n * (math.log(r) - r + 1.0) + (1.0 - r) * q.U == pytest.approx(direct, rel=1e-11)


def test_merging_different_windows_or_types_is_refused():
    with pytest.raises(DataError):
        MarginalSums.of(X, threshold=0.1) + MarginalSums.of(X)
    with pytest.raises(DataError):
        QModelSums.of(X, upper=5.0) + QModelSums.of(X)
    with pytest.raises(TypeError):
        MarginalSums.of(X) + QModelSums.of(X)
    with pytest.raises(DataError):
        BinnedSums.of(X, degree=2) + BinnedSums.of(X, degree=3)
    with pytest.raises(ArgumentError):
        merge([])


@pytest.mark.parametrize("name", ["maxent", "exponential", "q-model"])
@pytest.mark.parametrize("threshold", [None, 0.5])
def test_fit_from_merged_statistics_is_the_fit_from_data(name, threshold):
    fam = get(name)
    win = fam.window(X, threshold)
    sw = fam.window_from_stats(merge([fam.stats_of(p, threshold) for p in _split(X)]))
    assert sw.n == win.n and not sw.complete and sw.x.size == 0
    f, fs = fam.fit(win), fam.fit(sw)
    assert fs.loglike == pytest.approx(f.loglike, rel=1e-11)
    np.testing.assert_allclose(fs.values, f.values, rtol=2e-6)
    th = np.asarray(fam.theta_of(f, win), dtype=float)
    assert float(fam.loglike(th, sw)) == pytest.approx(float(fam.loglike(th, win)), rel=1e-12)
    np.testing.assert_allclose(fam.mle(sw), fam.mle(win), rtol=1e-7)


def test_a_family_without_statistics_says_so():
    fam = get("radjai-roux")
    with pytest.raises(ArgumentError, match="no additive statistics"):
        fam.stats_of(X)
    with pytest.raises(ArgumentError):
        fam.window_from_stats(MarginalSums.of(X))
    with pytest.raises(ArgumentError):            # the wrong family's statistics
        get("q-model").window_from_stats(MarginalSums.of(X))


def test_window_count_and_subset():
    fam = get("maxent")
    s = fam.stats_of(X)
    sw = fam.window_from_stats(s, sample=X[:50])
    assert sw.n == X.size and sw.x.size == 50 and not sw.complete
    assert sw.unit == pytest.approx(X.mean(), rel=1e-12)
    sub = fam.window(X).subset(np.arange(10))
    assert sub.n == 10 and sub.complete
    with pytest.raises(ArgumentError):
        fam.window_from_stats(MarginalSums.of(X, threshold=1.0), sample=X[X < 1.0][:3])
    assert isinstance(sw, Window)


# --------------------------------------------------------------------------- binned moments
@pytest.mark.parametrize("degree", [1, 3, 5])
def test_binned_sums_are_exact_for_polynomials_of_their_degree(degree):
    b = BinnedSums.of(X, degree=degree)
    coef = RNG.normal(size=degree + 1)
    poly = np.polynomial.Polynomial(coef)
    assert b.logsum(poly) == pytest.approx(poly(X).sum(), rel=1e-11, abs=1e-8)
    # one degree more is not exact (the test can fail)
    if degree < 5:
        big = np.polynomial.Polynomial(np.r_[np.zeros(degree + 1), 1.0])
        assert abs(b.logsum(big) - big(X).sum()) > 1e-13 * abs(big(X).sum())   # far above rounding


@pytest.mark.parametrize("degree, per_octave", [(2, 16), (3, 32), (4, 8)])
def test_binned_log_x_within_the_interpolation_bound(degree, per_octave):
    x = np.concatenate([RNG.exponential(1.0, 20000), 10.0 ** RNG.uniform(-12, 3, 2000)])
    b = BinnedSums.of(x, degree=degree, per_octave=per_octave)
    err = b.logsum(np.log) - np.log(x).sum()
    bound = interpolation_bound(degree, per_octave)
    assert abs(err) <= x.size * bound
    # and the bound is the remainder's order, not a loose one: the largest error of one
    # force in a bin (the interpolant at that point) within a factor 10 of it
    lo = 2.0 ** (np.floor(np.log2(1.5) * per_octave) / per_octave)
    pts = np.linspace(lo, lo * 2.0 ** (1 / per_octave), 201)[:-1]
    worst = max(abs(BinnedSums.of([v], degree=degree, per_octave=per_octave).logsum(np.log)
                    - math.log(v)) for v in pts)
    assert bound / 10 < worst <= bound


def test_binned_zeros_need_g_at_zero():
    b = BinnedSums.of(np.r_[X, 0.0, 0.0])
    assert b.hist.zeros == 2
    with pytest.raises(ArgumentError):
        b.logsum(np.log)
    assert b.logsum(lambda v: v, zero=0.0) == pytest.approx(X.sum(), rel=1e-12)


BLAIR_POINTS = [np.array([0.8, 2.0, 1.5]), np.array([1.0, 1e-8, 2.0]),   # b = 1, c -> 0: 2 log x
                np.array([1.0, 3.0, 1.0]), np.array([-0.5, 1.0, 0.8])]
WEIBULL_POINTS = [np.array([1.5, 1.0]), np.array([0.4, 1.0]), np.array([4.0, 2.0])]


@pytest.mark.parametrize("name, points", [("blair", BLAIR_POINTS), ("weibull", WEIBULL_POINTS)])
def test_binned_loglike_within_the_stated_accuracy(name, points):
    fam = get(name)
    for th0 in points:
        x = fam.rvs(th0, 20000, RNG, fam.template_window())
        win = fam.window(x)
        bw = fam.binned_view(win)
        assert bw is not None and bw.n == win.n
        # at the data's own law, at its fit and far from it
        th_fit = fam.mle(win)
        for th in (th0, th_fit, th0 * 1.3):
            if not fam.in_domain(th):
                continue
            exact = float(fam.pointwise(th, win).sum())
            binned = float(fam.loglike(th, bw))
            # the log x coefficient is at most |k - 1| (Weibull) or 2 (Blair near 0); the
            # smooth terms' remainder is of the same order: 8 x the log-x bound per force
            assert abs(binned - exact) <= 8 * win.n * interpolation_bound(), (th, binned - exact)


def test_binned_refit_matches_the_exact_refit():
    fam = get("blair")
    x = fam.rvs(np.array([0.8, 2.0, 1.5]), 40000, np.random.default_rng(3), fam.template_window())
    win = fam.window(x)
    assert fam.binned_view(win) is not None
    th_b = fam.mle(win)                                     # on the binned moments
    th_e = refit_quasi_newton(fam, win, [th_b])             # the exact sum's refit
    np.testing.assert_allclose(th_b, th_e, rtol=1e-4)
    # log L at the binned optimum is within the likelihood's accuracy of the exact maximum
    ll_e = float(fam.loglike(th_e, win))
    assert ll_e - float(fam.loglike(th_b, win)) < 1e-3


def test_small_windows_refit_exactly():
    fam = get("weibull")
    win = fam.window(X[:300])
    assert fam.binned_view(win) is None


@pytest.mark.parametrize("e", [-200, -181, 0, 197, 250])
def test_statistics_are_scale_free(e):
    """The families read only scale-free statistics: the window of forces times 10^e gives the
    same normalized moments, merged or not (m2 itself under/overflows beyond 1e+-154)."""
    y = X * 10.0**e
    for T in (MarginalSums, QModelSums):
        a = merge([T.of(p) for p in _split(y)])
        b = merge([T.of(p) for p in _split(X)])
        rel = "rel_m2" if T is MarginalSums else "m2"
        assert getattr(a, rel) == pytest.approx(getattr(b, rel), rel=1e-11)
        assert a.mean == pytest.approx(b.mean * 10.0**e, rel=1e-13)
    fam = get("maxent")
    assert float(fam.loglike(fam.mle(fam.window(y)), fam.window(y))) == pytest.approx(
        float(fam.loglike(fam.mle(fam.window(X)), fam.window(X))) - X.size * e * math.log(10), rel=1e-9)
