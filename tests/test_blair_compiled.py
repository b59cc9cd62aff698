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


def _mp_logsf(x, b, c, d):
    """``log S(x) = log int_x^inf (1 - b e^{-c s^2}) e^{-d s} ds - log Z`` at 40 digits, the
    integral by its closed form ``e^{-d x}/d - b sqrt(pi)/(2 sqrt c) e^{y^2} erfc(y + sqrt(c)
    x)``."""
    with mp.workdps(40):
        x, b, c, d = (mp.mpf(v) for v in (x, b, c, d))
        y = d / (2 * mp.sqrt(c))
        tail = (mp.exp(-d * x) / d
                - b * mp.sqrt(mp.pi) / (2 * mp.sqrt(c)) * mp.exp(y * y) * mp.erfc(y + mp.sqrt(c) * x))
        return float(mp.log(tail) - mp.mpf(_mp_logz(b, c, d)))


@pytest.mark.parametrize("b,c,d", [v for v in CASES if v[2] != 1.0 or v[1] != 1e-4])
def test_compiled_logsf_is_mpmaths_and_numpys(b, c, d):
    """The sampler's window mass (``blair_logsf_rows``, compiled) against mpmath's closed
    form at thresholds 0.05-5 (within 1e-13 of max(1, |log S|) and 1e-11 relative) and
    against the numpy ``blair_gen._logsf`` it compiles, to 1e-13 of max(1, |log S|)."""
    from maxforce.families._blairz import blair_logsf_rows
    from maxforce.families.blair import blair

    xs = np.array([0.05, 0.1, 1.0, 5.0])
    got = np.array([blair_logsf_rows(x, [b], [c], [d])[0] for x in xs])
    ref = blair._logsf(xs, np.full(4, b), np.full(4, c), np.full(4, d))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * max(1.0, np.abs(ref).max()))
    if b != 1.0 and c >= 1e-2:     # mpmath's difference loses no digits at 40 there
        want = np.array([_mp_logsf(x, b, c, d) for x in xs])
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-13 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("case", ["face", "weighted", "broad"])
def test_sum_table_is_the_exact_data_sum(case):
    """The sampler's table of the data sum (SumTable) against the compiled exact sum at 3000
    walkers spread over its box, the face b = 1 included: within its own measured error
    and the target ``SUM_TABLE_TOL`` per unit of the data's weight; walkers outside the box
    are reported outside."""
    from maxforce.families._blairsum import SUM_TABLE_TOL, SumTable

    rng = np.random.default_rng(21)
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0).rvs(1500, random_state=rng)
    w = None
    box = (0.0, 0.15, 0.05, 1.5)
    if case == "face":
        x = x[x > 0.1]             # the singularity in b at e^{c x0^2}, just beyond b = 1
    elif case == "weighted":
        w = rng.uniform(0.2, 3.0, x.size)
    else:
        box = (0.0, 2.0, 0.01, 10.0)
    tab = SumTable(x, w, *box)
    assert tab.coef is not None and tab.error <= SUM_TABLE_TOL * (x.size if w is None else w.sum())
    b = 1.0 - rng.uniform(box[0], box[1], 3000)
    c = np.exp(rng.uniform(math.log(box[2]), math.log(box[3]), 3000))
    b[:5] = 1.0                    # the face
    want = blair_rows(x, b, c, w)
    assert tab.inside(b, c).all()
    scale = x.size if w is None else w.sum()
    np.testing.assert_allclose(tab(b, c), want, rtol=0, atol=3 * SUM_TABLE_TOL * scale)
    out = tab.inside(np.array([1.0 - box[1] - 1e-3, 1.0, 1.0]),
                     np.array([box[2], box[2] * 0.99, box[3] * 1.01]))
    assert not out.any()


def test_sum_table_refuses_when_the_check_fails():
    """A target no degree meets leaves the table empty: the sampler then sums exactly."""
    from maxforce.families._blairsum import SumTable

    x = np.random.default_rng(3).exponential(1.0, 400)
    tab = SumTable(x, None, 0.0, 0.5, 0.1, 2.0, tol=1e-30)
    assert tab.coef is None and not tab.inside(np.array([0.9]), np.array([1.0])).any()


def test_sampler_uses_the_table_around_the_fit():
    """On 2000 forces above 0.1 the sampler's log-density tabulates the data sum around the
    MLE (walkers within a few standard errors are inside its box) and is the reported
    log-likelihood to 1e-13 relative there and at walkers beyond the box (summed exactly)."""
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=1.0).rvs(
        2000, random_state=np.random.default_rng(5))
    fam = families.get("blair")
    win = fam.window(x, 0.1)
    d = fam._data(win)
    tab = fam._sum_table(win, d["blair_x"], d["blair_w"])
    fit = fam.fit(win)
    th0 = fam.theta_of(fit, win)
    sd = np.asarray(fit.stderr, dtype=float)
    rng = np.random.default_rng(6)
    th = th0 + 2.0 * sd * rng.standard_normal((200, 3))
    th = th[fam.in_domain(th)]
    assert tab is not None and tab.inside(th[:, 0], th[:, 1]).mean() > 0.95
    far = th0 * np.array([1.0, 1e3, 1.0])           # c far beyond the box (at most x50)
    assert not tab.inside(far[:1], far[1:2]).any()
    th = np.vstack([th, far])
    want = fam.loglike(th, win)
    np.testing.assert_allclose(fam.vectorized_loglike(win)(th), want, rtol=1e-13)
