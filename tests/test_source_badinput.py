"""Bad input to the readers (issue 12, parts 2-4): nothing lost without a count, no hang, no raw
exception. Each case is built by hand so the right answer is known exactly."""
from __future__ import annotations

import gzip
import warnings

import numpy as np
import pytest
from conftest import shared_dataset

import maxforce
from maxforce import MaxforceError
from maxforce.errors import SourceError, SourceWarning


def _w(tmp_path, name, text, encoding="utf-8"):
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding=encoding)
    return p


def _load(*a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SourceWarning)
        return maxforce.load(*a, **kw)


# ---------------------------------------------------------------------- empty files
@pytest.mark.parametrize("source", ["liggghts", "mercurydpm"])
@pytest.mark.parametrize("content", ["", "  \n\n\t\n", "gz"])
def test_an_empty_file_is_never_silent(tmp_path, source, content):
    if content == "gz":
        p = tmp_path / "empty.gz"
        with gzip.open(p, "wb"):
            pass
    else:
        p = _w(tmp_path, "empty.txt", content)
    with pytest.raises(SourceError) as ei:
        maxforce.load(source, p, empty="raise")
    assert ei.value.reason == "empty" and ei.value.file == str(p)
    (s,) = maxforce.load(source, p)  # empty="keep": an empty snapshot that says so
    assert len(s) == 0 and s.provenance.file == str(p) and "empty file" in s.provenance.notes[0]
    assert maxforce.load(source, p, empty="skip") == []


# ---------------------------------------------------------------------- table reader
def test_table_warn_counts_skipped_rows_per_snapshot(tmp_path):
    p = _w(tmp_path, "t.csv", "f,fn,ft\n1,1,0.1\n1,x,0.2\n2,2,0.3\n2,bad\n2,nan,1\n3,1,1\n")
    with pytest.warns(SourceWarning, match="skipped 2 malformed row"):
        snaps = maxforce.load("table", p, fn="fn", ft="ft", frame="f", errors="warn")
    got = [(s.step, len(s), s.provenance.rows_in, dict(s.provenance.dropped)) for s in snaps]
    assert got == [(1, 1, 2, {"malformed": 1}), (2, 1, 3, {"malformed": 1, "non_finite": 1}), (3, 1, 1, {})]


def test_table_header_true_on_data_and_utf8_bom(tmp_path):
    p = _w(tmp_path, "nh.csv", "1,0.1\n2,0.3\n")
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", p, fn=0, ft=1, header=True)
    assert ei.value.reason == "header" and ei.value.line == 1
    assert [len(s) for s in maxforce.load("table", p, fn=0, ft=1)] == [2]
    b = _w(tmp_path, "bom.csv", "fn,ft\n1,0.1\n2,0.3\n", encoding="utf-8-sig")
    assert b.read_bytes()[:3] == b"\xef\xbb\xbf"
    (s,) = maxforce.load("table", b, fn="fn", ft="ft")
    np.testing.assert_array_equal(s.fn, [1.0, 2.0])


@pytest.mark.parametrize("opt, value", [("mu", "abc"), ("mu", -0.1), ("mu", float("nan")), ("scale", 0),
                                        ("scale", -2.0), ("scale", float("inf")), ("chunk_lines", 0),
                                        ("chunk_lines", 2.5), ("errors", "Warn"), ("angle_unit", "degrees"),
                                        ("units", "N")])
def test_table_options_are_validated_before_reading(tmp_path, opt, value):
    p = _w(tmp_path, "t.csv", "fn,ft\n1,0.1\n")
    with pytest.raises(MaxforceError, match=opt):
        maxforce.load("table", p, fn="fn", ft="ft", **{opt: value})


def test_degrees_read_as_radians_warn(tmp_path):
    p = _w(tmp_path, "deg.csv", "F,a\n1,30\n2,45\n")
    with pytest.warns(SourceWarning, match="degrees"):
        maxforce.load("table", p, force="F", angle="a")
    with warnings.catch_warnings():
        warnings.simplefilter("error", SourceWarning)
        (s,) = maxforce.load("table", p, force="F", angle="a", angle_unit="deg")
    np.testing.assert_allclose(s.fn, [np.cos(np.pi / 6), 2 * np.cos(np.pi / 4)], rtol=1e-15)


# ---------------------------------------------------------------------- PeGS consistency
def test_pegs2_self_contacts_raise_or_are_counted(tmp_path):
    p = _w(tmp_path, "Adjacency_list.txt", "1,1,2,0.1,1.0\n1,2,1,0.3,3.0\n1,3,3,0.1,1.0\n1,4,-1,0.0,2.0\n")
    with pytest.raises(SourceError) as ei:
        maxforce.load("pegs", p)
    assert ei.value.reason == "self_contact" and ei.value.line == 3
    (s,) = _load("pegs", p, errors="warn")
    assert s.provenance.dropped == {"self_contact": 1} and s.provenance.rows_in == 4
    assert len(s) == 2 and s.fn.tolist() == [2.0, 2.0]  # the averaged pair, the wall row


