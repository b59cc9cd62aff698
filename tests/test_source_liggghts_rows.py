"""The compiled row parser of the LIGGGHTS reader (sources/liggghts/rows.py): every value is
float()'s bit for bit, fast path or not; malformed rows are reported with their line number
whatever the chunk and read-buffer boundaries; the fast path really covers LIGGGHTS' output."""
from __future__ import annotations

import gzip
import io
import re
import struct

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import maxforce
from maxforce.errors import SourceError, SourceWarning
from maxforce_sources.liggghts import rows as R

KW = "id pos delta force"   # 13 columns: pos(6) id(3) force(3) delta(1)


def _reader(data: bytes, piece=1 << 18):
    r = R.Reader(io.BytesIO(data), "mem.txt")
    r.PIECE = piece
    return r


def _bits(x):
    return struct.pack("<d", x)


def _read(lines: list[bytes], ncols, piece=1 << 18, errors="raise", n=None):
    r = _reader(b"".join(lines), piece)
    return R.read_rows(r, len(lines) if n is None else n, ncols, errors)


def _assert_float_bits(data, lines):
    ref = [[float(t) for t in ln.split()] for ln in lines]
    assert data.shape == (len(ref), len(ref[0]) if ref else 0)
    for row, rrow in zip(data.tolist(), ref):
        assert [_bits(v) for v in row] == [_bits(v) for v in rrow], (row, rrow)


def _kernel_status(line: bytes, ncols, py=False):
    """Run the kernel (or its Python version, as under NUMBA_DISABLE_JIT=1) on one line."""
    f = getattr(R.parse_rows, "py_func", R.parse_rows) if py else R.parse_rows
    out = np.full((1, ncols), -1.0)
    flag = np.empty(1, np.int8)
    starts = np.empty(2, np.int64)
    m, end = f(np.frombuffer(line, np.uint8), 0, 1, out, flag, starts, True)
    assert m == 1 and end == len(line)
    return int(flag[0]), out[0]


# ---------------------------------------------------------------------- values
TRICKY = [
    "0", "-0", "+0.0", "-0e5", "0e999999", "-0.000", "00012", "0000000000000000000000001.5",
    "1.00000000000000000000000", "1e22", "1e23", "9e22", "123e20", "1e37", "9007199254740992",
    "9007199254740993", "9007199254740991e5", "123456789012345678", "4.9e-324", "5e-324",
    "2.2250738585072011e-308", "2.2250738585072014e-308", "1.7976931348623157e308", "1.8e308",
    "1e309", "-1e400", "1e-400", "0.1", "0.3", ".5", "5.", "-.5e-3", "1.e5", "1E+05", "1e0022",
    "1e-0022", "3.0517578125e-05", "0.000709514", "-5.55278", "1.23457e+06", "999999",
    "1e-22", "1e-23", "123456789012345e-22", "8.98846567431158e307", "nan", "-nan", "NaN",
    "inf", "-inf", "+Infinity", "1_0", "1_000.5", "0.1e-21", "0.1e-22",
]


_FIELD = re.compile(r"[+-]?(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?")


def _fast(tok):
    """Whether the documented fast path (Clinger's) applies to ``tok``."""
    m = _FIELD.fullmatch(tok)
    if m is None or not (m[1] or m[2]):
        return False
    w = int((m[1] or "") + (m[2] or ""))
    e = int(m[3] or 0) - len(m[2] or "")
    two53 = 2**53
    return w == 0 or w <= two53 and (-22 <= e <= 22 or 22 < e <= 37 and w * 10 ** (e - 22) <= two53)


def _check_token(t, py):
    line = f" {t}\t{t}\r\n".encode()
    status, vals = _kernel_status(line, 2, py=py)
    assert status == (R.OK if _fast(t) else R.SLOW_FIELD), t
    if status == R.OK:                           # the kernel's own value
        assert [_bits(v) for v in vals] == [_bits(float(t))] * 2, t


