"""The source registry: entry-point discovery, third-party sources, load/iter_load, helpers."""
from __future__ import annotations

import gzip
import importlib
import sys
import textwrap

import numpy as np
import pytest

import maxforce
from maxforce import Contacts, MaxforceError
from maxforce import registry
from maxforce.errors import SourceError, UnknownSourceError

BUILTIN = {"liggghts", "table", "pegs", "mercurydpm", "npz"}


def test_builtin_sources_listed_with_descriptions():
    av = maxforce.sources.available()
    assert BUILTIN <= set(av)
    for name in BUILTIN:
        assert av[name] and not av[name].startswith("(unavailable"), (name, av[name])
    text = registry.format_available()
    lines = text.splitlines()
    assert len(lines) == len(av)
    for name, line in zip(sorted(av), lines):
        assert line.split()[0] == name and av[name] in line


def test_unknown_source_names_the_available_ones():
    with pytest.raises(UnknownSourceError) as ei:
        maxforce.load("LIGGGHTS", "x")
    e = ei.value
    assert e.name == "LIGGGHTS" and "liggghts" in e.available
    assert "Did you mean 'liggghts'" in str(e)
    assert isinstance(e, MaxforceError) and isinstance(e, LookupError)


@pytest.fixture
def thirdparty(tmp_path, monkeypatch):
    """A throwaway distribution on sys.path declaring a maxforce.sources entry point.

    importlib.metadata finds ``*.dist-info`` directories on sys.path exactly as it finds
    pip-installed ones, so this is what ``pip install`` of a plugin package leaves behind,
    without network or a build.
    """
    mod = tmp_path / "mf_thirdparty_src.py"
    mod.write_text(textwrap.dedent('''
        import numpy as np
        from maxforce import Contacts
        from maxforce.contacts import Provenance

        class Counting:
            description = "test source: n snapshots of k equal forces"
            def iter_load(self, spec, *, k=3, scale=1.0):
                for s in range(int(spec)):
                    yield Contacts(fn=np.full(k, scale * (s + 1)), ft=np.zeros(k), step=s,
                                   provenance=Provenance("counting", options={"k": k}))

        class Broken:
            description = "yields the wrong thing"
            def iter_load(self, spec):
                yield [1.0, 2.0]

        class Engine:
            description = "test driver: a Run with the scene's first target as every force"
            def iter_load(self, scene):
                yield from self.simulate(scene).snapshots
            def simulate(self, scene, *, progress=False, checkpoint=None):
                from maxforce.ensemble import Run
                p = scene.protocol.compress[0]
                snap = Contacts(fn=np.full(2, p), ft=np.zeros(2), meta={"target_pressure": p})
                return Run(scene=scene, stages={"target": np.array([p])}, snapshots=[snap], snapshot_stage=(0,))
            def write_deck(self, scene, directory, **options):
                raise NotImplementedError
    '''))
    di = tmp_path / "mf_thirdparty_src-0.1.dist-info"
    di.mkdir()
    (di / "METADATA").write_text("Metadata-Version: 2.1\nName: mf-thirdparty-src\nVersion: 0.1\n")
    (di / "entry_points.txt").write_text(
        "[maxforce.sources]\n"
        "counting = mf_thirdparty_src:Counting\n"
        "broken = mf_thirdparty_src:Broken\n"
        "engine = mf_thirdparty_src:Engine\n"
        "missing = mf_thirdparty_nonexistent_module\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    registry._cache.clear()
    yield
    registry._cache.clear()
    sys.modules.pop("mf_thirdparty_src", None)


def test_thirdparty_source_via_entry_point(thirdparty):
    av = maxforce.sources.available()
    assert av["counting"] == "test source: n snapshots of k equal forces"
    assert av["missing"].startswith("(unavailable") and "mf_thirdparty_nonexistent_module" in av["missing"]
    assert BUILTIN <= set(av)
    snaps = maxforce.load("counting", 4, k=5, scale=2.0)
    assert [s.step for s in snaps] == [0, 1, 2, 3]
    np.testing.assert_array_equal(snaps[2].fn, np.full(5, 6.0))
    it = maxforce.iter_load("counting", 2)
    assert next(it).step == 0  # lazy
    with pytest.raises(MaxforceError, match="yielded list"):
        maxforce.load("broken", None)
    with pytest.raises(MaxforceError, match="failed to import"):
        maxforce.load("missing", None)


def test_register_at_runtime():
    class Mine:
        description = "in-process"

        def iter_load(self, spec):
            yield Contacts(fn=[float(spec)], ft=[0.0])

    try:
        registry.register("mine_rt", Mine)
        assert maxforce.sources.available()["mine_rt"] == "in-process"
        assert maxforce.load("mine_rt", 3)[0].fn[0] == 3.0
        with pytest.raises(MaxforceError, match="already registered"):
            registry.register("mine_rt", Mine())
        with pytest.raises(MaxforceError, match="already registered"):
            registry.register("liggghts", Mine())
        with pytest.raises(MaxforceError, match="iter_load"):
            registry.register("bad_rt", object())
    finally:
        registry._runtime.pop("mine_rt", None)
    # a source object can be passed directly
    assert maxforce.load(Mine(), 2)[0].fn[0] == 2.0


def test_expand_spec_natural_order_and_errors(tmp_path):
    for n in (1000, 500, 0, 4000, 1500):
        (tmp_path / f"pair{n}.txt").write_text("")
    (tmp_path / "other.dat").write_text("")
    names = [p.name for p in registry.expand_spec(str(tmp_path / "pair*.txt"))]
    assert names == ["pair0.txt", "pair500.txt", "pair1000.txt", "pair1500.txt", "pair4000.txt"]
    assert [p.name for p in registry.expand_spec(tmp_path, pattern="*.dat")] == ["other.dat"]
    lst = [tmp_path / "pair4000.txt", tmp_path / "pair0.txt"]
    assert registry.expand_spec(lst) == lst  # explicit order kept
    with pytest.raises(SourceError) as ei:
        registry.expand_spec(str(tmp_path / "nothing*.txt"))
    assert ei.value.reason == "not_found" and "nothing" in str(ei.value)
    with pytest.raises(MaxforceError, match="path"):
        registry.expand_spec(3.5)


def test_open_binary_gz(tmp_path):
    data = b"line 1\nline 2\n"
    (tmp_path / "a.txt").write_bytes(data)
    with gzip.open(tmp_path / "a.txt.gz", "wb") as f:
        f.write(data)
    (tmp_path / "hidden").write_bytes(gzip.compress(data))  # gzip by magic, not by name
    for name in ("a.txt", "a.txt.gz", "hidden"):
        with registry.open_binary(tmp_path / name) as f:
            assert f.read() == data
    with pytest.raises(SourceError, match="cannot open"):
        registry.open_binary(tmp_path / "absent")


def test_npz_source_roundtrip(tmp_path):
    snaps = [Contacts(fn=np.arange(1.0, k + 2), ft=np.zeros(k + 1), step=k) for k in (10, 2, 1)]
    for s in snaps:
        s.save(tmp_path / f"snap{s.step}.npz")
    back = maxforce.load("npz", tmp_path)
    assert [s.step for s in back] == [1, 2, 10]
    np.testing.assert_array_equal(back[2].fn, snaps[0].fn)
    with pytest.raises(MaxforceError, match="no options"):
        maxforce.load("npz", tmp_path, mu=1)


def test_core_does_not_import_sources():
    # the adapters are the package maxforce_sources (the old top-level name: sources)
    import pathlib
    import re

    core = pathlib.Path(maxforce.__file__).parent
    pat = re.compile(r"^\s*(from|import)\s+(maxforce_sources|sources)\b"
                     r"|import_module\(\s*[\"'](maxforce_sources|sources)\b", re.M)
    files = list(core.rglob("*.py"))
    assert len(files) > 20 and any(p.parent.name == "families" for p in files)
    for py in files:
        assert not pat.search(py.read_text()), py.relative_to(core)
    # the check finds such an import where there is one
    assert pat.search("x = 1\n    from maxforce_sources.driver import x\n")


def test_cli_lists_sources(capsys):
    from maxforce import cli
    rc = cli.main(["sources"])
    out = capsys.readouterr().out
    assert rc in (0, None)
    assert out.rstrip("\n") == registry.format_available().rstrip("\n")


def test_thirdparty_driver_via_entry_point(thirdparty):
    assert "engine" in maxforce.sources.drivers() and "counting" not in maxforce.sources.drivers()
    scene = maxforce.scenes.default(protocol={"compress": [7.0], "decompress": []})
    run = maxforce.simulate(scene, source="engine")
    assert run.snapshots[0].fn.tolist() == [7.0, 7.0] and run.snapshots[0].meta == {"target_pressure": 7.0}
    assert maxforce.load("engine", scene)[0].meta["target_pressure"] == 7.0


# ---------------------------------------------------------------------- sniff: telling a file's source
@pytest.fixture
def sniffing(tmp_path, monkeypatch):
    """A third-party source with ``sniff``, installed as an entry point (as ``thirdparty``)."""
    mod = tmp_path / "mf_sniffing_src.py"
    mod.write_text(textwrap.dedent('''
        import numpy as np
        from maxforce import Contacts
        from maxforce.contacts import Provenance

        class Forces:
            description = "test source: 'MYFORCES' files, one force per line"
            def sniff(self, path, head):
                return {"scale": 2.0} if head.startswith(b"MYFORCES") else False
            def iter_load(self, spec, *, scale=1.0):
                from maxforce.registry import expand_spec
                for p in expand_spec(spec):
                    x = np.loadtxt(p, skiprows=1) * scale
                    yield Contacts(fn=x, ft=0.1 * x, provenance=Provenance("myforces", file=str(p)))

        class Faulty:
            description = "a sniff that raises"
            def sniff(self, path, head):
                raise RuntimeError("boom")
            def iter_load(self, spec):
                yield from ()
    '''))
    di = tmp_path / "mf_sniffing_src-0.1.dist-info"
    di.mkdir()
    (di / "METADATA").write_text("Metadata-Version: 2.1\nName: mf-sniffing-src\nVersion: 0.1\n")
    (di / "entry_points.txt").write_text("[maxforce.sources]\nmyforces = mf_sniffing_src:Forces\n"
                                         "faulty = mf_sniffing_src:Faulty\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    registry._cache.clear()
    yield tmp_path
    registry._cache.clear()
    sys.modules.pop("mf_sniffing_src", None)


def test_fit_tells_a_thirdparty_source_by_its_sniff(sniffing, tmp_path):
    from maxforce.workflows import fit_files, guess_source

    x = maxforce.maxent_marginal(-0.5, 0.8).rvs(300, random_state=1)
    f = tmp_path / "run.frc"
    f.write_text("MYFORCES\n" + "\n".join(f"{v!r}" for v in x.tolist()) + "\n")
    with pytest.warns(RuntimeWarning, match="faulty.*boom"):
        assert registry.sniff(f) == {"myforces": {"scale": 2.0}}
        assert guess_source([f]) == "myforces"
    with pytest.warns(RuntimeWarning):
        res, _ = fit_files([f], out=tmp_path / "r", progress=False, quiet=True)
    assert res["all contacts normal"]["fit"].la == maxforce.fit_marginal(2.0 * x).la  # scale told


def test_builtin_sniffs(tmp_path):
    c = Contacts(fn=np.ones(3), ft=np.zeros(3))
    c.save(tmp_path / "a.npz")
    (tmp_path / "pair10.txt").write_text("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ENTRIES\n0\n"
                                         "ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ENTRIES c_1[1]\n")
    (tmp_path / "atoms10.txt").write_text("ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n0\n")
    (tmp_path / "f.csv").write_text("# made by hand\nFn,Ft\n1,0.1\n")
    (tmp_path / "g.csv").write_text("a,b\n1,0.1\n")
    (tmp_path / "x.fstat").write_text("")
    (tmp_path / "Adjacency_list.txt").write_text("1,2,3,0.1,0.2\n")
    (tmp_path / "in.deck").write_text("units si\n")
    with gzip.open(tmp_path / "log.liggghts.gz", "wt") as f:
        f.write("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\n")
    names = {"a.npz": ["npz"], "pair10.txt": ["liggghts"], "atoms10.txt": [], "f.csv": ["table"],
             "g.csv": [], "x.fstat": ["mercurydpm"], "Adjacency_list.txt": ["pegs"],
             "in.deck": [], "log.liggghts.gz": []}
    for name, want in names.items():
        assert sorted(registry.sniff(tmp_path / name)) == want, name
    from maxforce.workflows import collect_files
    files, notes = collect_files([tmp_path])
    assert sorted(p.name for p in files) == sorted(k for k, v in names.items() if v)
    assert "log.liggghts.gz" in notes[0] and "in.deck" in notes[0]
    files, notes = collect_files([str(tmp_path / "*")])      # a glob over the folder, the same
    assert sorted(p.name for p in files) == sorted(k for k, v in names.items() if v)
    assert "log.liggghts.gz" in notes[0]
