"""Radjai–Roux's best break in one compiled pass (maxforce.families._rrprofile) is numpy's
``nanargmax`` of the vectorized profile (``RadjaiRouxFamily._profile`` over the sorted
forces): the same index, the same value to rounding, ties and a constant tail included."""
import numpy as np
import pytest

from maxforce import families
from maxforce.families._rrprofile import best_break


def _window(x):
    fam = families.get("radjai-roux")
    return fam, fam.window(x)


@pytest.mark.parametrize("case", ["exponential", "gamma", "ties", "few", "heavy"])
def test_best_break_is_numpys_nanargmax(case):
    rng = np.random.default_rng(3)
    x = {"exponential": rng.exponential(1.0, 5000), "gamma": rng.gamma(2.5, 0.4, 5000),
         "ties": np.round(rng.exponential(1.0, 3000), 2) + 0.01,
         "few": rng.exponential(1.0, 5), "heavy": rng.pareto(1.5, 4000) + 1e-3}[case]
    fam, win = _window(x)
    xs = win.cache["xs"]
    ll, _, _ = fam._profile(xs[1:], win)
    j, best = best_break(xs, win.cache["cumlog"], win.cache["cumx"], win.n)
    if not np.isfinite(ll).any():
        assert j == -1
        return
    ref = int(np.nanargmax(ll))
    assert best == pytest.approx(float(ll[ref]), rel=1e-13, abs=1e-9)
    # the same break, or one whose profile ties the best to rounding
    assert j == ref or abs(float(ll[j]) - float(ll[ref])) <= 1e-12 * abs(float(ll[ref]))


def test_the_refit_is_the_profiles_maximum():
    """The refit (mle) reaches at least the best profile value over the forces."""
    x = np.random.default_rng(5).exponential(2.0, 20000)
    fam, win = _window(x)
    th = fam.mle(win)
    ll, _, _ = fam._profile(win.cache["xs"][1:], win)
    assert float(fam.loglike(th, win)) >= float(np.nanmax(ll)) - 1e-9 * abs(float(np.nanmax(ll)))
