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
