"""maxforce.compare: LOO ranking, AIC/BIC, Vuong tests, the threshold for all forms, recovery."""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce.bayes import ConvergenceWarning
from maxforce.comparison import (NESTED, CompareError, Comparison, Nesting, ParetoKWarning,
                                 vuong)
from maxforce.studies import paper_truths, recovery


@pytest.fixture(scope="module")
def qdata():
    return maxforce.qmodel(2.0, scale=3.0).rvs(2000, random_state=np.random.default_rng(1))


def test_mle_path_fits_score_the_same_window_and_agree_with_closed_forms(qdata):
    t = 1.0
    c = maxforce.compare(qdata, threshold=t, loo=False, bootstrap=0)
    assert isinstance(c, Comparison) and c.ranked_by == "aic" and c.null == {}
    n = int((qdata >= t).sum())
    assert c.n == n and all(r["n"] == n for r in c.rows)
    # the pointwise log-likelihoods sum to each fit's log-likelihood
    for name, m in c.models.items():
        assert m.pointwise.shape == (n,)
        assert m.pointwise.sum() == pytest.approx(m.loglike, rel=1e-11, abs=1e-9)
    # the exponential above t: scale = mean(F - t), loglike = -n (1 + log scale) (closed form)
    e = next(r for r in c.rows if r["model"] == "exponential")
    s = (qdata[qdata >= t] - t).mean()
    assert e["loglike"] == pytest.approx(-n * (1 + math.log(s)), rel=1e-10)
    for r in c.rows:
        assert r["aic"] == pytest.approx(2 * r["k"] - 2 * r["loglike"], rel=1e-14)
        assert r["bic"] == pytest.approx(r["k"] * math.log(n) - 2 * r["loglike"], rel=1e-14)
    assert [r["rank"] for r in c.rows] == list(range(len(c.rows)))
    assert [r["aic"] for r in c.rows] == sorted(r["aic"] for r in c.rows)
    assert c.best == "q-model"


def test_vuong_statistics():
    rng = np.random.default_rng(5)
    la, lb = rng.normal(size=400), rng.normal(size=400)
    r = vuong(la, lb)
    d = la - lb
    assert r["z"] == pytest.approx(d.sum() / (math.sqrt(400) * d.std()), rel=1e-14)
    assert r["p_value"] == pytest.approx(2 * stats.norm.cdf(-abs(r["z"])), rel=1e-12)
    # nested: 2 LR against chi2 with the parameter difference; the order of the pair is free
    r1 = vuong(la, la + 0.01, k_a=1, k_b=3, nested="a")
    r2 = vuong(la + 0.01, la, k_a=3, k_b=1, nested="b")
    assert r1["p_value"] == pytest.approx(stats.chi2.sf(8.0, 2), rel=1e-12) == r2["p_value"]
    # the larger model cannot lose: a gain below 0 is p = 1
    assert vuong(la + 0.01, la, k_a=1, k_b=2, nested="a")["p_value"] == 1.0
    # on a boundary (one parameter): the chi-bar-square chi2_0/2 + chi2_1/2; 2 LR = 0 is p = 1
    r = vuong(la, la + 0.01, k_a=1, k_b=2, nested="a", point="boundary")
    assert r["reference"] == "chi-bar-square"
    assert r["p_value"] == pytest.approx(0.5 * stats.chi2.sf(8.0, 1), rel=1e-12)
    assert vuong(la, la, k_a=1, k_b=2, nested="a", point="boundary")["p_value"] == 1.0
    r = vuong(la, la + 0.01, k_a=1, k_b=3, nested="a", point="boundary")
    assert r["p_value"] == pytest.approx(0.5 * (stats.chi2.sf(8.0, 1) + stats.chi2.sf(8.0, 2)))
    # a bootstrap reference: (1 + #{draws >= observed}) / (1 + #draws), nan draws left out
    draws = np.r_[np.arange(1.0, 20.0), np.nan]       # 2 LR = 8: draws 8..19 reach it
    r = vuong(la, la + 0.01, k_a=1, k_b=3, nested="a", null=draws)
    assert r["reference"] == "bootstrap" and r["p_value"] == pytest.approx(13 / 20, rel=1e-14)
    # not nested: the variance test of omega^2 = 0 from draws of n omega^2
    d = la - lb
    r = vuong(la, lb, null=np.array([0.5, 400 * d.var() + 1, 1e9]))
    assert r["omega2"] == pytest.approx(400 * d.var(), rel=1e-14)
    assert r["omega2_p"] == pytest.approx(3 / 4, rel=1e-14)
    assert vuong(la, lb)["omega2_p"] is None


