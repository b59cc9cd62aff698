"""The LIGGGHTS source, tested on dumps made by the real program (tests/data_liggghts) and on
the shared Force Chain Finder output; bad input; fuzzing; memory-flat streaming."""
from __future__ import annotations

import gc
import gzip
import shutil
import subprocess
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_dataset
from fuzzing import check_rule, mutate, mutations
from hypothesis import HealthCheck, given, settings, strategies as st

import maxforce
from maxforce import MaxforceError
from maxforce.errors import SourceError, SourceWarning
from maxforce_sources import liggghts

DATA = Path(__file__).parent / "data_liggghts"
RADIUS = 0.001
# coordinates < 0.03 m printed with 6 significant digits: each is off by <= 5e-8, a
# difference of two points by <= 2 * sqrt(3) * 5e-8 in length
POS_ERR = 2 * np.sqrt(3) * 5e-8 + 1e-10
SETS = {
    "total": "id force pos",
    "default": None,
    "split": "force_tangential id force_normal pos delta contactPoint",
    "idforce": "force id",
}


@pytest.fixture(scope="module")
def dumps(liggghts_bin, tmp_path_factory):
    """Run the three shipped input scripts with the real liggghts; returns the run directory."""
    d = tmp_path_factory.mktemp("liggghts")
    for f in DATA.iterdir():
        shutil.copy(f, d)
    for k in SETS:
        r = subprocess.run([liggghts_bin, "-in", f"in.{k}"], cwd=d, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        assert (d / f"pair_{k}.txt").stat().st_size > 0
    return d


def _load(d, k, **kw):
    return maxforce.load("liggghts", d / f"pair_{k}.txt", input_script=d / f"in.{k}", **kw)


# ---------------------------------------------------------------------- facts about LIGGGHTS 3.8
def test_column_counts_and_header_facts(dumps):
    for k, kw in SETS.items():
        text = (dumps / f"pair_{k}.txt").read_text().splitlines()
        hdr = next(ln for ln in text if ln.startswith("ITEM: ENTRIES"))
        names = hdr.split()[2:]
        assert names == [f"c_pg[{n}]" for n in range(1, len(names) + 1)]  # no quantity names
        assert len(names) == liggghts.columns(kw)[1]
        data_rows = [ln for ln in text if ln and not ln.startswith("ITEM") and len(ln.split()) == len(names)]
        assert data_rows and all(ln.endswith(" ") for ln in data_rows[:50])  # trailing space
    assert liggghts.columns(None)[1] == 25 and liggghts.columns("pos id force")[1] == 12


def test_same_run_three_keyword_sets_agree(dumps):
    snaps = {k: _load(dumps, k) for k in ("total", "default", "split")}
    steps = [s.step for s in snaps["total"]]
    assert steps == [0, 4000, 8000, 12000]
    for k in snaps:
        assert [s.step for s in snaps[k]] == steps
    nper = 0
    for a, b, c in zip(snaps["total"], snaps["default"], snaps["split"]):
        assert len(a) == len(b) == len(c)
        if not len(a):
            continue
        np.testing.assert_array_equal(a.i, c.i)
        np.testing.assert_array_equal(a.j, c.j)
        np.testing.assert_array_equal(a.fn, b.fn)  # same columns, same arithmetic
        np.testing.assert_array_equal(a.branch, c.branch)
        # total-force decomposition vs LIGGGHTS' own force_normal/force_tangential: they differ
        # only by the 6-significant-digit printing of positions (direction error dtheta) and forces
        F = np.linalg.norm(a.force, axis=1)
        bound = F * (_dtheta(c) + 2e-5)
        assert np.all(np.abs(a.fn - c.fn) <= bound)
        assert np.all(np.abs(a.ft - c.ft) <= bound)
        # the signs: fn > 0 is repulsive, and F.(x1 - x2) > 0 for those
        F_on_1 = -a.force
        np.testing.assert_array_equal(a.fn > 0, np.einsum("ij,ij->i", F_on_1, -a.branch) > 0)
        # branch length = r1 + r2 - delta (LIGGGHTS' overlap), also across the periodic boundary
        L = np.linalg.norm(c.branch, axis=1)
        np.testing.assert_allclose(L, 2 * RADIUS - c.extra["delta"], rtol=0, atol=POS_ERR)
        nper += int(c.extra["periodic"].sum())
        # contact point halfway between equal spheres (6-digit output, remapped into the box)
        assert "point" in c.columns()
        assert a.mu == 0.5 and c.time == pytest.approx(c.step * 2e-5)
        assert a.units == {"force": "N", "length": "m", "time": "s"}
    assert nper > 0, "the test scene must have periodic pairs"


def _dtheta(c, box=0.03):
    """Bound on the centre-line direction error from 6-significant-digit coordinates < box."""
    ulp = 0.5 * 10.0 ** (np.floor(np.log10(box)) - 5)
    return 2 * np.sqrt(3) * ulp / np.linalg.norm(c.branch, axis=1)


def test_branch_vectors_match_per_atom_dump(dumps):
    snaps = _load(dumps, "total")
    atoms = _read_atoms(dumps / "atoms_total.txt")
    L = np.array([0.02, 0.02, np.inf])
    for s in snaps:
        if not len(s):
            continue
        pos = atoms[s.step]
        d = pos[s.j] - pos[s.i]
        d[:, :2] -= L[:2] * np.round(d[:, :2] / L[:2])
        np.testing.assert_allclose(s.branch, d, rtol=0, atol=POS_ERR)


def _read_atoms(path):
    out = {}
    lines = path.read_text().splitlines()
    k = 0
    while k < len(lines):
        assert lines[k] == "ITEM: TIMESTEP"
        step = int(lines[k + 1])
        n = int(lines[k + 3])
        ncol = len(lines[k + 8].split()) - 2
        rows = np.array([ln.split() for ln in lines[k + 9:k + 9 + n]], dtype=float).reshape(n, ncol)
        pos = np.full((int(rows[:, 0].max(initial=0)) + 1, 3), np.nan)
        pos[rows[:, 0].astype(int)] = rows[:, 2:5]
        out[step] = pos
        k += 9 + n
    return out


def test_branch_vectors_from_atoms_dump_when_pos_is_absent(dumps):
    with pytest.raises(MaxforceError, match="force together with pos"):
        _load(dumps, "idforce")
    a = _load(dumps, "idforce", atoms=dumps / "atoms_idforce.txt")
    ref = _load(dumps, "total")
    assert [s.step for s in a] == [s.step for s in ref]
    for x, y in zip(a, ref):
        np.testing.assert_array_equal(x.i, y.i)
        # atoms are dumped with the same 6 digits as the local dump's positions
        np.testing.assert_allclose(x.branch, y.branch, rtol=0, atol=POS_ERR)
        np.testing.assert_allclose(x.fn, y.fn, rtol=0, atol=1e-12 + 2 * np.abs(y.force).max(initial=0) * 1e-4)
        if len(x):
            np.testing.assert_array_equal(x.extra["radius_i"], RADIUS)
    with pytest.raises(SourceError, match="no per-atom snapshot for time step 4000"):
        _load(dumps, "idforce", atoms=_first_step_only(dumps))


def _first_step_only(d):
    text = (d / "atoms_idforce.txt").read_text()
    k = text.index("ITEM: TIMESTEP", 1)
    p = d / "atoms_step0.txt"
    p.write_text(text[:k])
    return p


def test_wall_dumps_and_merge(dumps):
    W = maxforce.load("liggghts", dumps / "wall_split.txt", input_script=dumps / "in.split")
    last = W[-1]
    assert len(last) > 0 and last.wall.all() and (last.j == 0).all()
    # the floor carries the weight: it pushes up, the normal force is repulsive
    assert (last.fn > 0).mean() > 0.95
    assert np.all(last.branch[:, 2] < 0)
    np.testing.assert_allclose(np.linalg.norm(last.branch, axis=1), RADIUS - last.extra["delta"], rtol=0, atol=POS_ERR)
    # same contacts read through the total-force keyword set: same decomposition
    Wt = maxforce.load("liggghts", dumps / "wall_total.txt", input_script=dumps / "in.total")
    np.testing.assert_allclose(Wt[-1].fn, last.fn, rtol=0, atol=3e-5 * np.abs(Wt[-1].force).max())
    # weight balance: sum of wall normal forces ~ total weight (static pile at the end)
    m = 2500 * 4 / 3 * np.pi * RADIUS**3
    n_atoms = int(np.isfinite(_read_atoms(dumps / "atoms_split.txt")[last.step][:, 0]).sum())
    assert n_atoms == 200
    assert last.fn.sum() == pytest.approx(n_atoms * m * 9.81, rel=0.01)
    M = _load(dumps, "split", walls=dumps / "wall_split.txt")
    assert len(M[-1]) == len(_load(dumps, "split")[-1]) + len(last)
    assert M[-1].wall.sum() == len(last)


def test_keywords_mismatch_is_a_clear_error(dumps):
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", dumps / "pair_total.txt", keywords="id force")
    e = ei.value
    assert e.reason == "columns" and e.values == {"expected": 6, "found": 12}
    assert "pair_total.txt" in str(e) and "id(3) force(3)" in str(e)
    # no keywords and no deck: 12 columns are pos id force, inferred (the real dump's own set)
    inferred = maxforce.load("liggghts", dumps / "pair_total.txt")
    told = maxforce.load("liggghts", dumps / "pair_total.txt", keywords="pos id force")
    assert len(inferred) == len(told) > 1
    for a, b in zip(inferred, told):
        np.testing.assert_array_equal(a.fn, b.fn)
        np.testing.assert_array_equal(a.ft, b.ft)
    assert any("inferred from the 12 columns" in n for n in inferred[-1].provenance.notes)
    with pytest.raises(SourceError, match="keeps 3 history values .not 5., pass history_size=3"):
        maxforce.load("liggghts", dumps / "pair_default.txt", history_size=5)
    with pytest.raises(MaxforceError, match="unknown pair/gran/local keyword"):
        maxforce.load("liggghts", dumps / "pair_total.txt", keywords="id forces pos")
    with pytest.raises(MaxforceError, match="force_normal, or force together with pos"):
        maxforce.load("liggghts", dumps / "pair_total.txt", keywords="id force vel")


def test_gzip_streams_identically(dumps, tmp_path):
    src = dumps / "pair_split.txt"
    gz = tmp_path / "pair_split.txt.gz"
    gz.write_bytes(gzip.compress(src.read_bytes()))
    a = _load(dumps, "split")
    b = maxforce.load("liggghts", gz, input_script=dumps / "in.split")
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.fn, y.fn)
        np.testing.assert_array_equal(x.ft, y.ft)


