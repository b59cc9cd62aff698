"""A report's figures saved by worker processes (maxforce.reporting._figures.saving_in_parallel)
are the files the serial path writes: the same names, the same PNG pixels; a figure that
cannot be pickled, or a worker that fails, is saved by the caller; a bad
``MAXFORCE_REPORT_WORKERS`` is a clear error."""
from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

import maxforce
from maxforce.errors import ArgumentError
from maxforce.reporting import _figures

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="figures are saved in worker processes on Linux only")


@pytest.fixture(scope="module")
def results():
    """A small report's results (the data, one marginal fit, a comparison: 2 figures)."""
    rng = np.random.default_rng(8)
    j = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0)
    x = j.rvs(800, random_state=rng)
    c = maxforce.Contacts(fn=3 * x[:, 0], ft=0.5 * x[:, 1], mu=2.0 * 0.5 / 3, pressure=3.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {"P = 3.5 contacts": c,
                "P = 3.5 normal": {"fit": maxforce.fit_marginal(c.fn), "component": "normal",
                                   "pressure": 3.5},
                "P = 3.5: forms compared": maxforce.compare(
                    c.fn, models=("exponential", "maxent", "q-model"), loo=False, bootstrap=0)}


@pytest.fixture(scope="module")
def serial(results, tmp_path_factory):
    """The report written with no worker (the serial path), once for the module."""
    mp = pytest.MonkeyPatch()
    try:
        return _written(tmp_path_factory.mktemp("serial"), "r", results, mp, 0)
    finally:
        mp.undo()


def _pixels(path):
    import matplotlib.image as mpimg
    return mpimg.imread(path)


def _written(tmp_path, name, results, monkeypatch, workers):
    monkeypatch.setenv(_figures.WORKERS_ENV, str(workers))
    out = tmp_path / name
    maxforce.report(results, out)
    return out


def test_workers_write_the_serial_files(results, serial, tmp_path, monkeypatch):
    calls = []
    real = _figures._Saver.submit
    monkeypatch.setattr(_figures._Saver, "submit",
                        lambda self, fig, name: calls.append(r := real(self, fig, name)) or r)
    par = _written(tmp_path, "par", results, monkeypatch, 2)
    assert any(calls), "no figure went to a worker"
    pngs = sorted(p.name for p in serial.glob("*.png"))
    assert len(pngs) >= 2 and pngs == sorted(p.name for p in par.glob("*.png"))
    assert sorted(p.name for p in serial.glob("*.svg")) == sorted(p.name for p in par.glob("*.svg"))
    for name in pngs:
        np.testing.assert_array_equal(_pixels(serial / name), _pixels(par / name), err_msg=name)


def test_a_figure_that_cannot_be_pickled_is_saved_here(results, serial, tmp_path, monkeypatch):
    import pickle

    def refuse(obj, *a, **k):
        raise pickle.PicklingError("a local artist")

    monkeypatch.setattr(pickle, "dumps", refuse)
    par = _written(tmp_path, "par", results, monkeypatch, 1)
    assert sorted(p.name for p in par.iterdir()) == sorted(p.name for p in serial.iterdir())
    for p in serial.glob("*.png"):
        np.testing.assert_array_equal(_pixels(p), _pixels(par / p.name), err_msg=p.name)


def test_a_failed_worker_is_drawn_again_here(results, serial, tmp_path, monkeypatch):
    calls = []

    def broken(blob, rc):
        raise RuntimeError("the worker died")

    real = _figures._render_pickled
    monkeypatch.setattr(_figures, "_render_pickled",
                        lambda blob, rc: calls.append(1) or real(blob, rc))
    # the pool's function (pickled by name) fails in the worker; the caller redraws it
    monkeypatch.setattr(_figures._Saver, "submit", _submit_with(broken))
    par = _written(tmp_path, "par", results, monkeypatch, 1)
    assert calls, "the failed figures were not drawn again"
    for p in serial.glob("*.png"):
        np.testing.assert_array_equal(_pixels(p), _pixels(par / p.name), err_msg=p.name)


def test_a_hung_worker_is_not_waited_for(results, serial, tmp_path, monkeypatch):
    """A worker that never answers (a lock held at the fork) costs WORKER_TIMEOUT, then the
    caller draws the figure itself."""
    import time

    def hangs(blob, rc):
        time.sleep(1.5)
        raise RuntimeError("late")

    monkeypatch.setattr(_figures, "WORKER_TIMEOUT", 0.2)
    monkeypatch.setattr(_figures._Saver, "submit", _submit_with(hangs))
    par = _written(tmp_path, "par", results, monkeypatch, 1)
    for p in serial.glob("*.png"):
        np.testing.assert_array_equal(_pixels(p), _pixels(par / p.name), err_msg=p.name)


def _submit_with(fn):
    """``_Saver.submit`` with the worker running ``fn`` (a thread pool stands in)."""
    import pickle
    from concurrent.futures import ThreadPoolExecutor

    def submit(self, fig, name):
        self.pending = [p for p in self.pending if not self._done(p)]
        if self.pool is None:
            self.pool = ThreadPoolExecutor(1)
        blob = pickle.dumps(fig)
        self.pending.append((self.pool.submit(fn, blob, {}), name, blob))
        return True
    return submit


@pytest.mark.parametrize("bad", ["two", "1.5", ""])
def test_a_bad_worker_count_is_named(bad, monkeypatch, tmp_path, results):
    monkeypatch.setenv(_figures.WORKERS_ENV, bad)
    with pytest.raises(ArgumentError, match=_figures.WORKERS_ENV) as e:
        maxforce.report(results, tmp_path / "r")
    assert e.value.name == _figures.WORKERS_ENV and e.value.value == bad
    assert not (tmp_path / "r" / "index.html").exists()
