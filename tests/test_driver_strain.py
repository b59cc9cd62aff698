"""The strain drive (``protocol.drive = "strain"``: fixed displacement steps, relaxed to static
after each, a stage ends where the Love-Weber pressure crosses its target) and the preparation
stage (``protocol.prepare_*``), issue 20 part 3."""
from __future__ import annotations

import numpy as np
import pytest

import maxforce
from maxforce import Scene, scenes
from maxforce.errors import SceneError
from maxforce_sources.driver import _hertz_kernel as _k
from maxforce_sources.driver.hertz import HertzEngine
from maxforce_sources.driver.protocol import iter_stages

STEP = 2e-3
STRAIN = scenes.default(packing={"n": 60}, protocol={"compress": [5.0], "decompress": [2.0, 0.8],
                                                       "drive": "strain", "strain_step": STEP})


@pytest.fixture(scope="module")
def strain_run():
    e = HertzEngine(STRAIN, STRAIN.seed)
    walls = [[]]                  # the top wall at every static check, stage by stage

    def track(eng):
        walls[-1].append(float(eng.walls[1]))

    orig = e._settle

    def settle(max_steps, callback=None):
        return orig(max_steps, track)

    e._settle = settle
    out = []
    for k, rec, snap in iter_stages(STRAIN, engine=e):
        out.append((rec, snap))
        walls.append([])
    return out, walls[:-1]


def test_each_stage_ends_at_the_first_static_state_past_its_target(strain_run):
    out, _ = strain_run
    for rec, snap in out:
        assert rec["static"] and rec["strain_steps"] >= 1
        p, before, tgt = snap.meta["pressure_love_weber"], rec["pressure_before"], rec["target"]
        if rec["phase"] == "compress":
            assert before < tgt <= p
        else:
            assert before > tgt >= p
        # the crossing state is static: its wall pressure agrees with the contacts' stress
        assert p == pytest.approx(rec["pressure_walls"], rel=2e-3)
    assert out[0][0]["prepare_steps"] > 0 and out[1][0]["prepare_steps"] == 0


def test_walls_move_in_fixed_steps_one_way_per_stage(strain_run):
    out, walls = strain_run
    for (rec, _snap), seen in zip(out[1:], walls[1:]):
        w = np.asarray(seen)
        assert np.all(np.diff(w) >= 0)                      # decompression: outward only
        moves = np.diff(w)[np.diff(w) > 0]
        assert moves.size == rec["strain_steps"] and np.allclose(moves, STEP, rtol=1e-9)
        assert rec["servo_v_min"] > 0
    w0 = np.asarray(walls[0])
    assert np.all(np.diff(w0) <= 0)  # loading after the preparation: inward only
    assert out[0][0]["servo_v_min"] < 0


def test_strain_scene_fields_validate_and_round_trip():
    sc = STRAIN.replace(protocol={"prepare_speed": 0.5, "prepare_damping": 0.2, "prepare_until": 0.3})
    back = Scene.from_toml(sc.to_toml())
    assert back == sc and back.protocol.drive == "strain" and back.protocol.prepare_until == 0.3
    assert {"strain:top", "preparation"} <= sc.effects and "servo:top" not in sc.effects
    assert "strain:top" not in scenes.default().effects and "preparation" not in scenes.default().effects
    with pytest.raises(SceneError, match="drive"):
        STRAIN.replace(protocol={"drive": "stress"})
    with pytest.raises(SceneError, match="hertz-mindlin"):
        scenes.rigid(protocol={"drive": "strain"})
    with pytest.raises(SceneError, match="servo only"):
        STRAIN.replace(protocol={"control": "top"})
    with pytest.raises(SceneError, match="prepare_speed"):
        STRAIN.replace(protocol={"prepare_damping": 0.1})
    with pytest.raises(SceneError, match="strain_step"):
        STRAIN.replace(protocol={"strain_step": 0.0})