@pytest.mark.parametrize("py", [False, True], ids=["jit", "python"])
def test_tricky_tokens_are_float_bit_for_bit(py):
    for t in TRICKY:
        _check_token(t, py)
    assert sum(map(_fast, TRICKY)) >= 30
    lines = [f"{a} {b}\n".encode() for a, b in zip(TRICKY, TRICKY[::-1])]
    data, n, bad = _read(lines, 2)
    assert n == len(lines) and bad == 0
    _assert_float_bits(data, lines)


def test_liggghts_output_takes_the_fast_path():
    # LIGGGHTS prints %g (6 significant digits); %.15g is what dump_modify advice suggests
    # (15 digits: down to magnitudes 1e-7, where the decimal exponent reaches -22)
    rng = np.random.default_rng(5)
    x = rng.choice([-1.0, 1.0], 2000) * rng.uniform(1.0, 10.0, 2000)
    for fmt, lo, hi in (("%g", -15, 20), ("%.6g", -15, 20), ("%.15g", -7, 20), ("%.10e", -10, 20),
                        ("%.8f", 0, 6), ("%d", 0, 15)):
        y = np.concatenate([x * 10.0 ** rng.integers(lo, hi, x.size), rng.integers(0, 10**6, 200)])
        line = (" ".join(fmt % v for v in y) + " \n").encode()
        status, vals = _kernel_status(line, len(y))
        assert status == R.OK, fmt
        assert [_bits(v) for v in vals] == [_bits(float(t)) for t in line.split()]


_formats = st.sampled_from(["%g", "%.1g", "%.6g", "%.12g", "%.15g", "%.16g", "%.17g", "%r", "%.3e", "%.17e",
                            "%.10f", "%E", "%.0f", "%.25f"])
_ws = st.sampled_from([" ", "  ", "\t", " \t ", "\x0b", "\x0c", "\r"])


@settings(max_examples=200, deadline=None)
@given(vals=st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=3, max_size=3),
                     min_size=1, max_size=30),
       fmts=st.lists(_formats, min_size=3, max_size=3), sep=_ws, lead=_ws, piece=st.sampled_from([1, 3, 16, 4096]),
       crlf=st.booleans())
def test_formatted_doubles_parse_as_float(vals, fmts, sep, lead, piece, crlf):
    lines = [(lead + sep.join(f % v if f != "%r" else repr(v) for f, v in zip(fmts, row))
              + ("\r\n" if crlf else "\n")).encode() for row in vals]
    data, n, bad = _read(lines, 3, piece=piece)
    assert n == len(lines) and bad == 0
    _assert_float_bits(data, lines)


_digits = st.text("0123456789", max_size=24)


@settings(max_examples=300, deadline=None)
@given(sign=st.sampled_from(["", "-", "+", "--", "+-"]), ip=_digits, point=st.sampled_from(["", ".", ".."]),
       fp=_digits, e=st.sampled_from(["", "e", "E", "e+", "e-", "E-0"]),
       ed=st.text("0123456789", max_size=4), junk=st.sampled_from(["", "", "", "x", ".", "e", "_1", ","]))
def test_digit_strings_parse_or_fail_as_float(sign, ip, point, fp, e, ed, junk):
    tok = sign + ip + point + fp + e + ed + junk
    if not tok:
        return
    line = f"1 {tok} 2\n".encode()
    try:
        ref = float(tok)
    except ValueError:
        with pytest.raises(SourceError) as ei:
            _read([line], 3)
        assert ei.value.reason == "non_numeric" and ei.value.line == 1 and repr(tok[:30]) in str(ei.value)
        return
    data, n, bad = _read([line], 3)
    assert _bits(data[0, 1]) == _bits(ref), tok
    _check_token(tok, py=False)
    _check_token(tok, py=True)                    # the same code without the JIT


