"""Bounded resources (issue 22, part 5): every reader stops at its line-length and
decompression limits with an error that names the limit and how to raise it; messages that
quote data stay short; archives (``.npz`` snapshots, checkpoints) are checked against
themselves before anything is allocated; a scheduler that is not there is said within the
timeout. The bombs are made here, small (a few MB decompressed at most), never committed."""
from __future__ import annotations

import gzip
import io
import json
import os
import time
import tracemalloc
import zipfile

import numpy as np
import pytest

import maxforce
from maxforce.errors import MESSAGE_LIMIT, ArgumentError, SourceError, clip, quote
from maxforce.sources import limits, read_limits

DUMP6 = "force_normal force_tangential"          # a dump local of 6 columns
ENTRIES6 = "ITEM: ENTRIES c_1[1] c_1[2] c_1[3] c_1[4] c_1[5] c_1[6]\n"
TEXT_SOURCES = {"liggghts": {"keywords": DUMP6}, "table": {"fn": 0, "ft": 1}, "mercurydpm": {}, "pegs": {}}
# a message that quotes data is at most this long (the clip's marker and the file name on top)
SHORT = MESSAGE_LIMIT + 400


def _gz(tmp_path, name, data: bytes):
    p = tmp_path / name
    p.write_bytes(gzip.compress(data, compresslevel=9))
    return p


# ---------------------------------------------------------------------- the helpers
def test_clip_keeps_both_ends_and_counts_the_cut():
    s = "a" * 5000 + "MIDDLE" + "z" * 5000
    c = clip(s, 1000)
    assert len(c) < 1100 and c.startswith("a" * 700) and c.endswith("z" * 250)
    assert f"{len(s) - 1000} characters cut" in c and "MIDDLE" not in c
    assert clip("short") == "short"
    q = quote(b"\x00" * 1000, 10)
    assert q.startswith(repr(b"\x00" * 10)) and "990 more bytes" in q
    assert quote("x" * 5, 10) == repr("x" * 5)


def test_every_maxforce_error_clips_its_message():
    e = SourceError("bad token " + "9" * 10**6, file="f.csv", line=3, reason="format", token="9" * 10)
    assert len(str(e)) <= SHORT and "characters cut" in str(e) and str(e).startswith("f.csv, line 3: bad token")
    assert e.values["token"] == "9" * 10        # the numbers stay whole in the attributes
    a = ArgumentError("f", "x", "v" * 10**5, "short")
    assert len(str(a)) <= SHORT and a.value == "v" * 10**5


# ---------------------------------------------------------------------- line length
@pytest.mark.parametrize("source", sorted(TEXT_SOURCES))
@pytest.mark.parametrize("gz", [False, True])
def test_nul_bytes_stop_at_a_limit(tmp_path, source, gz):
    # 4 MiB of NUL bytes (in 4 kB gzipped): no line end. Plain, the default 1 MiB line limit
    # stops every reader; gzipped, the line limit or the ratio (1000:1), whichever comes
    # first; each after a few buffers, with a short message naming the limit and its variable
    if gz:
        p = _gz(tmp_path, "nul.gz", bytes(4 << 20))
        assert p.stat().st_size < 10_000
    else:
        p = tmp_path / "nul.txt"
        p.write_bytes(bytes(4 << 20))
    tracemalloc.start()
    try:
        with pytest.raises(SourceError) as ei:
            maxforce.load(source, p, **TEXT_SOURCES[source])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    e, msg = ei.value, str(ei.value)
    assert len(msg) < 600 and peak < 24 << 20, peak        # a few buffers, not the stream
    if e.reason == "too_large":
        assert gz and e.values["option"] == "max_ratio" and "MAXFORCE_MAX_RATIO" in msg
        return
    assert e.reason == "line_too_long" and e.values["option"] == "max_line" and e.line == 1
    assert e.values["limit"] == read_limits().max_line == 1 << 20
    assert "MAXFORCE_MAX_LINE" in msg and "limits(max_line" in msg and "NUL" in msg


@pytest.mark.parametrize("source", sorted(TEXT_SOURCES))
def test_the_line_limit_is_raised_by_the_option_and_the_variable(tmp_path, source, monkeypatch):
    long_row = "1.0," * 3000 + "1.0"      # 12 kB: under the default, over a 10 kB limit
    if source == "liggghts":
        text = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
                "ITEM: ENTRIES " + long_row.replace("1.0", "c_1[1]") + "\n")     # a header line
    else:
        text = "1.0,0.5\n2.0,0.25\n" + long_row + "\n"
    p = tmp_path / "long.txt"
    p.write_text(text)
    with limits(max_line=10_000):
        assert read_limits().max_line == 10_000
        with pytest.raises(SourceError) as ei:
            maxforce.load(source, p, **TEXT_SOURCES[source])
    assert ei.value.reason == "line_too_long" and ei.value.line == text.count("\n")
    assert read_limits().max_line == 1 << 20                    # the block restored it
    monkeypatch.setenv("MAXFORCE_MAX_LINE", "10000")
    with pytest.raises(SourceError, match="line_too_long|longer than the limit of 10000 bytes"):
        maxforce.load(source, p, **TEXT_SOURCES[source])
    monkeypatch.setenv("MAXFORCE_MAX_LINE", "lots")
    with pytest.raises(ArgumentError, match="MAXFORCE_MAX_LINE"):
        read_limits()


