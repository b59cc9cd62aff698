"""The paper's slip-count legs from a *loaded* maximum (maxforce.paper.slip_leg_scene), wired
into the N_s claim of maxforce.paper.evaluate / reproduce (tiny N in the default suite)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from maxforce import paper as pp
from maxforce.ensemble import simulate_ensemble
from maxforce.errors import NotStaticWarning
from maxforce.paper.claims import ClaimError
from maxforce.paper.numbers import P_MAX, SLIP_LEG_P_MIN, SLIP_LEG_STEPS
from maxforce.paper.registry import MIN_STEPS_BELOW_PMAX


def test_slip_leg_scene_is_loaded_to_p_max_with_enough_stages():
    sc = pp.slip_leg_scene(n=100)
    pr = sc.protocol
    # the maximum is the loaded state: the last compression stage, and nothing above it
    assert pr.compress == (P_MAX,) and max(sc.stage_pressures()) == P_MAX
    dec = pr.decompression_pressures
    assert len(dec) == SLIP_LEG_STEPS >= MIN_STEPS_BELOW_PMAX
    assert math.isclose(dec[-1], SLIP_LEG_P_MIN) and all(b < a for a, b in zip((P_MAX, *dec), dec))
    # geometric steps: a constant ratio
    r = np.array(dec[1:]) / np.array(dec[:-1])
    assert np.allclose(r, (SLIP_LEG_P_MIN / P_MAX) ** (1 / SLIP_LEG_STEPS))
    assert "slips" in sc.measure and pr.slip_log == 0 and pr.snapshot_at == (P_MAX,)
    assert pp.slip_leg_scene(n=100, drive="strain").protocol.drive == "strain"
    assert pp.slip_leg_scene(n=100, loading=(20.0,)).protocol.compress == (20.0, P_MAX)


@pytest.mark.parametrize("kw", [{"steps": MIN_STEPS_BELOW_PMAX - 1}, {"steps": 8.5}, {"p_min": 40.0},
                                {"p_min": 0.0}, {"loading": (40.0,)}])
def test_slip_leg_scene_refuses_too_coarse_or_inverted_legs(kw):
    with pytest.raises(ClaimError):
        pp.slip_leg_scene(n=100, **kw)


@pytest.fixture(scope="module")
def tiny():
    main = pp.protocol_scene(n=40, loading=(), unloading=(20.0, 1.0))
    leg = pp.slip_leg_scene(n=40, steps=8, p_min=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        runs = simulate_ensemble(main, 2)
        legs = simulate_ensemble(leg, 2)
    return runs, legs


def test_n_s_counted_from_the_loaded_maximum(tiny):
    runs, legs = tiny
    rep = pp.evaluate(runs, slip_legs=legs, lc_test=0)
    sl = rep.slips
    # N_s starts at the legs' loaded maximum (measured within the servo's tolerance of 35.4),
    # is zero there, and has one point per stage below it
    assert sl.pressure.size == 9 and math.isclose(sl.pressure[0], P_MAX, rel_tol=0.02)
    assert sl.mean[0] == 0 and np.all(np.diff(sl.mean) >= 0) and sl.mean[-1] > 0
    # the same numbers as the legs' own slip curves, averaged
    c = legs.slip_curve()
    assert np.allclose(sl.mean, c.n_s) and np.allclose(sl.pressure, c.pressure)
    assert "loaded maximum P = 35.4" in rep.slip_protocol and "separate legs" in str(rep)
    v = next(v for v in rep.verdicts() if v.key == "slips")
    assert "8 stages below P_max" in v.measured
    # without the legs: the unloading path of the main protocol, counted from p_max (re-zeroed)
    rep2 = pp.evaluate(runs, lc_test=0, p_max=20.0)
    assert "unloading path" in rep2.slip_protocol and rep2.slips.pressure.size == 2
    assert rep2.to_dict()["slip_protocol"] == rep2.slip_protocol


def test_reproduce_runs_the_slip_legs_as_further_packings(tiny, monkeypatch):
    runs, legs = tiny
    import maxforce.paper.protocol as mod
    seen = []

    def fake(scene, n, executor=None, **kw):
        seen.append((scene, n, kw.get("checkpoint_dir")))
        return legs if scene.protocol.decompress_steps else runs

    monkeypatch.setattr(mod, "simulate_ensemble", fake)
    main = pp.protocol_scene(n=40, loading=(), unloading=(20.0, 1.0))
    rep = pp.reproduce(main, 2, slip_scene=True, slip_legs=3, lc_test=0, checkpoint_dir="ck")
    (s0, n0, c0), (s1, n1, c1) = seen
    assert s0 == main and n0 == 2 and str(c0) == "ck"
    assert s1 == pp.slip_leg_scene(n=40, seed=main.seed + 1) and n1 == 3 and str(c1).endswith("slip_legs")
    assert s1.seed != main.seed          # other packings than the main protocol's
    assert math.isclose(rep.slips.pressure[0], P_MAX, rel_tol=0.02)