def test_preparation_uses_its_own_damping_and_speed_then_the_scenes():
    sc = scenes.default(packing={"n": 60}, protocol={"compress": [5.0], "prepare_speed": 0.5,
                                                       "prepare_damping": 0.1, "prepare_until": 0.5})
    e = HertzEngine(sc, 0)
    seen = []
    orig = e.step

    def step(n=1):
        seen.append((e.damp, float(e.wall_v[1])))
        orig(n)

    e.step = step
    prep = e.prepare(5.0)
    assert prep > 0 and e.wall_pressure() >= 0.5 * 5.0
    damp, speed = zip(*seen)
    assert set(damp) == {1 / (1 + 0.1 * e.dt)} and set(speed) == {-0.5}
    assert e.damp == 1 / (1 + sc.physics.damping * e.dt) == e._prm[_k.DAMP] and e.wall_v[1] == 0
    # through the protocol: the first stage's steps include the preparation's, and it ends static
    run = maxforce.simulate(sc)
    assert run.stages["prepare_steps"][0] > 0 and run.stages["static"].all()
    assert run.stages["steps"][0] > run.stages["prepare_steps"][0]


def test_deck_and_drive_like_deck_prepare_at_their_own_speed_and_damping(tmp_path, monkeypatch):
    sc = scenes.default(packing={"n": 60}, physics={"kt": 1.2 * 2e5, "slip_reset": 1.0},
                        protocol={"compress": [50.0], "decompress": [], "prepare_speed": 1.0,
                                  "prepare_damping": 0.1}, measure=["forces", "stress", "walls"])
    text = sc.to_liggghts(tmp_path, heights=[9.0, 8.9], steps=100, segments=1).read_text()
    runs = text[text.index("unfix damp"):]
    prep, rest = runs.split("fix damp all viscous 1\n", 1)
    assert "fix damp all viscous 0.1\n" in prep and prep.count("move/mesh") == 1 and rest.count("move/mesh") == 1
    from maxforce_sources.driver.packing import initial_packing
    h0 = initial_packing(sc, sc.seed)[2][1]
    nmove = int(prep.split("run ")[1].split()[0])
    assert nmove == int(np.ceil((h0 - 9.0) / 1.0 / sc.time_step()))          # at the preparation's speed
    # the driver through the same deck protocol: the preparation's damping on the first move only
    from maxforce_sources.driver import hertz, liggghts_deck
    seen = []
    orig = hertz.HertzEngine._set_damping

    def record(self, d):
        seen.append(d)
        orig(self, d)

    monkeypatch.setattr(hertz.HertzEngine, "_set_damping", record)
    snaps = liggghts_deck.drive_like_deck(sc, [h0 - 0.2, h0 - 0.3], steps=100)
    assert len(snaps) == 2 and seen[1:] == [0.1, 1.0, 1.0]


def test_paper_protocol_scene_selects_the_drive():
    from maxforce.paper.protocol import protocol_scene
    assert protocol_scene(n=200).protocol.drive == "servo"
    sc = protocol_scene(n=200, drive="strain")
    assert sc.protocol.drive == "strain" and "strain:top" in sc.effects
    assert sc.stage_pressures() == protocol_scene(n=200).stage_pressures()
    with pytest.raises(SceneError, match="protocol.drive"):
        protocol_scene(n=200, drive="stress")


def test_a_resumed_strain_run_is_the_uninterrupted_one(tmp_path, strain_run):
    ck = tmp_path / "s.ckpt"
    for k, _rec, _snap in iter_stages(STRAIN, checkpoint=ck):
        if k == 1:
            break
    run = maxforce.simulate(STRAIN, checkpoint=ck)
    out, _ = strain_run
    for f in ("pressure_walls", "steps", "strain_steps", "pressure_before", "slips"):
        assert np.array_equal(run.stages[f], [rec[f] for rec, _s in out]), f
    assert all(np.array_equal(a.fn, s.fn) for a, (_r, s) in zip(run.snapshots, out))