def test_the_dump_reader_bounds_a_row_inside_a_snapshot(tmp_path):
    # the numba row parser takes blocks from the buffer: a row without end is still bounded
    head = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n3\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
            + ENTRIES6 + "1 2 3 4 5 6\n1 2 3 4 5 6\n")
    p = tmp_path / "d.txt"
    p.write_bytes(head.encode() + b"5" * (3 << 20))
    with pytest.raises(SourceError) as ei:
        maxforce.load("liggghts", p, keywords=DUMP6)
    assert ei.value.reason == "line_too_long" and ei.value.line == 12 and len(str(ei.value)) < 600


def test_a_cr_only_table_is_named_and_short(tmp_path):
    p = tmp_path / "mac.csv"
    p.write_bytes(b"fn,ft\r" + b"1.5,0.5\r" * 6000)           # 48 kB, one "line"
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", p, fn="fn", ft="ft")
    assert ei.value.reason == "line_ends" and "CR" in str(ei.value) and len(str(ei.value)) < 400
    with pytest.raises(SourceError) as ei:                     # past the line limit, it says CR too
        with limits(max_line=1000):
            maxforce.load("table", p, fn="fn", ft="ft")
    assert ei.value.reason == "line_too_long" and "CR only" in str(ei.value)
    p.write_bytes(b"fn,ft\r\n" + b"1.5,0.5\r\n" * 10)         # CRLF is fine
    (s,) = maxforce.load("table", p, fn="fn", ft="ft")
    assert len(s) == 10


def test_a_header_of_many_names_gives_a_short_message(tmp_path):
    p = tmp_path / "wide.csv"
    p.write_text(",".join(f"column_{k}" for k in range(20000)) + "\n" + ",".join(["1"] * 20000) + "\n")
    with pytest.raises(SourceError) as ei:
        maxforce.load("table", p, fn="fn", ft="ft")
    assert ei.value.reason == "unknown_column" and len(str(ei.value)) <= SHORT
    assert "more characters" in str(ei.value)             # errors.quote cut the list of names


# ---------------------------------------------------------------------- decompressed size
@pytest.mark.parametrize("source", sorted(TEXT_SOURCES))
def test_a_gzip_bomb_of_blank_lines_stops_at_the_ratio(tmp_path, source):
    # blank lines are skipped, so only the ratio can stop them: 8 MiB of spaces in 8 kB
    p = _gz(tmp_path, "blank.gz", (b" " * 1023 + b"\n") * (8 << 10))
    with pytest.raises(SourceError) as ei:
        maxforce.load(source, p, **TEXT_SOURCES[source])
    e = ei.value
    assert e.reason == "too_large" and e.values["option"] == "max_ratio" and e.values["ratio"] > 200
    assert "MAXFORCE_MAX_RATIO" in str(e) and len(str(e)) < 600


def test_max_bytes_bounds_what_a_file_decompresses_to(tmp_path):
    rows = "".join(f"{k + 1}.5,0.25\n" for k in range(2000)).encode()     # 20 kB
    p = _gz(tmp_path, "t.csv.gz", rows)
    (s,) = maxforce.load("table", p, fn=0, ft=1)
    assert len(s) == 2000
    with limits(max_bytes=5000):
        with pytest.raises(SourceError) as ei:
            maxforce.load("table", p, fn=0, ft=1)
    assert ei.value.reason == "too_large" and ei.value.values == {"limit": 5000, "option": "max_bytes"}
    assert "MAXFORCE_MAX_BYTES" in str(ei.value)
    with pytest.raises(ArgumentError):
        with limits(max_bytes=0):
            pass
    with pytest.raises(ArgumentError):
        with limits(max_lines=5):
            pass


# ---------------------------------------------------------------------- .npz archives
def _npz_with_member(path, name, header_shape, data: bytes, dtype="<f8", compress=zipfile.ZIP_STORED, extra=None):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": header_shape})
    with zipfile.ZipFile(path, "w", compression=compress) as z:
        for k, v in (extra or {}).items():
            b = io.BytesIO()
            np.save(b, v)
            z.writestr(f"{k}.npy", b.getvalue())
        z.writestr(f"{name}.npy", buf.getvalue() + data)


