"""The paper's fitting method (maxforce.histfit): least squares on the normalized histogram.

References are independent: scipy.optimize.curve_fit on the same histogram, scipy.integrate.quad
for the unit-mean map, Monte Carlo spreads of repeated fits for the standard errors, the
maxent density's own logpdf for the log-likelihood. The bias/variance/coverage study at the
paper's table points is benchmarks/histfit_study.py (docs/marginal.md); a small version is here.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from maxforce import FitError, MarginalFit, fit_marginal, maxent_marginal
from maxforce.errors import ArgumentError
from maxforce.histfit import HistogramFit, fit_histogram, unit_mean_multipliers
from maxforce.paper import PAPER_TABLE

PRINTED = [v for comps in PAPER_TABLE.values() for v in comps.values()]


def _sample(la, lb, n, seed, scale=2.5):
    return maxent_marginal(la, lb, scale=scale).rvs(n, random_state=np.random.default_rng(seed))


# --------------------------------------------------------------------------- the unit-mean map
@pytest.mark.parametrize("la, lb", PRINTED)
def test_unit_mean_map_gives_mean_one(la, lb):
    """(la m, lb m^2) has mean 1, with m the printed density's mean by quadrature."""
    w = lambda x, k: x**k * math.exp(-la * x - lb * x * x)  # noqa: E731
    z = integrate.quad(w, 0, np.inf, args=(0,), epsabs=0, epsrel=1e-13)[0]
    m_ref = integrate.quad(w, 0, np.inf, args=(1,), epsabs=0, epsrel=1e-13)[0] / z
    la1, lb1, m = unit_mean_multipliers(la, lb)
    assert m == pytest.approx(m_ref, rel=1e-11)
    w1 = lambda x, k: x**k * math.exp(-la1 * x - lb1 * x * x)  # noqa: E731
    mean1 = integrate.quad(w1, 0, np.inf, args=(1,), epsrel=1e-13)[0] / integrate.quad(
        w1, 0, np.inf, args=(0,), epsrel=1e-13)[0]
    assert mean1 == pytest.approx(1.0, rel=1e-11)
    # the same law on the rescaled axis: p1(y) = m p(m y)
    y = np.array([0.05, 0.5, 1.0, 2.0, 3.5])
    np.testing.assert_allclose(maxent_marginal(la1, lb1).pdf(y), m * maxent_marginal(la, lb).pdf(m * y),
                               rtol=1e-12)


def test_unit_mean_map_is_what_the_fit_reports():
    f = fit_histogram(_sample(-0.65, 0.58, 3000, 1))
    la1, lb1, m = unit_mean_multipliers(f.la_fit, f.lb_fit)
    assert (f.la, f.lb) == pytest.approx((la1, lb1), rel=1e-13)
    assert f.scale == pytest.approx(m * f.x_unit, rel=1e-13)
    assert float(f.dist.mean()) == pytest.approx(f.scale, rel=1e-12)


# --------------------------------------------------------------------------- the optimum
def _curve_fit(f):
    """An independent fit of the same histogram: scipy.optimize.curve_fit, no bounds."""
    e = f.edges
    c = 0.5 * (e[1:] + e[:-1])
    if f.evaluate == "center":
        def model(k, la, lb):
            return maxent_marginal(la, lb).pdf(c[k.astype(int)])
    else:
        def model(k, la, lb):
            d = maxent_marginal(la, lb)
            k = k.astype(int)
            return (d.sf(e[k]) - d.sf(e[k + 1])) / (e[k + 1] - e[k])
    k = np.flatnonzero(f.used).astype(float)
    y = f.hist[f.used]
    if f.density == "log":
        p, pcov = optimize.curve_fit(lambda k, a, b: np.log(model(k, a, b)), k, np.log(y),
                                     p0=(f.la_fit + 0.05, f.lb_fit * 1.05), xtol=1e-13, ftol=1e-13)
    else:
        p, pcov = optimize.curve_fit(model, k, y, p0=(f.la_fit + 0.05, f.lb_fit * 1.05), xtol=1e-13,
                                     ftol=1e-13)
    return p, pcov


@pytest.mark.parametrize("la, lb, kw", [(-0.99, 0.69, {}), (0.65, 0.10, {}),
                                        (-0.44, 0.48, {"evaluate": "average"}),
                                        (-0.44, 0.48, {"density": "log", "width": 0.2}),
                                        (-0.99, 0.69, {"threshold": 1.0})])
