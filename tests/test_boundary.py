"""The package boundary: ``maxforce_sources`` installed under its own name, ``maxforce.sources``
a module, the core importing no source, and scene drivers plugging in through the registry."""
from __future__ import annotations

import ast
import importlib.metadata as md
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import maxforce
from maxforce import Contacts, MaxforceError, registry, scenes
from maxforce.ensemble import Run
from maxforce.errors import NotADriverError, UnknownSourceError

ROOT = Path(__file__).resolve().parents[1]


def test_maxforce_sources_imports_in_a_fresh_interpreter(tmp_path):
    # run outside the checkout, so only the installed packages are importable
    code = ("import json, sys, maxforce.sources, maxforce_sources; "
            "av = maxforce.sources.available(); "
            "[maxforce.sources.get(n) for n in av]; "
            "print(json.dumps({'av': av, 'drivers': sorted(maxforce.sources.drivers()), "
            "'file': maxforce_sources.__file__, 'top': 'sources' in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert {"liggghts", "table", "pegs", "mercurydpm", "npz", "driver"} <= set(res["av"])
    assert not any(d.startswith("(unavailable") for d in res["av"].values()), res["av"]
    assert res["drivers"] == ["driver"]
    assert Path(res["file"]).resolve() == (ROOT / "sources" / "__init__.py").resolve()
    assert res["top"] is False  # nothing imported a top-level package named "sources"


def test_maxforce_sources_is_a_module_not_the_registry():
    import maxforce.sources as ms
    assert ms is not registry and ms.__name__ == "maxforce.sources"
    for name in ms.__all__:
        assert getattr(ms, name) is getattr(registry, name)


def test_entry_points_point_into_maxforce_sources():
    eps = {ep.name: ep.value for ep in md.entry_points(group=registry.GROUP)
           if ep.dist is not None and ep.dist.name == "maxforce"}
    # a superset: adding a source adds an entry point
    assert set(eps) >= {"liggghts", "table", "pegs", "mercurydpm", "npz", "driver"}
    assert all(v.startswith("maxforce_sources.") for v in eps.values()), eps


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            out.add("." * node.level + (node.module or ""))
    return out


def test_the_core_imports_no_source_and_contacts_not_the_registry():
    for path in (ROOT / "maxforce").rglob("*.py"):   # subpackages (paper/, reporting/) too
        mods = _imports(path)
        assert not any(m.split(".")[0] in ("sources", "maxforce_sources") for m in mods), (path.name, mods)
    assert not any(m in (".registry", "maxforce.registry", ".sources") for m in _imports(ROOT / "maxforce" / "contacts.py"))


def test_npz_source_reads_what_save_wrote(tmp_path):
    a = Contacts(fn=[1.0, 2.0], ft=[0.1, 0.0], step=3, meta={"phi": 0.8})
    a.save(tmp_path / "s1.npz")
    Contacts(fn=[5.0], ft=[0.5], step=4).save(tmp_path / "s2.npz")
    snaps = maxforce.load("npz", tmp_path)
    assert [s.step for s in snaps] == [3, 4] and snaps[0].meta == {"phi": 0.8}
    np.testing.assert_array_equal(snaps[0].fn, a.fn)
    with pytest.raises(MaxforceError, match="takes no options"):
        maxforce.load("npz", tmp_path, mu=0.3)


# ---------------------------------------------------------------------- drivers
SCENE = scenes.default(packing={"n": 20}, protocol={"compress": [2.0], "decompress": []})


class _ToyDriver:
    """A third-party driver: one snapshot of equal forces, a Run around it, a one-line deck."""

    description = "toy driver (tests)"

    def __init__(self):
        self.calls = []

    def iter_load(self, scene, **options):
        yield Contacts(fn=np.full(3, scene.protocol.compress[0]), ft=np.zeros(3),
                       meta={"target_pressure": scene.protocol.compress[0]})

    def simulate(self, scene, *, progress=False, checkpoint=None):
        self.calls.append(("simulate", progress, checkpoint))
        snaps = list(self.iter_load(scene))
        stages = {"phase": np.array(["compress"]), "target": np.array([scene.protocol.compress[0]])}
        return Run(scene=scene, stages=stages, snapshots=snaps, snapshot_stage=(0,))

    def write_deck(self, scene, directory, **options):
        p = Path(directory) / "in.toy"
        p.write_text(f"pressure {scene.protocol.compress[0]} {options}\n")
        return p


@pytest.fixture
def toy():
    drv = _ToyDriver()
    registry.register("toy_rt", drv)
    yield drv
    registry._runtime.pop("toy_rt", None)


def test_thirdparty_driver_registered_at_run_time(toy, tmp_path):
    assert isinstance(toy, registry.Driver) and isinstance(toy, registry.Source)
    assert maxforce.sources.drivers()["toy_rt"] == "toy driver (tests)"
    assert "toy_rt" in maxforce.sources.available()
    run = maxforce.simulate(SCENE, source="toy_rt", checkpoint="x.ckpt")
    assert isinstance(run, Run) and toy.calls == [("simulate", False, "x.ckpt")]
    assert run.snapshots[0].fn.tolist() == [2.0, 2.0, 2.0]
    (snap,) = maxforce.load("toy_rt", SCENE)
    assert snap.meta["target_pressure"] == 2.0
    p = SCENE.to_liggghts(tmp_path, driver="toy_rt", steps=10)
    assert p.read_text() == "pressure 2.0 {'steps': 10}\n"


def test_a_reader_is_not_a_driver_and_a_driver_must_return_a_run(toy):
    with pytest.raises(NotADriverError) as ei:
        maxforce.simulate(SCENE, source="table")
    assert ei.value.name == "table" and set(ei.value.missing) == {"simulate", "write_deck"}
    assert "toy_rt" in str(ei.value) and isinstance(ei.value, MaxforceError)
    with pytest.raises(UnknownSourceError):
        maxforce.simulate_ensemble(SCENE, 1, source="nosuch_driver")
    toy.simulate = lambda scene, **kw: {"stages": {}}
    with pytest.raises(MaxforceError, match="returned dict"):
        maxforce.simulate(SCENE, source="toy_rt")


def test_builtin_driver_names_its_engines_and_the_old_name_warns():
    drv = maxforce.sources.get_driver("driver")
    assert isinstance(drv, registry.Driver)
    assert "numba" in drv.description and "pymunk" in drv.description
    with pytest.warns(DeprecationWarning, match="now called 'driver'"):
        assert maxforce.sources.get("pymunk") is drv
