"""simulate_ensemble: derived seeds, any concurrent.futures executor, dask LocalCluster."""
from __future__ import annotations

import concurrent.futures as cf
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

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
    c = ens.slip_curve()
    ns = np.array([r.slip_curve().n_s for r in reference])
    assert c.runs == 2 and np.allclose(c.n_s, ns.mean(0)) and mean_zero(c)
    assert np.allclose(c.stderr, ns.std(0, ddof=1) / np.sqrt(2)) and np.all(np.isfinite(c.stderr[1:]))
    assert np.allclose(c.pressure, np.mean([r.slip_curve().pressure for r in reference], axis=0))
    # one meaning on both: a Run's curve is an ensemble of one
    one, alone = reference[0].slip_curve(), Ensemble((reference[0],)).slip_curve()
    assert one.runs == alone.runs == 1 and np.isnan(one.stderr).all() and np.isnan(alone.stderr).all()
    assert np.array_equal(one.pressure, alone.pressure) and np.array_equal(one.n_s, alone.n_s)
    # the old per-type returns stay reachable, deprecated
    with pytest.warns(DeprecationWarning, match="slip_curve"):
        p, n = reference[0].cumulative_slips()
    with pytest.warns(DeprecationWarning, match="slip_curve"):
        p3, m3, se3 = ens.cumulative_slips()
    assert np.array_equal(n, one.n_s) and np.array_equal(m3, c.n_s) and np.array_equal(se3, c.stderr)


def mean_zero(c):
    return c.n_s[0] == 0 and c.stderr[0] == 0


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


def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"     # a zombie has ended


_KILLED = """
import maxforce
from maxforce import scenes
maxforce.simulate_ensemble(scenes.default(packing={"n": 600}), 2)
"""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc (Linux)")
@pytest.mark.parametrize("sig", [pytest.param(signal.SIGTERM, id="SIGTERM"),
                                 pytest.param(signal.SIGINT, id="SIGINT", marks=pytest.mark.slow)])
def test_killing_the_parent_leaves_no_simulation_worker(sig):
    # a parent killed in the middle of an ensemble (a timeout's SIGTERM: no cleanup runs; Ctrl-C's
    # SIGINT to the parent alone: KeyboardInterrupt) must not leave its workers computing
    proc = subprocess.Popen([sys.executable, "-c", _KILLED], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        kids, deadline = set(), time.time() + 120
        while time.time() < deadline and len(kids) < 2 and proc.poll() is None:
            kids = {k for k in _children(proc.pid) if _alive(k)}
            time.sleep(0.2)
        assert len(kids) >= 2, proc.stderr.read().decode() if proc.poll() is not None else "no workers started"
        time.sleep(1.5)                                   # the workers are in their runs now
        assert all(_alive(k) for k in kids)
        os.kill(proc.pid, sig)
        proc.wait(timeout=60)
        deadline = time.time() + 15
        while time.time() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.2)
        assert not [k for k in kids if _alive(k)]
    finally:
        if proc.poll() is None:
            proc.kill()
