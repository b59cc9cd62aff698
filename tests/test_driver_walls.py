"""Walls made of particles (``box.walls = "particles"``, issue 20 part 3): rows of rigid grains
moved with their wall, whose contacts with the bulk are Hertz-Mindlin wall contacts.

Independent checks: a static packing between grain walls balances (each wall's readout is the
sum of its grains' contact forces recomputed from the geometry; opposite walls carry equal
loads; the disks' net forces are the table's contact forces summed), the Love-Weber pressure
equals the wall pressure up to the residual force moments (the identity of its convention),
the grains move rigidly with their wall, the bulk statistics leave their contacts out, and a
flat-wall scene is bit-identical to the driver before this change (a stored reference).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

import maxforce
from maxforce import Scene, scenes
from maxforce.errors import SceneError
from maxforce.paper.protocol import protocol_scene
from maxforce_sources.driver.hertz import HertzEngine, wall_rows
from maxforce_sources.driver.measures import love_weber_pressure

MEASURE = ["forces", "stress", "walls", "slips"]
SCENE = scenes.default(packing={"n": 60}, physics={"mu": 0.3}, box={"walls": "particles"},
                       protocol={"compress": [5.0]}, measure=MEASURE)
REF = Path(__file__).parent / "reference"
_INWARD = {0: (1, 1.0), 1: (1, -1.0), 2: (0, 1.0), 3: (0, -1.0)}   # wall -> (axis, sign of its inward normal)


@pytest.fixture(scope="module")
def static():
    e = HertzEngine(SCENE, SCENE.seed)
    g0, w0 = e.wall_grains()[0].copy(), e.walls.copy()
    rec = e.relax(5.0)
    return e, rec, e.compute_forces(readout=True), g0, w0


def _on_disk(table):
    """The force each contact row exerts on its disk ``i`` (the table's ``force`` is i's on j)."""
    return -np.asarray(table["force"])


def test_static_packing_between_grain_walls(static):
    e, rec, t, _, _ = static
    assert rec["static"] and rec["residual"] < SCENE.accuracy.force_tol
    wall = t["wall"]
    assert wall.sum() > 10 and np.all(t["wall_grain"][wall] >= 0) and np.all(t["wall_grain"][~wall] == -1)
    # no flat-wall candidates at all
    assert np.all(e.wg >= 0)
    # each wall contact recomputed from the grain's position: overlap and the Hertz normal force
    pos, gr, gk = e.wall_grains()
    i, g = t["i"][wall], t["wall_grain"][wall]
    assert np.array_equal(gk[g], t["j"][wall])
    d = e.x[i] - pos[g]
    dist = np.linalg.norm(d, axis=1)
    delta = e.r[i] + gr[g] - dist
    np.testing.assert_allclose(t["delta"][wall], delta, rtol=0, atol=1e-12)
    reff = e.r[i] * gr[g] / (e.r[i] + gr[g])
    hertz = SCENE.physics.kn * np.sqrt(reff * delta) * delta      # at rest: no damping term
    np.testing.assert_allclose(t["fn"][wall], hertz, rtol=1e-3, atol=1e-6 * hertz.max())
    # the normal is the grain-disk line and the friction is capped
    n = d / dist[:, None]
    f = _on_disk(t)[wall]
    np.testing.assert_allclose(np.einsum("ij,ij->i", f, n), t["fn"][wall], rtol=1e-12, atol=1e-12 * hertz.max())
    assert np.all(t["ft"][wall] <= SCENE.physics.wall_mu_ * t["fn"][wall] * (1 + 1e-12))
    # each wall's readout is its grains' forces along its inward normal
    for k, (ax, sg) in _INWARD.items():
        mine = t["j"][wall] == k
        np.testing.assert_allclose(sg * f[mine, ax].sum(), t["wall_force"][k], rtol=1e-12)
    # at force balance (no gravity) the walls' forces on the packing sum to zero, as vectors:
    # rough side walls carry part of the vertical load (tilted grain contacts), so the top and
    # bottom loads differ, but the total does not
    total = f.sum(axis=0)
    assert np.all(np.abs(total) < 1e-3 * t["wall_force"][1])
    assert not np.isclose(t["wall_force"][0], t["wall_force"][1], rtol=1e-3)
    # the disks' net forces are the table's contact forces summed (pairs act on i and j)
    net = np.zeros((e.n, 2))
    on_i = _on_disk(t)
    np.add.at(net, t["i"], on_i)
    np.add.at(net, t["j"][~wall], -on_i[~wall])
    np.testing.assert_allclose(net, t["net_force"], rtol=0, atol=1e-9 * hertz.max())


def test_love_weber_pressure_is_the_wall_pressure(static):
    """The convention: the Love-Weber stress of the bulk disks, a wall-grain contact entering
    with the branch from the disk's centre to the contact point (the grain's half of the
    centre-to-centre branch is the wall's own stress, left out). Then at exact force balance it
    is the boundary stress of the wall contacts; in general they differ by the disks' residual
    force moments, an identity checked to rounding."""
    e, rec, t, _, _ = static
    area = e.area()
    p_lw = love_weber_pressure(t["branch"], t["force"], area)
    wall = t["wall"]
    centre = np.array([0.5 * (e.walls[2] + e.walls[3]), 0.5 * (e.walls[0] + e.walls[1])])
    f = _on_disk(t)[wall]
    p_boundary = -0.5 * np.sum((t["point"][wall] - centre) * f) / area
    residual_moment = 0.5 * np.sum((e.x - centre) * t["net_force"]) / area
    assert p_lw == pytest.approx(p_boundary + residual_moment, rel=1e-10)
    # at the static state: the wall pressure the servo held, within a stated 0.2 %
    assert p_lw == pytest.approx(e.wall_pressure(), rel=2e-3)
    assert p_lw == pytest.approx(5.0, rel=2 * SCENE.accuracy.pressure_tol)
    # the centre-to-centre branch would count the grains' own stress: measurably more
    gpos = e.wall_grains()[0][t["wall_grain"][wall]]
    b_full = np.concatenate((t["branch"][~wall], gpos - e.x[t["i"][wall]]))
    f_all = np.concatenate((t["force"][~wall], t["force"][wall]))
    assert love_weber_pressure(b_full, f_all, area) > 1.01 * p_lw
    # a coarse independent reading: the mean normal stress from the walls' loads
    fb, ftop, fl, fr = t["wall_force"]
    w, h = e.walls[3] - e.walls[2], e.walls[1] - e.walls[0]
    assert 0.25 * ((fb + ftop) / w + (fl + fr) / h) == pytest.approx(p_lw, rel=0.05)


def test_wall_grains_move_rigidly_with_the_wall(static):
    e, _, _, g0, w0 = static
    pos, _, gk = e.wall_grains()
    shift = pos - g0
    top = gk == 1
    assert e.walls[1] < w0[1] - 1.0                       # the servo moved the top wall down
    np.testing.assert_allclose(shift[top, 1], e.walls[1] - w0[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(shift[top, 0], 0.0, rtol=0, atol=0)
    assert np.all(shift[~top] == 0.0)                     # the fixed walls' grains did not move
    rel0, rel = g0[top] - g0[top][0], pos[top] - pos[top][0]
    np.testing.assert_allclose(rel, rel0, rtol=0, atol=1e-12)
    # no disk leaked through a row: every centre inside the box
    assert np.all((e.x > e.walls[[2, 0]]) & (e.x < e.walls[[3, 1]]))


def test_strain_drive_moves_both_walls_rows():
    sc = SCENE.replace(box={"moving": ["top", "right"]}, protocol={"drive": "strain"})
    e = HertzEngine(sc, 1)
    g0, w0 = e.wall_grains()[0].copy(), e.walls.copy()
    e.set_time_step(sc.time_step(5.0))
    e._move_walls(-0.37)
    pos, _, gk = e.wall_grains()
    d = pos - g0
    for k, ax in ((1, 1), (3, 0)):
        np.testing.assert_allclose(d[gk == k, ax], -0.37, rtol=0, atol=1e-12)
        assert np.all(d[gk == k, 1 - ax] == 0.0)
        assert e.walls[k] - w0[k] == pytest.approx(-0.37, abs=1e-12)
    assert np.all(d[gk < 1] == 0.0) and np.all(d[gk == 2] == 0.0)


def test_bulk_statistics_leave_wall_grain_contacts_out(static):
    run = maxforce.simulate(SCENE)
    snap = run.snapshots[0]
    grain = snap.extra["wall_grain"]
    assert np.array_equal(grain >= 0, snap.wall) and snap.wall.any()
    keep = snap.statistics_mask()
    assert not np.any(keep & (grain >= 0))
    # the pairs kept are the touching pairs of the final positions (the fixture's engine ran
    # the same stage from the same seed), recomputed independently
    e = static[0]
    assert snap.fn.size == static[2]["fn"].size
    pairs = cKDTree(e.x).query_pairs(2 * e.r.max(), output_type="ndarray")
    dist = np.linalg.norm(e.x[pairs[:, 0]] - e.x[pairs[:, 1]], axis=1)
    touching = int(np.sum(e.r[pairs[:, 0]] + e.r[pairs[:, 1]] - dist > 0))
    assert int(keep.sum()) == touching
    assert snap.meta["coordination"] == pytest.approx(2 * touching / SCENE.packing.n, rel=1e-12)
    assert run.stages["wall_slips"][0] >= 0 and run.stages["static"].all()


def _ref_module():
    spec = importlib.util.spec_from_file_location("make_walls_flat_ref", REF / "make_walls_flat_ref.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _check_flat(name):
    mod = _ref_module()
    sc = mod.reference_scenes()[name]
    assert sc.box.walls == "flat" and "particle_walls" not in sc.effects
    got = mod.arrays(name, maxforce.simulate(sc))
    ref = np.load(REF / "walls_flat_regression.npz")
    keys = sorted(k for k in ref.files if k.startswith(name + "_"))
    assert keys == sorted(got)
    for k in keys:
        assert np.array_equal(ref[k], got[k]), k


def test_flat_walls_bit_identical_to_before_servo():
    _check_flat("servo")


@pytest.mark.slow
def test_flat_walls_bit_identical_to_before_strain():
    _check_flat("strain")


def test_flat_engine_computes_no_grains():
    sc = SCENE.replace(box={"walls": "flat"})
    assert "particle_walls" not in sc.effects and "particle_walls" in SCENE.effects
    e = HertzEngine(sc, 0)
    assert e.gu.size == 0 and np.all(e.wg == -1) and e.wi.size == e.wg.size
    assert "wall_grain" not in e.compute_forces(readout=True)


def test_rows_cover_the_box_without_gaps():
    sc = SCENE.replace(box={"wall_diameter": 0.8, "wall_spacing": 0.9})
    wk, u, r = wall_rows(sc, (10.0, 17.0))
    assert np.all(r == 0.4)
    for k, length in enumerate((10.0, 10.0, 17.0, 17.0)):
        uk = u[wk == k]
        assert uk[0] <= -0.8 + 1e-12 and uk[-1] >= 2 * length
        np.testing.assert_allclose(np.diff(uk), 0.9, rtol=1e-12)


def test_state_round_trip_carries_wall_grain_contacts(static):
    e, _, _, _, _ = static
    st = e.state()
    assert "wg" in st
    a = HertzEngine(SCENE, SCENE.seed)
    a.set_state(st)
    b = HertzEngine(SCENE, SCENE.seed)
    b.set_state(st)
    assert np.array_equal(a.whist, e.whist) and np.array_equal(a.wg, e.wg)
    a.wall_v[1] = b.wall_v[1] = -0.05
    a.step(400)
    b.step(400)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.whist, b.whist)
    assert np.any(a.whist != 0)


def test_toml_round_trip():
    sc = SCENE.replace(box={"wall_diameter": 1.2, "wall_spacing": 1.1})
    text = sc.to_toml()
    assert 'walls = "particles"' in text and "wall_diameter = 1.2" in text
    back = Scene.from_toml(text)
    assert back == sc and back.box.wall_grain(back.packing) == (1.2, 1.1)
    assert Scene.from_dict(sc.to_dict()) == sc
    flat = Scene()
    assert flat.box.walls == "flat" and Scene.from_toml(flat.to_toml()) == flat
    assert "wall_diameter" not in flat.to_toml()
    assert SCENE.box.wall_grain(SCENE.packing) == (1.0, 1.0)     # defaults: the small diameter, touching


@pytest.mark.parametrize("box, field", [
    ({"walls": "rough"}, "box.walls"),
    ({"walls": "particle"}, "box.walls"),
    ({"walls": 1}, "box.walls"),
    ({"walls": "flat", "wall_diameter": 1.0}, "box.wall_diameter"),
    ({"wall_spacing": 1.0}, "box.wall_spacing"),
    ({"walls": "particles", "wall_diameter": 0.0}, "box.wall_diameter"),
    ({"walls": "particles", "wall_diameter": -1.0}, "box.wall_diameter"),
    ({"walls": "particles", "wall_diameter": "big"}, "box.wall_diameter"),
    ({"walls": "particles", "wall_spacing": float("nan")}, "box.wall_spacing"),
    ({"walls": "particles", "wall_spacing": 1.6}, "box.wall_spacing"),     # gap 0.6 > d_min/2
    ({"walls": "particles", "wall_spacing": 0.2}, "box.wall_spacing"),     # < d_w/4
])
def test_bad_values_rejected(box, field):
    with pytest.raises(SceneError) as ei:
        Scene(box=box)
    assert ei.value.field == field
    assert field.split(".")[1] in str(ei.value)


def test_did_you_mean_and_rigid_refused():
    with pytest.raises(SceneError, match="did you mean 'particles'"):
        Scene(box={"walls": "particle"})
    with pytest.raises(SceneError, match="hertz-mindlin") as ei:
        scenes.rigid(box={"walls": "particles"})
    assert ei.value.field == "box.walls"


def test_protocol_scene_walls_choice():
    assert protocol_scene(n=100).box.walls == "flat"
    sc = protocol_scene(n=100, walls="particles", drive="strain")
    assert sc.box.walls == "particles" and "particle_walls" in sc.effects and sc.protocol.drive == "strain"
    with pytest.raises(SceneError):
        protocol_scene(n=100, walls="bumpy")


def test_liggghts_deck_refuses_particle_walls(tmp_path):
    with pytest.raises(SceneError, match="walls made of particles") as ei:
        SCENE.to_liggghts(tmp_path)
    assert ei.value.field == "box.walls"
    assert not any(tmp_path.iterdir())


def test_checkpoint_resume_between_grain_walls(tmp_path):
    """Interrupted after its first stage and resumed from the checkpoint (the wall contacts'
    grains, histories and slide states carried), the run is the uninterrupted one bit for bit."""
    from maxforce_sources.driver.protocol import iter_stages
    sc = SCENE.replace(protocol={"decompress": [2.0]})
    whole = maxforce.simulate(sc)
    ck = tmp_path / "walls.ckpt"
    for k, rec, snap in iter_stages(sc, checkpoint=ck):
        break                                  # interrupted after stage 0 (its checkpoint written)
    resumed = maxforce.simulate(sc, checkpoint=ck)
    for f in ("pressure_walls", "steps", "slips", "wall_slips", "height"):
        assert np.array_equal(resumed.stages[f], whole.stages[f]), f
    a, b = resumed.snapshots[-1], whole.snapshots[-1]
    assert np.array_equal(a.fn, b.fn) and np.array_equal(a.extra["wall_grain"], b.extra["wall_grain"])
