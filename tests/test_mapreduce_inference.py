"""--bayes and --compare with --scheduler (issue 21 part 4): the families' statistics and a
mergeable uniform subsample reduce on a dask cluster to the serial numbers; sampling and
comparison on windows of statistics equal the in-process ones (fits to rounding, sampled
quantities within Monte-Carlo error); the subsample is uniform."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce import bayes
from maxforce import mapreduce as mr
from maxforce.families import get

MODELS = ["maxent", "exponential", "q-model", "blair", "weibull"]


def _forces(n, seed):
    return np.asarray(maxforce.maxent_marginal(-0.65, 0.58, scale=2.0).rvs(n, random_state=seed))


@pytest.fixture(scope="module")
def npz_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("inf")
    for k in range(4):
        x = _forces(150 + 31 * k, 20 + k)
        maxforce.Contacts(fn=x, ft=0.3 * x[::-1], step=k, pressure=1.0).save(d / f"s{k}.npz")
    return sorted(str(p) for p in d.glob("*.npz"))


def test_force_sample_is_mergeable_and_uniform():
    x = np.arange(10000.0)
    parts = np.array_split(x, 9)
    one = [mr.ForceSample.of(p, 300, seed=4, part=(j,)) for j, p in enumerate(parts)]
    a = one[0]
    for s in one[1:]:
        a = a + s
    b = one[-1]
    for s in reversed(one[:-1]):
        b = b + s
    assert a.n == x.size and a.values.size == 300
    np.testing.assert_array_equal(a.values, b.values)          # any merge order, same sample
    assert np.unique(a.values).size == 300                      # without replacement
    # uniform over the whole: the sampled ranks against the uniform law (KS, 300 draws)
    assert stats.kstest(a.values / x.size, "uniform").pvalue > 1e-3
    # and over many seeds each part is hit in proportion to its size
    hits = np.zeros(9)
    for seed in range(40):
        s = mr.ForceSample.of(parts[0], 50, seed=seed, part=(0,))
        for j, p in enumerate(parts[1:], 1):
            s = s + mr.ForceSample.of(p, 50, seed=seed, part=(j,))
        hits += np.bincount(np.searchsorted(np.cumsum([q.size for q in parts]), s.values, side="right"), minlength=9)
    expect = 40 * 50 * np.array([p.size for p in parts]) / x.size
    assert stats.chisquare(hits, expect).pvalue > 1e-3
    small = mr.ForceSample.of(x[:10], 300, seed=1)
    assert small.values.size == 10                              # all of them when n <= size


def test_cluster_reduces_the_serial_statistics_and_sample(npz_files):
    distributed = pytest.importorskip("distributed")
    kw = dict(families=MODELS, sample=200, seed=3)
    serial = mr.merge_inference(mr.map_reduce("npz", npz_files, **kw))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cl, distributed.Client(cl) as client:
        remote = mr.merge_inference(mr.map_reduce("npz", npz_files, client=client, **kw))
    (ss, sa), (rs, ra) = serial, remote
    assert set(ss) == set(rs) == {get(m).name for m in MODELS}
    for k in ss:
        assert (ss[k].n, ss[k].mean) == (rs[k].n, rs[k].mean)   # to the bit
    np.testing.assert_array_equal(sa["normal"].values, ra["normal"].values)
    pooled = np.concatenate([maxforce.Contacts.read(p).fn for p in npz_files])
    assert ss["maxent"].n == pooled.size and sa["normal"].values.size == 200
    assert np.isin(sa["normal"].values, pooled).all()


def _windows(x, sample, k=5):
    st = {}
    for j, p in enumerate(np.array_split(x, k)):
        for m in MODELS:
            s = get(m).stats_of(p)
            st[get(m).name] = s if j == 0 else st[get(m).name] + s
    smp = mr.ForceSample.of(x, sample, seed=2)
    return mr.stats_windows(st, smp)


@pytest.mark.parametrize("models, n, boot", [
    (["maxent", "exponential", "q-model", "weibull"], 400, 0),
    pytest.param(MODELS, 700, 19, marks=pytest.mark.slow)])
def test_compare_on_statistics_equals_the_compare_on_data(models, n, boot):
    x = _forces(n, 9)
    wins = _windows(x, n)            # the subsample is every contact: the same observations
    kw = dict(loo=False, bootstrap=boot, seed=1, gof=19)
    a = maxforce.compare(x, models, **kw)
    b = maxforce.compare(wins, models, **kw)
    assert [r["model"] for r in a.rows] == [r["model"] for r in b.rows]
    for ra, rb in zip(a.rows, b.rows):
        assert rb["n"] == ra["n"] == x.size
        assert rb["loglike"] == pytest.approx(ra["loglike"], rel=1e-9)
        assert rb["aic"] == pytest.approx(ra["aic"], rel=1e-9)
    for pa, pb in zip(a.pairs, b.pairs):
        assert pb["lr"] == pytest.approx(pa["lr"], rel=1e-7, abs=1e-6)
        assert pb["omega2"] == pytest.approx(pa["omega2"], rel=1e-6, abs=1e-6)
        assert pb["p_value"] == pytest.approx(pa["p_value"], rel=1e-6, abs=1e-9, nan_ok=True)
    ga, gb = a.gof["maxent"], b.gof["maxent"]
    assert gb.value == pytest.approx(ga.value, rel=1e-8) and gb.p_value == ga.p_value


@pytest.mark.parametrize("steps", [250, pytest.param(800, marks=pytest.mark.slow)])
def test_compare_on_statistics_with_a_subsample(steps):
    x = _forces(1500, 11)
    wins = _windows(x, 300)
    kw = dict(loo=True, bootstrap=0, gof=0, seed=2, sample_kwargs=dict(steps=steps, draws=400))
    with pytest.warns(Warning):      # (the short chains' ConvergenceWarning)
        c = maxforce.compare(wins, ["maxent", "exponential"], **kw)
        full = maxforce.compare(x, ["maxent", "exponential"], loo_observations=None, **kw)
    for rc in c.rows:
        rf = next(r for r in full.rows if r["model"] == rc["model"])
        assert rc["n"] == 1500 and rc["loglike"] == pytest.approx(rf["loglike"], rel=1e-10)
        # the subsampled elpd within its reported subsampling error (4 s.e.) of the exact one,
        # MC error of two chains aside (0.5)
        assert abs(rc["elpd_loo"] - rf["elpd_loo"]) < 4 * rc["subsampling_se"] + 0.5
        assert rc["subsampling_se"] > 0
    # the Vuong variance from the subsample: the same order as the full one's
    assert c.pairs[0]["lr"] == pytest.approx(full.pairs[0]["lr"], rel=1e-9)
    assert 0.5 < c.pairs[0]["omega2"] / full.pairs[0]["omega2"] < 2.0


@pytest.mark.parametrize("name", ["maxent", "q-model"])
def test_bayes_sample_on_statistics_is_the_sample_on_data(name):
    x = _forces(2000, 13)
    fam = get(name)
    sw = fam.window_from_stats(sum((fam.stats_of(p) for p in np.array_split(x, 4)[1:]),
                                   fam.stats_of(np.array_split(x, 4)[0])),
                               sample=mr.ForceSample.of(x, 150, seed=1).values)
    kw = dict(steps=700, seed=5, progress=False, log_likelihood=False, chains=1)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = bayes.sample(name, x, **kw)
        b = bayes.sample(name, sw, **kw)
    assert b.attrs["n"] == 2000 and b.attrs["subsample"] == 150
    assert b.posterior_predictive["obs"].shape[-1] == 150
    np.testing.assert_allclose(b.attrs["mle"], a.attrs["mle"], rtol=1e-6)
    for p in fam.param_names:
        ma, mb = float(a.posterior[p].mean()), float(b.posterior[p].mean())
        sd = float(a.posterior[p].std())
        assert abs(ma - mb) < 0.6 * sd      # within MC error of ~50 effective draws each
        assert float(b.posterior[p].std()) == pytest.approx(sd, rel=0.4)


def test_fit_files_scheduler_bayes_and_compare(npz_files, tmp_path, monkeypatch):
    """Reduced: the comparison without LOO, references or GOF and short chains (what is
    compared, on which observations, is the point here; the full-size pieces are tested
    above)."""
    distributed = pytest.importorskip("distributed")
    import functools
    import warnings

    from maxforce import workflows
    from maxforce.workflows import fit_files
    monkeypatch.setattr(workflows, "_comparer", lambda: functools.partial(
        maxforce.compare, loo=False, bootstrap=0, gof=0))
    monkeypatch.setattr(workflows, "_sampler", lambda: functools.partial(
        bayes.sample, steps=300, predictive=True))
    monkeypatch.setattr(mr, "SAMPLE_SIZE", 300)     # below the 786 contacts: a subsample
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cl, distributed.Client(cl) as client, \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res, page = fit_files(npz_files, group="all", compare=True, bayes=True, scheduler=client,
                              out=tmp_path / "r", progress=False, quiet=True)
    comp = res["comparison"]
    assert {r["model"] for r in comp.rows} == {"exponential", "q-model", "blair", "maxent"}
    pooled = np.concatenate([maxforce.Contacts.read(p).fn for p in npz_files])
    assert comp.n == pooled.size
    serial = maxforce.compare(pooled, ["exponential", "q-model", "blair", "maxent"], loo=False,
                              bootstrap=0, gof=0)
    for r in comp.rows:
        rs = next(q for q in serial.rows if q["model"] == r["model"])
        assert r["loglike"] == pytest.approx(rs["loglike"], rel=1e-9)
    post = [k for k in res if k.endswith(": posterior")]
    assert post and res[post[0]].attrs["n"] == pooled.size
    assert res[post[0]].attrs["subsample"] == 300
    assert page.exists()
    # the page says what ran on statistics and on the subsample, and what was left out
    html = page.read_text()
    assert "uniform random subsample of at most 300" in html and "radjai-roux left out" in html