def test_optimum_and_jacobian_se_equal_curve_fit(la, lb, kw):
    """The LSQ optimum and its Jacobian covariance are curve_fit's on the same histogram."""
    f = fit_histogram(_sample(la, lb, 4000, 2), **kw)
    if "threshold" in kw:
        # the window's model divides by P(x >= t/<F>): compare the reference on that model
        tx = f.edges[0]
        e = f.edges
        c = 0.5 * (e[1:] + e[:-1])
        p, pcov = optimize.curve_fit(
            lambda k, a, b: maxent_marginal(a, b).pdf(c[k.astype(int)]) / maxent_marginal(a, b).sf(tx),
            np.arange(c.size, dtype=float), f.hist, p0=(f.la_fit + 0.05, f.lb_fit * 1.05),
            xtol=1e-13, ftol=1e-13)
    else:
        p, pcov = _curve_fit(f)
    np.testing.assert_allclose((f.la_fit, f.lb_fit), p, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f.cov_fit, pcov, rtol=1e-3, atol=1e-9)
    assert f.converged and not f.on_boundary and f.dof == int(f.used.sum()) - 2


def test_histogram_and_binning_as_stated():
    x = _sample(-0.65, 0.58, 2000, 3)
    f = fit_histogram(x)
    xs = x / x.mean()
    assert f.x_unit == pytest.approx(x.mean(), rel=1e-14)
    np.testing.assert_allclose(np.diff(f.edges), 0.1, rtol=1e-12)
    assert f.edges[0] == 0 and f.edges[-2] <= xs.max() < f.edges[-1]
    counts, _ = np.histogram(xs, f.edges)
    np.testing.assert_allclose(f.hist, counts / (x.size * 0.1), rtol=1e-12)
    # integer bins over a range; points outside still normalize the density
    g = fit_histogram(x, bins=20, range=(0.0, 2.0))
    assert g.edges.size == 21 and g.n_outside_range == int(np.sum(xs >= 2.0)) > 0
    assert g.hist.sum() * 0.1 == pytest.approx(1 - g.n_outside_range / x.size, rel=1e-12)
    h = fit_histogram(x, bins=np.linspace(0, 3, 16))
    assert h.edges.size == 16
    # a range off the width's grid: the last bin is narrower, the density per its own width
    k = fit_histogram(x, range=(0.0, 2.05))
    np.testing.assert_allclose(np.diff(k.edges), [0.1] * 20 + [0.05], rtol=1e-9)
    c2, _ = np.histogram(xs, k.edges)
    np.testing.assert_allclose(k.hist, c2 / (x.size * np.diff(k.edges)), rtol=1e-12)
    # with an upper limit the default bins stop at it
    up = 2.0 * x.mean()
    u = fit_histogram(x, upper=up)
    assert u.x_unit == pytest.approx(x[x < up].mean(), rel=1e-14)
    assert u.edges[-1] == pytest.approx(up / u.x_unit, rel=1e-12) and u.n_excluded == int(np.sum(x >= up))


# --------------------------------------------------------------------------- errors and recovery
@pytest.mark.parametrize("la, lb", [(-0.99, 0.69), (0.65, 0.10), (0.1, 0.28)])
def test_recovers_known_multipliers_within_stated_error(la, lb):
    """N = 30000 from a known unit-mean density: the bin-mean fit's multipliers lie within 3
    sandwich s.e. of the truth."""
    la1, lb1, _ = unit_mean_multipliers(la, lb)
    f = fit_histogram(_sample(la1, lb1, 30_000, 4), evaluate="average")
    z = (np.array([f.la, f.lb]) - (la1, lb1)) / f.stderr_sandwich[:2]
    assert np.all(np.abs(z) < 3), z


def test_bootstrap_se_against_the_sandwich():
    """The bootstrap (40 resamples: its s.e. are good to ~11%) and the sandwich s.e. agree
    within 30%, for (la_fit, lb_fit) and for the unit-mean (la, lb)."""
    la1, lb1, _ = unit_mean_multipliers(0.65, 0.10)
    f = fit_histogram(_sample(la1, lb1, 10_000, 5), bootstrap=40, random_state=5)
    np.testing.assert_allclose(f.stderr_fit_sandwich, f.stderr_fit_bootstrap, rtol=0.3)
    np.testing.assert_allclose(f.stderr_sandwich[:2], f.stderr_bootstrap[:2], rtol=0.3)
    # the curve_fit Jacobian s.e. are well below both here (0.6-0.65 of the spread in
    # benchmarks/histfit_study.py at this point)
    assert np.all(f.stderr_fit < 0.85 * f.stderr_fit_bootstrap)
    assert f.n_bootstrap == 40 and f.n_bootstrap_failed == 0
    assert "bootstrap" in str(f) and "least squares" in str(f)