def test_many_slow_fields_in_one_block_via_loadtxt(monkeypatch):
    # %.17g needs the exact fallback for most fields: beyond _BATCH lines (and 1/8 of the
    # block) the block goes to numpy.loadtxt at once
    calls = []
    orig = R._loadtxt
    monkeypatch.setattr(R, "_loadtxt", lambda *a: calls.append(orig(*a)) or calls[-1])
    rng = np.random.default_rng(3)
    lines = [(" ".join("%.17g" % v for v in rng.normal(size=4) * 1e-3) + "\n").encode() for _ in range(3 * R._BATCH)]
    lines[5] = b"nan -inf 1e400 -0\n"
    data, n, bad = _read(lines, 4, piece=1000)
    assert n == len(lines) and bad == 0
    assert calls and all(c is not None for c in calls)       # the block path was taken
    _assert_float_bits(data, lines)
    lines[7] = b"1_0 2 3 4\n"                                  # float() takes it, loadtxt does not
    calls.clear()
    data, n, bad = _read(lines, 4)
    assert calls == [None]
    _assert_float_bits(data, lines)
    lines[100] = b"1 2 3 x4\n"                      # one bad line: per-line path, exact line number
    with pytest.raises(SourceError) as ei:
        _read(lines, 4)
    assert ei.value.line == 101 and ei.value.reason == "non_numeric"
    data, n, bad = _read(lines, 4, errors="warn")
    assert bad == 1 and n == len(lines)
    _assert_float_bits(data, lines[:100] + lines[101:])
    lines[100] = b"1 2 3 4\xa05\n"                  # loadtxt would split at \xa0: never sent to it
    calls.clear()
    with pytest.raises(SourceError) as ei:
        _read(lines[:7] + lines[8:], 4)
    assert calls == [] and ei.value.line == 100 and ei.value.reason == "non_numeric"


# ---------------------------------------------------------------------- lines
def test_line_ends_and_short_reads():
    lines = [b"1 2\n", b"3 4\r\n", b"  5\t6 \n", b"7 8"]     # no newline at the end of the file
    data, n, bad = _read(lines, 2, piece=1)
    np.testing.assert_array_equal(data, [[1, 2], [3, 4], [5, 6], [7, 8]])
    data, n, bad = _read(lines, 2, n=10)                     # the file ends: 4 lines read
    assert n == 4 and len(data) == 4
    r = _reader(b"".join(lines) + b"\n\nITEM: TIMESTEP\n", 2)
    assert R.read_rows(r, 2, 2, "raise")[1] == 2 and r.lineno == 2
    assert R.read_rows(r, 2, 2, "raise")[1] == 2 and r.lineno == 4
    assert r.readline() == b"\n" and r.readline() == b"ITEM: TIMESTEP\n" and r.lineno == 6
    assert r.readline() == b"" and r.lineno == 6
    with pytest.raises(SourceError, match="0 fields where 2") as ei:
        _read([b"1 2\n", b"\n", b"3 4\n"], 2)
    assert ei.value.line == 2 and ei.value.reason == "columns"
    with pytest.raises(SourceError, match="1 fields where 2") as ei:   # only ASCII whitespace separates
        _read([b"1 2\n", b"3\xa04\n"], 2)
    assert ei.value.line == 2


def _dump(rows: np.ndarray, step=0):
    head = (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{len(rows)}\nITEM: BOX BOUNDS pp pp pp\n"
            "0 1\n0 1\n0 1\nITEM: ENTRIES " + " ".join(f"c_pg[{k}]" for k in range(1, 14)) + " \n")
    return head + "".join(" ".join("%g" % v for v in r) + " \n" for r in rows)


def _rows(rng, n):
    x1 = rng.uniform(0.1, 0.9, (n, 3))
    x2 = x1 + rng.normal(scale=0.01, size=(n, 3))
    ids = np.column_stack([rng.integers(1, 1000, n), rng.integers(1, 1000, n), np.zeros(n)])
    return np.column_stack([x1, x2, ids, rng.normal(size=(n, 3)), rng.uniform(0, 1e-4, n)])


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 400), where=st.floats(0, 1, exclude_max=True),
       kind=st.sampled_from(["drop", "extra", "word", "empty", "double_point"]),
       chunk=st.integers(1, 300), piece=st.sampled_from([1, 7, 100, 1 << 18]), seed=st.integers(0, 2**16))
