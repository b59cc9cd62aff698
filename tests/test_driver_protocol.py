"""The driver's protocol: the servo (monotone decompression, ramp, control), slip onsets,
data-only checkpoints, and the contact-law choices a LIGGGHTS cross-check needs."""
from __future__ import annotations

import math
import pickle
import warnings
import zipfile

import numpy as np
import pytest

import maxforce
from maxforce import Scene, scenes
from maxforce.errors import SceneError
from maxforce_sources.driver import _hertz_kernel as _k
from maxforce_sources.driver import checkpoint as ck
from maxforce_sources.driver.hertz import HertzEngine, hertz_mindlin_forces
from maxforce_sources.driver.protocol import SlipLogFullWarning, iter_stages

SMALL = scenes.default(packing={"n": 120}, protocol={"compress": [5.0], "decompress": [2.0, 0.8]})


@pytest.fixture(scope="module")
def default_run():
    return maxforce.simulate(scenes.default())


# ---------------------------------------------------------------------- the servo
def test_decompression_walls_move_outward_only_and_pressure_approaches_from_above(default_run):
    run, tol = default_run, scenes.default().accuracy.pressure_tol
    st = run.stages
    dec = st["phase"] == "decompress"
    assert st["static"].all() and not st["undershoot"].any()
    # the servo speed over every step of a decompression stage: one sign (outward)
    assert np.all(st["servo_v_min"][dec] >= 0) and np.all(st["servo_v_max"][dec] > 0)
    # P / target over every step: never below the target by more than the tolerance
    assert np.all(st["p_min"][dec] >= 1 - tol)
    assert np.allclose(st["pressure_walls"], st["target"], rtol=tol)


def test_wall_positions_in_a_decompression_never_go_back():
    # independent of the kernel's own extremes: the top wall's position at every static check,
    # in a stage at the run's step (5 -> 2) and in one at its own, longer step (2 -> 0.8)
    e = HertzEngine(SMALL, 0)
    e.relax(5.0)
    tol = SMALL.accuracy.pressure_tol
    for target, prev in ((2.0, 5.0), (0.8, 2.0)):
        seen = []
        rec = e.relax(target, callback=lambda eng: seen.append(float(eng.walls[1])))
        assert rec["static"] and len(seen) > 10 and rec["dt"] == SMALL.time_step(prev)
        assert np.all(np.diff(seen) >= 0) and seen[-1] > seen[0]
        assert rec["servo_v_min"] >= 0 and rec["p_min"] >= 1 - tol
    assert e.dt > SMALL.time_step()


def test_each_stage_integrates_with_its_own_time_step(default_run):
    sc, st = scenes.default(), default_run.stages
    prev = np.concatenate(([0.0], st["target"][:-1]))
    assert np.array_equal(st["dt"], [sc.time_step(max(a, b)) for a, b in zip(prev, st["target"])])
    assert st["dt"][0] == st["dt"][1] == sc.time_step() and np.all(np.diff(st["dt"][1:]) > 0)
    # the engine's copies follow: the kernel's step and the damping factors 1/(1 + damping dt)
    e = HertzEngine(sc, 0)
    for target in st["target"][-2:]:
        e.relax(float(target), max_steps=0)
    damp = 1 / (1 + sc.physics.damping * e.dt)
    assert e.dt == st["dt"][-1] == e._prm[_k.DT]
    assert e._prm[_k.DAMP] == e._prm[_k.DAMPW] == e.damp == damp


# ---------------------------------------------------------------------- slip onsets
def _decompression_counts(sc):
    run = maxforce.simulate(sc)
    dec = run.stages["phase"] == "decompress"
    return int(run.stages["slips"][dec].sum()), int(run.stages["capped"][dec].sum()), run.stages["dt"]