def test_nested_table_flags_the_nesting_points():
    """Every nesting says where the smaller form sits in the larger: the chi-square only where
    it is the law of 2 LR (Blair's c is not identified at b = 0; Radjai-Roux reaches the
    exponential only in a limit; the maxent marginal's lb = 0 is its domain's boundary)."""
    pts = {k: (v if isinstance(v, Nesting) else Nesting(v)).point for k, v in NESTED.items()}
    assert pts[("exponential", "blair")] == pts[("exponential", "radjai-roux")] == "non-regular"
    assert pts[("exponential", "maxent")] == "boundary"
    assert pts[("exponential", "q-model")] == "regular"
    assert pts[("joint", "joint-log")] == "regular"


def test_under_the_null_vuong_z_is_standard_normal():
    """Two distinct models at equal KL distance from the truth (N(+0.3, 1) and N(-0.3, 1)
    for standard-normal data): the normalized statistic is N(0, 1) (Vuong's Theorem 5.1);
    KS test on 300 replicates."""
    rng = np.random.default_rng(7)
    zs = []
    for _ in range(300):
        x = rng.normal(size=500)
        zs.append(vuong(stats.norm.logpdf(x, 0.3), stats.norm.logpdf(x, -0.3))["z"])
    assert stats.kstest(zs, "norm").pvalue > 0.01


def test_exponential_data_wider_than_every_maxent_member_fit_on_the_face():
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.exponential(2.0, 500)
        if x.std() > x.mean():
            break
    with pytest.raises(maxforce.FitError):
        maxforce.fit_marginal(x)
    c = maxforce.compare(x, ["exponential", "maxent"], loo=False)
    e, m = (c.models[k] for k in ("exponential", "maxent"))
    assert m.theta[1] == 0.0
    assert m.loglike == pytest.approx(e.loglike, rel=1e-10)
    p = c.pair("exponential", "maxent")
    assert p["test"] == "nested" and p["winner"] is None and p["p_value"] > 0.99


def test_table_object(qdata):
    c = maxforce.compare(qdata, ["exponential", "q-model", "maxent"], loo=False, bootstrap=19)
    d = c.to_dict()
    assert [r["model"] for r in d["rows"]] == c.ranking and len(d["pairs"]) == 3
    assert {"a", "b", "test", "z", "p_value", "winner"} <= set(d["pairs"][0])
    md = c.to_markdown()
    assert str(c) == md and all(f"| {m} |" in md for m in c.ranking)
    assert "| omega2_p |" in md and "| chi-bar-square |" in md
    df = c.to_dataframe()
    assert list(df.index) == c.ranking and df.loc["q-model", "k"] == 2
    assert c.pair("maxent", "exponential") is c.pair("exponential", "maxent")
    with pytest.raises(CompareError, match="no pair"):
        c.pair("q-model", "blair")


