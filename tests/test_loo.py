"""maxforce.loo: PSIS-LOO from a pointwise log-likelihood function, exact in blocks or
subsampled with the difference estimator (Magnusson et al. 2020), against arviz.loo and
arviz.compare on the full draws x n matrix where both run.

The reference model is a normal likelihood with draws from the normal approximation to the
posterior of (mu, sigma) (independent of maxforce); one test runs the maxent family's own
pointwise log-likelihood against :func:`maxforce.bayes.loo`.
"""
from __future__ import annotations

import math
import tracemalloc
import warnings

import numpy as np
import pytest
from scipy import stats

import arviz as az

from maxforce import loo as L
from maxforce.errors import ArgumentError


def _normal_problem(n, S, seed=0, scale=1.0):
    rng = np.random.default_rng(seed)
    x = rng.normal(0.3, scale, n)
    m, s = x.mean(), x.std()
    draws = np.column_stack([rng.normal(m, s / math.sqrt(n), S),
                             s * np.exp(rng.normal(0.0, 1.0 / math.sqrt(2 * n), S))])

    def ll(th, idx):
        return stats.norm.logpdf(x[idx][None, :], th[:, :1], th[:, 1:2])
    return x, draws, ll


def _laplace(x):
    """A second, worse model of the same data: Laplace with (loc, scale) draws."""
    def ll(th, idx):
        return stats.laplace.logpdf(x[idx][None, :], th[:, :1], th[:, 1:2] / math.sqrt(2))
    return ll


