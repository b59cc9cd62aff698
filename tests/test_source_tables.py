"""The table and pegs sources on the shared experimental data, bad input, and fuzzing."""
from __future__ import annotations


import numpy as np
import pytest
from conftest import shared_dataset
from fuzzing import check_rule, mutate, mutations
from hypothesis import HealthCheck, given, settings, strategies as st

import maxforce
from maxforce import MaxforceError
from maxforce.errors import SourceError, SourceWarning


@pytest.fixture(scope="module")
def step09(shared_data):
    p = shared_data / "pegs2_step09_testdata" / "Adjacency_list.txt"
    if not p.exists():
        pytest.skip("pegs2_step09_testdata not in ../shared/data")
    return p


def _raw(path, delimiter=","):
    return np.loadtxt(path, delimiter=delimiter)


# ---------------------------------------------------------------------- PeGS2 adjacency lists
def test_pegs2_both_sides_is_the_raw_table(step09):
    raw = _raw(step09)
    snaps = maxforce.load("pegs", step09, symmetrize="both", mu=0.5)
    assert [s.step for s in snaps] == [1, 2, 3, 4]
    assert [len(s) for s in snaps] == [58, 60, 55, 59]
    allc = maxforce.contacts.concatenate(snaps)
    np.testing.assert_array_equal(allc.fn, raw[:, 4])
    np.testing.assert_array_equal(allc.ft, np.abs(raw[:, 3]))
    np.testing.assert_array_equal(allc.extra["ft_signed"], raw[:, 3])
    np.testing.assert_array_equal(allc.i, raw[:, 1].astype(int))
    np.testing.assert_array_equal(allc.wall, raw[:, 2] == -1)
    assert [int(s.wall.sum()) for s in snaps] == [8, 8, 9, 9]
    assert sum(int(s.negative.sum()) for s in snaps) == int((raw[:, 4] < 0).sum()) > 0
    assert snaps[0].units == {"force": "N"} and snaps[0].provenance.source == "pegs"
    assert "symmetrize='both'" in snaps[0].provenance.notes[0]
    assert snaps[1].provenance.lines == (59, 118)


def test_pegs2_average_matches_independent_pairing(step09):
    raw = _raw(step09)
    snaps = maxforce.load("pegs", step09)
    for s in snaps:
        rows = raw[raw[:, 0] == s.step]
        sides = {}
        walls = []
        for fr, a, b, ft, fn in rows:
            if b == -1:
                walls.append((int(a), fn, abs(ft)))
            else:
                sides.setdefault((int(min(a, b)), int(max(a, b))), []).append((fn, abs(ft)))
        pp = s.select(walls=False)
        got = {(int(i), int(j)): (fn, ft) for i, j, fn, ft in zip(pp.i, pp.j, pp.fn, pp.ft)}
        assert set(got) == set(sides)
        for k, v in sides.items():
            assert got[k][0] == pytest.approx(np.mean([x[0] for x in v]), rel=1e-15)
            assert got[k][1] == pytest.approx(np.mean([x[1] for x in v]), rel=1e-15)
        w = s.select(walls=True)
        assert sorted(zip(w.i.tolist(), w.fn.tolist())) == sorted((a, fn) for a, fn, _ in walls)
        # nothing lost: the per-side values are kept
        assert np.all(pp.extra["sides"] == 2)
        assert len(s) + int((pp.extra["sides"] == 2).sum()) == len(rows)
        assert f"{len(rows)} rows -> {len(s)} contacts" in s.provenance.notes[0]