# ---------------------------------------------------------------------- shared real data
@pytest.fixture(scope="module")
def fcf(shared_data):
    return shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d")


def test_force_chain_finder_dumps(fcf):
    snaps = maxforce.load("liggghts", str(fcf / "pair*.txt"), keywords="id pos delta force", mu=0.5)
    assert [s.step for s in snaps] == list(range(0, 4001, 500))
    for s in snaps:
        f = fcf / f"pair{s.step}.txt"
        lines = f.read_text().splitlines()
        assert len(s) == int(lines[3]) == len(lines) - 9
        assert s.provenance.file == str(f) and s.provenance.lines == (1, len(lines))
        if not len(s):
            continue
        assert np.all(s.fn > 0)
        # Coulomb: |ft|/fn <= mu, up to the 6-digit positions' ~1e-3
        assert s.coulomb_ratio().max() <= 1 + 2e-3
        np.testing.assert_allclose(np.linalg.norm(s.branch, axis=1), 0.005 - s.extra["delta"], atol=2e-6)
        assert s.volume is not None and s.pressure > 0  # fully periodic box
    # compression raises the pressure
    P = [s.pressure for s in snaps[1:]]
    assert all(np.diff(P) > 0)


def test_keywords_inferred_from_the_column_count(fcf):
    # no keywords= and no deck: the 13 columns fit only layouts with pos, id, force at the same
    # columns, so those are read (the 13th left unread), and equal the keyworded read
    told = maxforce.load("liggghts", fcf / "pair2000.txt", keywords=KW)[0]
    (s,) = maxforce.load("liggghts", fcf / "pair2000.txt")
    assert len(s) == len(told) > 100
    np.testing.assert_array_equal(s.fn, told.fn)
    np.testing.assert_array_equal(s.ft, told.ft)
    np.testing.assert_array_equal(s.branch, told.branch)
    assert "delta" not in s.extra
    note = next(n for n in s.provenance.notes if "inferred" in n)
    assert "pos id force" in note and "delta" in note and "contactArea" in note


