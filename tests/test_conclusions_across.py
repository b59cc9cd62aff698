"""Conclusions drawn across the results of one report: how the maxent marginal changes with
the pressure (`pressure_trend`), a marginal fit pointing to the comparison run on its forces,
the demo's choice of pressures, the protocol order of the pools, and the Simulation table
tying each stage to its pool."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import maxforce
from maxforce.conclusions import conclusions, pressure_trend
from maxforce.marginal import maxent_marginal


def _fit(la, lb, n, seed):
    x = maxent_marginal(la, lb).rvs(n, random_state=np.random.default_rng(seed))
    return maxforce.fit_marginal(x)


@pytest.fixture(scope="module")
def falling():
    """lb falling with the pressure (the demo's trend): 0.53 at P = 10 to 0.26 at P = 0.5,
    4000 forces each: lb's standard error is ~0.02, so the two ends are ~10 s.e. apart."""
    pts = [(10.0, -0.55, 0.53), (3.7, -0.08, 0.35), (1.4, 0.08, 0.29), (0.5, 0.17, 0.26)]
    return [(p, _fit(la, lb, 4000, k)) for k, (p, la, lb) in enumerate(pts)]


def test_a_falling_tail_is_said_with_its_numbers(falling):
    (s,) = pressure_trend(falling, "normal")
    hi, lo = falling[0][1], falling[-1][1]
    z = (hi.lb - lo.lb) / math.hypot(hi.stderr[1], lo.stderr[1])
    assert s.kind == "trend" and s.numbers["z"] == pytest.approx(z, rel=1e-12) and z > 2
    assert s.text.startswith("Normal forces at 4 pressures, P = 10 down to 0.5")
    assert f"{hi.lb:.3g} ± {hi.stderr[1]:.2g}" in s.text and "weakens as the pressure drops" in s.text
    steps = [b.lb - a.lb for (_, a), (_, b) in zip(falling, falling[1:])]
    assert s.numbers["steps_same_way"] == sum(v < 0 for v in steps)
    # the order the fits come in does not matter: sorted by pressure
    assert pressure_trend(falling[::-1], "normal")[0].text == s.text


def test_no_change_within_errors_and_too_few_pressures(falling):
    # one fit at three pressures: z = 0, within its errors by construction
    f0 = _fit(0.1, 0.3, 3000, 10)
    same = [(p, f0) for p in (8.0, 4.0, 1.0)]
    (s,) = pressure_trend(same, "tangential")
    assert s.numbers["z"] == 0.0 and s.text.startswith("Tangential forces at 3 pressures")
    assert "does not change with the pressure beyond its errors" in s.text
    # a rising tail is said as rising
    rising = [(p, f) for (p, _), (_, f) in zip(falling, falling[::-1])]
    assert "grows as the pressure drops" in pressure_trend(rising)[0].text
    assert pressure_trend(same[:2]) == []
    # uncertified fits and unknown pressures do not count
    import dataclasses
    bad = [(same[0][0], dataclasses.replace(same[0][1], optimum_ok=False))] + same[1:]
    assert pressure_trend(bad) == [] and pressure_trend([(None, f) for _, f in same]) == []


def test_marginal_sentence_points_to_its_comparison():
    f = _fit(-0.3, 0.4, 1500, 3)
    assert "not tested" in conclusions({"fit": f}, "normal")[0].text
    s = conclusions({"fit": f}, "normal", tested=True)[0]
    assert "not tested" not in s.text and "the comparison of the forms on these forces" in s.text


def test_report_says_the_trend_first_and_ties_fits_to_comparisons(falling, tmp_path):
    from maxforce.reporting._conclusions import _tested

    results = {f"P = {p:.3g} normal": {"fit": f, "component": "normal", "pressure": p}
               for p, f in falling}
    x = maxent_marginal(-0.55, 0.53).rvs(400, random_state=np.random.default_rng(0))
    comp = maxforce.compare(x, ["exponential", "maxent"], loo=False, bootstrap=0, gof=0)
    results["P = 10: forms compared"] = comp
    maxforce.report(results, tmp_path / "r")
    said = json.loads((tmp_path / "r" / "results.json").read_text())["conclusions"]
    assert said[0].startswith("Normal forces at 4 pressures")
    by_label = {s.split(":")[0]: s for s in said if s.startswith("P = ") and " normal" in s.split(":")[0]}
    assert "the comparison of the forms on these forces" in by_label["P = 10 normal"]
    assert "not tested" in by_label["P = 0.5 normal"]
    t = _tested([("comparison", comp)])
    assert t("normal", {"fit": maxforce.fit_marginal(x), "component": "normal"})
    assert not t("tangential", {"fit": maxforce.fit_marginal(x), "component": "tangential"})


def _snap(p, target, stage):
    return maxforce.Contacts(fn=np.ones(4), ft=np.zeros(4), pressure=p,
                             meta={"target_pressure": target, "stage": stage, "phase": "decompress"})


def test_pools_keep_the_protocols_order_when_a_first_snapshot_is_left_out():
    from maxforce.grouping import group_snapshots

    # two packings, three stages; packing 0's stage 1 undershot (left out): its pool is still
    # the second, not the last
    snaps = [_snap(10.0, 10.0, 0), _snap(3.0, 3.7, 1), _snap(1.0, 1.0, 2),
             _snap(10.1, 10.0, 0), _snap(3.68, 3.7, 1), _snap(1.01, 1.0, 2)]
    g = group_snapshots(snaps)
    assert [x.target for x in g.groups] == [10.0, 3.7, 1.0]
    assert g.groups[1].members == (4,) and g.groups[1].left_out == (1,)


def test_demo_compares_at_the_highest_and_lowest_pressure():
    from maxforce.workflows import _ends

    rows = [{"pressure": p} for p in (10.0, 6.0, 2.2, 0.5, 3.7)]
    assert [r["pressure"] for r in _ends(rows)] == [10.0, 0.5]
    assert _ends(rows[:1]) == rows[:1]
    nan = [{"pressure": math.nan}, {"pressure": math.nan}]
    assert _ends(nan) == nan[:1]


def test_simulation_table_names_each_stages_pool():
    from maxforce.reporting import _pool_of
    from maxforce.reporting._page import Page

    page = Page("t")
    page.pressure(3.688, "P = 3.69 contacts")
    page.pressure(9.99, "P = 9.99 contacts")
    assert _pool_of(page, 3.684) == "3.69" or _pool_of(page, 3.684).startswith("3.69")
    assert _pool_of(page, 10.0).startswith("9.99")
    assert _pool_of(page, 0.5) == "not pooled"


def test_joint_families_compared_where_the_edge_mixture_can_be_fitted():
    """The demo's and `fit --joint --compare`'s joint comparison: the paper's joint and its
    <log xn> extension always, both scoring edge contacts by their band (one base measure);
    the edge mixture only with >= 3 contacts on the Coulomb edge, else a note with the
    count."""
    from maxforce.workflows import _EDGE_MIN, _compare_joints

    calls = []

    def compare(c, models, threshold=None, loo=True, gof=99):
        calls.append((models, c.fn.size, threshold, loo, gof))
        return "comparison"

    rng = np.random.default_rng(5)
    fn = rng.exponential(1.0, 200)
    ft = 0.3 * fn * rng.uniform(0, 0.9, 200)
    fn[:5] = 0.0                                   # touching contacts: left out (fn > 0)
    results, notes = {}, []
    _compare_joints("P = 1", maxforce.Contacts(fn=fn, ft=ft, mu=0.3), results, compare,
                    notes=notes)
    assert calls[-1] == (("joint-banded", "joint-log"), 195, None, False, 0)
    assert results == {"P = 1: joint families compared": "comparison"}
    assert len(notes) == 1 and "0 of 195 contacts sit on the edge" in notes[0]
    ft[10:10 + _EDGE_MIN] = 0.3 * fn[10:10 + _EDGE_MIN]      # on the edge
    results, notes = {}, []
    _compare_joints(None, maxforce.Contacts(fn=fn, ft=ft, mu=0.3), results, compare,
                    threshold=0.2, notes=notes)
    assert calls[-1][:3] == (("joint-banded", "joint-log", "joint-edge"), 195, 0.2)
    assert list(results) == ["joint families compared"] and notes == []


def test_an_underflowed_p_value_is_not_written_as_zero():
    from maxforce.conclusions import _p

    assert _p(0.0) == "p < 1e-300" and _p(0.0123) == "p = 0.0123" and _p(None) == "p = n/a"
