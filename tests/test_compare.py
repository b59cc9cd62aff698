"""maxforce.compare: LOO ranking, AIC/BIC, Vuong tests, the threshold for all forms, recovery."""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce.compare import (CompareError, Comparison, ParetoKWarning, paper_truths, recovery,
                              vuong)


@pytest.fixture(scope="module")
def qdata():
    return maxforce.qmodel(2.0, scale=3.0).rvs(2000, random_state=np.random.default_rng(1))


def test_mle_path_fits_score_the_same_window_and_agree_with_closed_forms(qdata):
    t = 1.0
    c = maxforce.compare(qdata, threshold=t, loo=False)
    assert isinstance(c, Comparison) and c.ranked_by == "aic"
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
    c = maxforce.compare(qdata, ["exponential", "q-model", "maxent"], loo=False)
    d = c.to_dict()
    assert [r["model"] for r in d["rows"]] == c.ranking and len(d["pairs"]) == 3
    assert {"a", "b", "test", "z", "p_value", "winner"} <= set(d["pairs"][0])
    md = c.to_markdown()
    assert str(c) == md and all(f"| {m} |" in md for m in c.ranking)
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
    with pytest.raises(maxforce.FitError):   # a zero force where the q-model's density is 0
        maxforce.compare(np.r_[0.0, qdata], ["exponential", "q-model"], loo=False)


def test_loo_ranking_and_pareto_k_flag():
    rng = np.random.default_rng(2)
    x = maxforce.qmodel(3.0).rvs(400, random_state=rng)
    c = maxforce.compare(x, ["exponential", "q-model"], loo=True, seed=1,
                         sample_kwargs=dict(steps=300))
    assert c.ranked_by == "loo" and c.best == "q-model"
    for r in c.rows:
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


def _check_recovery(rows, alpha, false_rate=0.0):
    for r in rows:
        if r["distinguishable"] >= r["reps"] / 2:      # the Vuong test calls them distinct
            assert r["true_ahead"] >= 0.9, r
            assert r["vuong_right"] >= 0.9, r
        if r["contained_pairs"]:
            # pairs of forms that both contain the truth: never a significant winner in the
            # reduced study; in the full one at most 0.5% of the 600 pair-repetitions (both
            # forms must beat the truth spuriously first: measured 1 of 600 at two seeds)
            assert r["false_winners"] <= false_rate * r["contained_pairs"] * r["reps"], r
            # a nested pair called distinct from data of the smaller form: the test's size
            assert r["distinguishable"] <= stats.binom.ppf(0.999, r["reps"], alpha), r


def test_recovery_reduced():
    """The recovery study on three true forms and four candidates, 8 repetitions each (the
    full study is the slow test below and benchmarks/compare_recovery.py)."""
    truths = paper_truths(n=20_000, forms=("exponential", "q-model"))
    rows = recovery(truths, ["exponential", "q-model", "maxent", "radjai-roux"],
                    n=2000, repetitions=8, seed=4)
    assert len(rows) == 3 * 3
    _check_recovery(rows, 0.05)
    assert any(r["distinguishable"] == r["reps"] for r in rows)   # the test can decide


@pytest.mark.slow
def test_recovery_full():
    rows = recovery(paper_truths(), n=2000, repetitions=100, seed=5)
    _check_recovery(rows, 0.05, false_rate=0.005)


def test_no_warning_on_clean_mle_path(qdata):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        maxforce.compare(qdata, ["exponential", "q-model"], loo=False)
