"""benchmarks/paper_scan.py in seconds: the scale fit recovers a known s from synthetic fits,
rejects targets that no scale matches, and the script's saved output (docs/figures/paper_scan.json)
holds its schema and reproduces its own scale fits."""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ps():
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location("paper_scan", ROOT / "benchmarks" / "paper_scan.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))


PAIRS = [(83.5, "normal"), (83.5, "tangential"), (20.0, "normal"), (20.0, "tangential"),
         (0.27, "normal"), (0.27, "tangential")]


def _truth(pstar, P, comp):
    """A smooth synthetic (la, lb) against log p*: different per pair, monotone."""
    u = np.log10(pstar)
    a = 0.4 if comp == "normal" else 0.15
    return np.stack([a * (u + 5.0) - 0.3 * np.log10(P), 0.6 - 0.08 * (u + 5.0) + 0.01 * np.log10(P)], axis=-1)


def _synthetic(s_true, se=0.02, shift=0.0, seed=0):
    rng = np.random.default_rng(seed)
    s_points = 1.0 / np.geomspace(2e4, 2e6, 9)
    cov = np.array([[se ** 2, -0.5 * se ** 2], [-0.5 * se ** 2, se ** 2]])
    ours, targets = {}, {}
    for P, comp in PAIRS:
        m = _truth(s_points * P, P, comp)
        ours[(P, comp)] = (m, np.broadcast_to(cov, (len(s_points), 2, 2)).copy())
        # the target carries its own noise, and says so (its variance), as the paper's
        # rounding does
        v = _truth(np.array(s_true * P), P, comp) + rng.normal(0.0, se, 2)
        if (P, comp) == (20.0, "normal"):
            v = v + shift
        targets[(P, comp)] = (v, np.full(2, se ** 2))
    return s_points, ours, targets


@pytest.mark.parametrize("model", ["interp", "linear"])
def test_scale_fit_recovers_a_known_scale(ps, model):
    # ours: both models are exact for a function linear in log s;
    # targets carry one draw of our own noise: s inside the interval, chi2 ~ its dof
    hits = 0
    for seed in range(10):
        s_points, ours, targets = _synthetic(3.0e-6, seed=seed)
        r = ps.scale_fit(s_points, ours, targets, model=model)
        assert r["dof"] == 11 and r["n_pairs"] == 6
        assert r["interval"][0] <= r["s"] <= r["interval"][1]
        assert abs(math.log10(r["s"] / 3.0e-6)) < 0.1
        hits += r["interval"][0] <= 3.0e-6 <= r["interval"][1]
        assert r["p_value"] > 1e-4
    assert hits >= 5  # 68% coverage, 10 draws: >= 5 fails with probability ~0.03


def test_scale_fit_says_when_no_scale_matches(ps):
    # one pair moved by 15 of our s.e. (10.6 of the combined): no single s fits all six
    s_points, ours, targets = _synthetic(3.0e-6, shift=np.array([0.3, 0.0]))
    for model in ("interp", "linear"):
        r = ps.scale_fit(s_points, ours, targets, model=model)
        assert r["p_value"] < 1e-6
        assert max(r["pairs"], key=r["pairs"].get) == "20 normal"


def test_scale_fit_drops_missing_points_and_needs_two(ps):
    s_points, ours, targets = _synthetic(3.0e-6)
    m, c = ours[(0.27, "tangential")]
    m[:] = np.nan
    r = ps.scale_fit(s_points, ours, targets)
    assert r["n_pairs"] == 5 and r["dof"] == 9
    for k in ours:
        ours[k][0][:] = np.nan
    with pytest.raises(ValueError):
        ps.scale_fit(s_points, ours, targets)


def test_paper_targets_unit_mean_is_the_renormalization(ps):
    from maxforce.histfit import unit_mean_multipliers
    from maxforce.paper.numbers import SIMULATION_TABLE

    pr, um = ps.paper_targets("printed"), ps.paper_targets("unit_mean")
    for P, comps in SIMULATION_TABLE.items():
        for comp, (la, lb) in comps.items():
            assert np.allclose(pr[(P, comp)][0], [la, lb])
            la1, lb1, _ = unit_mean_multipliers(la, lb)
            assert np.allclose(um[(P, comp)][0], [la1, lb1])
            assert np.all(um[(P, comp)][1] > 0)


def test_saved_output_holds_its_schema(ps, tmp_path):
    path = ROOT / "docs" / "figures" / "paper_scan.json"
    if not path.is_file():
        pytest.skip("docs/figures/paper_scan.json not produced (run benchmarks/paper_scan.py)")
    d = json.loads(path.read_text())
    for k in ("machine", "date", "n", "legs", "scan", "sizes", "scale"):
        assert k in d
    for c in d["scan"]:
        assert {"kn", "kt_ratio", "wall_time", "fits"} <= set(c)
        for P, row in c["fits"].items():
            assert float(P) in (83.5, 20.0, 0.27)
            assert {"p_over_kn", "overlap", "phi", "coordination"} <= set(row["meta"])
            # P/kn' of the snapshot is the stage's pressure over kn' (d = 1)
            assert row["meta"]["p_over_kn"] == pytest.approx(row["pressure"] / c["kn"], rel=0.06)
            for comp in ("normal", "tangential"):
                for meth in ("mle", "histogram"):
                    r = row[comp][meth]
                    if r is not None:
                        assert len(r["unit_mean"]["value"]) == 2 and np.shape(r["unit_mean"]["cov"]) == (2, 2)
    for c in d["sizes"]:
        assert {"n", "mu", "legs", "wall_time", "pileup", "cv", "ns_per_disk"} <= set(c)
    # the saved scale fits are what scale_fit makes of the saved scan
    again = ps.scale_fits(d["scan"])
    assert len(again) == len(d["scale"])
    for a, b in zip(again, d["scale"]):
        assert (a["method"], a["against"], a["kt_ratio"], a["model"]) == (b["method"], b["against"], b["kt_ratio"],
                                                                          b["model"])
        if "s" in b:
            assert a["s"] == pytest.approx(b["s"], rel=1e-9) and a["p_value"] == pytest.approx(b["p_value"], rel=1e-9)
    assert ps.markdown(d).count("\n") > len(d["scan"])
