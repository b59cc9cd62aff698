"""The q-model's density at one shape broadcast over the data (what a likelihood, a frozen
law and the bootstrap's pointwise terms evaluate) is the element-by-element one, exactly:
its normalizer evaluated once (qmodel._norm_of_rows) changes no number."""
from __future__ import annotations

import numpy as np
import pytest

from maxforce.families.qmodel import _qmodel_logpdf, _qmodel_norm


@pytest.mark.parametrize("k", [0.3, 1.0, 2.7, 9.999, 10.0, 37.5, 1e9, 1e300])
def test_logpdf_at_one_shape_is_the_elementwise_one(k):
    x = np.r_[0.0, 1e-300, np.random.default_rng(1).gamma(2.0, 0.5, 200), 1.0, np.inf]
    got = _qmodel_logpdf(x, k)
    want = np.array([_qmodel_logpdf(np.array([v]), np.array([k]))[0] for v in x])
    np.testing.assert_array_equal(got, want)
    # a k that varies over the data takes the per-element path, with the same numbers
    ks = np.full(x.size, k)
    ks[3] = 2.0 * k
    mixed = _qmodel_logpdf(x, ks)
    np.testing.assert_array_equal(np.delete(mixed, 3), np.delete(want, 3))
    assert mixed[3] == _qmodel_logpdf(x[3:4], np.array([2.0 * k]))[0]
    assert _qmodel_norm(np.array([k]))[0][0] == _qmodel_norm(k)[0]


def _log1pmx_numpy(t):
    """The numpy form of the series (the reference the compiled pass replaced)."""
    t = np.asarray(t, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        sm = np.abs(t) < 0.5
        ts = np.where(sm, t, 0.0)
        sv = ts / (2.0 + ts)
        s2 = sv * sv
        acc = np.zeros_like(ts)
        for j in range(16, 0, -1):
            acc = acc * s2 + 1.0 / (2 * j + 1)
        series = -ts * ts / (2.0 + ts) + 2.0 * sv * s2 * acc
        return np.where(sm, series, np.log1p(t) - t)


def test_log1pmx_compiled_is_the_series_and_mpmath():
    import mpmath as mp
    from maxforce.families.qmodel import _log1pmx
    rng = np.random.default_rng(2)
    t = np.r_[0.0, 1e-300, -1e-12, 0.4999, -0.4999, 0.5, -0.5, -1.0, -2.0, np.inf, np.nan,
              rng.uniform(-0.99, 3.0, 2000), rng.normal(0, 1e-4, 100)]
    got = _log1pmx(t)
    np.testing.assert_allclose(got, _log1pmx_numpy(t), rtol=4e-16, atol=0, equal_nan=True)
    assert _log1pmx(t[:21].reshape(3, 7)).shape == (3, 7) and np.ndim(_log1pmx(0.1)) == 0
    with mp.workdps(40):
        for v in t[11:60]:
            want = float(mp.log1p(mp.mpf(v)) - mp.mpf(v))
            assert _log1pmx(v) == pytest.approx(want, rel=1e-14, abs=1e-300)