def test_slip_onsets_do_not_depend_on_the_time_step():
    # slip_reset = 1 (LIGGGHTS'): a sliding contact is capped at every step, so counting
    # capped steps gives 1/dt; onsets must not. The seeds run at the stages' own steps, the
    # comparison at a fixed half of the run's step (P_max's), at most half of every stage's.
    sc = SMALL.replace(measure=["walls", "slips"], physics={"slip_reset": 1.0})
    dt = sc.time_step()
    seeds = [_decompression_counts(sc.with_seed(s)) for s in range(4)]
    half = _decompression_counts(sc.replace(accuracy={"dt": dt / 2}))
    assert np.all(half[2] == dt / 2) and np.all(seeds[0][2] >= dt)     # an explicit dt stays fixed
    onsets = np.array([s[0] for s in seeds], float)
    # statistical error of one run's count: the seed-to-seed standard deviation
    assert abs(half[0] - seeds[0][0]) <= 3 * onsets.std(ddof=1)
    # the capped contact-steps (the old "slip" count) do follow 1/dt: the test can tell
    assert half[1] / seeds[0][1] > 1.5


def test_a_sliding_contact_is_one_event_until_it_sticks():
    # one disk on a frictional floor under gravity, kicked sideways: it slides (capped at
    # every step) until friction has spun it up to rolling: one onset (a second one at most,
    # if the spring's oscillation at the transition to rolling reaches the cap once more)
    sc = Scene(packing={"n": 2, "diameters": [1.0], "fractions": [1.0]},
               physics={"mu": 0.3, "gravity": (0.0, -1.0), "damping": 0.0, "slip_reset": 0.8},
               measure=["walls", "slips"], accuracy={"dt": 1e-4, "skin": 0.3})
    x = np.array([[2.0, 0.5 - 3.7e-4], [8.0, 0.5 - 3.7e-4]])
    e = HertzEngine(sc, 0, initial=(x, np.full(2, 0.5), (10.0, 10.0)))
    e.step(30000)                                   # settle on the floor
    assert e.wall_slips == 0
    for kick in (1, 2):
        base = e.wall_slips
        e.v[0, 0] += 0.5 if kick == 1 else -1.0
        acc0 = e.slip_acc[2]
        e.step(20000)
        capped = e.slip_acc[2] - acc0
        assert capped > 500                         # capped at many steps...
        assert 1 <= e.wall_slips - base <= 2        # ...but one slip event
        if kick == 1:   # rolling: v = v0 / (1 + I/(m r^2)) = 2/3 v0 for a disk (angular momentum about the contact)
            assert abs(e.v[0, 0] - 0.5 * 2 / 3) < 0.01 * 0.5
            assert abs(e.v[0, 0] + e.w[0] * 0.5) < 0.02 * abs(e.v[0, 0])


def test_slip_log_is_capped_and_says_so():
    sc = SMALL.replace(protocol={"slip_log": 50})
    with pytest.warns(SlipLogFullWarning, match="raise protocol.slip_log"):
        run = maxforce.simulate(sc)
    total = int(run.stages["slips"].sum())
    assert run.events.shape == (50, 3) and run.cost["slip_log_dropped"] == total - 50 > 0
    e = HertzEngine(sc, 0)
    assert e.slide.shape == e.pi.shape and e.slide.dtype == np.uint8     # state per contact, not per event


def test_slip_distance_and_work_are_positive_where_contacts_slip(default_run):
    st = default_run.stages
    assert np.all(st["slip_distance"] > 0) and np.all(st["slip_work"] > 0)
    lean = maxforce.simulate(SMALL.replace(measure=["walls"]))
    assert np.all(np.isnan(lean.stages["slip_work"])) and np.all(lean.stages["slips"] == -1)


def test_n_s_grows_as_pressure_falls_in_the_default_scene(default_run):
    p, ns = default_run.slip_curve()[:2]
    assert np.all(np.diff(p) < 0)
    assert ns[0] == 0 and np.all(np.diff(ns) > 0)     # every decompression step adds onsets


# ---------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def two_stage_checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ck") / "run.ckpt"
    it = iter_stages(SMALL, checkpoint=path)
    next(it), next(it)
    it.close()
    return path


