"""The MercuryDPM .fstat source on the shared self-test output; bad input; fuzzing."""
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
def fstat(shared_data):
    return shared_dataset(shared_data, "mercurydpm_fstat_selftests")


def _rows(path):
    return np.array([ln.split() for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")],
                    dtype=float)


@pytest.mark.parametrize("name, mu, n_rows, n_wall", [("hopper_3d_demo.fstat", 0.8, 446, 76),
                                                      ("chute_periodic.fstat", 0.5, 171, 0)])
def test_fstat_against_raw_rows(fstat, name, mu, n_rows, n_wall):
    raw = _rows(fstat / name)
    assert raw.shape == (n_rows, 16)
    t0, snap = maxforce.load("mercurydpm", fstat / name, mu=mu, pairs="both")
    assert len(t0) == 0 and t0.time == 0.0
    assert snap.time == raw[0, 0] and len(snap) == n_rows
    np.testing.assert_array_equal(snap.fn, raw[:, 8])
    np.testing.assert_array_equal(snap.ft, raw[:, 9])
    np.testing.assert_array_equal(snap.point, raw[:, 3:6])
    w = raw[:, 2] < 0
    assert int(snap.wall.sum()) == n_wall == int(w.sum())
    np.testing.assert_array_equal(snap.j[w], -raw[w, 2].astype(int) - 1)
    # Coulomb cone, repulsive contacts: ft <= mu fn (MercuryDPM enforces it)
    rep = snap.fn > 0
    assert np.all(snap.coulomb_ratio()[rep] <= 1 + 1e-9)
    # unit vectors
    np.testing.assert_allclose(np.linalg.norm(snap.extra["normal"], axis=1), 1, rtol=1e-9)
    # pairs="once": one row per particle-particle contact, walls untouched
    once = maxforce.load("mercurydpm", fstat / name, mu=mu, empty="skip")
    assert len(once) == 1
    o = once[0]
    keys = {(min(a, b), max(a, b)) for a, b in zip(raw[~w, 1].astype(int), raw[~w, 2].astype(int))}
    assert len(o.select(walls=False)) == len(keys)
    assert int(o.wall.sum()) == n_wall
    assert o.provenance.rows_in == n_rows and "pairs='once'" in o.provenance.notes[0]


def test_fstat_bad_input(fstat, tmp_path):
    text = (fstat / "hopper_3d_demo.fstat").read_text()
    lines = text.splitlines(keepends=True)
    bad = lines.copy()
    bad[10] = bad[10].replace(" ", " x", 1)
    p = tmp_path / "bad.fstat"
    p.write_text("".join(bad))
    with pytest.raises(SourceError) as ei:
        maxforce.load("mercurydpm", p)
    assert ei.value.line == 11 and ei.value.reason in ("non_numeric", "columns")
    with pytest.warns(SourceWarning, match="skipped 1"):
        out = maxforce.load("mercurydpm", p, errors="warn", pairs="both")
    assert len(out[1]) == 445 and out[1].provenance.dropped == {"malformed": 1}
    p.write_text("".join(lines[:5]))
    with pytest.raises(SourceError, match="ends inside a header"):
        maxforce.load("mercurydpm", p)
    p.write_text(text + "".join(lines[3:]))
    with pytest.raises(SourceError) as ei:
        maxforce.load("mercurydpm", p)
    assert ei.value.reason == "duplicate_frame"
    with pytest.warns(SourceWarning, match=r"repeated output time\(s\) left out"):
        assert len(maxforce.load("mercurydpm", p, duplicates="first")) == 2
    p.write_text(lines[6])
    with pytest.raises(SourceError, match="before any '#' header"):
        maxforce.load("mercurydpm", p)
    with pytest.raises(MaxforceError, match="pairs must be"):
        maxforce.load("mercurydpm", fstat / "hopper_3d_demo.fstat", pairs="average")


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=mutations(), lenient=st.booleans(), pairs=st.sampled_from(["once", "both"]))
def test_fuzz_fstat(fstat, tmp_path, muts, lenient, pairs):
    path = tmp_path / "fuzz.fstat"
    path.write_bytes(mutate((fstat / "chute_periodic.fstat").read_bytes()[:6000], muts))
    # pairs='once' keeps one of a contact's two rows: rows and contacts are not one to one
    check_rule("mercurydpm", path, one_row_per_contact=pairs == "both", pairs=pairs,
               errors="warn" if lenient else "raise", duplicates="keep")