def test_malformed_row_reports_its_line(tmp_path_factory, n, where, kind, chunk, piece, seed):
    rng = np.random.default_rng(seed)
    text = _dump(_rows(rng, n))
    lines = text.splitlines(keepends=True)
    idx = 9 + int(where * n)                   # 0-based line of the bad row
    toks = lines[idx].split()
    k = int(rng.integers(0, 13))
    if kind == "drop":
        del toks[k]
    elif kind == "extra":
        toks.insert(k, "1")
    elif kind == "word":
        toks[k] = "abc"
    elif kind == "double_point":
        toks[k] = "1.2.3"
    lines[idx] = "\n" if kind == "empty" else " ".join(toks) + " \n"
    d = tmp_path_factory.mktemp("rows")
    p = d / "bad.txt"
    p.write_text("".join(lines))
    good = lines[:idx] + lines[idx + 1:]         # the same file without the bad row
    good[3] = f"{n - 1}\n"
    (d / "good.txt").write_text("".join(good))
    old_piece = R.Reader.PIECE
    R.Reader.PIECE = piece
    try:
        with pytest.raises(SourceError) as ei:
            maxforce.load("liggghts", p, keywords=KW, chunk_rows=chunk)
        assert ei.value.line == idx + 1 and type(ei.value.line) is int
        assert ei.value.reason == ("non_numeric" if kind in ("word", "double_point") else "columns")
        with pytest.warns(SourceWarning, match="skipped 1 malformed"):
            (s,) = maxforce.load("liggghts", p, keywords=KW, chunk_rows=chunk, errors="warn")
    finally:
        R.Reader.PIECE = old_piece
    (ref,) = maxforce.load("liggghts", d / "good.txt", keywords=KW)
    assert s.provenance.dropped == {"malformed": 1} and len(s) == n - 1
    np.testing.assert_array_equal(s.fn, ref.fn)
    np.testing.assert_array_equal(s.branch, ref.branch)


@settings(max_examples=25, deadline=None)
@given(sizes=st.lists(st.integers(0, 150), min_size=1, max_size=6), chunk=st.integers(1, 200),
       piece=st.sampled_from([1, 13, 512, 1 << 18]), seed=st.integers(0, 2**16))
def test_chunk_and_buffer_sizes_do_not_change_the_result(tmp_path_factory, sizes, chunk, piece, seed):
    rng = np.random.default_rng(seed)
    p = tmp_path_factory.mktemp("rows") / "many.txt"
    p.write_text("".join(_dump(_rows(rng, m), step=100 * s) for s, m in enumerate(sizes)))
    ref = maxforce.load("liggghts", p, keywords=KW)
    old_piece = R.Reader.PIECE
    R.Reader.PIECE = piece
    try:
        got = maxforce.load("liggghts", p, keywords=KW, chunk_rows=chunk)
    finally:
        R.Reader.PIECE = old_piece
    assert [s.step for s in got] == [s.step for s in ref] == [100 * s for s in range(len(sizes))]
    for a, b in zip(got, ref):
        assert a.provenance.lines == b.provenance.lines
        np.testing.assert_array_equal(a.fn, b.fn)
        np.testing.assert_array_equal(a.ft, b.ft)
        np.testing.assert_array_equal(a.i, b.i)
    # and the values are float()'s of the file's fields (through the decomposition's inputs)
    lines = p.read_text().splitlines()
    first = [float(t) for t in lines[9].split()] if sizes[0] else None
    if first is not None:
        assert ref[0].i[0] == first[6] and ref[0].extra["delta"][0] == first[12]