def test_inferred_layout_refuses_an_ambiguous_count():
    from maxforce_sources.liggghts.script import columns, infer_layout
    # 12 = pos id force exactly; 13 = pos id force + one 1-wide block, used columns agree
    assert infer_layout(12) == ({"pos": slice(0, 6), "id": slice(6, 9), "force": slice(9, 12)}, ["pos id force"])
    cols, cands = infer_layout(13)
    assert cols["force"] == slice(9, 12) and len(cands) == 3
    # 18 columns: pos id force + force_normal (3) or + torque (3) or ... : not one layout
    assert infer_layout(18) is None
    # every candidate the count fits really is that wide
    for n in range(12, 30):
        got = infer_layout(n)
        if got is not None:
            assert all(columns(k)[1] == n for k in got[1])


def test_a_wrong_inferred_layout_fails_on_the_ids(real_text, tmp_path):
    # the same 13-column header over rows whose 'id' columns are not integers (e.g. a dump of
    # pos force torque + 1 column): the id check stops it, nothing is read silently
    lines = real_text.splitlines(keepends=True)
    rows = [" ".join(f"{float(v) + 0.37:.6g}" if 6 <= k < 9 else v for k, v in enumerate(line.split())) + "\n"
            for line in lines[9:]]
    p = _write(tmp_path, "".join(lines[:9] + rows))
    with pytest.raises(SourceError, match="particle ids must be"):
        maxforce.load("liggghts", p)