def test_standard_errors_against_the_spread_of_repeated_fits():
    """60 repeated fits of 2000 points (the s.d. of an s.d. from 60 draws: ~9%): the sandwich
    and the bootstrap s.e. match the Monte Carlo spread within 25%; the curve_fit Jacobian
    s.e. understates it (it takes the bins' errors as equal and independent)."""
    la1, lb1, _ = unit_mean_multipliers(-0.99, 0.69)
    d = maxent_marginal(la1, lb1)
    rng = np.random.default_rng(6)
    est, se_j, se_s = [], [], []
    for _ in range(60):
        f = fit_histogram(d.rvs(2000, random_state=rng))
        est.append((f.la_fit, f.lb_fit))
        se_j.append(f.stderr_fit)
        se_s.append(f.stderr_fit_sandwich)
    sd = np.std(est, axis=0, ddof=1)
    np.testing.assert_allclose(np.mean(se_s, axis=0), sd, rtol=0.25)
    assert np.all(np.mean(se_j, axis=0) < 0.9 * sd)
    b = fit_histogram(d.rvs(2000, random_state=rng), bootstrap=60, random_state=7)
    np.testing.assert_allclose(b.stderr_fit_bootstrap, sd, rtol=0.25)


def test_mle_is_the_more_efficient():
    """Same samples, both methods: the MLE's spread is smaller (Cramer-Rao)."""
    la1, lb1, _ = unit_mean_multipliers(-0.44, 0.48)
    d = maxent_marginal(la1, lb1)
    rng = np.random.default_rng(8)
    h, m = [], []
    for _ in range(60):
        x = d.rvs(3000, random_state=rng)
        h.append(fit_marginal(x, method="histogram").la)
        m.append(fit_marginal(x).la)
    assert np.std(m, ddof=1) < np.std(h, ddof=1)


def test_threshold_recovers_the_full_density():
    """Forces below a detection limit unseen: the windowed fit recovers the full model."""
    la1, lb1, _ = unit_mean_multipliers(-0.99, 0.69)
    x = _sample(la1, lb1, 30_000, 9, scale=2.0)
    f = fit_histogram(x, threshold=0.8, evaluate="average")
    assert f.n_excluded == int(np.sum(x < 0.8)) > 0
    assert f.edges[0] == pytest.approx(0.8 / f.x_unit, rel=1e-12)
    z = (np.array([f.la, f.lb, f.scale]) - (la1, lb1, 2.0)) / f.stderr_sandwich
    assert np.all(np.abs(z) < 3), z


def test_loglike_is_the_data_at_the_fitted_density():
    x = _sample(-0.65, 0.58, 2000, 10)
    f = fit_histogram(x)
    assert f.loglike == pytest.approx(float(np.sum(f.dist.logpdf(x))), rel=1e-10)
    assert f.loglike <= fit_marginal(x).loglike
    t = 1.0
    g = fit_histogram(x, threshold=t)
    w = x[x >= t]
    ref = float(np.sum(g.dist.logpdf(w)) - w.size * g.dist.logsf(t))
    assert g.loglike == pytest.approx(ref, rel=1e-10)
    assert g.loglike <= fit_marginal(x, threshold=t).loglike


def test_force_unit_does_not_matter():
    x = _sample(-0.65, 0.58, 2000, 11)
    f = fit_histogram(x)
    for c in (1e-3, 1e150):
        g = fit_histogram(x * c)
        assert (g.la, g.lb) == pytest.approx((f.la, f.lb), rel=1e-9)
        assert g.scale == pytest.approx(f.scale * c, rel=1e-9)


# --------------------------------------------------------------------------- fit_marginal(method=)
def test_fit_marginal_dispatches_and_records_the_method():
    x = _sample(-0.65, 0.58, 2000, 12)
    h = fit_marginal(x, method="histogram", width=0.2)
    assert isinstance(h, MarginalFit) and isinstance(h, HistogramFit) and h.method == "histogram"
    assert h.self_consistency["max_rel_diff"] < 1e-8   # Eq. 25 from the fitted density's moments
    ref = fit_histogram(x, width=0.2)
    assert (h.la, h.lb, h.scale) == (ref.la, ref.lb, ref.scale)
    m = fit_marginal(x)
    assert m.method == "mle" and not isinstance(m, HistogramFit)
    assert fit_marginal(x, method="mle").la == m.la