def test_pegs2_annulus_and_duplicated_frame(shared_data, tmp_path):
    d = shared_data / "pegs2_annulus_carmlingling"
    files = sorted(d.glob("*_Adjacency.txt"))
    if not files:
        pytest.skip("pegs2_annulus_carmlingling not in ../shared/data")
    both = maxforce.load("pegs", files, symmetrize="both")
    assert [s.step for s in both] == [5, 6, 7]
    assert [len(s) for s in both] == [2057, 1965, 1639]
    assert [int(s.negative.sum()) for s in both] == [225, 254, 278]
    avg = maxforce.load("pegs", files[0])[0]
    # SOURCES.md: 2054 of the 2057 rows of frame 5 have their reciprocal
    assert int((avg.extra["sides"] == 2).sum()) == 2054 // 2 and int((avg.extra["sides"] == 1).sum()) == 3
    # each one-sided contact counts 1 row, each two-sided 2 rows
    assert int(avg.extra["sides"].sum()) == 2057
    # the upstream repo's Adjacency_list.txt concatenates frame 5 twice: a duplicate frame
    cat = tmp_path / "Adjacency_list.txt"
    cat.write_bytes(files[0].read_bytes() + files[1].read_bytes() + files[0].read_bytes())
    with pytest.raises(SourceError) as ei:
        maxforce.load("pegs", cat)
    assert ei.value.reason == "duplicate_frame" and ei.value.line == 2057 + 1965 + 1
    with pytest.warns(SourceWarning, match=r"2057 row\(s\) of 1 repeated frame\(s\) left out .*frame\(s\) 5$"):
        assert [s.step for s in maxforce.load("pegs", cat, duplicates="first")] == [5, 6]
    assert [s.step for s in maxforce.load("pegs", cat, duplicates="keep")] == [5, 6, 5]


def test_rigidlibrary_annulus_is_pre_symmetrized(shared_data):
    p = shared_data / "rigidlibrary_annulus_photoelastic" / "230502_run6" / "Adjacency_list.txt"
    if not p.exists():
        pytest.skip("rigidlibrary_annulus_photoelastic not in ../shared/data")
    it = maxforce.iter_load("pegs", p)
    s = next(it)
    assert s.step == 1
    fs = s.extra["fn_sides"]
    np.testing.assert_array_equal(fs[:, 0], fs[:, 1])  # both directions identical in this data set
    assert int(s.negative.sum()) == 182 // 2


# ---------------------------------------------------------------------- PeGS1 matrices and bonds
@pytest.fixture(scope="module")
def square(shared_data):
    return shared_dataset(shared_data, "rigidlibrary_square_shear_pegs1")


def test_pegs1_matrix_and_bonds_agree(square):
    N = np.loadtxt(square / "DSC05384_solved_Tracke_NormWeightedAdjacencyMatrix.dlm", delimiter=",")
    T = np.loadtxt(square / "DSC05384_solved_Tracke_TanWeightedAdjacencyMatrix.dlm", delimiter=",")
    both = maxforce.load("pegs", square / "DSC05384_solved_Tracke_NormWeightedAdjacencyMatrix.dlm",
                         symmetrize="both")[0]
    assert len(both) == int(((N != 0) | (T != 0)).sum())
    np.testing.assert_array_equal(both.fn, N[both.i, both.j])
    np.testing.assert_array_equal(both.ft, np.abs(T[both.i, both.j]))
    (bonds,) = maxforce.load("pegs", square / "DSC05384_solved_Tracke_bonds.txt")
    assert len(bonds) == 785 and np.all(bonds.i > bonds.j)
    np.testing.assert_array_equal(bonds.fn, N[bonds.i, bonds.j])
    assert any("nothing to symmetrize" in n for n in bonds.provenance.notes)
    avg = maxforce.load("pegs", square / "DSC05384_solved_Tracke_NormWeightedAdjacencyMatrix.dlm")[0]
    nz = (N != 0) | (T != 0)
    pairs = nz | nz.T
    assert len(avg) == int(np.triu(pairs, 1).sum())
    two = avg.extra["sides"] == 2
    np.testing.assert_allclose(avg.fn[two], 0.5 * (N[avg.i[two], avg.j[two]] + N[avg.j[two], avg.i[two]]), rtol=1e-15)
    assert len(maxforce.load("pegs", str(square / "*_bonds.txt"))) == 14


def test_pegs_matrix_errors(tmp_path):
    (tmp_path / "a_NormWeightedAdjacencyMatrix.dlm").write_text("0,1\n1,0\n")
    with pytest.raises(SourceError, match="cannot open"):
        maxforce.load("pegs", tmp_path / "a_NormWeightedAdjacencyMatrix.dlm")
    (tmp_path / "a_TanWeightedAdjacencyMatrix.dlm").write_text("0,1,0\n1,0,0\n0,0,0\n")
    with pytest.raises(SourceError, match="2x2 but tangential"):
        maxforce.load("pegs", tmp_path / "a_NormWeightedAdjacencyMatrix.dlm")
    (tmp_path / "b_NormWeightedAdjacencyMatrix.dlm").write_text("0,1,0\n1,0,0\n")
    (tmp_path / "b_TanWeightedAdjacencyMatrix.dlm").write_text("0,1,0\n1,0,0\n")
    with pytest.raises(SourceError, match="square"):
        maxforce.load("pegs", tmp_path / "b_NormWeightedAdjacencyMatrix.dlm")


