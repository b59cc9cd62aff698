"""Blair's compiled likelihood parts (issue 21: compare's sampler and bootstrap refits of
Blair's form) against independent references: the normalizer ``log Z`` against mpmath's
closed form at 40 digits and against the numpy reference, its ``erfcx`` against mpmath, the
walkers' data sums against numpy's ``_log_h``, and the sampler's vectorized log-likelihood
against the reported one on windows of forces and of binned moments."""
from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest

import maxforce
from maxforce import families
from maxforce.families._blairsum import blair_rows, blair_sum
from maxforce.families._blairz import _erfcx, blair_logz_rows
from maxforce.families.blair import _blair_logz, _log_h


def _mp_logz(b, c, d):
    """``log Z = log(1/d - b J)``, ``J = sqrt(pi) exp(y^2) erfc(y) / (2 sqrt c)``, ``y = d /
    (2 sqrt c)``, in 40-digit arithmetic (no cancellation left at that precision)."""
    with mp.workdps(40):
        b, c, d = mp.mpf(b), mp.mpf(c), mp.mpf(d)
        y = d / (2 * mp.sqrt(c))
        J = mp.sqrt(mp.pi) * mp.exp(y * y) * mp.erfc(y) / (2 * mp.sqrt(c))
        return float(mp.log(1 / d - b * J))


# y = d / (2 sqrt c) from 0.05 to 50 (both sides of the series' y = 7), b across its range
CASES = [(b, c, d) for b in (-2.0, -0.3, 0.0, 0.4, 0.97, 1.0)
         for c, d in ((100.0, 1.0), (1.0, 1.0), (0.3, 2.0), (0.05, 3.0), (0.01, 1.3),
                      (0.0204, 2.0), (1e-4, 1.0), (1e-6, 2.0))]


@pytest.mark.parametrize("b,c,d", CASES)
def test_logz_is_mpmaths(b, c, d):
    got = float(blair_logz_rows([b], [c], [d])[0])
    want = _mp_logz(b, c, d)
    # the series' region (y >= 7) and the direct one carry the numpy reference's accuracy
    assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert got == pytest.approx(float(_blair_logz(b, c, d)), rel=1e-13, abs=1e-13)


def test_logz_rows_is_the_numpy_reference_on_a_wide_grid():
    rng = np.random.default_rng(0)
    m = 5000
    b = np.r_[rng.uniform(-3.0, 1.0, m - 2), 1.0, 0.0]
    c = np.exp(rng.uniform(-40.0, 8.0, m))
    d = np.exp(rng.uniform(-4.0, 4.0, m))
    want = _blair_logz(b, c, d)
    got = blair_logz_rows(b, c, d)
    assert np.isfinite(want).all()
    np.testing.assert_allclose(got, want, rtol=5e-14, atol=5e-14)


def test_erfcx_is_mpmaths():
    ys = np.r_[0.0, 1e-300, 1e-8, np.linspace(1e-3, 6.999, 120)]
    with mp.workdps(40):
        want = np.array([float(mp.exp(mp.mpf(y) ** 2) * mp.erfc(mp.mpf(y))) for y in ys])
    got = np.array([_erfcx(y) for y in ys])
    np.testing.assert_allclose(got, want, rtol=2e-15)


def test_rows_data_sum_is_numpys_log_h():
    rng = np.random.default_rng(1)
    x = np.r_[0.0, 1e-200, rng.exponential(1.0, 500)]
    b = np.array([0.5, 1.0, -0.4, 0.0, 1.0, 0.999])
    c = np.array([1.0, 3.0, 0.7, 2.0, 1e-310, 50.0])
    got = blair_rows(x[1:], b, c)
    want = _log_h(x[None, 1:], b[:, None], c[:, None]).sum(axis=1)
    np.testing.assert_allclose(got, want, rtol=1e-13)
    # the value of blair_sum, row by row, weighted or not
    w = rng.uniform(0.0, 2.0, x.size)
    for r in range(b.size):
        assert blair_rows(x, b[r:r + 1], c[r:r + 1], w)[0] == pytest.approx(
            blair_sum(x, b[r], c[r], w)[0], rel=1e-14, abs=1e-300)
    # b = 1 at a force of 0: h = 0, log h = -inf
    assert blair_rows(x[:3], [1.0], [1.0])[0] == -math.inf


def test_vectorized_loglike_on_binned_moments_is_binned_loglike():
    """On a window of binned moments (what the bootstrap's refits and a window of
    statistics hold) the walkers' log-likelihood is the family's binned one, to rounding."""
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0).rvs(
        20000, random_state=np.random.default_rng(3))
    fam = families.get("blair")
    win = fam.binned_view(fam.window(x))
    assert win is not None and not win.complete
    rng = np.random.default_rng(4)
    th = np.column_stack([rng.uniform(-0.5, 1.0, 30), np.exp(rng.normal(0, 1, 30)),
                          np.exp(rng.normal(0, 0.5, 30))])
    th[0, 0] = 1.5                     # outside the domain
    want = fam.loglike(th, win)
    got = fam.vectorized_loglike(win)(th)
    np.testing.assert_array_equal(np.isneginf(got), np.isneginf(want))
    fin = np.isfinite(want)
    assert fin.sum() == 29
    np.testing.assert_allclose(got[fin], want[fin], rtol=1e-12)


@pytest.mark.parametrize("n", [10000, 40000])
def test_sampler_on_binned_moments_is_the_exact_sum_within_the_bound(n):
    """Where the window is large (``binned_view``), the sampler's log-likelihood is summed
    over the binned moments: within ``2 interpolation_bound()`` per observation of the exact
    sum at rows around the fit, and it is the binned window's likelihood."""
    from maxforce.families._sums import interpolation_bound
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0).rvs(
        n, random_state=np.random.default_rng(1))
    fam = families.get("blair")
    win = fam.window(x)
    bv = fam.binned_view(win)
    assert bv is not None
    th0 = fam.theta_of(fam.fit(win, profile=False), win)
    th = th0 * (1 + 0.05 * np.random.default_rng(2).standard_normal((50, 3)))
    th[:, 0] = np.minimum(th[:, 0], 1.0)
    got = fam.vectorized_loglike(win)(th)
    exact = fam.loglike(th, win)
    assert np.isfinite(exact).all()
    assert np.abs(got - exact).max() <= 2 * interpolation_bound() * n
    np.testing.assert_allclose(got, fam.loglike(th, bv), rtol=1e-12)
