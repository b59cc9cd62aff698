"""Scene: validation names field and reason, TOML round trip, effects as a pure function."""
from __future__ import annotations

import math

import pytest

import maxforce
from maxforce import Scene, scenes
from maxforce.errors import MaxforceError, SceneError


@pytest.mark.parametrize("kwargs, field, words", [
    ({"packing": {"n": 1}}, "packing.n", ">= 2"),
    ({"packing": {"n": 10.5}}, "packing.n", "whole"),
    ({"packing": {"fractions": [0.5, 0.6]}}, "packing.fractions", "sum to 1"),
    ({"packing": {"fractions": [1.0]}}, "packing.fractions", "one fraction per diameter"),
    ({"packing": {"diameters": [1.0, -1.4]}}, "packing.diameters", "> 0"),
    ({"packing": {"nn": 3}}, "packing.nn", "did you mean 'n'"),
    ({"box": {"phi0": 0.9}}, "box.phi0", "<= 0.6"),
    ({"box": {"moving": ["bottom"]}}, "box.moving", "'top' and 'right'"),
    ({"physics": {"contact": "hertz"}}, "physics.contact", "did you mean 'hertz-mindlin'"),
    ({"physics": {"mu": -0.1}}, "physics.mu", ">= 0"),
    ({"physics": {"slip_reset": 1.5}}, "physics.slip_reset", "<= 1"),
    ({"physics": {"kn": float("nan")}}, "physics.kn", "finite"),
    ({"protocol": {"compress": [5.0, 2.0]}}, "protocol.compress", "increase"),
    ({"protocol": {"compress": [5.0], "decompress": [6.0]}}, "protocol.decompress", "below the last compression"),
    ({"protocol": {"decompress_steps": 3}}, "protocol.p_min", "needs p_min"),
    ({"protocol": {"compress": [5.0], "snapshot_at": [4.0]}}, "protocol.snapshot_at", "not a stage pressure"),
    ({"measure": ["forces", "torques"]}, "measure", "unknown measurement 'torques'"),
    ({"accuracy": {"dt": 0.0}}, "accuracy.dt", "> 0"),
    ({"accuracy": {"dt_rule": "stages"}}, "accuracy.dt_rule", "did you mean 'stage'"),
    ({"seed": -1}, "seed", ">= 0"),
])
def test_validation_names_field_and_reason(kwargs, field, words):
    with pytest.raises(SceneError) as ei:
        Scene(**kwargs)
    assert ei.value.field == field
    assert words in str(ei.value)
    assert isinstance(ei.value, MaxforceError) and isinstance(ei.value, ValueError)


@pytest.mark.parametrize("kwargs, field", [
    ({"physics": {"contact": "rigid"}, "measure": ["forces", "slips"]}, "measure"),
    ({"physics": {"contact": "rigid"}, "protocol": {"compress": [1.0, 2.0]}}, "protocol.compress"),
    ({"physics": {"contact": "rigid"}, "protocol": {"compress": [2.0], "decompress": [1.0]}}, "protocol.decompress"),
    ({"physics": {"mu": 0.0}, "measure": ["slips"]}, "measure"),
])
def test_impossible_requests_are_rejected_with_the_reason(kwargs, field):
    with pytest.raises(SceneError) as ei:
        Scene(**kwargs)
    assert ei.value.field == field
    if "rigid" in str(kwargs):
        assert "rigid contacts are scale-free" in str(ei.value) and "hertz-mindlin" in str(ei.value)