def test_per_atom_dump_is_rejected_with_a_reason(fcf):
    with pytest.raises(SourceError, match="per-atom dump"):
        maxforce.load("liggghts", fcf / "compress500.liggghts")


# ---------------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def real_text(fcf):
    return (fcf / "pair1000.txt").read_text()


def _write(tmp_path, text, name="bad.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


KW = "id pos delta force"


def test_truncated_file(real_text, tmp_path):
    lines = real_text.splitlines(keepends=True)
    p = _write(tmp_path, "".join(lines[:-10]))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "truncated" and ei.value.values["expected"] == 109 and ei.value.values["found"] == 99
    with pytest.warns(SourceWarning, match="1 truncated"):
        (s,) = maxforce.load("liggghts", p, keywords=KW, errors="warn")
    assert len(s) == 99 and s.provenance.dropped == {"truncated": 10}


def test_count_header_disagrees(real_text, tmp_path):
    two = real_text + real_text.replace("ITEM: TIMESTEP\n1000", "ITEM: TIMESTEP\n1001")
    p = _write(tmp_path, two.replace("ENTRIES\n109", "ENTRIES\n108", 1))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "count_mismatch" and ei.value.line == 9 + 108 + 1
    p = _write(tmp_path, two.replace("ENTRIES\n109", "ENTRIES\n110", 1))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "count_mismatch" and "fewer rows" in str(ei.value)


def test_non_numeric_and_short_rows(real_text, tmp_path):
    lines = real_text.splitlines(keepends=True)
    bad = lines.copy()
    bad[20] = bad[20].replace(" 0 ", " zero ", 1)
    p = _write(tmp_path, "".join(bad))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.line == 21 and ei.value.reason == "non_numeric" and "'zero'" in str(ei.value)
    bad = lines.copy()
    bad[30] = " ".join(bad[30].split()[:-1]) + "\n"
    p = _write(tmp_path, "".join(bad))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.line == 31 and ei.value.reason == "columns" and "12 fields where 13" in str(ei.value)
    with pytest.warns(SourceWarning, match="skipped 1 malformed"):
        (s,) = maxforce.load("liggghts", p, keywords=KW, errors="warn")
    assert len(s) == 108 and s.provenance.dropped == {"malformed": 1}
    assert s.provenance.rows_in == 109


def test_duplicate_and_empty_steps(real_text, fcf, tmp_path):
    p = _write(tmp_path, real_text + real_text)
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "duplicate_frame" and ei.value.line == 9 + 109 + 1
    with pytest.warns(SourceWarning, match=r"109 row\(s\) of 1 repeated time step\(s\) left out"):
        assert len(maxforce.load("liggghts", p, keywords=KW, duplicates="first")) == 1
    assert len(maxforce.load("liggghts", p, keywords=KW, duplicates="keep")) == 2
    # across files as well
    with pytest.raises(SourceError, match="appears twice"):
        maxforce.load("liggghts", [fcf / "pair1000.txt", p], keywords=KW)
    files = [fcf / "pair0.txt", fcf / "pair500.txt"]
    assert [len(s) for s in maxforce.load("liggghts", files, keywords=KW)] == [0, 56]
    assert [len(s) for s in maxforce.load("liggghts", files, keywords=KW, empty="skip")] == [56]
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", files, keywords=KW, empty="raise")
    assert ei.value.reason == "empty"


def test_negative_normal_forces_are_kept_and_flagged(dumps):
    snaps = _load(dumps, "split")
    neg = sum(int(s.negative.sum()) for s in snaps)
    assert neg > 0  # colliding spheres: viscous damping makes some attractive
    s = next(s for s in snaps if s.negative.any())
    assert any("fn < 0 kept" in n for n in s.provenance.notes)
    assert len(s.select(negative=False)) == len(s) - int(s.negative.sum())


# ---------------------------------------------------------------------- fuzzing
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans())
def test_fuzz_mutated_real_dump(real_text, tmp_path, muts, lenient):
    path = tmp_path / "fuzz.txt"
    path.write_bytes(mutate(real_text.encode(), muts))
    check_rule("liggghts", path, keywords=KW, errors="warn" if lenient else "raise")


# ---------------------------------------------------------------------- memory-flat streaming
def _big(tmp_path, real_text, copies):
    lines = real_text.splitlines(keepends=True)
    head, body = lines[:9], lines[9:]
    out = tmp_path / f"big{copies}.txt"
    with open(out, "w") as f:
        for c in range(copies):
            h = head.copy()
            h[1] = f"{c}\n"
            h[3] = f"{len(body) * 20}\n"
            f.writelines(h)
            for _ in range(20):
                f.writelines(body)
    return out


def _peak(path):
    gc.collect()
    tracemalloc.start()
    n = 0
    for s in maxforce.iter_load("liggghts", path, keywords=KW):
        n += len(s)
        del s
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, n


def test_streaming_memory_is_flat(real_text, tmp_path):
    small = _big(tmp_path, real_text, 5)
    large = _big(tmp_path, real_text, 60)  # 12x the rows, 130k rows
    p_small, n_small = _peak(small)
    p_large, n_large = _peak(large)
    assert n_large == 12 * n_small
    assert p_large < 1.5 * p_small + 256 * 1024, (p_small, p_large)
    # and the large file's text is much bigger than what was ever held
    assert large.stat().st_size > 5 * p_large
