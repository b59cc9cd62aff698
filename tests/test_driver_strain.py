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


# ---------------------------------------------------------------------- the strain protocol in LIGGGHTS
# the LIGGGHTS-equivalent physics of tests/test_driver_liggghts.py, one time step for the run
LIG_STRAIN = scenes.default(
    packing={"n": 100}, physics={"kt": 1.2 * 2e5, "slip_reset": 1.0, "wall_mu": 0.0, "damping_model": "restitution",
                                 "restitution": 0.5, "coulomb": "spring", "inertia": "sphere",
                                 "rotational_damping": False},
    protocol={"compress": [50.0], "decompress": [20.0], "drive": "strain", "strain_step": 2e-3,
              "servo_crossings": 30.0},
    measure=["forces", "stress", "walls"], accuracy={"dt_rule": "run"})


def test_deck_writes_the_strain_protocol_displacement_by_displacement(tmp_path):
    from maxforce_sources.driver.liggghts_deck import _displacements
    moves = _displacements(10.0, 9.9905, 2e-3)
    assert len(moves) == 5 and moves[-1][1] == 9.9905 and np.allclose(np.diff(moves, axis=1)[:-1], -2e-3)
    text = LIG_STRAIN.to_liggghts(tmp_path, heights=[12.0, 11.99, 11.995], steps=50, strain_step=2e-3).read_text()
    # one move to the first height (the preparation), then 5 + 3 displacements, each relaxed 50 steps
    assert text.count("move/mesh") == 1 + 5 + 3 and text.count("run 50\n") == 1 + 5 + 3
    assert all(f"pair_{k}.txt" in text for k in range(3))


@pytest.mark.slow
@pytest.mark.liggghts
def test_strain_protocol_in_liggghts_beside_the_driver(liggghts_bin, tmp_path):
    # the driver's strain run replayed in LIGGGHTS: the same loose start, one move to the height the
    # driver's preparation reached, then the driver's displacements of strain_step, each relaxed
    # `relax` steps; the contacts at each stage's crossing height compared with the driver's
    import math
    import subprocess
    from scipy.stats import ks_2samp
    relax, mu = 4000, LIG_STRAIN.physics.mu
    out = []
    for seed in (0, 1):
        sc = LIG_STRAIN.with_seed(seed)
        run = maxforce.simulate(sc)
        assert run.stages["static"].all() and np.all(run.stages["strain_steps"] >= 1)
        hs = [float(run.stages["prepare_height"][0]), *map(float, run.stages["height"])]
        d = tmp_path / f"s{seed}"
        p = sc.to_liggghts(d, heights=hs, steps=relax, strain_step=sc.protocol.strain_step, speed=1.0)
        subprocess.run([liggghts_bin, "-in", p.name], cwd=d, check=True, capture_output=True, timeout=900)
        lig = [maxforce.load("liggghts", d / f"pair_{k}.txt", input_script=p)[-1] for k in range(1, len(hs))]
        parts = [[(c.fn[c.fn > 0], c.ft[c.fn > 0]) for c in (s.select(walls=False) for s in snaps)]
                 for snaps in (run.snapshots, lig)]
        out.append(parts)
    for k in range(len(LIG_STRAIN.stages())):
        xs = [[fn / fn.mean() for fn, _ in (o[c][k] for o in out)] for c in (0, 1)]     # [driver, lig][seed]
        scatter = ks_2samp(xs[1][0], xs[1][1]).statistic
        for s in range(2):
            n1, n2 = xs[0][s].size, xs[1][s].size
            tol = max(2 * scatter, 1.358 * math.sqrt((n1 + n2) / (n1 * n2)))
            assert ks_2samp(xs[0][s], xs[1][s]).statistic <= tol, (k, s)
            # the same number of contacts (coordination) within the seeds' spread
            spread = max(abs(xs[1][0].size - xs[1][1].size), 3 * math.sqrt(n2))
            assert abs(n1 - n2) <= 2 * spread, (k, s, n1, n2)
            # relaxed at fixed walls in both codes: hardly a contact at the Coulomb limit
            for fn, ft in (out[s][0][k], out[s][1][k]):
                assert np.mean(ft >= 0.999 * mu * fn) < 0.05
