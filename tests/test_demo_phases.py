"""The demo times its phases in its own output, one line per phase, and states its peak
memory (issue 21 part 4)."""
from __future__ import annotations

import re
import time

import pytest

from maxforce.workflows import _Phases


def test_phases_print_one_line_each_and_sum(capsys):
    phase = _Phases(quiet=False)
    with phase("a"):
        time.sleep(0.05)
    with phase("b"):
        pass
    phase.summary()
    lines = capsys.readouterr().out.splitlines()
    assert re.fullmatch(r"phase a: \d+\.\d s", lines[0])
    assert re.fullmatch(r"phase b: \d+\.\d s", lines[1])
    assert phase.seconds["a"] >= 0.05 and set(phase.seconds) == {"a", "b"}
    m = re.fullmatch(r"phases: (\d+\.\d) s in all; peak memory (\d+) MB in this process.*", lines[2])
    assert m and float(m.group(1)) >= 0.0
    me, _ = _Phases.peak()
    assert int(m.group(2)) > 10 and abs(int(m.group(2)) - me) <= 1 + 0.01 * me


def test_quiet_phases_print_nothing(capsys):
    phase = _Phases(quiet=True)
    with phase("a"):
        pass
    phase.summary()
    assert capsys.readouterr().out == ""


@pytest.mark.slow   # a simulation (minutes where the DEM kernels compile on a loaded machine)
def test_scene_demo_prints_its_phases(capsys):
    from maxforce import scenes
    from maxforce.workflows import scene_demo

    tiny = scenes.default(packing={"n": 30}, protocol={"compress": [4.0], "decompress": [2.0]})
    scene_demo(tiny, out=None, runs=1)
    text = capsys.readouterr().out
    assert re.search(r"^phase simulation \(1 packing\(s\)\): \d+\.\d s$", text, re.M)
    assert re.search(r"^phase maximum-likelihood fits: \d+\.\d s$", text, re.M)
    assert re.search(r"^phases: \d+\.\d s in all; peak memory \d+ MB", text, re.M)


def test_report_pool_is_the_given_executor_or_one_process_per_core(monkeypatch):
    """The demo's posteriors and the comparison's bootstrap run on the simulation's executor,
    else on a process pool of one worker per core that is shut down after the report, and
    serially on one core."""
    import concurrent.futures as cf
    import os

    from maxforce.workflows import _report_pool

    with cf.ThreadPoolExecutor(1) as ex:
        with _report_pool(ex) as p:
            assert p is ex
        assert ex.submit(int, "3").result() == 3     # a given executor is left running
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    with _report_pool(None) as p:
        assert p is None
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    with _report_pool(None) as p:
        assert isinstance(p, cf.ProcessPoolExecutor) and p._max_workers == 2
        assert p.submit(abs, -2).result() == 2
    with pytest.raises(RuntimeError):                # shut down at the end
        p.submit(abs, -2)


def test_demo_posteriors_are_seeded_by_the_scene():
    """The demo's posteriors are the same from run to run for a scene and its seed (they
    were unseeded: the trace, pair and band figures changed between two runs of one scene):
    one chain seed per pool from the scene's seed, distinct across pools and seeds, and
    the same chain for the same seed."""
    import numpy as np

    from maxforce.marginal import maxent_marginal
    from maxforce.workflows import _posterior, _posterior_seeds

    a, b = _posterior_seeds(7, 3), _posterior_seeds(7, 3)
    assert a == b and len(set(a)) == 3
    assert not set(a) & set(_posterior_seeds(8, 3))
    fn = maxent_marginal(-0.5, 0.5).rvs(300, random_state=np.random.default_rng(1))
    one, two = _posterior(fn, a[0]), _posterior(fn, a[0])
    np.testing.assert_array_equal(one.posterior["la_s"].values, two.posterior["la_s"].values)
    other = _posterior(fn, a[1])
    assert not np.array_equal(one.posterior["la_s"].values, other.posterior["la_s"].values)
