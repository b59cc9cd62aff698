"""Simulation-based calibration (Talts et al. 2018) of maxforce.bayes.sample.

The default suite runs a reduced version (fewer simulations and draws, fixed chain length)
that can still fail: the same check flags a deliberately wrong likelihood (the detection
threshold ignored). The full version (200 simulations, 99 draws, chains to 50 tau; benchmarks/sbc.py
makes the figures of docs/bayes.md) is marked slow.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from maxforce import bayes
from maxforce import families as F

PRIORS = bayes.SBC_PRIORS


def _model(name):
    return F.JointFamily(mu=1.0) if name == "joint" else name


def _binomial_ok(cov, sims, level=0.9):
    lo, hi = stats.binom.interval(0.99, sims, level)
    return np.all((cov * sims >= lo) & (cov * sims <= hi))


@pytest.mark.parametrize("name,sims,n", [("maxent", 40, 200), ("q-model", 40, 200), ("joint", 24, 150)])
def test_sbc_reduced(name, sims, n):
    # the joint without a threshold: its truncated likelihood is adaptive quadrature (slow)
    r = bayes.calibrate(_model(name), PRIORS[name], simulations=sims, n=n,
                        threshold=None if name == "joint" else 0.3,
                        draws=19, steps=300, seed=11)
    assert not r.flagged(), str(r)
    assert _binomial_ok(r.coverage, sims), str(r)
    assert r.ranks.shape == (sims, len(PRIORS[name])) and r.ranks.max() <= 19


def test_sbc_flags_a_wrong_likelihood():
    """Data cut at a detection threshold, the likelihood told there is none."""
    r = bayes.calibrate("maxent", PRIORS["maxent"], simulations=20, n=200, threshold=0.3,
                        fit_threshold=None, draws=19, steps=300, seed=11)
    assert r.flagged(), str(r)
    assert np.min(r.chi2_p) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("name,n", [("maxent", 300), ("q-model", 300), ("joint", 200)])
def test_sbc_full(name, n):
    r = bayes.calibrate(_model(name), PRIORS[name], simulations=200, n=n,
                        threshold=None if name == "joint" else 0.3,
                        draws=99, steps="auto", seed=5)
    assert not r.flagged(), str(r)
    assert np.all((r.coverage >= 0.85) & (r.coverage <= 0.95)), str(r)


def test_sbc_result_and_plot():
    """Uniform ranks pass, ranks piled at one end fail; the figure has one panel each."""
    import matplotlib
    matplotlib.use("Agg")
    rng = np.random.default_rng(0)
    S, L = 200, 99

    def result(ranks):
        hist_p = np.array([stats.chisquare(np.bincount(r // 10, minlength=10)).pvalue for r in ranks.T])
        return bayes.SBCResult(names=("a", "b"), ranks=ranks, draws=L, covered=np.ones((S, 2), bool),
                               level=0.9, chi2_p=hist_p, bins=10, band_ok=np.ones(2, bool),
                               wall_time=0.0, truths=np.zeros((S, 2)))

    good = result(rng.integers(0, L + 1, (S, 2)))
    assert not good.flagged()
    bad = result(np.minimum(rng.integers(0, L + 1, (S, 2)), rng.integers(0, L + 1, (S, 2))))
    assert bad.flagged()
    axes = bayes.plot_sbc(good)
    assert len(axes) == 2
    matplotlib.pyplot.close("all")