def test_pegs_bonds_row_repeated_raises_or_is_counted(tmp_path):
    p = _w(tmp_path, "X_bonds.txt", "2 1 0 0.1 1.0\n3 1 0 0.1 1.0\n1 2 0 0.1 1.0\n")
    with pytest.raises(SourceError) as ei:
        maxforce.load("pegs", p)
    assert ei.value.reason == "duplicate_row" and ei.value.line == 3
    (s,) = _load("pegs", p, errors="warn")
    assert len(s) == 2 and s.provenance.dropped == {"duplicate_row": 1} and s.provenance.rows_in == 3


def test_pegs_more_than_two_sides_counted(tmp_path):
    p = _w(tmp_path, "Adjacency_list.txt", "1,1,2,0.1,1.0\n1,2,1,0.1,3.0\n1,1,2,0.1,9.0\n")
    with pytest.raises(SourceError, match="appears 3 times"):
        maxforce.load("pegs", p)
    (s,) = _load("pegs", p, errors="warn")
    assert s.fn.tolist() == [2.0] and s.provenance.dropped == {"duplicate_row": 1}


def test_pegs1_matrix_nan_and_diagonal(tmp_path):
    N = np.array([[np.nan, 1.0, 0.0], [1.0, 0.0, 2.0], [0.0, 2.0, 4.0]])
    T = np.array([[0.0, 0.1, 0.0], [0.1, 0.0, 0.2], [0.0, 0.2, 0.0]])
    np.savetxt(tmp_path / "A_NormWeightedAdjacencyMatrix.dlm", N, delimiter=",")
    np.savetxt(tmp_path / "A_TanWeightedAdjacencyMatrix.dlm", T, delimiter=",")
    p = tmp_path / "A_NormWeightedAdjacencyMatrix.dlm"
    with pytest.raises(SourceError) as ei:
        maxforce.load("pegs", p)
    assert ei.value.reason == "non_finite" and ei.value.line == 1
    with pytest.warns(SourceWarning, match="non finite"):
        (s,) = maxforce.load("pegs", p, errors="warn")
    assert s.provenance.dropped == {"non_finite": 1, "self_contact": 1}
    assert sorted(zip(s.i.tolist(), s.j.tolist())) == [(0, 1), (1, 2)] and s.fn.tolist() == [1.0, 2.0]


# ---------------------------------------------------------------------- MercuryDPM
@pytest.fixture(scope="module")
def hopper(shared_data):
    return (shared_dataset(shared_data, "mercurydpm_fstat_selftests") / "hopper_3d_demo.fstat").read_text()


def _edit_row(text, col, f):
    lines = text.splitlines(keepends=True)
    k = next(n for n, ln in enumerate(lines) if n > 5 and ln.strip() and not ln.startswith("#"))
    t = lines[k].split()
    t[col] = f(t[col])
    lines[k] = " ".join(t) + "\n"
    return "".join(lines), k + 1


def test_mercurydpm_nan_force(tmp_path, hopper):
    text, line = _edit_row(hopper, 8, lambda v: "nan")
    p = _w(tmp_path, "nan.fstat", text)
    with pytest.raises(SourceError) as ei:
        maxforce.load("mercurydpm", p)
    assert ei.value.reason == "non_finite" and ei.value.line == line
    snaps = _load("mercurydpm", p, errors="warn", pairs="both")
    ref = _load("mercurydpm", _w(tmp_path, "ok.fstat", hopper), pairs="both")
    s = next(s for s in snaps if s.provenance.dropped)
    r = next(r for r in ref if r.time == s.time)
    assert s.provenance.dropped == {"non_finite": 1} and len(s) == len(r) - 1 and s.provenance.rows_in == len(r)


def test_mercurydpm_pair_rows_that_disagree(tmp_path, hopper):
    text, line = _edit_row(hopper, 8, lambda v: repr(3 * float(v)))
    p = _w(tmp_path, "mm.fstat", text)
    with pytest.raises(SourceError) as ei:
        maxforce.load("mercurydpm", p)
    assert ei.value.reason == "pair_mismatch" and "disagree" in str(ei.value)
    with pytest.warns(SourceWarning, match="1 particle pair"):
        snaps = maxforce.load("mercurydpm", p, errors="warn")
    assert any("disagree" in n for s in snaps for n in s.provenance.notes)


# ---------------------------------------------------------------------- LIGGGHTS
KW = "id pos delta force"


