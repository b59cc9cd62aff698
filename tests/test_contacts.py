"""The Contacts data model: validation, physics helpers, selection, pooling, save/read."""
from __future__ import annotations

import json
import time

import numpy as np
import pytest
from fuzzing import TIME_BOUND, mutate, mutations
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from maxforce import Contacts, MaxforceError
from maxforce.contacts import Provenance, concatenate
from maxforce.errors import SourceError


def _square_lattice(n=6, r=0.5, f=2.0):
    """Periodic n x n square lattice of disks, every contact pressed with normal force f."""
    i, j, br = [], [], []
    for a in range(n):
        for b in range(n):
            k = a * n + b
            i += [k, k]
            j += [((a + 1) % n) * n + b, a * n + (b + 1) % n]
            br += [[2 * r, 0.0], [0.0, 2 * r]]
    br = np.array(br)
    return Contacts(fn=np.full(len(i), f), ft=np.zeros(len(i)), i=i, j=j, branch=br,
                    force=f * br / (2 * r), volume=(2 * r * n) ** 2, mu=0.3)


def test_lattice_pressure_closed_form():
    # force per unit length of a cell edge: P = f / (2 r); stress isotropic, no shear
    c = _square_lattice(n=6, r=0.5, f=2.0)
    assert c.pressure == pytest.approx(2.0 / 1.0, rel=1e-14)
    s = c.stress()
    np.testing.assert_allclose(s, np.eye(2) * 2.0, rtol=1e-14, atol=1e-14)
    # without force vectors the trace (pressure) is still exact
    c2 = Contacts(fn=c.fn, ft=c.ft, branch=c.branch, volume=c.volume)
    assert c2.pressure == pytest.approx(c.pressure, rel=1e-14)


def test_stress_matches_explicit_sum():
    rng = np.random.default_rng(1)
    n = 50
    br = rng.normal(size=(n, 3))
    F = rng.normal(size=(n, 3))
    c = Contacts(fn=np.abs(rng.normal(size=n)), ft=np.abs(rng.normal(size=n)), branch=br, force=F, volume=7.5)
    ref = np.zeros((3, 3))
    for k in range(n):
        for a in range(3):
            for b in range(3):
                ref[a, b] += br[k, a] * F[k, b]
    np.testing.assert_allclose(c.stress(), ref / 7.5, rtol=1e-13)
    assert c.pressure == pytest.approx(np.trace(ref) / 7.5 / 3, rel=1e-13)


def test_given_pressure_wins_and_stress_needs_inputs():
    c = Contacts(fn=[1.0], ft=[0.0], pressure=3.0)
    assert c.pressure == 3.0
    with pytest.raises(MaxforceError, match="branch"):
        c.stress()


