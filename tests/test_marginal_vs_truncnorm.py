"""The places where scipy.stats.truncnorm breaks down, against mpmath and maxforce.

Each case is one of the issue's measured failures; the mpmath values come from
tests/reference/marginal_mpmath.json (400 digits). maxforce must be right to
1e-10 there, and no worse than truncnorm (whose errors in scipy 1.17, measured
by benchmarks/bench_marginal.py, are in docs/marginal.md).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from maxforce import maxent_marginal

REF = {(c["la"], c["lb"]): c for c in
       json.loads((Path(__file__).parent / "reference" / "marginal_mpmath.json").read_text())["cases"]}


def as_truncnorm(la, lb):
    """The same density as scipy.stats.truncnorm: N(-la/(2lb), 1/(2lb)) truncated at 0."""
    sigma = 1 / math.sqrt(2 * lb)
    mu = -la / (2 * lb)
    return stats.truncnorm(-mu / sigma, np.inf, loc=mu, scale=sigma)


def rel(a, b):
    return np.abs(np.asarray(a, float) - b) / np.abs(b)


def test_variance_near_exponential():
    c = REF[(1.0, 1e-8)]
    ref = float(c["var"])
    ours = rel(maxent_marginal(1.0, 1e-8).var(), ref)
    with np.errstate(all="ignore"):
        theirs = rel(as_truncnorm(1.0, 1e-8).var(), ref)
    assert ours < 1e-12
    assert not theirs < ours


def test_ppf_paper_tangential_fit():
    c = REF[(0.97, 0.01)]
    q = np.array(c["q"])
    ref = np.array([float(v) for v in c["ppf"]])
    ours = rel(maxent_marginal(0.97, 0.01).ppf(q), ref).max()
    with np.errstate(all="ignore"):
        theirs = np.nan_to_num(rel(as_truncnorm(0.97, 0.01).ppf(q), ref), nan=np.inf).max()
    assert ours < 1e-10
    assert not theirs < ours


def test_entropy_with_infinite_upper_end():
    for key in [(-0.65, 0.58), (0.97, 0.01), (300.0, 0.5)]:
        ref = float(REF[key]["entropy"])
        assert abs(maxent_marginal(*key).entropy() - ref) <= 1e-12 * max(1, abs(ref))
        ours = abs(maxent_marginal(*key).entropy() - ref)
        with np.errstate(all="ignore"):
            theirs = abs(as_truncnorm(*key).entropy() - ref)
        assert ours <= np.nan_to_num(theirs, nan=np.inf)  # truncnorm: NaN in scipy 1.17


def test_isf_deep_tail():
    c = REF[(-0.65, 0.58)]
    q = np.array(c["q"])
    ref = np.array([float(v) for v in c["isf"]])
    tail = q <= 1e-100
    ours = rel(maxent_marginal(-0.65, 0.58).isf(q[tail]), ref[tail]).max()
    assert ours < 1e-10
    with np.errstate(all="ignore"):
        theirs = rel(as_truncnorm(-0.65, 0.58).isf(q[tail]), ref[tail]).max()
    assert ours <= np.nan_to_num(theirs, nan=np.inf)  # truncnorm: stuck near 8.2 in scipy 1.17