def test_errors(qdata):
    with pytest.raises(CompareError, match="at least two"):
        maxforce.compare(qdata, ["maxent"])
    with pytest.raises(CompareError, match="repeat"):
        maxforce.compare(qdata, ["maxent", "maxent_marginal"], loo=False)
    with pytest.raises(CompareError, match="alpha"):
        maxforce.compare(qdata, alpha=1.5, loo=False)
    for bad in (5, -1, 2.5, True):
        with pytest.raises(CompareError, match="bootstrap must be"):
            maxforce.compare(qdata, ["q-model", "maxent"], loo=False, bootstrap=bad)
    with pytest.raises(maxforce.FitError):   # a zero force where the q-model's density is 0
        maxforce.compare(np.r_[0.0, qdata], ["exponential", "q-model"], loo=False)


def test_loo_ranking_and_pareto_k_flag(monkeypatch):
    rng = np.random.default_rng(2)
    x = maxforce.qmodel(3.0).rvs(400, random_state=rng)
    fits = []
    for name in ("exponential", "q-model"):
        cls = type(maxforce.families.get(name))
        monkeypatch.setattr(cls, "fit", lambda self, *a, _f=cls.fit, **k: (
            fits.append(self.name), _f(self, *a, **k))[1])
    c = maxforce.compare(x, ["exponential", "q-model"], loo=True, seed=1)
    assert sorted(fits) == ["exponential", "q-model"]    # one fit each: the sampler starts there
    assert c.ranked_by == "loo" and c.best == "q-model"
    for r in c.rows:
        # the chains ran to n_tau = 50 autocorrelation times
        assert r["loo_converged"] and r["n_tau"] >= 50, r
        # LOO ~ loglike - k for a regular model with many data (AIC/2); k from PSIS reported
        assert r["elpd_loo"] == pytest.approx(r["loglike"] - r["k"], abs=1.5)
        assert r["pareto_k_max"] < r["good_k"] and r["flag"] == ""
    assert c.rows[0]["d_loo"] == 0 and c.rows[1]["d_loo"] > 0
    # one outlier in few data: its Pareto k is high, flagged in the table and warned about
    y = np.r_[rng.exponential(1.0, 60), 25.0]
    with pytest.warns(ParetoKWarning) as w:
        c = maxforce.compare(y, ["exponential", "q-model"], seed=3,
                             sample_kwargs=dict(steps=300))
    bad = [r for r in c.rows if r["n_bad_k"]]
    assert bad and all("Pareto k" in r["flag"] for r in bad)
    ours = [x.message for x in w if isinstance(x.message, ParetoKWarning)]
    assert len(ours) == 1 and set(ours[0].models) == {r["model"] for r in bad}


def test_subsampled_loo_in_compare_agrees_with_exact():
    """compare(loo_observations=m): the subsampled difference estimator (maxforce.loo) on
    one subsample shared by the models, never the draws x n matrix: each elpd within 4 of
    its subsampling s.e. (plus the two posteriors' own Monte Carlo spread, 0.5) of the exact
    PSIS-LOO on the same data and seed, the same ranking, elpd_diff within its s.e.s."""
    x = maxforce.qmodel(3.0).rvs(800, random_state=np.random.default_rng(4))
    kw = dict(sample_kwargs=dict(steps=300), bootstrap=0, seed=2)
    exact = maxforce.compare(x, ["exponential", "q-model"], loo_observations=None, **kw)
    sub = maxforce.compare(x, ["exponential", "q-model"], loo_observations=200, **kw)
    assert [r["model"] for r in sub.rows] == [r["model"] for r in exact.rows] == ["q-model", "exponential"]
    ex = {r["model"]: r for r in exact.rows}
    for r in sub.rows:
        assert r["loo_observations"] == 200 and r["subsampling_se"] > 0
        assert "subsampling_se" not in ex[r["model"]]
        assert abs(r["elpd_loo"] - ex[r["model"]]["elpd_loo"]) < 4 * r["subsampling_se"] + 0.5, r
        assert "log_likelihood" not in sub.models[r["model"]].idata.groups()
    d_sub, d_ex = sub.rows[1]["d_loo"], exact.rows[1]["d_loo"]
    assert abs(d_sub - d_ex) < 4 * sub.rows[1]["subsampling_dse"] + 0.5
    assert d_sub > 3 * sub.rows[1]["dse"]


