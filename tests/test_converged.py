"""What "converged" means, split in two (FitResult.optimum_ok and .uncertainty), and compare's
rule that a form whose optimum is not certified is retried or left out of the ranking."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import optimize, stats

import maxforce
import maxforce.families as F
from maxforce.comparison import _certified, _fit_one, compare
from maxforce.errors import ArgumentError
from maxforce.families import base


@pytest.fixture(scope="module")
def edge_data():
    # exponential data on which Radjai-Roux's likelihood rises toward its limit scale -> 0
    return np.random.default_rng(1).exponential(1.0, 300)


def test_smooth_fit_is_certified_with_the_hessian():
    x = np.random.default_rng(0).gamma(2.0, 1.5, 800)
    f = F.get("q-model").fit(x)
    assert f.optimum_ok and f.uncertainty == "hessian" and f.converged and f.certified
    assert f.intervals is None and f.optimum_note == ""


def test_constructors_without_the_split_take_converged():
    f = maxforce.fit_marginal(np.random.default_rng(0).gamma(3.0, 1.0, 500))
    assert f.optimum_ok is True and f.uncertainty == "hessian"
    g = dataclasses.replace(f, converged=False, optimum_ok=None, uncertainty=None)
    assert g.optimum_ok is False and g.uncertainty == "none"
    with pytest.raises(ArgumentError, match="uncertainty"):
        dataclasses.replace(f, uncertainty="sandwich")


def test_profile_intervals_where_the_hessian_fails(monkeypatch):
    # without a Hessian (as at a kink) the errors are profile-likelihood intervals; for the
    # exponential the profile is the likelihood: n log(1/s) - S/s, whose 1.92 drop is solved
    # here independently
    x = np.random.default_rng(3).exponential(2.0, 400)
    monkeypatch.setattr(base, "_observed_cov",
                        lambda f, th, dom, bounds=None: (np.full((1, 1), np.nan), False))
    f = F.get("exponential").fit(x)
    assert f.optimum_ok and f.uncertainty == "profile" and f.converged
    n, S = x.size, x.sum()
    ll = lambda s: -n * math.log(s) - S / s            # noqa: E731
    top = ll(S / n) - 0.5 * stats.chi2.ppf(0.95, 1)
    lo = optimize.brentq(lambda s: ll(s) - top, 0.5 * S / n, S / n, xtol=1e-12)
    hi = optimize.brentq(lambda s: ll(s) - top, S / n, 2 * S / n, xtol=1e-12)
    got = f.intervals["scale"]
    assert got[0] == pytest.approx(lo, rel=1e-5) and got[1] == pytest.approx(hi, rel=1e-5)
    assert f.stderr[0] == pytest.approx((hi - lo) / (2 * 1.959963984540054), rel=1e-5)
    # no profile asked: no uncertainty, so not converged, though the optimum is certified
    g = F.get("exponential").fit(x, profile=False)
    assert g.optimum_ok and g.uncertainty == "none" and not g.converged
    # nor for families with more parameters than profiles are run for (said in the message)
    monkeypatch.setattr(base, "_PROFILE_MAX_K", 0)
    h = F.get("exponential").fit(x)
    assert h.uncertainty == "none" and not h.converged and "no profile intervals" in h.message


def test_profile_of_an_unidentified_direction_reaches_the_edge():
    # Blair's c is not identified when b is pinned near 0: its profile never drops by 1.92
    fam = F.get("exponential")
    x = np.random.default_rng(4).exponential(1.0, 200)
    win = fam.window(x)
    iv = fam.profile_intervals(win, np.array([x.mean()]))
    assert 0 < iv["scale"][0] < x.mean() < iv["scale"][1] < math.inf


def test_the_probe_check_catches_a_point_that_is_not_the_maximum():
    x = np.random.default_rng(5).gamma(2.0, 1.0, 500)
    fam = F.get("q-model")
    win = fam.window(x)
    f = fam.fit(win)
    z = fam._to_z(f.theta)
    assert base.certify_optimum(fam, win, z) == (True, "")
    ok, why = base.certify_optimum(fam, win, z + np.array([0.05, 0.0]))
    assert not ok and "higher" in why


def test_a_supremum_at_the_domain_edge_is_not_certified(edge_data):
    f = F.get("radjai-roux").fit(edge_data)
    assert not f.optimum_ok and not f.converged and f.uncertainty == "none"
    assert "edge of the domain" in f.optimum_note and "NOT certified" in f.message


def test_face_fit_is_certified_by_kkt_with_profile_intervals():
    heavy = np.random.default_rng(6).weibull(0.6, 400)
    fam = F.MaxentClosed()
    win = fam.window(heavy)
    f = fam.fit(win)
    assert f.theta[1] == 0 and f.optimum_ok and f.uncertainty == "profile" and f.converged
    # against a brute-force profile on a grid (la_s two-sided, Wilks 1.92; lb_s one-sided on
    # its boundary, chi-bar-square 1.35)
    (la_lo, la_hi), (lb_lo, lb_hi) = f.intervals["la_s"], f.intervals["lb_s"]
    la = np.linspace(la_lo - 0.05, la_hi + 0.05, 401)
    lb = np.concatenate([[0.0], np.geomspace(1e-7, 0.05, 500)])
    grid = np.stack(np.meshgrid(la, lb, indexing="ij"), axis=-1)
    L = np.asarray(fam.loglike(grid.reshape(-1, 2), win)).reshape(la.size, lb.size)
    inside = la[L.max(axis=1) >= f.loglike - 0.5 * stats.chi2.ppf(0.95, 1)]
    assert inside.min() == pytest.approx(la_lo, abs=1e-3) and inside.max() == pytest.approx(la_hi, abs=1e-3)
    top = lb[L.max(axis=0) >= f.loglike - 0.5 * stats.chi2.ppf(0.90, 1)].max()
    assert lb_lo == 0 and top == pytest.approx(lb_hi, rel=0.03)
    g = fam.fit(win, profile=False)
    assert g.optimum_ok and g.uncertainty == "none" and not g.converged
    # on data narrower than the exponential the face is not the maximum: KKT says so
    fam = F.MaxentClosed()
    narrow = np.abs(np.random.default_rng(7).normal(size=400))
    win = fam.window(narrow)
    th = F.maxent.maxent_face(fam, win)
    ok, why = F.maxent.face_kkt(fam, win, th, float(fam.loglike(th, win)))
    assert not ok and "into the domain" in why


def test_retry_certifies_a_fit_stopped_short():
    x = np.random.default_rng(8).gamma(2.0, 1.0, 500)
    fam = F.get("q-model")
    good = _fit_one(fam, x, None, None)
    win = good.win
    off = fam._certified_fit(win, fam._to_z(good.theta) + np.array([0.2, -0.1]), None, None,
                             True, "a stopped search")
    assert not off.optimum_ok
    m = _fit_one(fam, None, None, None, win=win, fit=off)
    m2, why = _certified(m)
    assert why == "" and m2.optimum_ok and m2.loglike == pytest.approx(good.loglike, abs=1e-6)
    assert "retry" in m2.note


def test_compare_leaves_an_uncertified_form_out_of_the_ranking(edge_data):
    c = compare(edge_data, ["exponential", "q-model", "radjai-roux"], loo=False, bootstrap=0,
                gof=0)
    assert "radjai-roux" in c.excluded and "edge of the domain" in c.excluded["radjai-roux"]
    assert c.ranking == ["exponential", "q-model"] and c.best != "radjai-roux"
    last = c.rows[-1]
    assert last["model"] == "radjai-roux" and last["rank"] is None and not last["ranked"]
    assert "left out of the ranking" in last["note"]
    assert all({p["a"], p["b"]} <= {"exponential", "q-model"} for p in c.pairs)
    md = c.to_markdown()
    assert "radjai-roux: left out of the ranking" in md
    assert c.to_dict()["excluded"] == c.excluded


def test_compare_refits_a_local_maximum_at_the_higher_one():
    # gamma(2) data, n = 300: Radjai-Roux's first fit (Nelder-Mead, certified by its probes)
    # stops 0.019 below the maximum its own quasi-Newton search finds; compare refits there
    from maxforce import comparison as C
    x = np.random.default_rng(5).gamma(2.0, 1.0, 300)
    m = C._fit_one(C._family("radjai-roux"), x, None, None, profile=True)
    m2, why = C._global(m)
    assert why == "" and m2.optimum_ok
    assert m2.loglike > m.loglike + 1e-3 and "refitted at a higher maximum" in m2.note
    # the refitted maximum is a maximum: no start of the family's search beats it
    fam = m2.fam
    best = max(float(fam.loglike(fam.mle(m2.win, [s]), m2.win)) for s in fam._starts(m2.win))
    assert best <= m2.loglike + 1e-6
    # and a fit already at its maximum is left as it is
    q = C._fit_one(C._family("q-model"), x, None, None, profile=True)
    assert C._global(q)[0] is q


def test_derivatives_near_a_bound_take_steps_by_its_distance():
    """``f(b) = A log(1 - b) + B b`` (Blair's ``log(1 - b e^{-c x^2})`` of the small forces,
    plus the rest linear in ``b``), maximal at ``b* = 1 - A/B = 0.9976`` (the demo's fit at
    P = 9.99): at ``b*`` the score is 0 and ``f'' = -A/(1 - b*)^2`` exactly. Steps of ``1e-4
    |b|`` (0.04 of ``1 - b``) give a score of ``f''' h^2 / 6 ~ -24`` where it is 0 (on the
    demo's forces the gradient check then failed at a maximum); steps of ``1e-4`` of the
    distance to the bound give it to 1e-2 and ``f''`` to 2e-5 (the rounding of f / h^2)."""
    from maxforce.families._optimize import _num_grad, _observed_cov

    A, bstar = 100.0, 0.9976
    B = A / (1.0 - bstar)
    f = lambda th: A * math.log1p(-th[0]) + B * th[0]     # noqa: E731
    inside = lambda th: bool(th[0] < 1.0)                   # noqa: E731
    th = np.array([bstar])
    bounds = ((-math.inf, 1.0),)
    g_old = _num_grad(f, th, inside)
    assert abs(g_old[0]) > 5.0                  # what the old steps gave: the check is needed
    g = _num_grad(f, th, inside, bounds)
    assert abs(g[0]) < 1e-2
    cov, ok = _observed_cov(f, th, inside, bounds)
    assert ok
    assert 1.0 / cov[0, 0] == pytest.approx(A / (1.0 - bstar) ** 2, rel=2e-5)   # (rounding)


def test_blair_finds_its_maxent_limit():
    """Maxent data with la > 0: Blair's family holds the maxent marginal as its limit
    b -> -inf (e^{-c x^2 - d x}, la = d, lb = c), so its maximum is at least the maxent
    fit's (less rounding): found by its searched starts (the three starts' searches stopped
    at a local maximum tens below on the demo's forces), with (c, d) near (lb, la) in the
    fit's unit (the mean force)."""
    x = maxforce.maxent_marginal(0.165, 0.259).rvs(20000, random_state=np.random.default_rng(4))
    fam = F.get("blair")
    fb = fam.fit(x)
    fm = F.get("maxent").fit(x)
    assert fb.optimum_ok, fb.message
    assert fb.loglike >= fm.loglike - 1e-3, (fb.theta, fb.loglike, fm.loglike)
    assert fb.theta[0] < -100
    m = float(x.mean())
    la_unit, lb_unit = 0.165 * m, 0.259 * m * m        # the multipliers in units of the mean
    assert fb.theta[1] == pytest.approx(lb_unit, rel=0.1)
    assert fb.theta[2] == pytest.approx(la_unit, abs=0.05)
