"""maxent_marginal against mpmath references at 400 digits (tests/reference/).

Tolerance (issue 2, part 3): 1e-10 relative for values, and for logarithms
1e-12 absolute near zero (|ref| < 1) and 1e-12 relative elsewhere.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from maxforce import maxent_marginal

REF = json.loads((Path(__file__).parent / "reference" / "marginal_mpmath.json").read_text())
CASES = REF["cases"]
IDS = [f"la={c['la']:g},lb={c['lb']:g}" for c in CASES]
RTOL = 1e-10


def f(v):
    return np.array([float(s) for s in v]) if isinstance(v, list) else float(v)


def assert_log_close(got, ref, what):
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    fin = np.isfinite(ref)
    assert np.array_equal(np.isfinite(got), fin), f"{what}: finiteness {got} vs {ref}"
    err = np.abs(got[fin] - ref[fin]) / np.maximum(1.0, np.abs(ref[fin]))
    assert np.all(err <= 1e-12), f"{what}: max err {err.max():.2e} at {ref[fin][err.argmax()]}"


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_log_densities(c):
    d = maxent_marginal(c["la"], c["lb"])
    x = np.array(c["x"])
    assert_log_close(d.logpdf(x), f(c["logpdf"]), "logpdf")
    assert_log_close(d.logsf(x), [float(s) for s in c["logsf"]], "logsf")
    assert_log_close(d.logcdf(x), f(c["logcdf"]), "logcdf")
    # the values themselves, relatively, where they are representable
    ref_cdf = np.exp(f(c["logcdf"]))
    ok = ref_cdf > 1e-300
    np.testing.assert_allclose(d.cdf(x)[ok], ref_cdf[ok], rtol=RTOL, atol=0)
    ref_sf = np.exp([float(s) for s in c["logsf"]])
    ok = ref_sf > 1e-300
    np.testing.assert_allclose(d.sf(x)[ok], ref_sf[ok], rtol=RTOL, atol=0)


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_inversion(c):
    d = maxent_marginal(c["la"], c["lb"])
    q = np.array(c["q"])
    np.testing.assert_allclose(d.ppf(q), f(c["ppf"]), rtol=RTOL, atol=0)
    np.testing.assert_allclose(d.isf(q), f(c["isf"]), rtol=RTOL, atol=0)


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_moments_entropy(c):
    d = maxent_marginal(c["la"], c["lb"])
    m, v, s, k = d.stats("mvsk")
    for got, key in ((m, "mean"), (v, "var"), (s, "skew"), (k, "kurt"),
                     (d.moment(3), "m3"), (d.moment(4), "m4")):
        np.testing.assert_allclose(got, f(c[key]), rtol=RTOL, atol=0, err_msg=key)
    ent = f(c["entropy"])
    assert abs(d.entropy() - ent) <= 1e-12 * max(1.0, abs(ent))
    np.testing.assert_allclose(d.std(), np.sqrt(f(c["var"])), rtol=RTOL)


def test_log_partition():
    for c in CASES:
        d = maxent_marginal(c["la"], c["lb"])
        ref = f(c["log_z"])
        assert abs(d.log_z - ref) <= 1e-13 * max(1.0, abs(ref)), (c["la"], c["lb"])


@pytest.mark.parametrize("row", REF["multipliers"], ids=[str(r["sigma2"]) for r in REF["multipliers"]])
def test_multipliers(row):
    la, lb = maxent_marginal.solve_multipliers(row["sigma2"])
    la_ref, lb_ref = f(row["la"]), f(row["lb"])
    np.testing.assert_allclose(la, la_ref, rtol=RTOL)
    np.testing.assert_allclose(lb, lb_ref, rtol=RTOL)
