"""The family protocol (maxforce.families) and the forms' families: windowed normalization,
the O(1) likelihoods against the per-point sums, the fits, and the shared result base."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

import maxforce
from maxforce import families as F
from maxforce.errors import FitError, MaxforceError
from maxforce import blair, qmodel, radjai_roux

# (family, true parameters, a generator of data with those parameters in force units)
CASES = {
    "maxent": (None, lambda rng, n: maxforce.maxent_marginal(-0.65, 0.58, scale=2.0).rvs(n, random_state=rng)),
    "exponential": (np.array([2.0]), lambda rng, n: rng.exponential(2.0, n)),
    "q-model": (np.array([2.5, 2.0]), lambda rng, n: qmodel(2.5, scale=2.0).rvs(n, random_state=rng)),
    "radjai-roux": (np.array([0.6, 1.8, 2.0]), lambda rng, n: radjai_roux(0.6, 1.8, scale=2.0).rvs(n, random_state=rng)),
    "blair": (np.array([0.8, 2.0, 1.3]), lambda rng, n: blair(0.8, 2.0, 1.3, scale=2.0).rvs(n, random_state=rng)),
}


def _theta(fam, win):
    f = fam.fit(win)
    return fam.theta_of(f, win)


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("window", [(None, None), (0.4, None), (0.4, 5.0)])
def test_windowed_density_integrates_to_one(name, window):
    fam = F.get(name)
    rng = np.random.default_rng(1)
    x = CASES[name][1](rng, 3000)
    t, u = window
    win = fam.window(x, t, u, unit=2.0)
    th = _theta(fam, win)
    lo, hi = (t or 0.0), (u or np.inf)
    f = lambda v: float(np.exp(fam.logpdf(np.array([v]), th, threshold=lo, upper=hi, unit=2.0))[0])  # noqa: E731
    pts = [p for p in (1.0, 2.0, 4.0) if lo < p < hi]
    total = sum(integrate.quad(f, a, b, limit=200, epsabs=1e-13, epsrel=1e-12)[0]
                for a, b in zip([lo] + pts, pts + [hi]))
    assert total == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", list(CASES))
def test_fast_likelihood_equals_the_sum_over_points(name):
    """Sufficient statistics (O(1)) or sorted cumulative sums against per-point sums."""
    fam = F.get(name)
    rng = np.random.default_rng(2)
    x = CASES[name][1](rng, 2000)
    win = fam.window(x, 0.3, 6.0)
    th = _theta(fam, win)
    rows = th * (1 + 0.05 * rng.standard_normal((7, th.size)))
    ll = fam.loglike(rows, win)
    base = F.Family.pointwise(fam, rows, win).sum(axis=-1) if name != "maxent" else None
    pw = fam.pointwise(rows, win).sum(axis=-1)
    assert np.allclose(ll, pw, rtol=1e-12)
    if base is not None:
        assert np.allclose(ll, base, rtol=1e-12)


def test_maxent_family_is_fit_marginal():
    rng = np.random.default_rng(3)
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=2.0).rvs(4000, random_state=rng)
    fam = F.get("maxent")
    for t, u in ((None, None), (0.5, None), (0.5, 6.0)):
        win = fam.window(x, t, u)
        fit = fam.fit(win)
        ref = maxforce.fit_marginal(x, threshold=t, upper=u)
        assert fit.loglike == ref.loglike and fit.la == ref.la and fit.n_excluded == ref.n_excluded
        th = fam.theta_of(fit, win)
        assert float(fam.loglike(th, win)) == pytest.approx(ref.loglike, rel=1e-13)
        rep = fam.reported(th, win)
        assert [float(rep[k]) for k in ("la", "lb", "scale")] == pytest.approx(
            [ref.la, ref.lb, ref.scale], rel=1e-11)
        # the per-point density is the frozen maxent marginal renormalized on the window
        d = ref.dist
        lo, hi = (t or 0.0), (u or np.inf)
        lm = np.log(d.sf(lo) - (d.sf(hi) if np.isfinite(hi) else 0.0))
        assert np.allclose(fam.pointwise(th, win), d.logpdf(win.x) - lm, rtol=1e-11)


@pytest.mark.parametrize("name", ["exponential", "q-model", "radjai-roux", "blair"])
def test_fit_recovers_the_parameters(name):
    fam = F.get(name)
    truth, gen = CASES[name]
    x = gen(np.random.default_rng(4), 6000)
    fit = fam.fit(x, threshold=0.3, unit=2.0)
    assert isinstance(fit, F.FitResult) and fit.names == fam.param_names
    z = (fit.theta - truth) / fit.stderr
    assert np.all(np.abs(z) < 4.5), (fit.theta, fit.stderr)
    assert fit.loglike == pytest.approx(float(fam.loglike(fit.theta, fam.window(x, 0.3, unit=2.0))))
    assert fit.aic == pytest.approx(2 * fam.k - 2 * fit.loglike)


def test_results_share_the_base():
    rng = np.random.default_rng(5)
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(500, random_state=rng)
    m = maxforce.fit_marginal(x)
    assert isinstance(m, F.FitResult)
    assert m.params == {"la": m.la, "lb": m.lb, "scale": m.scale}
    d = maxforce.coulomb_joint(0.8, 0.6, 0.5, 0.4, 0.3, 2.0)
    xy = d.rvs(800, random_state=1)
    j = maxforce.fit_joint(xy[:, 0], xy[:, 1], 2.0)
    assert isinstance(j, F.FitResult) and j.converged
    assert list(j.params) == list(j.names) and j.params["slope"] == j.slope
    with pytest.raises(Exception):
        m.la = 1.0   # results are immutable


def test_joint_family_matches_fit_joint():
    d = maxforce.coulomb_joint(0.8, 0.6, 0.5, 0.4, 0.3, 2.0)
    xy = d.rvs(1500, random_state=2) * [3.0, 1.5]
    fam = F.JointFamily(mu=1.0)
    win = fam.window(xy)
    fit = fam.fit(win)
    th = fam.theta_of(fit, win)
    assert float(fam.loglike(th, win)) == pytest.approx(fit.loglike, rel=1e-10)
    assert float(fam.pointwise(th, win).sum()) == pytest.approx(fit.loglike, rel=1e-10)
    rep = fam.reported(th, win)
    assert [float(rep[k]) for k in fit.names] == pytest.approx(list(fit.values), rel=1e-8)


def test_registry_and_errors():
    assert set(F.available()) >= {"maxent", "exponential", "q-model", "radjai-roux", "blair", "joint"}
    assert F.get("qmodel").name == "q-model"
    with pytest.raises(MaxforceError, match="unknown family"):
        F.get("lognormal")   # (weibull is a family now: docs/families.md)
    with pytest.raises(FitError, match="exactly 0"):
        F.get("q-model").window(np.array([0.0, 1.0, 2.0, 3.0]))
    assert F.get("q-model").window(np.array([0.0, 1.0, 2.0, 3.0]), threshold=0.5).n == 3
    with pytest.raises(FitError, match="raw"):
        F.JointFamily().window(np.ones((5, 2)))
    assert math.isinf(F.get("maxent").window(np.arange(1.0, 6.0)).upper)


@pytest.mark.parametrize("sets", [3, pytest.param(8, marks=pytest.mark.slow)])
@pytest.mark.parametrize("name", ["radjai-roux", "blair", "q-model", "maxent"])
def test_form_fits_do_not_depend_on_the_force_unit(name, sets):
    """A form's maximum likelihood is the same optimum in any force unit: the gain over the
    exponential agrees for x, 3.7 x and 0.013 x (non-power-of-two factors, where rounding
    differs). Radjai-Roux's break makes its likelihood piecewise in the scale: with scipy's
    relative first simplex (5 % of each coordinate, hence of log scale) 16 of 40 exponential
    data sets stopped at another optimum after rescaling, by up to 4.6 log-likelihood units."""
    fam, expo = F.get(name), F.get("exponential")
    rng = np.random.default_rng(11)
    for _ in range(sets):
        # exponential data (where the old search failed); maxent needs CV < 1: gamma(1.5)
        x = rng.gamma(1.5, 1 / 1.5, 1500) if name == "maxent" else rng.exponential(1.0, 1500)
        gains = [fam.fit(x * c).loglike - expo.fit(x * c).loglike for c in (1.0, 3.7, 0.013)]
        assert max(gains) - min(gains) < 1e-6, gains


def test_joint_window_has_the_marginal_checks():
    """One validator: the joint's window refuses a bad threshold and fewer than 3 contacts,
    like every other family's (it skipped both before)."""
    X = np.column_stack([np.arange(1.0, 6.0), 0.2 * np.arange(1.0, 6.0)])
    fam = F.JointFamily(mu=1.0)
    for t in (-1.0, math.nan, math.inf):
        with pytest.raises(FitError) as e:
            fam.window(X, threshold=t)
        assert e.value.reason == "bad_threshold"
    with pytest.raises(FitError, match="need at least 3") as e:
        fam.window(X, threshold=3.5)
    assert e.value.reason == "too_few" and e.value.values["n"] == 2
    assert fam.window(X, threshold=3.0).n == 3


def test_every_family_is_registered_under_its_own_name():
    """One name per family (issue 19, part 3): the registry key is the instance's ``name``
    (the banded joint's was ``"joint"``, the paper's joint's key), so a comparison row, the
    sampler's attrs and ``families.get`` agree; every nesting declaration names registered
    families, and the banded joint is ``joint-log`` at ``kappa = 0`` as the paper's joint is."""
    fams = F.registered()
    assert {k: f.name for k, f in fams.items()} == {k: k for k in fams}
    assert all(F.get(k).name == k for k in fams)
    assert {a for pair in F.NESTED for a in pair} <= set(fams)
    assert F.NESTED[("joint-banded", "joint-log")] == F.NESTED[("joint", "joint-log")]
    assert F.get("joint_banded").name == "joint-banded"
