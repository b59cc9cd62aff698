"""Scenes from damaged TOML files: a Scene that validates, or a SceneError naming the field."""
from __future__ import annotations

import time

from fuzzing import TIME_BOUND, mutate, mutations
from hypothesis import HealthCheck, given, settings

import maxforce
from maxforce.errors import SceneError

TEXT = maxforce.scenes.default().to_toml().encode()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations())
def test_fuzz_scene_toml(tmp_path, muts):
    p = tmp_path / "scene.toml"
    p.write_bytes(mutate(TEXT, muts))
    t0 = time.perf_counter()
    try:
        sc = maxforce.Scene.from_toml(p)
    except SceneError as e:
        assert e.field and str(e)
    else:
        # a scene that parsed is a valid one: it round-trips and lists its stages
        assert maxforce.Scene.from_toml(sc.to_toml()) == sc
        assert len(sc.stages()) >= 1
    assert time.perf_counter() - t0 < TIME_BOUND