# ---------------------------------------------------------------------- generic tables
def test_table_on_simulation_contacts(shared_data):
    p = shared_data / "rigidlibrary_sim_frictional_disks_2d" / "Contact5000.dat"
    if not p.exists():
        pytest.skip("rigidlibrary_sim_frictional_disks_2d not in ../shared/data")
    raw = np.loadtxt(p)
    (s,) = maxforce.load("table", p, names="I J nx ny fullmobi fn fts fte".split(), fn="fn", ft="fts",
                         i="I", j="J", sliding="fullmobi", mu=0.1, extra=["nx", "ny"])
    assert len(s) == 1928 == raw.shape[0]
    np.testing.assert_array_equal(s.fn, raw[:, 5])
    np.testing.assert_array_equal(s.ft, np.abs(raw[:, 6]))
    np.testing.assert_array_equal(s.sliding, raw[:, 4] == 1)
    # the spring part obeys Coulomb exactly (mu = 0.1) and sliding contacts sit on the cone
    assert s.coulomb_ratio().max() <= 1 + 1e-12
    assert np.all(s.coulomb_ratio()[s.sliding] > 0.99)
    # index columns work as well as names
    (t,) = maxforce.load("table", p, fn=5, ft=6)
    np.testing.assert_array_equal(t.fn, s.fn)