@pytest.fixture(scope="module")
def pair1000(shared_data):
    return (shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d") / "pair1000.txt").read_text()


def test_liggghts_truncated_snapshot_inside_a_dump_is_kept_with_warn(tmp_path, shared_data, pair1000):
    other = (shared_data / "liggghts_forcechainfinder_compression2d" / "pair1500.txt").read_text()
    lines = pair1000.splitlines(keepends=True)
    p = _w(tmp_path, "mid.txt", "".join(lines[:9 + 30]) + other)
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "count_mismatch" and ei.value.line == 40
    with pytest.warns(SourceWarning, match="1 truncated"):
        a, b = maxforce.load("liggghts", p, keywords=KW, errors="warn")
    full = maxforce.load("liggghts", _w(tmp_path, "o.txt", other), keywords=KW)[0]
    assert (a.step, len(a), a.provenance.rows_in, a.provenance.dropped) == (1000, 30, 109, {"truncated": 79})
    assert b.step == full.step and np.array_equal(b.fn, full.fn)


@pytest.mark.parametrize("value", ["-3", "3.5"])
def test_liggghts_ids_must_be_nonnegative_integers(tmp_path, pair1000, value):
    lines = pair1000.splitlines(keepends=True)
    t = lines[12].split()
    t[6] = value                          # id1 (after the 6 pos columns)
    lines[12] = " ".join(t) + " \n"
    p = _w(tmp_path, "ids.txt", "".join(lines))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=KW)
    assert ei.value.reason == "bad_id" and ei.value.line == 13 and value in str(ei.value)


@pytest.mark.parametrize("opt, value", [("chunk_rows", 0), ("chunk_rows", -5), ("chunk_rows", 1.5),
                                        ("history_size", -1), ("mu", "abc"), ("timestep", 0.0),
                                        ("volume", -1.0), ("errors", None)])
def test_liggghts_numbers_that_drive_loops_are_validated(tmp_path, opt, value):
    p = _w(tmp_path, "x.txt", "")
    with pytest.raises(MaxforceError, match=opt if opt != "errors" else "errors"):
        maxforce.load("liggghts", p, **{opt: value})


def test_liggghts_small_chunks_read_the_same(pair1000, tmp_path):
    p = _w(tmp_path, "p.txt", pair1000)
    (a,) = maxforce.load("liggghts", p, keywords=KW)
    (b,) = maxforce.load("liggghts", p, keywords=KW, chunk_rows=1)
    assert np.array_equal(a.fn, b.fn) and np.array_equal(a.ft, b.ft)


@pytest.mark.parametrize("opt, value", [("sep", 5), ("sep", ""), ("comment", 5), ("header", "yes"), ("wall_id", "x"),
                                        ("extra", [None])])
def test_table_option_types(tmp_path, opt, value):
    p = _w(tmp_path, "t.csv", "fn,ft,i,j\n1,0.1,1,2\n")
    with pytest.raises(MaxforceError, match=opt):
        maxforce.load("table", p, fn="fn", ft="ft", i="i", j="j", **{opt: value})


def test_liggghts_option_types_and_an_empty_file_list(tmp_path):
    p = _w(tmp_path, "x.txt", "")
    with pytest.raises(MaxforceError, match="keywords must be"):
        maxforce.load("liggghts", p, keywords=5)
    with pytest.raises(MaxforceError, match="units must be"):
        maxforce.load("liggghts", p, units=5)
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", [])
    assert ei.value.reason == "not_found" and "empty" in str(ei.value)


@pytest.mark.parametrize("damage", ["magic_only", "cut"])
@pytest.mark.parametrize("source, text, opts", [
    ("table", "fn,ft\n" + "1,0.1\n2,0.3\n3,0.2\n" * 50, {"fn": "fn", "ft": "ft"}),
    ("pegs", None, {}),
], ids=["table", "pegs"])
def test_damaged_gzip_is_a_source_error(tmp_path, source, text, opts, damage):
    """A file that starts with gzip's magic bytes but is not a whole gzip stream (a flipped
    header, a cut download) raises SourceError naming the file, never gzip's EOFError,
    BadGzipFile or zlib.error (found by the fuzzer on the PeGS reader)."""
    import gzip
    if text is None:
        text = "".join(f"{i} {i + 1} 1.0 0.1 0.0 0.5 0.5\n" for i in range(1, 200))
    path = tmp_path / ("forces.csv" if source == "table" else "Adjacency_list.txt")
    raw = gzip.compress(text.encode())
    path.write_bytes(b"\x1f\x8b" + text.encode() if damage == "magic_only" else raw[: len(raw) // 2])
    with pytest.raises(maxforce.errors.SourceError) as e:   # any other exception fails too
        maxforce.load(source, path, **opts)
    assert str(path) in str(e.value) and e.value.reason == "format"


def test_unknown_option_is_named_before_reading(tmp_path):
    """A misspelled option is an ArgumentError naming it and the close match, raised before
    any file is opened (the file here does not exist), not Python's TypeError."""
    with pytest.raises(maxforce.errors.ArgumentError, match="symmetrize") as e:
        maxforce.load("pegs", tmp_path / "missing.txt", symetrize="both")
    assert e.value.value == ["symetrize"]
    with pytest.raises(maxforce.errors.ArgumentError, match="input_script"):
        maxforce.load("liggghts", tmp_path / "missing.txt", input_scrpt="in.deck")
