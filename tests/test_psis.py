"""The vectorized PSIS (maxforce._psis.psislw) against arviz.psislw, column for column:
light and heavy tails, r_eff below 1, ties and constant columns (arviz's own path), and
the PSIS-LOO of maxforce.loo unchanged by it."""
from __future__ import annotations

import warnings

import arviz as az
import numpy as np
import pytest

from maxforce._psis import psislw
from maxforce.errors import ArgumentError


def _arviz(lw, reff):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.psislw(lw, reff)


@pytest.mark.parametrize("S,reff", [(2000, 1.0), (2000, 0.4), (400, 1.0), (60, 0.9)])
def test_psislw_is_arviz_column_for_column(S, reff):
    rng = np.random.default_rng(S)
    C = 120
    scale = np.exp(rng.uniform(-3.0, 1.5, C))[:, None]     # light to heavy tails (k > 0.7)
    lw = scale * rng.standard_normal((C, S)) + rng.gumbel(size=(C, S)) * (scale > 1.5)
    lw[0] = 0.0                                     # constant: no tail (k = inf)
    lw[1, : S // 2] = 1.0                           # ties at the top
    lw[2, :] = np.round(lw[2], 1)                   # many ties
    got, k = psislw(lw, reff)
    want, kw = _arviz(lw, reff)
    np.testing.assert_array_equal(np.isfinite(k), np.isfinite(kw))
    fin = np.isfinite(kw)
    np.testing.assert_allclose(k[fin], kw[fin], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    assert (k > 0.7).any() and (k < 0.5).any()


def test_psislw_refuses_other_shapes():
    with pytest.raises(ArgumentError, match="2-d"):
        psislw(np.zeros(10))


def test_loo_elpd_is_arvizs_with_the_vectorized_psis():
    """maxforce.loo's exact path (every observation) against arviz.loo on the same matrix."""
    from maxforce import loo as L
    rng = np.random.default_rng(3)
    y = rng.normal(0.3, 1.0, 200)
    mu = rng.normal(0.3, 0.07, 1000)
    ll = -0.5 * (y[None, :] - mu[:, None]) ** 2 - 0.5 * np.log(2 * np.pi)
    got = L.loo(lambda t, idx: -0.5 * (y[idx][None, :] - t[:, :1]) ** 2 - 0.5 * np.log(2 * np.pi),
                mu[:, None], y.size, observations=None)
    idata = az.from_dict(posterior={"mu": mu[None]}, log_likelihood={"y": ll[None]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = az.loo(idata)
    assert float(got.elpd_loo) == pytest.approx(float(want.elpd_loo), rel=1e-10)
    np.testing.assert_allclose(np.asarray(got.pareto_k), np.asarray(want.pareto_k), rtol=1e-9)