def test_table_force_and_angle(step09, tmp_path):
    raw = _raw(step09)
    F = np.hypot(raw[:, 3], raw[:, 4])
    alpha = np.arctan2(raw[:, 3], raw[:, 4])
    p = tmp_path / "forces.tsv"
    with open(p, "w") as f:
        f.write("# PeGS-style |F| and alpha, degrees\nframe\tid1\tid2\tF\talpha_deg\n")
        for r, a, fm in zip(raw, np.rad2deg(alpha), F):
            f.write(f"{int(r[0])}\t{int(r[1])}\t{int(r[2])}\t{float(fm)!r}\t{float(a)!r}  # trailing comment\n")
    snaps = maxforce.load("table", p, force="F", angle="alpha_deg", angle_unit="deg", frame="frame",
                          i="id1", j="id2", wall_id=-1, units={"force": "N"})
    assert [len(s) for s in snaps] == [58, 60, 55, 59]
    allc = maxforce.contacts.concatenate(snaps)
    np.testing.assert_allclose(allc.fn, raw[:, 4], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(allc.ft, np.abs(raw[:, 3]), rtol=1e-9, atol=1e-15)
    assert allc.wall.sum() == 34


def _csv(tmp_path, text, name="t.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_table_errors_name_file_line_and_problem(tmp_path):
    p = _csv(tmp_path, "fn,ft,frame\n1,0.1,0\n2,0.2,0\n3,x,1\n")
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", p, fn="fn", ft="ft", frame="frame")
    e = ei.value
    assert e.line == 4 and e.reason == "non_numeric" and "'x'" in str(e) and e.file == str(p)
    with pytest.warns(SourceWarning, match="skipped 1 malformed"):
        snaps = maxforce.load("table", p, fn="fn", ft="ft", frame="frame", errors="warn")
    assert [len(s) for s in snaps] == [2]
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", p, fn="f_n", ft="ft")
    assert ei.value.reason == "unknown_column" and "['fn', 'ft', 'frame']" in str(ei.value)
    with pytest.raises(SourceError, match="out of range"):
        maxforce.load("table", p, fn=0, ft=7)
    q = _csv(tmp_path, "1,0.1\n2,0.2,5\n", "short.csv")
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", q, fn=0, ft=1)
    assert ei.value.line == 2 and ei.value.reason == "columns"
    r = _csv(tmp_path, "0,1,2\n0,2,2\n1,1,2\n0,3,2\n", "dup.csv")
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", r, frame=0, fn=1, ft=2)
    assert ei.value.reason == "duplicate_frame" and ei.value.line == 4
    e = _csv(tmp_path, "# only a comment\n\n", "empty.csv")
    (s,) = maxforce.load("table", e, fn=0, ft=1)
    assert len(s) == 0 and s.provenance.rows_in == 0
    with pytest.raises(SourceError, match="no data rows"):
        maxforce.load("table", e, fn=0, ft=1, empty="raise")
    with pytest.raises(MaxforceError, match="either fn= and ft="):
        maxforce.load("table", p, fn="fn", ft="ft", force="fn", angle="ft")
    n = _csv(tmp_path, "1,inf\n", "inf.csv")
    with pytest.raises(SourceError, match="non-finite"):
        maxforce.load("table", n, fn=0, ft=1)
    ids = _csv(tmp_path, "1.5,2,1,0\n", "ids.csv")
    with pytest.raises(SourceError, match="integers"):
        maxforce.load("table", ids, i=0, j=1, fn=2, ft=3)


def test_table_negative_and_over_coulomb_are_flagged_not_dropped(tmp_path):
    p = _csv(tmp_path, "fn ft\n1 0.1\n-0.5 0.1\n1 0.9\n")
    (s,) = maxforce.load("table", p, fn="fn", ft="ft", mu=0.5)
    assert len(s) == 3 and s.negative.tolist() == [False, True, False]
    assert s.over_coulomb().tolist() == [False, True, True]
    notes = " ".join(s.provenance.notes)
    assert "1 contact(s) with fn < 0 kept" in notes and "2 contact(s) with ft > mu fn kept" in notes
    # the note counts what Contacts.over_coulomb() flags, at one tolerance: an overrun of
    # 1e-7 (printed-digit rounding) is neither, 1e-5 is both
    p = _csv(tmp_path, "fn ft\n1 0.50000005\n1 0.500005\n1 0.5\n")
    (s,) = maxforce.load("table", p, fn="fn", ft="ft", mu=0.5)
    assert s.over_coulomb().tolist() == [False, True, False]
    assert "1 contact(s) with ft > mu fn kept" in " ".join(s.provenance.notes)


# ---------------------------------------------------------------------- fuzzing
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans(), sym=st.sampled_from(["average", "both"]))
def test_fuzz_pegs_adjacency(step09, tmp_path, muts, lenient, sym):
    path = tmp_path / "Adjacency_list.txt"
    path.write_bytes(mutate(step09.read_bytes()[:3000], muts))
    # 'average' merges the two sides of a contact: rows and contacts are not one to one
    check_rule("pegs", path, one_row_per_contact=sym == "both", symmetrize=sym,
               errors="warn" if lenient else "raise", duplicates="keep")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans())
def test_fuzz_pegs1_bonds(square, tmp_path, muts, lenient):
    path = tmp_path / "X_bonds.txt"
    path.write_bytes(mutate((square / "DSC05384_solved_Tracke_bonds.txt").read_bytes()[:4000], muts))
    check_rule("pegs", path, errors="warn" if lenient else "raise")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans())
def test_fuzz_pegs1_matrix(square, tmp_path, muts, lenient):
    norm = sorted(square.glob("*_NormWeightedAdjacencyMatrix.dlm"))[0]
    tan = norm.with_name(norm.name.replace("Norm", "Tan"))
    path = tmp_path / "X_NormWeightedAdjacencyMatrix.dlm"
    path.write_bytes(mutate(norm.read_bytes(), muts))
    (tmp_path / "X_TanWeightedAdjacencyMatrix.dlm").write_bytes(tan.read_bytes())
    check_rule("pegs", path, one_row_per_contact=False, errors="warn" if lenient else "raise")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans(), frame=st.booleans())
def test_fuzz_table(step09, tmp_path, muts, lenient, frame):
    path = tmp_path / "t.csv"
    path.write_bytes(mutate(b"frame,i,j,ft,fn\n" + step09.read_bytes()[:3000], muts))
    check_rule("table", path, fn="fn", ft="ft", i="i", j="j", wall_id=-1, frame="frame" if frame else None,
               errors="warn" if lenient else "raise", duplicates="keep")