def test_toml_round_trip_and_text(tmp_path):
    s = scenes.default(seed=7, physics={"mu": 0.3, "wall_mu": 0.0})
    text = s.to_toml()
    assert Scene.from_toml(text) == s
    p = tmp_path / "scene.toml"
    p.write_text(text)
    assert Scene.from_toml(p) == s
    s2 = Scene.from_toml('seed = 3\nmeasure = ["forces"]\n[packing]\nn = 50\n[physics]\nmu = 0.2\n')
    assert (s2.seed, s2.packing.n, s2.physics.mu, s2.measure) == (3, 50, 0.2, ("forces",))
    with pytest.raises(SceneError, match="unknown scene field"):
        Scene.from_toml("[pakcing]\nn = 3\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        Scene.from_toml("[packing\nn = 3\n")


def test_replace_merges_sections_and_revalidates():
    s = scenes.default()
    t = s.replace(physics={"mu": 0.25}, seed=4)
    assert t.physics.mu == 0.25 and t.physics.kn == s.physics.kn and t.seed == 4
    assert s.physics.mu == 0.1  # immutable
    with pytest.raises(SceneError):
        s.replace(physics={"mu": -1})
    with pytest.raises(SceneError):
        s.replace(colour="red")


def test_effects_follow_the_scene():
    base = Scene(measure=["forces"])
    e = base.effects
    assert {"translation", "rotation", "tangential_history", "coulomb_cap", "contact_readout", "servo:top"} <= e
    assert "slip_accounting" not in e and "stress_tensor" not in e and "decompression" not in e
    assert "servo:right" not in e
    # no friction anywhere: no rotation, no history, no cap
    fl = base.replace(physics={"mu": 0.0, "wall_mu": 0.0}).effects
    assert fl.isdisjoint({"rotation", "tangential_history", "coulomb_cap"})
    # friction only at the walls still rotates the disks
    assert "rotation" in base.replace(physics={"mu": 0.0, "wall_mu": 0.2}).effects
    # rigid: no tangential history (pymunk's solver has none)
    rg = base.replace(physics={"contact": "rigid"}).effects
    assert "rotation" in rg and "tangential_history" not in rg
    assert "slip_accounting" in base.replace(measure=["slips"]).effects
    assert "contact_readout" not in base.replace(measure=["walls"]).effects
    assert "servo:right" in base.replace(box={"moving": ["top", "right"]}).effects
    assert "decompression" in scenes.default().effects
    assert set(scenes.paper().effects) <= set(maxforce.scene.EFFECTS)
    # a pure function: equal scenes, equal effects
    assert Scene(measure=["forces"]).effects == e


def test_protocol_stages_and_time_step():
    s = scenes.default()
    p = s.stage_pressures()
    assert p[0] == 10.0 and math.isclose(p[-1], 0.5) and len(p) == 7
    assert all(b < a for a, b in zip(p, p[1:]))
    # geometric steps
    r = [b / a for a, b in zip(p, p[1:])]
    assert max(r) - min(r) < 1e-12
    assert s.time_step() > 0
    # stiffer contacts need smaller steps; dt scales as kn^(-1/3) at fixed pressure
    s2 = s.replace(physics={"kn": 8 * s.physics.kn})
    assert math.isclose(s2.time_step() / s.time_step(), 8 ** (-1 / 3), rel_tol=1e-12)


def _hertz_dt(scene, pressure):
    """dt_factor x the period of two small disks carrying F = 5 P d_max, in closed form:
    F = kn sqrt(R) delta^(3/2), so k = dF/ddelta = 3/2 kn^(2/3) R^(1/3) F^(1/3); period
    2 pi sqrt(m_red / k), m_red = m/2 (m = 1, or density pi d_min^2/4)."""
    pk, kn = scene.packing, scene.physics.kn
    dmin, dmax = min(pk.diameters), max(pk.diameters)
    m = 1.0 if pk.density is None else pk.density * math.pi * dmin ** 2 / 4
    k = 1.5 * kn ** (2 / 3) * (dmin / 4) ** (1 / 3) * (5 * pressure * dmax) ** (1 / 3)
    return scene.accuracy.dt_factor * 2 * math.pi * math.sqrt(m / 2 / k)


@pytest.mark.parametrize("scene", [scenes.default(), scenes.paper(),
                                   scenes.default(packing={"density": 2.5, "diameters": [0.8, 1.1]},
                                                  physics={"kn": 3e4}, accuracy={"dt_factor": 0.05},
                                                  protocol={"compress": [2.0, 7.0], "decompress": [3.0]})])
def test_time_step_per_stage_is_the_hertz_period_at_the_stage_pressure(scene):
    prev = 0.0
    for _, p in scene.stages():
        # a stage's contacts start at the previous target's forces: the higher of the two
        assert math.isclose(scene.time_step(max(prev, p)), _hertz_dt(scene, max(prev, p)), rel_tol=1e-12)
        prev = p
    pmax = max(scene.stage_pressures())
    assert math.isclose(scene.time_step(), _hertz_dt(scene, pmax), rel_tol=1e-12)
    # dt ~ P^(-1/6) (the paper's last stage, at P = 1, may take a 2.1x longer step than at 83.5)
    lo = min(scene.stage_pressures())
    assert math.isclose(scene.time_step(lo) / scene.time_step(), (pmax / lo) ** (1 / 6), rel_tol=1e-12)
    # the run rule and an explicit dt ignore the stage's pressure
    run = scene.replace(accuracy={"dt_rule": "run"})
    assert run.time_step(lo) == run.time_step() == scene.time_step()
    fixed = scene.replace(accuracy={"dt": 1.25e-4})
    assert fixed.time_step(lo) == fixed.time_step() == 1.25e-4
    with pytest.raises(maxforce.errors.ArgumentError, match="positive pressure") as ei:
        scene.time_step(0.0)
    assert ei.value.value == 0.0


def test_named_scenes():
    d, p = scenes.default(), scenes.paper()
    assert 100 <= d.packing.n <= 1000 and "slips" in d.measure
    assert p.packing.n == 4000 and p.physics.mu == 0.1 and math.isclose(p.box.aspect, 102 / 57)
    assert p.physics.slip_reset == 0.8 and p.packing.diameters == (1.0, 1.4)
    assert scenes.rigid().physics.contact == "rigid"


@pytest.mark.parametrize("section, field, value, reason", [
    ("physics", "damping_model", "liggghts", "must be one of"),
    ("physics", "coulomb", "sprng", "did you mean 'spring'"),
    ("physics", "inertia", "ball", "must be one of"),
    ("physics", "wall_damping", 1, "true or false"),
    ("physics", "restitution", 0.5, "damping_model = 'restitution' only"),
    ("protocol", "control", "bottom", "must be one of"),
    ("protocol", "servo_crossings", 0.0, "must be > 0"),
    ("protocol", "ramp_crossings", -1.0, "must be >= 0"),
    ("protocol", "slip_log", 2.5, "whole number"),
])
def test_servo_and_contact_law_fields_are_validated(section, field, value, reason):
    with pytest.raises(SceneError, match=reason) as ei:
        scenes.default(**{section: {field: value}})
    assert ei.value.field == f"{section}.{field}"


def test_servo_and_contact_law_fields_round_trip_and_are_consistent():
    s = scenes.default(physics={"damping_model": "restitution", "restitution": 0.5, "coulomb": "spring",
                                "inertia": "sphere", "wall_damping": False, "rotational_damping": False},
                       protocol={"control": "top", "servo_crossings": 20.0, "ramp_crossings": 2.0, "slip_log": 10})
    assert Scene.from_toml(s.to_toml()) == s
    with pytest.raises(SceneError, match="needs the restitution"):
        scenes.default(physics={"damping_model": "restitution"})
    with pytest.raises(SceneError, match="box.moving"):
        scenes.default(protocol={"control": "top"}, box={"moving": ["top", "right"]})
    with pytest.raises(SceneError, match="'hertz-mindlin' only"):
        scenes.rigid(physics={"coulomb": "spring"})
    # documented defaults
    d = scenes.default()
    assert (d.physics.damping_model, d.physics.coulomb, d.physics.inertia) == ("paper", "total", "disk")
    assert d.protocol.control == "mean" and d.protocol.servo_crossings == 15.0 and d.protocol.ramp_crossings == 0.0
