"""Exact sampling of the joint: envelope rigour, stage-wise KS tests, hard cases."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, stats

from maxforce import coulomb_joint
from maxforce._jointrvs import WedgeSampler

REF = json.loads((Path(__file__).parent / "reference" / "joint_reference.json").read_text())
CASES = {k: tuple(v["params"]) for k, v in REF.items()}
CASES["lnn_zero"] = (1.0, 0.0, 1.0, 0.5, 0.3, 2.0)        # B(0) = 0: exponential along xn
CASES["B_touches_zero"] = (1.0, 1.0, 2.0, 1.0, -2.0, 2.0)  # B = (1 - u)^2 inside the wedge


@pytest.mark.parametrize("name", sorted(CASES))
def test_stage1_envelope_dominates_and_squeeze_is_below(name):
    S = WedgeSampler(CASES[name])
    # every piece, 64 points each including both ends: log h <= log c (and >= the squeeze)
    t = np.linspace(0.0, 1.0, 64)
    u = S.lo[:, None] + S.w[:, None] * t
    u = np.minimum(u, CASES[name][5])
    lh = S._log_h(u.ravel()).reshape(u.shape)
    fin = np.isfinite(lh)
    c = np.broadcast_to(S.logc[:, None], u.shape)
    l = np.broadcast_to(S.logl[:, None], u.shape)
    tol = 1e-13 * np.maximum(1.0, np.abs(lh[fin]))
    assert np.all(lh[fin] <= c[fin] + tol)
    assert np.all(l[fin] <= lh[fin] + tol)
    assert S.acceptance > 0.85


@pytest.mark.parametrize("A,B", [(1.0, 0.5), (2.0, 0.0), (-40.0, 1.0), (30.0, 1e-8),
                                 (0.0, 3.0), (1e-3, 1e-3)])
def test_stage2_radial_draws(A, B):
    rng = np.random.default_rng(5)
    x = WedgeSampler._draw_x(np.full(40000, A), np.full(40000, B), rng)
    assert np.all(x > 0)
    xs = 2.0 / (A + math.sqrt(A * A + 8 * B)) if A >= 0 else (math.sqrt(A * A + 8 * B) - A) / (4 * B)

    def logg(r):
        return math.log(r) - A * r - B * r * r - (math.log(xs) - A * xs - B * xs * xs)
    Z = integrate.quad(lambda r: math.exp(logg(r)), 0, np.inf, points=None, limit=200,
                       epsrel=1e-12)[0] if A > -10 else \
        integrate.quad(lambda r: math.exp(logg(r)), 0, 60, points=[xs], limit=200, epsrel=1e-12)[0]

    def cdf(r):
        return np.array([integrate.quad(lambda s: math.exp(logg(s)), 0, ri, limit=200,
                                        points=[xs] if ri > xs else None, epsrel=1e-12)[0]
                         for ri in np.atleast_1d(r)]) / Z
    q = np.quantile(x, [0.1, 0.3, 0.5, 0.7, 0.9])
    # the empirical quantiles sit at the right probabilities (binomial sd ~ 2e-3)
    np.testing.assert_allclose(cdf(q), [0.1, 0.3, 0.5, 0.7, 0.9], atol=1e-2)


@pytest.mark.parametrize("name", ["apex", "near_exponential", "full_quadrant", "closed_wedge",
                                  "gauss_inside", "lnn_zero", "B_touches_zero"])
def test_hard_case_samples_match_marginals(name):
    J = coulomb_joint(*CASES[name])
    X = J.rvs(8000, random_state=2024)
    s = J.slope
    assert np.all(X[:, 1] >= 0) and np.all(X[:, 1] <= s * X[:, 0])
    assert stats.kstest(X[:, 0], J.marginal("n").cdf).pvalue > 1e-3
    assert stats.kstest(X[:, 1], J.marginal("t").cdf).pvalue > 1e-3


def test_marginal_and_gap_rvs_use_the_exact_sampler():
    J = coulomb_joint(1.0, 0.5, 1.0, -0.3, 0.2, 1.5)
    for d in (J.marginal("n"), J.marginal("t"), J.coulomb_gap()):
        x = d.rvs(size=(100, 50), random_state=np.random.default_rng(8))
        assert x.shape == (100, 50)
        assert stats.kstest(x.ravel(), d.cdf).pvalue > 1e-3
    g = J.coulomb_gap().rvs(size=1000, random_state=1)
    assert np.all(g <= 0)
    # same seed, same draws: reproducible
    np.testing.assert_array_equal(J.rvs(50, random_state=3), J.rvs(50, random_state=3))