def test_corrupt_gzip_is_reported_as_io(tmp_path):
    # a .gz cut in the middle: the snapshots before the cut come out whole, then an "io"
    # error at the last line read (the gzip stream is read in 1 MB blocks)
    rng = np.random.default_rng(1)
    n, k = 8000, 10
    raw = "".join(_dump(_rows(rng, n), step=s) for s in range(k)).encode()
    z = gzip.compress(raw, compresslevel=1)
    p = tmp_path / "cut.txt.gz"
    p.write_bytes(z[: len(z) // 2])
    seen = []
    with pytest.raises(SourceError) as ei:
        for s in maxforce.iter_load("liggghts", p, keywords=KW):
            seen.append(s)
    assert ei.value.reason == "io" and "cannot read" in str(ei.value)
    assert 1 <= len(seen) < k and all(len(s) == n for s in seen)
    assert (n + 9) * len(seen) <= ei.value.line < (n + 9) * (len(seen) + 1)
    assert raw.count(b"\n", 0, len(raw) // 3) < ei.value.line   # well past the first 1 MB block


# ---------------------------------------------------------------------- geometry kernel
@pytest.mark.parametrize("py", [False, True], ids=["jit", "python"])
@pytest.mark.parametrize("wall", [False, True])
def test_decomposition_kernel_matches_the_numpy_formulation(py, wall):
    from maxforce_sources.liggghts import decompose as D
    rng = np.random.default_rng(7 + wall)
    n = 5000 if not py else 300
    a = _rows(rng, n)
    a[:, 9:12] *= 10.0 ** rng.uniform(-6, 3, (n, 1))
    a[:5, 3:6] = a[:5, 0:3]                               # coincident centres: nan, as numpy gives
    per = np.array([True, False, True])
    L = np.array([0.05, 1.0, 0.3])
    branch, fn, ft, force = np.empty((n, 3)), np.empty(n), np.empty(n), np.empty((n, 3))
    bv = getattr(D.branch_vectors, "py_func", D.branch_vectors) if py else D.branch_vectors
    tf = getattr(D.total_force, "py_func", D.total_force) if py else D.total_force
    with np.errstate(invalid="ignore", divide="ignore"):
        bv(a, 0, wall, per, L, branch)
        tf(a, 9, branch, fn, ft, force)
        b = a[:, 0:3] - a[:, 3:6] if wall else a[:, 3:6] - a[:, 0:3]
        for d in np.flatnonzero(per):
            b[:, d] -= L[d] * np.round(b[:, d] / L[d])
        F = a[:, 9:12]
        nrm = np.sqrt(np.einsum("ij,ij->i", b, b))
        fn_ref = -np.einsum("ij,ij->i", F, b) / nrm
        ft_ref = np.linalg.norm(np.cross(F, b), axis=1) / nrm
    np.testing.assert_array_equal(branch, b)
    np.testing.assert_array_equal(force, -F)
    assert np.isnan(fn[:5]).all() and np.isnan(ft[:5]).all()
    # the sums' order may differ from einsum's: a few ulp of the terms
    scale = np.linalg.norm(F, axis=1)
    assert np.all(np.abs(fn[5:] - fn_ref[5:]) <= 8 * np.spacing(scale[5:]))
    assert np.all(np.abs(ft[5:] - ft_ref[5:]) <= 8 * np.spacing(scale[5:]))
    assert np.all(ft[5:] >= 0)


@pytest.mark.parametrize("py", [False, True], ids=["jit", "python"])
def test_particle_ids_kernel(py, tmp_path):
    from maxforce_sources.liggghts import decompose as D
    rng = np.random.default_rng(11)
    n = 400
    a = _rows(rng, n)
    a[:, 8] = rng.integers(0, 2, n)
    f = getattr(D.particle_ids, "py_func", D.particle_ids) if py else D.particle_ids
    i, j, tri, per = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, bool)
    assert f(a, 6, False, i, j, tri[:0], per) == (-1, a[:, 6:8].max())
    np.testing.assert_array_equal(i, a[:, 6].astype(np.int64))
    np.testing.assert_array_equal(j, a[:, 7].astype(np.int64))
    np.testing.assert_array_equal(per, a[:, 8] != 0)
    assert f(a, 6, True, i, j, tri, per[:0]) == (-1, a[:, 8].max())
    np.testing.assert_array_equal(i, a[:, 8].astype(np.int64))
    np.testing.assert_array_equal(tri, a[:, 7].astype(np.int64))
    for bad in (np.nan, np.inf, 2.0**53 + 2):
        b = a.copy()
        b[123, 7] = bad
        assert f(b, 6, False, i, j, tri[:0], per)[0] == 123
    # through the reader: the row and the value are named
    text = _dump(a).splitlines(keepends=True)
    toks = text[9 + 200].split()
    toks[6] = "nan"
    text[9 + 200] = " ".join(toks) + " \n"
    p = tmp_path / "nanid.txt"
    p.write_text("".join(text))
    with pytest.raises(maxforce.MaxforceError, match=r"non-negative integers; found \[.*nan.*\] in data row 201 "):
        maxforce.load("liggghts", p, keywords=KW, chunk_rows=64)