def test_loo_step_cap_warns_naming_the_model():
    x = maxforce.qmodel(3.0).rvs(400, random_state=np.random.default_rng(2))
    with pytest.warns(ConvergenceWarning) as w:
        c = maxforce.compare(x, ["exponential", "q-model"], seed=1,
                             sample_kwargs=dict(max_steps=120))
    ours = [x.message for x in w if isinstance(x.message, ConvergenceWarning)]
    assert len(ours) == 2 and all(m.needed > 120 and m.steps == 120 for m in ours)
    assert {str(m).split("'")[1] for m in ours} == {"exponential", "q-model"}
    assert all("max_steps=120" in str(m) and "sample_kwargs" in str(m) for m in ours)
    assert all(not r["loo_converged"] and r["n_tau"] < 50 for r in c.rows)


def test_variance_test_has_its_size_where_both_forms_contain_the_truth():
    """Exponential data: the q-model and the maxent marginal both contain the law, omega^2 = 0.
    The bootstrap variance test (drawn once: without a threshold it is pivotal) rejects at
    its level: the count of omega2_p < 0.1 over 150 data sets is inside the binomial 99.9%
    interval; and never a winner."""
    rng = np.random.default_rng(8)
    models = ["exponential", "q-model", "maxent"]
    boot, ps, winners = 99, [], 0
    for _ in range(150):
        c = maxforce.compare(rng.exponential(2.0, 1000), models, loo=False, bootstrap=boot,
                             gof=0)
        boot = c.null
        p = c.pair("q-model", "maxent")
        assert p["test"] == "overlapping"
        ps.append(p["omega2_p"])
        winners += p["winner"] is not None
    ps = np.array(ps)
    k = int(np.sum(ps < 0.1))
    assert stats.binom.ppf(0.0005, 150, 0.1) <= k <= stats.binom.ppf(0.9995, 150, 0.1), k
    assert winners == 0


def test_bootstrap_is_pivotal_in_the_scale_and_is_reused_only_where_it_holds():
    x = np.random.default_rng(3).exponential(1.0, 600)
    models = ["exponential", "q-model", "radjai-roux"]
    a = maxforce.compare(x, models, loo=False, bootstrap=19)
    b = maxforce.compare(3.7 * x, models, loo=False, bootstrap=19)
    na, nb = a.null["exponential"], b.null["exponential"]
    assert na.count == 19 and na.window == (0.0, math.inf) and na.seconds > 0
    for key in na.lr2:
        np.testing.assert_array_equal(na.lr2[key], nb.lr2[key])
    for key in na.omega2:
        np.testing.assert_array_equal(na.omega2[key], nb.omega2[key])
    # reused: the same p-values as recomputing
    r = maxforce.compare(3.7 * x, models, loo=False, bootstrap=a.null)
    assert r.pairs == b.pairs
    # not for another n, nor a window that is not the same in units of the scale
    with pytest.raises(CompareError, match="do not hold"):
        maxforce.compare(x[:500], models, loo=False, bootstrap=a.null)
    with pytest.raises(CompareError, match="do not hold"):
        maxforce.compare(x, models, 0.05, loo=False, bootstrap=a.null)


def _check_recovery(rows, alpha):
    for r in rows:
        if r["distinguishable"] >= r["reps"] / 2:      # the Vuong test calls them distinct
            assert r["true_ahead"] >= 0.9, r
            assert r["vuong_right"] >= 0.9, r
        if r["contained_pairs"]:
            # pairs of forms that both contain the truth: never a significant winner (the
            # variance test of omega^2 = 0 comes first)
            assert r["false_winners"] == 0, r
            # a nested pair called distinct from data of the smaller form: the test's size
            assert r["distinguishable"] <= stats.binom.ppf(0.999, r["reps"], alpha), r