def _az(ll, draws, n, reff=1.0):
    full = ll(draws, np.arange(n))
    idata = az.from_dict(log_likelihood={"obs": full[None]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.loo(idata, pointwise=True, reff=reff)


@pytest.fixture(scope="module")
def problem():
    n, S = 1000, 200
    x, draws, ll = _normal_problem(n, S)
    ex = L.loo(ll, draws, n, observations=None)
    return n, x, draws, ll, ex


# --------------------------------------------------------------------------- exact
def test_exact_equals_arviz_loo_to_rounding():
    n, S = 150, 300
    _, draws, ll = _normal_problem(n, S, seed=3)
    for reff in (1.0, 0.6):
        ref = _az(ll, draws, n, reff)
        ours = L.loo(ll, draws, n, observations=None, reff=reff, block=S * 37)  # 5 blocks
        for f in ("elpd_loo", "se", "p_loo", "good_k"):
            assert ours[f] == pytest.approx(float(ref[f]), rel=1e-12, abs=1e-12), f
        assert ours.n_samples == ref.n_samples and ours.n_data_points == ref.n_data_points
        assert ours.warning == ref.warning and ours.scale == "log"
        np.testing.assert_allclose(ours.loo_i.values, ref.loo_i.values, rtol=1e-12)
        # the vectorized PSIS (maxforce._psis) sums in another order: k to rounding
        np.testing.assert_allclose(ours.pareto_k.values, ref.pareto_k.values, rtol=1e-12, atol=1e-15)
        assert ours.subsampling_SE == 0.0 and ours.subsample_size == n
        assert ours.method == "exact"


def test_auto_is_exact_up_to_exact_max_and_full_subsample_is_exact(problem):
    n, x, draws, ll, ex = problem
    assert n <= L.EXACT_MAX
    auto = L.loo(ll, draws, n)
    assert auto.method == "exact" and auto.elpd_loo == ex.elpd_loo and auto.se == ex.se
    x, draws, ll = _normal_problem(40, 200, seed=9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # a few high k at n = 40: not the point
        full = L.loo(ll, draws, 40, observations=40)
        exact = L.loo(ll, draws, 40, observations=None)
        assert L.loo(ll, draws, 40, observations=np.arange(40)).method == "exact"
    assert full.method == "exact" and full.elpd_loo == exact.elpd_loo and full.se == exact.se


def test_arviz_compare_accepts_ours_and_prints():
    n, S = 300, 200
    x, draws, ll = _normal_problem(n, S, seed=4)
    a = L.loo(ll, draws, n, observations=None)
    b = L.loo(_laplace(x), draws, n, observations=None)
    t = az.compare({"normal": a, "laplace": b})
    ref = az.compare({"normal": _az(ll, draws, n), "laplace": _az(_laplace(x), draws, n)})
    np.testing.assert_allclose(t[["elpd_loo", "elpd_diff", "se", "dse", "p_loo"]].to_numpy(float),
                               ref[["elpd_loo", "elpd_diff", "se", "dse", "p_loo"]].to_numpy(float),
                               rtol=1e-10)
    assert "Pareto k diagnostic values" in str(a)


# --------------------------------------------------------------------------- subsampled
def test_subsample_holds_the_exact_psis_values_and_sums_to_its_estimate(problem):
    n, x, draws, ll, ex = problem
    r = L.loo(ll, draws, n, observations=200, seed=1)
    idx = r.subsample
    assert r.method == "diff_srs" and r.approximation == "plpd" and r.subsample_size == 200
    assert idx.size == 200 and np.unique(idx).size == 200
    # PSIS of a column depends on that column only: the subsample's values are the exact ones
    np.testing.assert_allclose(r.loo_i.values[idx], ex.loo_i.values[idx], rtol=1e-13)
    np.testing.assert_array_equal(r.pareto_k.values, ex.pareto_k.values[idx])
    np.testing.assert_array_equal(r.pareto_k.obs_id.values, idx)
    assert float(r.loo_i.values.sum()) == pytest.approx(r.elpd_loo, rel=1e-12)
    # the control variate is the log density at the posterior mean
    np.testing.assert_allclose(r.elpd_loo_approx, ll(draws.mean(axis=0)[None], np.arange(n))[0],
                               rtol=1e-13)
    assert r.subsampling_SE > 0 and r.se == pytest.approx(ex.se, rel=0.02)
    assert r.p_loo == pytest.approx(ex.p_loo, abs=5 * r.p_loo_subsampling_SE)
    # same seed, same subsample; an earlier result passes its subsample on
    assert np.array_equal(L.loo(ll, draws, n, observations=200, seed=1).subsample, idx)
    assert np.array_equal(L.loo(ll, draws, n, observations=r).subsample, idx)


def _coverage(problem, approximation, seeds, m=250):
    n, x, draws, ll, ex = problem
    z = []
    for seed in range(seeds):
        r = L.loo(ll, draws, n, observations=m, seed=seed, approximation=approximation)
        assert r.subsampling_SE > 0
        z.append((r.elpd_loo - ex.elpd_loo) / r.subsampling_SE)
    return np.array(z)


@pytest.mark.parametrize("approximation", ["plpd", "sis"])
def test_subsampled_elpd_within_its_reported_error(problem, approximation):
    """Coverage over 8 subsamples (m = 250 of 1000): the exact elpd lies within 2.5
    reported subsampling s.e. in at least 7 (nominal 98.8 %; the residuals' skew makes
    the s.e. from 250 of them a little small now and then: with a true coverage of 0.9,
    7 of 8 or more has probability 0.81, 6 or more 0.96 -- so 6 is the bound), and the
    mean of z^2 is in [0.2, 3] (the s.e. is neither far too small nor far too large)."""
    z = _coverage(problem, approximation, 8)
    assert np.sum(np.abs(z) < 2.5) >= 6, z
    assert 0.2 <= np.mean(z * z) <= 3.0, z


@pytest.mark.slow
@pytest.mark.parametrize("approximation", ["plpd", "sis"])
def test_subsampled_elpd_coverage_over_40_subsamples(problem, approximation):
    """The same over 40 subsamples: at least 34 within 2.5 s.e. (true coverage 0.9:
    P(>= 34) = 0.8; 0.95: 0.99), mean z^2 in [0.4, 3]: the residuals elpd_i - pi_i are
    skewed (a long tail of influential points), so the s.e. from 250 of them is somewhat
    optimistic (mean z^2 = 2.3 with "sis" here, the s.e. about 1.5x small); docs/compare.md
    "LOO at scale" measures it against m."""
    z = _coverage(problem, approximation, 40)
    assert np.sum(np.abs(z) < 2.5) >= 34, z
    assert 0.4 <= np.mean(z * z) <= 3.0, z


def test_sis_control_variate_is_tighter_than_plpd(problem):
    n, x, draws, ll, ex = problem
    p = L.loo(ll, draws, n, observations=150, seed=5)
    s = L.loo(ll, draws, n, observations=150, seed=5, approximation="sis")
    assert s.subsampling_SE < 0.2 * p.subsampling_SE
    assert abs(s.elpd_loo - ex.elpd_loo) < 5 * s.subsampling_SE


def test_given_approximation_is_used_as_is(problem):
    n, x, draws, ll, ex = problem
    approx = ll(draws.mean(axis=0)[None], np.arange(n))[0]
    a = L.loo(ll, draws, n, observations=200, seed=2, approximation=approx)
    b = L.loo(ll, draws, n, observations=200, seed=2)
    assert a.approximation == "given" and a.elpd_loo == pytest.approx(b.elpd_loo, rel=1e-14)
    # a perfect control variate (the exact values) leaves no subsampling error
    c = L.loo(ll, draws, n, observations=200, seed=2, approximation=ex.loo_i.values)
    assert c.subsampling_SE == pytest.approx(0.0, abs=1e-9)
    assert c.elpd_loo == pytest.approx(ex.elpd_loo, rel=1e-12)
    assert c.se == pytest.approx(ex.se, rel=1e-9)


# --------------------------------------------------------------------------- elpd_diff
def _diff_study(problem, seeds, m=250):
    n, x, draws, ll, ex = problem
    lap = _laplace(x)
    ex_b = L.loo(lap, draws, n, observations=None)
    exact = az.compare({"normal": ex, "laplace": ex_b})
    d_exact = float(exact.loc["laplace", "elpd_diff"])
    dse_exact = float(exact.loc["laplace", "dse"])
    # on exact inputs compare is arviz.compare's table plus two zero columns
    t0 = L.compare({"normal": ex, "laplace": ex_b})
    assert list(t0.columns[:9]) == list(exact.columns)
    np.testing.assert_allclose(t0[["elpd_diff", "dse", "se"]].to_numpy(float),
                               exact[["elpd_diff", "dse", "se"]].to_numpy(float), rtol=1e-12)
    np.testing.assert_allclose(L.diff(ex, ex_b), (d_exact, dse_exact, 0.0), rtol=1e-9,
                               atol=1e-9)
    z = []
    for seed in range(seeds):
        a = L.loo(ll, draws, n, observations=m, seed=seed)
        b = L.loo(lap, draws, n, observations=a)          # the same subsample
        t = L.compare({"normal": a, "laplace": b})
        assert list(t.index) == ["normal", "laplace"]
        assert list(t.columns) == list(exact.columns) + ["subsampling_se", "subsampling_dse"]
        d, dse, sub = (float(t.loc["laplace", c]) for c in ("elpd_diff", "dse", "subsampling_dse"))
        # elpd_diff is the difference of the two estimates (the estimator is linear) ...
        assert d == pytest.approx(a.elpd_loo - b.elpd_loo, rel=1e-9)
        assert dse == pytest.approx(dse_exact, rel=0.15)
        assert sub > 0 and t.loc["normal", "subsampling_se"] == a.subsampling_SE
        z.append((d - d_exact) / sub)
    # a subsampled model against an exact one: the exact one's values at the subsample
    est, se, sub = L.diff(ex, b)
    assert abs(est - (ex.elpd_loo - ex_b.elpd_loo)) < 5 * sub
    return np.array(z)


def test_elpd_diff_from_the_same_subsample_against_the_exact_difference(problem):
    """elpd_diff within 2.5 of its subsampling s.e. of the exact difference in at least 3
    of 4 subsamples (nominal 98.8 %), and its dse within 15 % of arviz's exact one."""
    z = _diff_study(problem, 4)
    assert np.sum(np.abs(z) < 2.5) >= 3, z


@pytest.mark.slow
def test_elpd_diff_coverage_over_24_subsamples(problem):
    z = _diff_study(problem, 24)
    assert np.sum(np.abs(z) < 2.5) >= 20, z
    assert 0.3 <= np.mean(z * z) <= 2.5, z


def test_compare_refuses_different_subsamples(problem):
    n, x, draws, ll, ex = problem
    a = L.loo(ll, draws, n, observations=100, seed=0)
    b = L.loo(_laplace(x), draws, n, observations=100, seed=1)
    with pytest.raises(ArgumentError, match="subsampled at different observations") as e:
        L.compare({"a": a, "b": b})
    assert e.value.name == "elpds"


# --------------------------------------------------------------------------- memory
def test_the_function_sees_only_the_subsample_with_all_draws(problem):
    n, x, draws, ll, ex = problem
    S = draws.shape[0]
    calls = []

    def rec(th, idx):
        calls.append((th.shape[0], np.array(idx)))
        return ll(th, idx)
    block, chunk = S * 45, 256
    r = L.loo(rec, draws, n, observations=200, seed=3, block=block, chunk=chunk)
    full = [i for s, i in calls if s == S]
    point = [i for s, i in calls if s == 1]
    assert len(full) + len(point) == len(calls)           # all draws, or the one point
    assert all(i.size <= block // S for i in full)
    np.testing.assert_array_equal(np.sort(np.concatenate(full)), r.subsample)
    assert all(i.size <= chunk for i in point)
    np.testing.assert_array_equal(np.sort(np.concatenate(point)), np.arange(n))


def test_peak_memory_is_bounded_by_the_subsample_not_draws_times_n():
    """n = 10^6 observations, 1000 draws: the matrix would be 8 GB; the traced peak stays
    under 100 MB (two length-n vectors, one chunk of the control variate, one block)."""
    n, S = 1_000_000, 1000
    x, draws, ll = _normal_problem(n, S, seed=7)
    tracemalloc.start()
    try:
        r = L.loo(ll, draws, n, observations=100, seed=0, block=S * 100)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.method == "diff_srs" and r.n_data_points == n
    assert peak < 100e6, peak
    # and the estimate is a sensible elpd: n times the entropy of the fitted normal
    h = 0.5 * math.log(2 * math.pi * math.e * x.var())
    assert r.elpd_loo == pytest.approx(-n * h, rel=1e-3)


# --------------------------------------------------------------------------- maxforce's families
def test_maxent_family_pointwise_against_bayes_loo():
    import maxforce
    from maxforce import bayes, families
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(300, random_state=np.random.default_rng(2))
    fam = families.get("maxent")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample(fam, x, seed=1, steps=200, progress=False, predictive=False,
                             log_likelihood=True)
        ref = bayes.loo(idata)
    win = fam.window(x)
    th = np.stack([idata.posterior[p].values for p in fam.param_names], axis=-1)
    ess = np.asarray(idata.attrs["ess_tau"], float)
    reff = min(1.0, max(float(np.mean(ess)) / (th.shape[0] * th.shape[1]), 1e-3))
    ours = L.loo(lambda t, i: fam.pointwise(t, win)[:, i], th, win.n, observations=None,
                 reff=reff)
    assert ours.elpd_loo == pytest.approx(float(ref.elpd_loo), rel=1e-10)
    assert ours.p_loo == pytest.approx(float(ref.p_loo), rel=1e-8)
    np.testing.assert_allclose(ours.pareto_k.values, ref.pareto_k.values, rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, name", [
    (dict(observations=0), "observations"),
    (dict(observations=-5), "observations"),
    (dict(observations=1), "observations"),
    (dict(observations=201), "observations"),
    (dict(observations="some"), "observations"),
    (dict(observations=np.array([3, 3, 4])), "observations"),
    (dict(observations=np.array([0, 200])), "observations"),
    (dict(observations=np.array([0.5, 2.0])), "observations"),
    (dict(observations=np.array([[1, 2], [3, 4]])), "observations"),
    (dict(reff=0.0), "reff"),
    (dict(reff=float("nan")), "reff"),
    (dict(block=0), "block"),
    (dict(chunk=-1), "chunk"),
    (dict(approximation="waic"), "approximation"),
    (dict(approximation=np.zeros(7)), "approximation"),
    (dict(approximation=np.full(200, np.nan)), "approximation"),
    (dict(observations=50, point=np.zeros(3)), "point"),
    (dict(observations=50, point=np.array([np.nan, 1.0])), "point"),
])
def test_bad_arguments_name_themselves(kwargs, name):
    n, S = 200, 50
    _, draws, ll = _normal_problem(n, S)
    with pytest.raises(ArgumentError) as e:
        L.loo(ll, draws, n, **kwargs)
    assert e.value.name == name and e.value.who == "loo"
    assert name in str(e.value)


def test_bad_draws_n_and_function_name_themselves():
    n, S = 200, 50
    x, draws, ll = _normal_problem(n, S)
    bad = draws.copy()
    bad[7, 1] = np.nan
    cases = [
        (lambda: L.loo(ll, bad, n), "draws", "row 7"),
        (lambda: L.loo(ll, draws[:5], n), "draws", "at least 10"),
        (lambda: L.loo(ll, np.zeros((2, 3, 4, 5)), n), "draws", "shape"),
        (lambda: L.loo(ll, "abc", n), "draws", "real numbers"),
        (lambda: L.loo(ll, draws, 1), "n", ">= 2"),
        (lambda: L.loo(ll, draws, 20.5), "n", "integer"),
        (lambda: L.loo("f", draws, n), "loglik", "function"),
        (lambda: L.loo(lambda t, i: ll(t, i)[:, :-1], draws, n), "loglik", "shape"),
        (lambda: L.loo(lambda t, i: ll(t, i).T, draws, n, observations=20), "loglik", "shape"),
        (lambda: L.loo(lambda t, i: np.log(0 * ll(t, i)), draws, n), "loglik", "non-finite"),
        (lambda: L.subsample(10, 11), "m", "<= 10"),
        (lambda: L.compare({}), "elpds", "non-empty"),
        (lambda: L.compare({"a": 1.0}), "elpds", "PSIS-LOO results"),
    ]
    for f, name, text in cases:
        with pytest.raises(ArgumentError) as e:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                f()
        assert e.value.name == name, (name, str(e.value))
        assert text in str(e.value), (text, str(e.value))


def test_compare_refuses_different_n():
    x, draws, ll = _normal_problem(60, 400)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # a high k at n = 50: not the point
        a = L.loo(ll, draws, 60, observations=None)
        b = L.loo(ll, draws, 50, observations=None)
    with pytest.raises(ArgumentError, match="same observations"):
        L.compare({"a": a, "b": b})


def test_high_pareto_k_warns_like_arviz():
    n, S = 60, 100
    rng = np.random.default_rng(0)
    x = np.r_[rng.normal(size=n - 1), 40.0]          # one far outlier under a normal model
    draws = np.column_stack([rng.normal(x.mean(), 0.3, S), np.abs(rng.normal(1.0, 0.2, S)) + 0.3])

    def ll(th, idx):
        return stats.norm.logpdf(x[idx][None, :], th[:, :1], th[:, 1:2])
    with pytest.warns(UserWarning, match="Estimated shape parameter of Pareto"):
        r = L.loo(ll, draws, n, observations=None)
    assert r.warning and float(r.pareto_k.values[-1]) > r.good_k
