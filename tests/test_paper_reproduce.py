"""The paper's protocol (maxforce.paper.reproduce) at reduced scale: the code path of the
N = 4000 reproduction (benchmarks/reproduce_paper.py) on N = 500, 3 independent legs.

The assertions are the paper's qualitative claims that hold at this size (with margins
far beyond the leg-to-leg scatter measured for them), and the bookkeeping of the paths.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from maxforce import paper as pp


@pytest.fixture(scope="module")
def reduced():
    scene = pp.protocol_scene(n=500, loading=(20.0,), unloading=(20.0, 1.0, 0.27))
    return pp.reproduce(scene, 3)


def test_reduced_protocol_paths_and_table(reduced):
    r = reduced
    assert r.n == 500 and r.legs == 3 and r.wall_time > 0
    load, unload = r.paths["loading"], r.paths["unloading"]
    # measured pressures sit within the servo's tolerance of the targets
    assert np.allclose([x.pressure for x in load.correlation.rows], [83.5, 20.0], rtol=0.01)
    assert np.allclose([x.pressure for x in unload.correlation.rows], [83.5, 20.0, 1.0, 0.27], rtol=0.01)
    assert all(x.n_snapshots == 3 for x in unload.multipliers.rows)
    table = r.table()
    assert table.count("\n") == 6 and "(-0.99, 0.69)" in table and "(0.97, 0.01)" in table
    json.dumps(r.to_dict())
    assert "N_s(P)" in str(r)


def test_reduced_protocol_claims(reduced):
    un = reduced.paths["unloading"]
    m = un.multipliers
    # the normal pdf has its maximum at the top pressure and the low-pressure pdf has a
    # larger la (the maximum moves to 0 as P falls: the paper loses it at 0.27)
    top, low = m.get(83.5, "normal"), m.get(0.27, "normal")
    assert top.has_maximum and top.la < -0.2
    assert low.la > top.la + 3 * math.hypot(low.la_ens_se, top.la_ens_se)
    # <xn xt> is never 1, and is below the wedge's own 1 + CV_n^2 (measured: by 0.08-0.15)
    assert all(x.one_excluded and x.xnxt > 1.1 for x in un.correlation.rows)
    assert all(x.excess < -3 * max(x.excess_se, x.excess_ens_se) for x in un.correlation.rows)
    # the coulomb-gap density near 0 is larger at the lowest than at the highest pressure
    g_top, g_low = un.gap.rows[0], un.gap.rows[-1]
    assert g_low.pressure < 0.3 < 80 < g_top.pressure
    assert g_low.mass > g_top.mass + 3 * math.hypot(g_low.mass_se, g_top.mass_se)
    # N_s grows as P falls, and the band is a real spread over legs
    s = reduced.slips
    assert s.legs == 3 and s.grows and np.all(s.se[1:] > 0)
    assert s.pressure[0] == pytest.approx(20.0, rel=1e-2)  # counted from p_max = 35.4's nearest stage
    # P2(0,0) grows as P falls, with a negative exponent measured to better than 0.2
    assert un.origin.k < -1 and un.origin.k_se < 0.2


def test_reduced_protocol_verdicts_follow_the_claims(reduced, tmp_path):
    """Each verdict says what its table says, by its stated criterion; the saved JSON is judged
    the same; the report shows them."""
    import maxforce

    vs = reduced.verdicts()
    v = {x.key: x for x in vs}
    assert set(pp.CLAIMS) <= set(v)          # every registered claim gives a verdict here
    un = reduced.paths["unloading"]
    ex = [abs(r.excess) > 1.96 * max(r.excess_se, r.excess_ens_se) for r in un.correlation.rows]
    assert v["xnxt"].holds is all(ex)
    assert all(r.lc_replicates == 19 and r.lc_legs == 3 for r in un.correlation.rows)
    assert v["lc"].holds in (True, False)
    o = un.origin
    assert v["origin"].holds is pp.equivalence(o.k, o.k_se, -2.0, pp.P2_MARGIN)
    # decompression stages: 20, 1, 0.27 (the loading top 83.5 is not one): the trend's input
    assert "along decompression: 20" in v["pile-up"].measured and "83" not in v["pile-up"].measured
    # two steps below P_max: too coarse for a statement on N_s
    assert v["slips"].holds is None and "too coarse" in v["slips"].measured
    top = reduced.paths["loading"].multipliers.get(83.5, "normal")
    ea, eb = max(top.la_se, top.la_ens_se), max(top.lb_se, top.lb_ens_se)
    agree = abs(top.la + 0.99) <= 2 * ea + 0.005 and abs(top.lb - 0.69) <= 2 * eb + 0.005
    table = {x.claim: x for x in vs if x.key == "table"}
    assert table["fit at P = 83.5, normal"].holds is agree
    assert all(x.holds in (True, False, None) and x.criterion and x.reason for x in vs)
    # judged again from the saved form: the same verdicts
    saved = json.loads(json.dumps(reduced.to_dict()))
    assert [x.to_dict() for x in pp.verdicts(saved)] == [x.to_dict() for x in vs]
    assert "[holds]" in str(reduced) or "[fails]" in str(reduced)
    page = maxforce.report(reduced, tmp_path / "rep")
    doc = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert "paper" in doc["sections"] and "paper-0" in doc["figures"]
    assert doc["numbers"]["paper/0/legs"] == 3
    assert [doc["numbers"][f"paper/0/verdict/{i}/holds"] for i in range(len(vs))] == [x.holds for x in vs]
    assert "the paper" in page.read_text() and "why this criterion" in page.read_text()


def test_printed_rounding():
    from maxforce.paper.registry import _agrees, _printed

    assert _printed(0.69) == pytest.approx(0.005) and _printed(0.1) == pytest.approx(0.05)
    assert _printed(-0.99) == pytest.approx(0.005) and _printed(0.01) == pytest.approx(0.005)
    assert _agrees(0.948, 0.01, 0.97) and not _agrees(0.94, 0.01, 0.97)


@pytest.mark.slow
def test_paper_protocol_at_n_1000():
    """What docs/science.md finds at N = 500 and N = 4000, on N = 1000 x 4 legs: the top
    pressure's normal fit is the paper's within 4 combined standard errors (pooled MLE and
    leg-to-leg), the state at P = 20 depends on the path (unloading widens the normal
    distribution: larger la), and the normal pdf has lost its maximum at 0.27."""
    r = pp.reproduce(pp.protocol_scene(n=1000), 4)
    top = r.paths["loading"].multipliers.get(83.5, "normal")
    assert abs(top.la - pp.PAPER_TABLE[83.5]["normal"][0]) < 4 * math.hypot(top.la_se, top.la_ens_se)
    lo20 = r.paths["loading"].multipliers.get(20.0, "normal")
    un20 = r.paths["unloading"].multipliers.get(20.0, "normal")
    assert un20.la - lo20.la > 3 * math.hypot(lo20.la_ens_se, un20.la_ens_se)
    assert not r.paths["unloading"].multipliers.get(0.27, "normal").has_maximum


def test_saved_full_run_judged_by_todays_criteria(capsys):
    """docs/figures/paper_full.json (made before the fixed criteria) judged again: the claims whose
    numbers it has are decided, those needing new numbers say 'rerun' and make no statement."""
    import pathlib

    path = pathlib.Path(__file__).parents[1] / "docs" / "figures" / "paper_full.json"
    if not path.exists():
        pytest.skip("docs/figures/paper_full.json is not in this checkout")
    d = json.loads(path.read_text())
    v = {x.key + "|" + x.claim: x for x in pp.verdicts(d)}
    need = [x for x in v.values() if x.key in ("xnxt", "lc", "origin")]
    assert need and all(x.holds is None and "rerun" in x.measured for x in need)
    pile = next(x for x in v.values() if x.key == "pile-up")
    assert pile.holds is False                # the mass recedes along decompression
    assert next(x for x in v.values() if x.key == "slips").holds is None   # 4 stages below P_max
    import importlib.util

    spec = importlib.util.spec_from_file_location("reproduce_paper", path.parents[2] / "benchmarks" / "reproduce_paper.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.main(["--judge", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.count("\n  [") == len(v) and "today's criteria" in out


def test_sizes_table_per_disk(monkeypatch, tmp_path, capsys):
    """``--sizes``: N_s(P_min)/N per N from each size's reproduction (the runs stubbed here: the
    code path of the table, not a simulation)."""
    import importlib.util
    import pathlib
    import types

    root = pathlib.Path(__file__).parents[1]
    spec = importlib.util.spec_from_file_location("reproduce_paper", root / "benchmarks" / "reproduce_paper.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    seen = []

    def fake(scene, legs, **kw):
        n = scene.packing.n
        seen.append((n, legs, tuple(scene.protocol.decompress)))
        sl = types.SimpleNamespace(pressure=np.array([35.4, 1.0, 0.27]), mean=np.array([0.0, 50.0 * n, 90.0 * n]),
                                   se=np.array([0.0, 1.0, 2.0 * n]))
        return types.SimpleNamespace(slips=sl, wall_time=1.0)
    monkeypatch.setattr(bench.paper, "reproduce", fake)
    out = tmp_path / "sizes.json"
    assert bench.main(["--sizes", "100,200", "--legs", "2", "--workers", "1", "--json", str(out)]) == 0
    table = json.loads(out.read_text())["sizes"]
    assert [r["n"] for r in table] == [100, 200] and all(r["ns_per_disk"] == 90.0 and r["se"] == 2.0 for r in table)
    assert seen[0][2] == bench.REDUCED_UNLOADING and sum(p < 35.4 for p in bench.REDUCED_UNLOADING) >= 8
    assert "N_s(0.27)/N = 90" in capsys.readouterr().out