def test_recovery_counts_a_form_left_out_instead_of_failing(monkeypatch):
    """A form compare leaves out of the ranking (an uncertified optimum; Radjai-Roux on
    exponential data, its supremum at the limit break -> 0) is counted per repetition, and its
    pairs are not tested there (the study used to stop with "no pair" CompareError)."""
    from scipy import stats as st

    from maxforce import comparison
    real = comparison._certified

    def certified(m):
        m, why = real(m)
        return (m, "left out for the test") if m.name == "radjai-roux" else (m, why)
    monkeypatch.setattr(comparison, "_certified", certified)
    rows = recovery({"exponential": st.expon(scale=1.0)}, ["exponential", "q-model",
                                                           "radjai-roux"],
                    n=300, repetitions=3, seed=1, bootstrap=19)
    by = {r["other"]: r for r in rows}
    assert by["radjai-roux"]["untested"] == 3 and by["radjai-roux"]["test"] is None
    assert by["radjai-roux"]["distinguishable"] == 0
    assert by["q-model"]["untested"] == 0 and by["q-model"]["test"] == "nested"
    assert by["q-model"]["excluded"] == {"radjai-roux": 3}
    # q-model and Radjai-Roux both contain the exponential: their pair was never tested
    assert by["q-model"]["contained_pairs"] == 1 and by["q-model"]["contained_tested"] == 0


def test_recovery_reduced():
    """The recovery study on three true forms and four candidates, 8 repetitions each (the
    full study is the slow test below and benchmarks/compare_recovery.py)."""
    truths = paper_truths(n=20_000, forms=("exponential", "q-model"))
    rows = recovery(truths, ["exponential", "q-model", "maxent", "radjai-roux"],
                    n=2000, repetitions=8, seed=4, bootstrap=39)
    assert len(rows) == 3 * 3
    _check_recovery(rows, 0.05)
    assert any(r["distinguishable"] == r["reps"] for r in rows)   # the test can decide


@pytest.mark.slow
def test_recovery_full():
    rows = recovery(paper_truths(), n=2000, repetitions=100, seed=5)
    _check_recovery(rows, 0.05)
    for r in rows:
        if r["contained_pairs"]:      # the nested tests on data of the smaller: size 5 %
            assert r["distinguishable"] >= stats.binom.ppf(0.001, r["reps"], 0.05), r


def test_no_warning_on_clean_mle_path(qdata):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maxforce.compare(qdata, ["exponential", "q-model"], loo=False)


def test_sampler_start_from_a_given_mle_is_checked():
    """bayes.sample(mle=...) (compare's LOO start): a vector of the wrong length is refused
    before any sampling."""
    from maxforce import bayes
    from maxforce.errors import ArgumentError
    x = np.random.default_rng(0).exponential(1.0, 50)
    with pytest.raises(ArgumentError, match="mle"):
        bayes.sample("q-model", x, mle=[1.0], steps=10, progress=False)


def test_loo_drops_each_models_pointwise_loglik_once_used():
    """The comparison needs each model's pointwise elpd, not its draws x n log-likelihood
    matrix: that is dropped after PSIS-LOO (kept on request), and the ranking is the same."""
    import maxforce

    x = maxforce.maxent_marginal(-0.5, 0.8).rvs(400, random_state=2)
    kw = dict(max_steps=600, draws=400, walkers=12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = maxforce.compare(x, ["maxent", "exponential"], seed=3, bootstrap=0, sample_kwargs=kw)
        b = maxforce.compare(x, ["maxent", "exponential"], seed=3, bootstrap=0,
                    sample_kwargs=dict(kw, keep_log_likelihood=True))
    for name in ("maxent", "exponential"):
        assert "log_likelihood" not in a.models[name].idata.groups()
        assert "log_likelihood" in b.models[name].idata.groups()
        assert a.models[name].loo.elpd_loo == b.models[name].loo.elpd_loo
        assert np.asarray(a.models[name].loo.loo_i).shape == (400,)
