"""Map-reduce of the marginals' sufficient statistics: merges are exact where they can be
(integer histograms), equal to the one-array fit within rounding, and a dask cluster gives
the serial numbers to the last bit."""
from __future__ import annotations

import numpy as np
import pytest

import maxforce
from maxforce.mapreduce import (ForceHistogram, JointSums, MarginalSums, fit_joint_sums,
                                fit_marginal_sums, map_reduce, merge_all)


def _forces(n, seed):
    return maxforce.maxent_marginal(-0.8, 0.6, scale=2.5).rvs(n, random_state=seed)


@pytest.mark.parametrize("threshold", [None, 0.4])
def test_merged_fit_equals_the_pooled_fit(threshold):
    x = _forces(6000, 3)
    parts = np.split(x, [7, 2000, 2001, 4500])  # uneven parts, one of a single force
    s = MarginalSums.of(parts[0], threshold=threshold)
    for p in parts[1:]:
        s = s + MarginalSums.of(p, threshold=threshold)
    a, b = fit_marginal_sums(s), maxforce.fit_marginal(x, threshold=threshold)
    assert (a.n, a.n_excluded) == (b.n, b.n_excluded)
    for u, v in ((a.la, b.la), (a.lb, b.lb), (a.scale, b.scale), (a.loglike, b.loglike)):
        assert u == pytest.approx(v, rel=1e-12, abs=1e-13)
    np.testing.assert_allclose(a.stderr, b.stderr, rtol=1e-10)


@pytest.mark.parametrize("threshold", [None, 0.5])
def test_merged_joint_fit_equals_the_pooled_fit(threshold):
    x = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0).rvs(3000, random_state=4)
    fn, ft, mu = 3 * x[:, 0], 0.5 * x[:, 1], 2 * 0.5 / 3
    ft[:3] *= 1.2  # three contacts over the Coulomb limit: clipped and counted
    idx = np.split(np.arange(fn.size), [4, 900, 2100])
    s = JointSums.of(fn[idx[0]], ft[idx[0]], mu, threshold=threshold)
    for p in idx[1:]:
        s = s + JointSums.of(fn[p], ft[p], mu, threshold=threshold)
    a = fit_joint_sums(s)
    b = maxforce.fit_joint(fn, ft, mu, threshold=threshold, on_violation="clip", boundary="allow")
    assert (a.n, a.n_excluded, a.repairs) == (b.n, b.n_excluded, b.repairs)
    np.testing.assert_allclose(list(a.multipliers.values()), list(b.multipliers.values()),
                               rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(a.stderr, b.stderr, rtol=1e-9)
    assert a.loglike == pytest.approx(b.loglike, rel=1e-12)


def test_histograms_merge_exactly_and_match_numpy():
    x = np.concatenate([_forces(3000, 1), np.zeros(7)])
    h = ForceHistogram.of(x[:1000]) + ForceHistogram.of(x[1000:])
    whole = ForceHistogram.of(x)
    assert (h.offset, h.zeros) == (whole.offset, 7) and np.array_equal(h.counts, whole.counts)
    ref, _ = np.histogram(x[x > 0], bins=h.edges())  # the same counts away from edge rounding
    assert np.abs(ref - h.counts).sum() <= 2 and h.n == x.size


def test_bad_parts_are_named():
    with pytest.raises(maxforce.FitError, match="file.txt: normal forces: 1 value"):
        MarginalSums.of([1.0, np.nan], what="file.txt: normal forces")
    with pytest.raises(maxforce.MaxforceError, match="windows"):
        MarginalSums.of([1.0, 2.0]) + MarginalSums.of([1.0, 2.0], threshold=0.5)


@pytest.fixture(scope="module")
def npz_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("npz")
    for k in range(6):
        x = _forces(500 + 37 * k, 10 + k)
        maxforce.Contacts(fn=x, ft=0.3 * x[::-1], step=k, pressure=1.0 + k).save(d / f"s{k}.npz")
    return sorted(d.glob("*.npz"))


def test_local_cluster_gives_the_serial_numbers_to_the_bit(npz_files):
    distributed = pytest.importorskip("distributed")
    serial = map_reduce("npz", [str(p) for p in npz_files])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        remote = map_reduce("npz", [str(p) for p in npz_files], client=client)
    assert [s.step for s in remote] == list(range(6))
    (sn, st), (rn, rt) = merge_all(serial), merge_all(remote)
    for a, b in ((sn, rn), (st, rt)):
        fa, fb = fit_marginal_sums(a), fit_marginal_sums(b)
        assert (fa.la, fa.lb, fa.scale, *fa.stderr) == (fb.la, fb.lb, fb.scale, *fb.stderr)
    pooled = np.concatenate([maxforce.Contacts.read(p).fn for p in npz_files])
    assert fit_marginal_sums(rn).la == pytest.approx(maxforce.fit_marginal(pooled).la, rel=1e-12)
