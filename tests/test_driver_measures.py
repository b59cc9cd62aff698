"""Every driver snapshot records its dimensionless state in ``Contacts.meta`` (issue 20, part 2):
``p_over_kn`` (P / (kn' sqrt(d))), the mean overlap ``overlap`` (delta/d), ``phi`` and
``coordination``, checked here against calculations from the disks' positions and radii alone."""
from __future__ import annotations

import math

import numpy as np
import pytest

from maxforce import scenes
from maxforce_sources.driver.hertz import HertzEngine
from maxforce_sources.driver.measures import MEASURES, state_measures
from maxforce_sources.driver.protocol import iter_stages

TINY = scenes.default(packing={"n": 60}, protocol={"compress": [5.0], "decompress": [2.0]})


def _from_positions(e):
    """Coordination, mean delta/(r_i + r_j), phi and the Love-Weber pressure of the Hertz
    forces, from positions, radii and walls only (all pairs, no neighbour list; static, so the
    damping terms are left out: they are below the tolerance used)."""
    x, r, walls = e.x, e.r, e.walls
    kn = e.scene.physics.kn
    iu, ju = np.triu_indices(r.size, 1)
    dist = np.linalg.norm(x[iu] - x[ju], axis=1)
    ov = r[iu] + r[ju] - dist
    c = ov > 0
    reff = r[iu] * r[ju] / (r[iu] + r[ju])
    fn = kn * np.sqrt(ov[c] * reff[c]) * ov[c]
    area = (walls[1] - walls[0]) * (walls[3] - walls[2])
    trace = np.sum(fn * dist[c])                      # |branch| fn: tangential forces add no trace
    for k, (ax, sg) in enumerate(((1, 1.0), (1, -1.0), (0, 1.0), (0, -1.0))):
        ow = r - sg * (x[:, ax] - walls[k])
        cw = ow > 0
        trace += np.sum(kn * np.sqrt(ow[cw] * r[cw]) * ow[cw] * (r[cw] - 0.5 * ow[cw]))
    return {"coordination": 2 * c.sum() / r.size, "overlap": float(np.mean(ov[c] / (r[iu] + r[ju])[c])),
            "phi": float(np.sum(np.pi * r ** 2) / area), "pressure": trace / (2 * area)}


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_snapshot_meta_matches_positions_and_radii(scale):
    sc = TINY if scale == 1.0 else TINY.replace(packing={"diameters": [scale, 1.4 * scale]})
    e = HertzEngine(sc, sc.seed)
    seen = 0
    for _k, rec, snap in iter_stages(sc, engine=e):
        m, ref = snap.meta, _from_positions(e)
        assert set(MEASURES) <= set(m)
        assert rec["static"]
        assert m["coordination"] == pytest.approx(ref["coordination"], abs=1e-12)
        assert m["overlap"] == pytest.approx(ref["overlap"], rel=1e-9)
        assert m["phi"] == pytest.approx(ref["phi"], rel=1e-12)
        # the Love-Weber pressure: the contact-stress read-out, the Hertz forces, the walls
        assert m["pressure_love_weber"] == pytest.approx(ref["pressure"], rel=1e-3)
        assert m["pressure_love_weber"] == pytest.approx(m["pressure_stress"], rel=1e-12)
        assert m["pressure_love_weber"] == pytest.approx(m["pressure_walls"], rel=2e-3)
        assert m["p_over_kn"] == pytest.approx(ref["pressure"] / (sc.physics.kn * math.sqrt(scale)), rel=1e-3)
        # a contact at the mean overlap carries about P d: delta/d ~ (p* d / (2 sqrt(R)))^(2/3)
        assert 0.2 < m["overlap"] / (m["p_over_kn"] / (2 * math.sqrt(0.3))) ** (2 / 3) < 5
        assert 2.0 < m["coordination"] < 5.0 and 0.7 < m["phi"] < 0.9
        seen += 1
    assert seen == 2


def test_meta_survives_save_and_load(tmp_path):
    e = HertzEngine(TINY, 0)
    snap = next(s for _k, _r, s in iter_stages(TINY.replace(protocol={"decompress": []}), engine=e))
    snap.save(tmp_path / "c.npz")
    from maxforce import Contacts
    back = Contacts.read(tmp_path / "c.npz")
    assert all(back.meta[k] == snap.meta[k] for k in MEASURES)


def test_state_measures_on_a_hand_made_table():
    # two disks of radius 1 at distance 1.9 (delta 0.1) pressing on each other, one wall contact
    table = {"wall": np.array([False, True]), "branch": np.array([[1.9, 0.0], [0.0, -0.95]]),
             "force": np.array([[3.0, 0.5], [0.2, -2.0]]), "delta": np.array([0.1, 0.1])}
    m = state_measures(table, n=4, area=10.0, phi=0.5, kn=100.0, d=4.0)
    p = (1.9 * 3.0 + 0.95 * 2.0) / 20.0
    assert m["pressure_love_weber"] == pytest.approx(p)
    assert m["p_over_kn"] == pytest.approx(p / 200.0)
    assert m["overlap"] == pytest.approx(0.1 / 2.0) and m["coordination"] == 0.5 and m["phi"] == 0.5
    rigid = state_measures(table, n=4, area=10.0, phi=0.5, kn=None, d=1.0)
    assert rigid["p_over_kn"] is None and rigid["overlap"] is None and rigid["coordination"] == 0.5