def test_checkpoint_is_data_only_and_tied_to_the_scene(two_stage_checkpoint):
    path = two_stage_checkpoint
    with np.load(path, allow_pickle=False) as z:           # plain numpy reads it, no pickles
        import json
        meta = json.loads(str(z["__meta__"]))
        assert all(z[k].dtype != object for k in z.files)
    assert meta["format"] == ck.FORMAT and meta["version"] == ck.VERSION and meta["done"] == 2
    assert meta["scene_hash"] == ck.scene_hash(SMALL) != ck.scene_hash(SMALL.with_seed(1))
    with pytest.raises(ck.CheckpointError, match="another scene or seed") as ei:
        maxforce.simulate(SMALL.with_seed(1), checkpoint=path)
    assert ei.value.reason == "scene" and ei.value.expected == ck.scene_hash(SMALL.with_seed(1))
    assert ei.value.found == meta["scene_hash"] and isinstance(ei.value, maxforce.MaxforceError)


def test_a_resumed_engine_reads_what_the_interrupted_one_left(two_stage_checkpoint):
    # the next stage's servo starts from the pressure (approach / decompression / ramp start)
    # and the step of the last stage; a resumed engine must read the same, to the bit
    done, state, out = ck.read(two_stage_checkpoint, SMALL)
    rec = out[-1][1]
    e = HertzEngine(SMALL, 0)
    e.set_state(state)
    assert e.wall_pressure() == rec["pressure_walls"] and e.top_pressure() == rec["pressure_top"]
    assert e.dt == rec["dt"] and e.target == rec["target"]