def test_masked_forces_left_out_and_counted():
    x = _sample(-0.65, 0.58, 2000, 13)
    mx = np.ma.masked_array(np.append(x, [np.nan, -1.0]), mask=[False] * x.size + [True, True])
    f = fit_histogram(mx)
    assert f.n == x.size and f.n_excluded == 2 and f.la == fit_histogram(x).la


@pytest.mark.parametrize("kw, name", [
    ({"width": 0.0}, "width"), ({"width": -0.1}, "width"), ({"width": math.nan}, "width"),
    ({"width": "0.1"}, "width"), ({"width": 1e-9}, "width"), ({"bins": 10**6}, "bins"), ({"width": True}, "width"), ({"width": [0.1]}, "width"),
    ({"bins": 2}, "bins"), ({"bins": True}, "bins"), ({"bins": [0.0, 1.0, 2.0]}, "bins"),
    ({"bins": [0.0, 2.0, 1.0, 3.0]}, "bins"), ({"bins": [-1.0, 0.0, 1.0, 2.0]}, "bins"),
    ({"bins": [0.0, 1.0, np.inf, 2.0]}, "bins"), ({"bins": "many"}, "bins"),
    ({"bins": 10, "width": 0.1}, "width"), ({"bins": [0, 1, 2, 3], "range": (0, 3)}, "range"),
    ({"range": (1.0, 0.5)}, "range"), ({"range": (-1.0, 2.0)}, "range"), ({"range": (0, np.inf)}, "range"),
    ({"range": "ab"}, "range"), ({"range": 3.0}, "range"), ({"range": (0, 1, 2)}, "range"),
    ({"density": "lin"}, "density"), ({"evaluate": "mid"}, "evaluate"),
    ({"bootstrap": -1}, "bootstrap"), ({"bootstrap": 1.5}, "bootstrap"),
    ({"bootstrap": 5, "random_state": "x"}, "random_state")
])
def test_bad_arguments_name_themselves(kw, name):
    x = _sample(-0.65, 0.58, 500, 14)
    with pytest.raises(ArgumentError) as e:
        fit_histogram(x, **kw)
    assert e.value.name == name and name in str(e.value)
    with pytest.raises(ArgumentError) as e:
        fit_marginal(x, method="histogram", **kw)
    assert e.value.name == name and e.value.who == "fit_marginal"


@pytest.mark.parametrize("kw, name", [({"method": "MLE"}, "method"), ({"method": None}, "method"),
                                      ({"method": "histogramm"}, "method"),
                                      ({"width": 0.1}, "width"), ({"method": "mle", "bins": 10}, "bins"),
                                      ({"method": "histogram", "binz": 10}, "binz")])
def test_fit_marginal_method_and_options_checked(kw, name):
    with pytest.raises(ArgumentError) as e:
        fit_marginal(_sample(-0.65, 0.58, 500, 15), **kw)
    assert e.value.name == name and name in str(e.value)


def test_range_outside_the_window_refused():
    x = _sample(-0.65, 0.58, 2000, 16)
    with pytest.raises(ArgumentError, match="outside the fitted window") as e:
        fit_histogram(x, threshold=1.0, range=(0.0, 2.0))
    assert e.value.name == "range"
    with pytest.raises(ArgumentError) as e:
        fit_histogram(x, upper=3.0, bins=[0.0, 1.0, 2.0, 8.0])
    assert e.value.name == "bins"


@pytest.mark.parametrize("x, reason", [([1.0, np.nan, 2.0, 3.0], "nonfinite"), ([1.0, -1.0, 2.0, 3.0], "negative"),
                                       ([1.0, 2.0], "too_few"), ([2.0] * 50, "constant"),
                                       ([1.0, 1.0, 1.0, 1.05, 1.05], "too_few_bins")])
def test_bad_data_is_a_fit_error(x, reason):
    with pytest.raises(FitError) as e:
        fit_histogram(np.array(x), density="log")
    assert e.value.reason == reason


@pytest.mark.parametrize("kw", [{"threshold": [0.1]}, {"upper": True}, {"threshold": -1.0},
                                {"threshold": 2.0, "upper": 1.0}])
def test_bad_window_is_a_fit_error_as_for_the_mle(kw):
    x = _sample(-0.65, 0.58, 500, 17)
    with pytest.raises(FitError) as h:
        fit_marginal(x, method="histogram", **kw)
    with pytest.raises(FitError) as m:
        fit_marginal(x, **kw)
    assert h.value.reason == m.value.reason
