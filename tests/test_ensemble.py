"""simulate_ensemble: derived seeds, any concurrent.futures executor, dask LocalCluster."""
from __future__ import annotations

import concurrent.futures as cf

import numpy as np
import pytest

import maxforce
from maxforce import scenes
from maxforce.ensemble import ensemble_seeds, Ensemble

TINY = scenes.default(packing={"n": 40}, protocol={"compress": [3.0], "decompress": [1.0]},
                      measure=["walls", "slips"],
                      accuracy={"force_tol": 1e-2, "ke_tol": 1e-6, "pressure_tol": 1e-2})


def test_seeds_are_derived_reproducibly():
    a = ensemble_seeds(TINY, 5)
    assert a == ensemble_seeds(TINY, 5) and len(set(a)) == 5
    assert ensemble_seeds(TINY, 3) == a[:3]
    assert ensemble_seeds(TINY.with_seed(1), 3) != a[:3]


@pytest.fixture(scope="module")
def reference():
    return [maxforce.simulate(TINY.with_seed(s)) for s in ensemble_seeds(TINY, 2)]


def _same(ens, ref):
    assert isinstance(ens, Ensemble) and len(ens) == len(ref)
    for r, q in zip(ens, ref):
        assert r.seed == q.seed
        assert np.array_equal(r.stages["pressure_walls"], q.stages["pressure_walls"])
        assert np.array_equal(r.stages["slips"], q.stages["slips"])


def test_thread_executor_matches_serial_runs(reference):
    with cf.ThreadPoolExecutor(2) as ex:
        ens = maxforce.simulate_ensemble(TINY, 2, ex)
    _same(ens, reference)
    p, mean, se = ens.cumulative_slips()
    ns = np.array([r.cumulative_slips()[1] for r in reference])
    assert np.allclose(mean, ns.mean(0)) and np.all(np.isfinite(se)) and mean[0] == 0


def test_default_process_pool(reference):
    _same(maxforce.simulate_ensemble(TINY, 2), reference)


def test_dask_local_cluster(reference):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        ens = maxforce.simulate_ensemble(TINY, 2, client)
    _same(ens, reference)


def test_ensemble_checkpoints_resume(tmp_path, reference):
    with cf.ThreadPoolExecutor(2) as ex:
        maxforce.simulate_ensemble(TINY, 2, ex, checkpoint_dir=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run-0.ckpt", "run-1.ckpt"]
    with cf.ThreadPoolExecutor(2) as ex:  # everything done: read back from the checkpoints
        _same(maxforce.simulate_ensemble(TINY, 2, ex, checkpoint_dir=tmp_path), reference)


def test_bad_arguments():
    with pytest.raises(maxforce.MaxforceError, match="positive integer"):
        maxforce.simulate_ensemble(TINY, 0)
    with pytest.raises(maxforce.MaxforceError, match="needs a Scene"):
        maxforce.simulate_ensemble({"packing": {}}, 2)
    with pytest.raises(maxforce.MaxforceError, match="no force source named"):
        maxforce.simulate_ensemble(TINY, 1, source="nosuch")