def test_damaged_or_planted_checkpoints_fail_clearly(tmp_path, two_stage_checkpoint):
    good = two_stage_checkpoint.read_bytes()
    marker = tmp_path / "executed"

    class Planted:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    cases = {"truncated": good[: len(good) // 2], "garbage": b"not a checkpoint at all",
             "empty": b"", "pickle": pickle.dumps({"done": 1, "x": Planted()})}
    for name, data in cases.items():
        p = tmp_path / f"{name}.ckpt"
        p.write_bytes(data)
        with pytest.raises(ck.CheckpointError, match="damaged or not a maxforce checkpoint") as ei:
            maxforce.simulate(SMALL, checkpoint=p)
        assert ei.value.reason == "damaged" and ei.value.path == str(p)
    assert not marker.exists()                      # the planted pickle was never unpickled
    # a newer format version is refused before anything is used
    import io
    import json
    with np.load(two_stage_checkpoint, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["__meta__"]))
    meta["version"] = ck.VERSION + 1
    arrays["__meta__"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    p = tmp_path / "future.ckpt"
    p.write_bytes(buf.getvalue())
    with pytest.raises(ck.CheckpointError, match="version") as ei:
        maxforce.simulate(SMALL, checkpoint=p)
    assert ei.value.reason == "format"
    assert zipfile.is_zipfile(two_stage_checkpoint)


# ---------------------------------------------------------------------- contact-law choices
def _collide(sc, v0, r=0.5):
    x = np.array([[5.0, 5.0], [5.0 + 2 * r + 0.01, 5.0]])
    e = HertzEngine(sc, 0, initial=(x, np.full(2, r), (10.0 + 2 * r, 10.0)))
    e.v[:] = [[v0 / 2, 0.0], [-v0 / 2, 0.0]]
    touched = False
    for _ in range(100000):
        e.step(10)
        delta = 2 * r - (e.x[1, 0] - e.x[0, 0])
        touched |= delta > 0
        if touched and delta <= 0:
            break
    return (e.v[1, 0] - e.v[0, 0]) / v0


def _pair(**phys):
    return Scene(packing={"n": 2, "diameters": [1.0], "fractions": [1.0]},
                 physics={"mu": 0.0, "wall_mu": 0.0, "damping": 0.0, **phys},
                 measure=["forces"], accuracy={"dt": 2e-5, "skin": 0.5})


def test_restitution_model_gives_a_speed_independent_restitution():
    # LIGGGHTS' hertz damping (2 sqrt(5/6) beta sqrt(S_n m*)) keeps the restitution constant;
    # the paper's damping does not (it depends on gamma v^(1/5), docs/driver.md)
    sc = _pair(damping_model="restitution", restitution=0.5)
    e_slow, e_fast = _collide(sc, 0.05), _collide(sc, 2.0)
    assert abs(e_slow - e_fast) < 2e-3 * e_slow
    # the damping ratio is the linear spring's for e; a Hertz spring returns a little more (0.55)
    assert abs(e_slow - 0.5) < 0.06
    paper = _pair(gamma_n=200.0)
    assert _collide(paper, 0.05) - _collide(paper, 2.0) > 0.02


def test_undamped_walls_and_translation_only_damping():
    sc = Scene(packing={"n": 2, "diameters": [1.0], "fractions": [1.0]},
               physics={"mu": 0.1, "damping": 0.0, "wall_damping": False, "gamma_n": 500.0},
               measure=["forces"], accuracy={"dt": 2e-5, "skin": 0.5})
    x = np.array([[2.0, 0.52], [8.0, 5.0]])
    e = HertzEngine(sc, 0, initial=(x, np.full(2, 0.5), (10.0, 10.0)))
    e.v[0] = [0.0, -1.0]
    e.step(5000)
    assert e.v[0, 1] == pytest.approx(1.0, rel=1e-6)        # elastic bounce off an undamped wall
    spin = scenes.default(physics={"rotational_damping": False, "damping": 5.0})
    f = HertzEngine(spin, 0)
    f.w[:] = 1.0
    f.step(1)                                               # loose packing: no contacts yet
    assert np.all(f.w == 1.0) and np.all(np.abs(f.v) < 1e-300 + 0)
    g = HertzEngine(scenes.default(physics={"damping": 5.0}), 0)
    g.w[:] = 1.0
    g.step(1)
    assert np.allclose(g.w, g.damp)


def test_sphere_inertia_and_the_coulomb_test_on_the_spring_alone():
    e = HertzEngine(scenes.default(physics={"inertia": "sphere"}), 0)
    assert np.allclose(e.inertia, 0.4 * e.m * e.r ** 2)
    rng = np.random.default_rng(3)
    m = 400
    ov, reff = rng.uniform(-0.01, 0.03, m), rng.uniform(0.2, 0.4, m)
    vn, vt, h = rng.normal(0, 2, m), rng.normal(0, 2, m), rng.normal(0, 0.03, m)
    law = dict(kn=2e5, kt=2.4e5, gn=200.0, gt=100.0, dt=1e-3, slip_reset=1.0)
    fn, ft, hn, sl = hertz_mindlin_forces(ov, reff, vn, vt, h, 0.1, coulomb="spring", **law)
    # independent formulation (LIGGGHTS' tangential_model_history): cap the spring force
    # |kt s h| at mu Fn, damping added only where it sticks
    s = np.sqrt(np.clip(ov, 0, None) * reff)
    fn_ref = np.maximum(s * (2e5 * np.clip(ov, 0, None) - 100.0 * vn), 0)
    hh = np.where(ov > 0, h + vt * 1e-3, 0.0)
    spring = -2.4e5 * s * hh
    slip = np.abs(spring) > 0.1 * fn_ref
    ft_ref = np.where(slip, np.sign(spring) * 0.1 * fn_ref, spring - 50.0 * s * vt)
    np.testing.assert_allclose(fn, fn_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ft, ft_ref, rtol=1e-12, atol=1e-9)
    assert np.array_equal(sl, slip) and sl.any() and (~sl & (ov > 0)).any()
    total = hertz_mindlin_forces(ov, reff, vn, vt, h, 0.1, **law)
    assert not np.array_equal(total[3], sl)       # the choice changes which contacts slip
    assert np.all(np.abs(ft[sl]) <= 0.1 * fn[sl] * (1 + 1e-12))


def test_liggghts_style_scene_runs_static_under_the_outward_only_servo():
    sc = SMALL.replace(physics={"damping_model": "restitution", "restitution": 0.5, "coulomb": "spring",
                                "inertia": "sphere", "rotational_damping": False, "wall_mu": 0.0,
                                "slip_reset": 1.0, "kt": 2.4e5}, protocol={"servo_crossings": 30.0})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = maxforce.simulate(sc)
    assert run.stages["static"].all() and np.all(run.stages["servo_v_min"][1:] >= 0)
    assert math.isclose(sc.physics.damping_coefficient,
                        2 * math.sqrt(5 / 6) * math.log(2) / math.sqrt(math.log(2) ** 2 + math.pi ** 2))