def test_normalized_and_coulomb_ratio():
    fn = np.array([1.0, 2.0, 3.0, -0.5])
    ft = np.array([0.1, 0.5, 0.0, 0.2])
    c = Contacts(fn=fn, ft=ft, mu=0.5)
    xn, xt = c.normalized()
    np.testing.assert_allclose(xn, fn / fn.mean())
    np.testing.assert_allclose(xt, ft / ft.mean())
    np.testing.assert_allclose(c.coulomb_ratio(), ft / (0.5 * fn))
    np.testing.assert_array_equal(c.negative, fn < 0)
    np.testing.assert_array_equal(c.over_coulomb(), [False, False, False, True])
    # per-contact mu wins
    c2 = Contacts(fn=fn, ft=ft, mu=0.5, mu_contact=[0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(c2.coulomb_ratio(), ft / (np.array([0.1, 0.2, 0.3, 0.4]) * fn))
    with pytest.raises(MaxforceError, match="mu"):
        Contacts(fn=fn, ft=ft).coulomb_ratio()
    with pytest.raises(MaxforceError, match="empty"):
        Contacts(fn=[], ft=[]).normalized()


@pytest.mark.parametrize("kw, msg", [
    (dict(fn=[1.0, 2.0], ft=[1.0]), "entries"),
    (dict(fn=[1.0], ft=[-1.0]), "magnitude"),
    (dict(fn=[1.0], ft=[0.0], i=[1.5], j=[2]), "integers"),
    (dict(fn=[1.0], ft=[0.0], branch=[1.0, 2.0]), "shape"),
    (dict(fn=[1.0], ft=[0.0], branch=[[1.0, 2.0]], point=[[1.0, 2.0, 3.0]]), "dimension"),
    (dict(fn=[1.0], ft=[0.0], volume=-1.0), "volume"),
    (dict(fn=[1.0], ft=[0.0], extra={"d": [1.0, 2.0]}), "extra"),
])
def test_validation_errors(kw, msg):
    with pytest.raises(MaxforceError, match=msg):
        Contacts(**kw)


def test_columns_are_readonly_copies():
    fn = np.array([1.0, 2.0])
    c = Contacts(fn=fn, ft=[0.0, 0.0])
    fn[0] = 99.0
    assert c.fn[0] == 1.0
    with pytest.raises(ValueError):
        c.fn[0] = 5.0


def test_select_masks_walls_and_provenance():
    c = Contacts(fn=[1.0, -2.0, 3.0, 4.0], ft=[0.0, 0.1, 0.2, 0.3], i=[1, 2, 3, 4], j=[2, 3, -1, 5],
                 wall=[False, False, True, False], sliding=[True, False, False, True],
                 extra={"delta": [0.1, 0.2, 0.3, 0.4]}, step=7, pressure=1.5)
    d = c.drop_walls()
    assert len(d) == 3 and not d.wall.any() and d.provenance.dropped == {"walls": 1}
    assert d.step == 7 and d.pressure == 1.5
    np.testing.assert_array_equal(d.extra["delta"], [0.1, 0.2, 0.4])
    s = c.select(negative=False, walls=False)
    np.testing.assert_array_equal(s.i, [1, 4])
    assert s.provenance.dropped == {"selected": 2}
    np.testing.assert_array_equal(c[c.fn > 2].fn, [3.0, 4.0])
    np.testing.assert_array_equal(c.select(sliding=True).i, [1, 4])
    np.testing.assert_array_equal(c[np.array([3, 0])].i, [4, 1])
    np.testing.assert_array_equal(c[1:3].i, [2, 3])
    with pytest.raises(MaxforceError, match="mask"):
        c.select(np.array([True, False]))
    with pytest.raises(MaxforceError, match="wall"):
        Contacts(fn=[1.0], ft=[0.0]).select(walls=True)


def test_concatenate():
    a = Contacts(fn=[1.0], ft=[0.1], i=[1], j=[2], step=1, mu=0.5, units={"force": "N"},
                 extra={"x": [1.0], "y": [2.0]}, provenance=Provenance("liggghts", file="a"))
    b = Contacts(fn=[2.0, 3.0], ft=[0.2, 0.3], i=[3, 4], j=[5, 6], step=2, mu=0.5, units={"force": "N"},
                 extra={"x": [3.0, 4.0]}, provenance=Provenance("liggghts", file="b"))
    c = concatenate([a, b])
    np.testing.assert_array_equal(c.fn, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(c.i, [1, 3, 4])
    assert c.step is None and c.mu == 0.5 and list(c.extra) == ["x"]
    assert [p.file for p in c.provenance.parts] == ["a", "b"] and c.provenance.source == "liggghts"
    assert Contacts.concatenate([a, b]).fn.size == 3
    with pytest.raises(MaxforceError, match="units"):
        concatenate([a, Contacts(fn=[1.0], ft=[0.0], units={"force": "kN"})])
    with pytest.raises(MaxforceError):
        concatenate([])


def test_save_read_roundtrip(tmp_path):
    c = _square_lattice(n=3)
    c = Contacts(**{k: getattr(c, k) for k in ("fn", "ft", "i", "j", "branch", "force", "volume", "mu")},
                 wall=np.arange(len(c)) % 5 == 0, sliding=np.arange(len(c)) % 2 == 0, step=12, time=0.5,
                 units={"force": "N", "length": "m"}, extra={"delta": np.arange(len(c)) * 0.1},
                 provenance=Provenance("liggghts", file="x.txt", lines=(3, 9), rows_in=18, dropped={"walls": 2},
                                       notes=("a note",), options={"keywords": "pos id force"}))
    p = c.save(tmp_path / "snap")
    assert p.suffix == ".npz"
    d = Contacts.read(p)
    for k in ("fn", "ft", "i", "j", "wall", "branch", "force", "sliding"):
        np.testing.assert_array_equal(getattr(d, k), getattr(c, k))
    np.testing.assert_array_equal(d.extra["delta"], c.extra["delta"])
    for k in ("step", "time", "pressure", "volume", "mu", "units"):
        assert getattr(d, k) == getattr(c, k)
    assert d.provenance == c.provenance
    # the format opens with plain numpy
    with np.load(p) as z:
        assert set(z.files) >= {"fn", "ft", "__meta__", "extra.delta"}
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(MaxforceError, match="npz"):
        Contacts.read(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", fn=np.ones(2))
    with pytest.raises(MaxforceError, match="__meta__"):
        Contacts.read(tmp_path / "other.npz")


def test_to_dataframe():
    pd = pytest.importorskip("pandas")
    c = Contacts(fn=[1.0, 2.0], ft=[0.0, 0.5], branch=[[1.0, 0.0], [0.0, 1.0]], step=3,
                 extra={"delta": [0.1, 0.2]})
    df = c.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["fn", "ft", "branch_x", "branch_y", "extra.delta"]
    np.testing.assert_array_equal(df["ft"].to_numpy(), [0.0, 0.5])
    assert df.attrs["step"] == 3


_floats = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(fn=hnp.arrays(np.float64, st.integers(0, 20), elements=_floats),
       step=st.one_of(st.none(), st.integers(-2**62, 2**62)),
       mu=st.one_of(st.none(), st.floats(0, 10)))
def test_roundtrip_property(tmp_path_factory, fn, step, mu):
    ft = np.abs(fn[::-1])
    c = Contacts(fn=fn, ft=ft, i=np.arange(fn.size), j=np.arange(fn.size) + 1, step=step, mu=mu)
    d = Contacts.read(c.save(tmp_path_factory.mktemp("rt") / "c.npz"))
    np.testing.assert_array_equal(d.fn, fn)
    np.testing.assert_array_equal(d.ft, ft)
    assert d.step == step and d.mu == mu and len(d) == fn.size


# ---------------------------------------------------------------------- measured metadata (meta)
def test_meta_is_validated_kept_by_select_and_round_tripped(tmp_path):
    meta = {"target_pressure": 5.0, "pressure_walls": 5.01, "residual": 1e-4, "ke": 2e-9, "phi": 0.82,
            "static": True, "stage": np.int64(3), "phase": "compress"}
    c = Contacts(fn=[1.0, 2.0, -0.5], ft=[0.1, 0.2, 0.0], meta=meta,
                 provenance=Provenance("driver", options={"seed": 7}))
    assert c.meta["stage"] == 3 and type(c.meta["stage"]) is int
    assert c.select(negative=False).meta == c.meta
    d = Contacts.read(c.save(tmp_path / "m.npz"))
    assert d.meta == c.meta and d.provenance.options == {"seed": 7}
    assert "meta" not in d.provenance.options
    with pytest.raises(MaxforceError, match=r"meta\['f'\]"):
        Contacts(fn=[1.0], ft=[0.0], meta={"f": np.ones(3)})
    with pytest.raises(MaxforceError, match="mapping"):
        Contacts(fn=[1.0], ft=[0.0], meta=[("a", 1)])


def test_concatenate_pools_meta_where_the_parts_agree():
    a = Contacts(fn=[1.0], ft=[0.0], meta={"target_pressure": 5.0, "static": True, "residual": 1e-4})
    b = Contacts(fn=[2.0], ft=[0.0], meta={"target_pressure": 5.0, "static": True, "residual": 3e-4, "ke": 1.0})
    assert concatenate([a, b]).meta == {"static": True, "target_pressure": 5.0}
    c = Contacts(fn=[2.0], ft=[0.0], meta={"target_pressure": 5, "static": False})
    assert concatenate([a, c]).meta == {}  # 5.0 vs 5 (float vs int) and True vs False: not agreed


# ---------------------------------------------------------------------- pooled pressure (issue 12, 1)
def test_pooled_pressure_is_the_union_stress_not_a_sum():
    # two packings of equal volume at pressures 2 and 3 (square lattices, closed form P = f / 2r)
    a = _square_lattice(n=4, f=2.0)
    b = _square_lattice(n=4, f=3.0)
    assert (a.pressure, b.pressure) == pytest.approx((2.0, 3.0), rel=1e-14)
    c = concatenate([a, b])
    assert c.volume == pytest.approx(a.volume + b.volume, rel=1e-15)
    assert c.pressure == pytest.approx(2.5, rel=1e-14)  # was 5.0: the sum
    # independently: the Love-Weber pressure of all contacts over the total area
    s = np.einsum("ca,cb->ab", c.branch, c.force) / c.volume
    assert c.pressure == pytest.approx(np.trace(s) / 2, rel=1e-14)
    # unequal volumes weigh by volume
    d = _square_lattice(n=8, f=3.0)
    assert concatenate([a, d]).pressure == pytest.approx((2.0 * a.volume + 3.0 * d.volume) / (a.volume + d.volume))
    # explicit pressures without volumes survive only when they agree
    e = Contacts(fn=[1.0], ft=[0.0], pressure=30800.0)
    f = Contacts(fn=[1.0], ft=[0.0], pressure=44411.0)
    assert concatenate([e, f]).pressure is None
    assert concatenate([e, e]).pressure == 30800.0
    # pieces of one packing: the volume is shared and the pressure recomputed from the union
    walls = a.select(np.arange(len(a)) % 3 == 0)
    rest = a.select(np.arange(len(a)) % 3 != 0)
    whole = concatenate([walls, rest], same_packing=True)
    assert whole.volume == a.volume and whole.pressure == pytest.approx(a.pressure, rel=1e-14)
    with pytest.raises(MaxforceError, match="one volume"):
        concatenate([a, d], same_packing=True)


# ---------------------------------------------------------------------- damaged files (issue 12, 4)
def _damaged(tmp_path):
    good = _square_lattice(n=3).save(tmp_path / "good.npz")
    raw = good.read_bytes()
    cases = {"truncated": raw[: len(raw) // 2], "empty": b"", "text": b"fn,ft\n1,2\n",
             "tail_cut": raw[:-30]}
    z = np.load(good)
    arrays = {k: z[k] for k in z.files}
    out = {k: tmp_path / f"{k}.npz" for k in cases}
    for k, b in cases.items():
        out[k].write_bytes(b)
    for name, meta in (("bad_json", "{not json"), ("json_list", "[1, 2]"),
                       ("no_provenance", json.dumps({"format": "maxforce.contacts", "version": 1})),
                       ("future", json.dumps({"format": "maxforce.contacts", "version": 99}))):
        np.savez(tmp_path / f"{name}.npz", **{**arrays, "__meta__": np.array(meta)})
        out[name] = tmp_path / f"{name}.npz"
    np.savez(tmp_path / "short_ft.npz", **{**arrays, "ft": arrays["ft"][:-1]})
    out["short_ft"] = tmp_path / "short_ft.npz"
    np.save(tmp_path / "plain.npy", np.ones(3))
    out["npy"] = tmp_path / "plain.npy"
    out["absent"] = tmp_path / "absent.npz"
    return out


def test_read_of_a_damaged_file_names_file_and_reason(tmp_path):
    want = {"truncated": {"not_npz", "damaged"}, "empty": {"not_npz"}, "text": {"not_npz"},
            "tail_cut": {"not_npz", "damaged"}, "bad_json": {"bad_meta"}, "json_list": {"bad_meta"},
            "no_provenance": {"bad_meta"}, "future": {"version"}, "short_ft": {"columns"},
            "npy": {"not_npz"}, "absent": {"not_found"}}
    for name, path in _damaged(tmp_path).items():
        with pytest.raises(SourceError) as ei:
            Contacts.read(path)
        e = ei.value
        assert e.file == str(path) and str(path) in str(e), name
        assert e.reason in want[name], (name, e.reason, str(e))


def test_bad_scalars_and_columns_are_maxforce_errors():
    for kw in ({"mu": "abc"}, {"pressure": "high"}, {"time": [1, 2]}, {"step": 1.5}, {"step": "3"}):
        with pytest.raises(MaxforceError):
            Contacts(fn=[1.0], ft=[0.0], **kw)
    with pytest.raises(MaxforceError, match="numbers"):
        Contacts(fn=["a"], ft=[0.0])
    with pytest.raises(MaxforceError, match="integers"):
        Contacts(fn=[1.0], ft=[0.0], i=["x"], j=[1])


_SAVED = None


def _saved_lattice(tmp_path_factory):
    global _SAVED
    if _SAVED is None:
        c = _square_lattice(n=4)
        c = Contacts(**{k: getattr(c, k) for k in ("fn", "ft", "i", "j", "branch", "force", "volume", "mu")},
                     extra={"delta": np.arange(len(c)) * 0.01}, meta={"phi": 0.8, "static": True},
                     provenance=Provenance("driver", options={"seed": 3}))
        _SAVED = (c, c.save(tmp_path_factory.mktemp("npz") / "c.npz").read_bytes())
    return _SAVED


@settings(max_examples=150, deadline=None)
@given(muts=mutations(kinds=("flip", "delete", "insert", "truncate")))
def test_fuzz_read_of_a_mutated_npz(tmp_path_factory, muts):
    # the zip CRCs and the stored column list catch every change to the data: a read that
    # succeeds gives back exactly what was saved
    c, raw = _saved_lattice(tmp_path_factory)
    p = tmp_path_factory.mktemp("fz") / "m.npz"
    p.write_bytes(mutate(raw, muts))
    t0 = time.perf_counter()
    try:
        d = Contacts.read(p)
    except SourceError as e:
        assert e.file == str(p) and e.reason in {"not_npz", "damaged", "no_meta", "bad_meta", "version", "columns"}
    else:
        assert d.columns() == c.columns() and d.meta == c.meta and d.provenance == c.provenance
        for k in ("fn", "ft", "i", "j", "branch", "force"):
            np.testing.assert_array_equal(getattr(d, k), getattr(c, k))
        assert (d.volume, d.mu, d.pressure) == (c.volume, c.mu, c.pressure)
    assert time.perf_counter() - t0 < TIME_BOUND


# ---------------------------------------------------------------------- arbitrary arrays in
_any_dtype = st.sampled_from([np.float64, np.float32, np.float16, np.int64, np.int8, np.uint16, np.bool_,
                              np.complex128])


@settings(max_examples=80, deadline=None)
@given(data=st.data(), dtype=_any_dtype, n=st.integers(0, 6), masked=st.booleans())
def test_contacts_from_arbitrary_arrays(data, dtype, n, masked):
    # nan, inf, extreme magnitudes, any dtype, masks: a faithful Contacts or a MaxforceError
    fn = data.draw(hnp.arrays(dtype, n))
    ft = data.draw(hnp.arrays(dtype, n))
    if masked:
        fn = np.ma.masked_array(fn, mask=data.draw(hnp.arrays(np.bool_, n)))
    try:
        with np.errstate(all="ignore"):
            c = Contacts(fn=fn, ft=ft)
    except MaxforceError as e:
        assert str(e)
        assert (np.iscomplexobj(fn) or (masked and np.ma.is_masked(fn))
                or np.any(np.asarray(ft, dtype=np.float64) < 0))
        return
    assert not np.iscomplexobj(fn) and not (masked and np.ma.is_masked(fn))
    np.testing.assert_array_equal(c.fn, np.asarray(fn, dtype=np.float64))
    np.testing.assert_array_equal(c.ft, np.asarray(ft, dtype=np.float64))
    assert c.fn.dtype == np.float64 and not c.fn.flags.writeable and len(c) == n


def test_statistics_mask_keeps_nan_for_the_fit_to_refuse():
    c = Contacts(fn=np.array([1.0, 0.0, -1.0, np.nan, 2.0]), ft=np.zeros(5),
                 wall=np.array([False, False, False, False, True]))
    assert c.statistics_mask().tolist() == [True, True, False, True, False]
    assert c.statistics_mask(strict=True).tolist() == [True, False, False, True, False]
    assert Contacts(fn=np.array([1.0, -1.0]), ft=np.zeros(2)).statistics_mask().tolist() == [True, False]