def test_a_member_declaring_7_tib_is_refused_before_allocation(tmp_path):
    c = maxforce.Contacts(fn=[1.0, 2.0], ft=[0.1, 0.2])
    good = tmp_path / "good.npz"
    c.save(good)
    with np.load(good) as z:
        members = {k: z[k] for k in z.files if k != "fn"}
    p = tmp_path / "huge.npz"
    _npz_with_member(p, "fn", (10**12,), np.zeros(2).tobytes(), extra=members)
    t0 = time.perf_counter()
    tracemalloc.start()
    try:
        with pytest.raises(SourceError) as ei:
            maxforce.load("npz", p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert ei.value.reason == "damaged" and "declares shape (1000000000000,)" in str(ei.value)
    assert peak < 8 << 20 and time.perf_counter() - t0 < 30
    assert len(maxforce.load("npz", good)[0]) == 2


def test_a_deflated_member_past_the_ratio_is_a_bomb(tmp_path):
    p = tmp_path / "bomb.npz"
    n = 4 << 20                                       # 32 MiB of zeros in ~32 kB
    _npz_with_member(p, "fn", (n,), bytes(8 * n), compress=zipfile.ZIP_DEFLATED)
    assert p.stat().st_size < 100_000
    with pytest.raises(SourceError) as ei:
        maxforce.load("npz", p)
    assert ei.value.reason == "too_large" and "MAXFORCE_MAX_RATIO" in str(ei.value)


def test_a_plain_npy_declaring_7_tib_is_never_loaded(tmp_path):
    p = tmp_path / "one.npz"
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
    p.write_bytes(buf.getvalue() + bytes(16))
    with pytest.raises(SourceError) as ei:
        maxforce.load("npz", p)
    assert ei.value.reason == "not_npz" and "single .npy" in str(ei.value)


def test_an_npz_of_objects_is_refused_without_unpickling(tmp_path):
    p = tmp_path / "obj.npz"
    _npz_with_member(p, "fn", (1,), b"\x80\x04N.", dtype="|O")
    with pytest.raises(SourceError, match="Python objects"):
        maxforce.load("npz", p)


# ---------------------------------------------------------------------- checkpoints
ck = pytest.importorskip("maxforce_sources.driver.checkpoint")


def _engine():
    rng = np.random.default_rng(3)
    return {"x": rng.random((6, 2)), "v": np.zeros((6, 2)), "pi": np.array([0, 1, 2]), "pj": np.array([1, 2, 3]),
            "hist": np.zeros(3), "slide": np.zeros(3, np.uint8), "events": np.zeros((2, 3), np.int64),
            "step_count": 12, "time": 0.5, "target": float("nan"), "cost": {"steps": 12}}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from maxforce import Scene

    scene = Scene()
    path = tmp_path_factory.mktemp("ck") / "run.ckpt"
    ck.write(path, scene, 0, _engine(), [])
    return scene, path


def _arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _rewrite(path, arrays, meta=None):
    if meta is not None:
        arrays = {**arrays, "__meta__": np.array(json.dumps(meta))}
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def _assert_damaged(path, scene, template=None):
    with pytest.raises(ck.CheckpointError) as ei:
        ck.read(path, scene, template=_engine() if template is None else template)
    assert ei.value.reason == "damaged" and ei.value.path == str(path)
    assert len(str(ei.value)) <= SHORT
    return ei.value


def test_a_good_checkpoint_reads_back_with_its_template(checkpoint):
    scene, path = checkpoint
    done, state, out = ck.read(path, scene, template=_engine())
    assert done == 0 and out == [] and state["step_count"] == 12
    np.testing.assert_array_equal(state["x"], _engine()["x"])


def test_checkpoint_members_declaring_huge_shapes_are_never_allocated(tmp_path, checkpoint):
    scene, path = checkpoint
    arrays = _arrays(path)
    p = tmp_path / "huge.ckpt"
    _npz_with_member(p, "engine.x", (10**12, 2), arrays["engine.x"].tobytes(),
                     extra={k: v for k, v in arrays.items() if k != "engine.x"})
    tracemalloc.start()
    try:
        e = _assert_damaged(p, scene)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "declares shape (1000000000000, 2)" in str(e) and peak < 8 << 20


def test_a_deeply_nested_header_is_damage_not_a_recursion_error(tmp_path, checkpoint):
    scene, path = checkpoint
    meta = json.loads(str(_arrays(path)["__meta__"]))
    deep = "[" * 200_000 + "]" * 200_000
    text = json.dumps(meta)[:-1] + f', "deep": {deep}}}'
    p = _rewrite(tmp_path / "deep.ckpt", {**_arrays(path), "__meta__": np.array(text)})
    _assert_damaged(p, scene)


@pytest.mark.parametrize("change", [
    ("x", np.zeros((1, 2))),              # broadcasts into x: a wrong shape, not an engine
    ("x", np.zeros(6 * 2)),
    ("x", np.zeros((6, 2), np.int64)),
    ("x", np.full((6, 2), np.nan)),
    ("pj", np.array([1, 2])),             # one contact list, two lengths
    ("pi", np.array([-1, 0, 1])),
    ("hist", np.zeros((3, 2))),
    ("events", np.zeros(3, np.int64)),
    ("unknown_field", np.zeros(3)),
])
def test_engine_fields_of_the_wrong_kind_never_reach_set_state(tmp_path, checkpoint, change):
    scene, path = checkpoint
    arrays = _arrays(path)
    name, value = change
    arrays[f"engine.{name}"] = value
    _assert_damaged(_rewrite(tmp_path / "bad.ckpt", arrays), scene)


@pytest.mark.parametrize("field,value", [("step_count", "12"), ("step_count", 1.5), ("time", [0.5]),
                                         ("cost", [12]), ("cost", {"steps": "many"}), ("target", True)])
def test_engine_scalars_of_the_wrong_type(tmp_path, checkpoint, field, value):
    scene, path = checkpoint
    arrays = _arrays(path)
    meta = json.loads(str(arrays["__meta__"]))
    meta["engine"][field] = value
    _assert_damaged(_rewrite(tmp_path / "bad.ckpt", arrays, meta), scene)


@pytest.mark.parametrize("edit", [
    lambda m: m.update(done="0"), lambda m: m.update(engine=[1]), lambda m: m.update(stages={"0": 1}),
    lambda m: m.update(done=1, stages=[{"stage": 0, "record": {}, "snapshot": {"meta": {}, "columns": ["fn"]}}]),
    lambda m: m.update(done=1, stages=[{"stage": "0", "record": {}, "snapshot": None}]),
    lambda m: m.update(done=1, stages=[[0, {}, None]]),
])
def test_header_fields_of_the_wrong_layout(tmp_path, checkpoint, edit):
    scene, path = checkpoint
    arrays = _arrays(path)
    meta = json.loads(str(arrays["__meta__"]))
    edit(meta)
    _assert_damaged(_rewrite(tmp_path / "bad.ckpt", arrays, meta), scene)


def test_every_truncation_is_damage(tmp_path, checkpoint):
    scene, path = checkpoint
    good = path.read_bytes()
    p = tmp_path / "cut.ckpt"
    for n in sorted({0, 1, 4, 30, 100, len(good) // 3, len(good) // 2, len(good) - 22, len(good) - 1}
                    | set(range(0, len(good), max(len(good) // 40, 1)))):
        p.write_bytes(good[:n])
        _assert_damaged(p, scene)


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_bit_flip_anywhere_reads_back_the_same_or_is_damage(tmp_path, checkpoint, data):
    # a flip in a timestamp or in padding may leave every value intact; anything else is a
    # CheckpointError("damaged"): never NotImplementedError, a raw zipfile or numpy error
    scene, path = checkpoint
    good = path.read_bytes()
    flips = data.draw(st.lists(st.tuples(st.integers(0, len(good) - 1), st.integers(0, 7)), min_size=1, max_size=3))
    b = bytearray(good)
    for pos, bit in flips:
        b[pos] ^= 1 << bit
    p = tmp_path / "flip.ckpt"
    p.write_bytes(bytes(b))
    try:
        done, state, out = ck.read(p, scene, template=_engine())
    except ck.CheckpointError as e:
        assert e.reason in ("damaged", "format", "scene")
        return
    want = _engine()
    assert done == 0 and out == [] and set(state) == set(want)
    for k, v in want.items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(state[k], v)


# ---------------------------------------------------------------------- the scheduler
def test_a_scheduler_that_is_not_there_is_said_within_the_timeout():
    pytest.importorskip("distributed")
    from maxforce.mapreduce import connect, map_reduce

    t0 = time.perf_counter()
    with pytest.raises(ArgumentError) as ei:
        connect("tcp://127.0.0.1:1", timeout=0.5)
    took = time.perf_counter() - t0
    assert "cannot connect to the dask scheduler at 'tcp://127.0.0.1:1' within 0.5 s" in str(ei.value)
    assert took < 20, took            # dask's default would wait 30 s
    for bad in (0, -1, float("nan"), "5", True):
        with pytest.raises(ArgumentError, match="timeout"):
            connect("tcp://127.0.0.1:1", timeout=bad)
    with pytest.raises(ArgumentError, match="cannot connect"):
        map_reduce("table", "x.csv", client="tcp://127.0.0.1:1", timeout=0.5)
