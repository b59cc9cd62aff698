"""The parametric bootstrap's refits (issue 21, part 2): each family's declared refit path
(:meth:`Family.refit`) against the old Nelder–Mead refits, Blair's compiled data sum against
the reported likelihood, Radjai–Roux's profile against a direct search, and the replicates'
independence of the executor that runs them."""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest
from scipy import optimize, stats

import maxforce
from maxforce import comparison as C
from maxforce import families as F
from maxforce.families.base import OPTIMUM_LLTOL
from maxforce.marginal import maxent_marginal

FORMS = C.DEFAULT_MODELS


def _paper_data(n, seed):
    return np.asarray(maxent_marginal(-0.65, 0.58).rvs(n, random_state=np.random.default_rng(seed)))


# --------------------------------------------------------------------------- Blair's sum
@pytest.mark.parametrize("theta", [(0.5, 1.0, 1.0), (0.97, 0.23, 2.2), (-0.3, 2.0, 1.1),
                                   (1.0 - 1e-13, 1e-5, 3.0), (1.0, 1e-310, 2.0),
                                   (0.9, 40.0, 0.5)])
@pytest.mark.parametrize("threshold", [None, 0.3])
def test_blair_compiled_likelihood_is_the_reported_one(theta, threshold):
    """The refits' value is the family's loglike to summation order (the far-regime
    numerics included: b = 1 with c x^2 underflowing), and its gradient the central
    difference of that loglike (to 1e-3 where the data sum and the normalizer's
    derivatives cancel, b -> 1 at small c; not where the gradient exceeds the floats,
    c = 1e-310: the refits work in log c)."""
    fam = F.get("blair")
    win = fam.window(_paper_data(700, 1), threshold)
    th = np.array(theta)
    ll, g = fam.loglike_score(th, win)
    ref = float(fam.loglike(th, win))
    assert math.isfinite(ref)
    assert ll == pytest.approx(ref, rel=1e-12)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h = 1e-6 * max(abs(th[i]), 1e-2) if i == 0 else 1e-4 * th[i]
        if not (fam.in_domain(th + e) and fam.in_domain(th - e)) or th[i] < 1e-300:
            continue
        fd = (float(fam.loglike(th + e, win)) - float(fam.loglike(th - e, win))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-3 if th[0] > 0.999 else 1e-6,
                                     abs=1e-6 * win.n), (i, g, fd)


# --------------------------------------------------------------------------- Radjai-Roux
def test_radjai_roux_profile_is_the_maximum_over_alpha_beta():
    """At fixed breaks the closed-form profile equals a direct search of the family's
    likelihood over (alpha, beta), and its parameters score no higher there."""
    fam = F.get("radjai-roux")
    win = fam.window(np.random.default_rng(2).gamma(2.0, 0.5, 800))
    for s in (0.4, 1.0, 1.7):
        ll, al, be = (float(v) for v in fam._profile(s, win))
        assert ll == pytest.approx(float(fam.loglike(np.array([al, be, s]), win)), rel=1e-12)
        r = optimize.minimize(lambda z: -float(fam.loglike(np.array([math.exp(z[0]) - 1,
                                                                     math.exp(z[1]), s]), win)),
                              [0.0, 0.5], method="Nelder-Mead",
                              options=dict(xatol=1e-10, fatol=1e-12, maxiter=4000))
        assert -r.fun <= ll + 1e-9 * abs(ll)
        assert -r.fun == pytest.approx(ll, rel=1e-9)


# --------------------------------------------------------------------------- vs the old path
def _nm_polish(fam, win, theta):
    """Nelder–Mead from ``theta`` (a small simplex): the log-likelihood it reaches."""
    n = win.n
    z0 = fam._to_z(theta)
    simplex = z0 + np.vstack([np.zeros(z0.size), 1e-3 * np.eye(z0.size)])
    r = optimize.minimize(lambda z: -float(fam.loglike(fam._from_z(z), win)) / n, z0,
                          method="Nelder-Mead", options=dict(xatol=1e-12, fatol=1e-15,
                                                             maxiter=4000,
                                                             initial_simplex=simplex))
    return -r.fun * n


@pytest.mark.parametrize("kind", ["exponential", "paper"])
def test_refit_maxima_equal_or_exceed_the_nelder_mead_ones(kind):
    """On bootstrap-like data sets (three per kind, n = 400), every form's refit reaches
    the old path's maximum (exponential, q-model, maxent: equal to 1e-8 relative) or a
    higher one (Blair and Radjai–Roux, whose Nelder–Mead searches stop at local maxima),
    and is itself a maximum: Nelder–Mead polishing from it gains less than 1e-8 relative."""
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = rng.exponential(1.0, 400) if kind == "exponential" else _paper_data(400, rng)
        for name in FORMS:
            fam = C._family(name)
            new, _ = C._refit(fam, x, 0.0, None, None)
            old, _ = C._refit_reference(fam, x, 0.0, None)
            tol = 1e-8 * abs(old)
            assert new >= old - tol, (name, new, old)
            if name in ("exponential", "q-model", "maxent"):
                assert new == pytest.approx(old, rel=1e-8), name
            win = fam.window(x)
            theta = fam.mle(win, [])
            if name != "radjai-roux":     # kinked at the data: no simplex polish is exact
                assert _nm_polish(fam, win, theta) <= new + tol, name


def _old_vs_new(n, B, check_p):
    x = _paper_data(n, 5)
    names = list(FORMS)
    fitted = {m: C._fit_one(C._family(m), x, None, None) for m in names}
    S, bigs = fitted["exponential"], [fitted[m] for m in names if m != "exponential"]
    new = C._bootstrap(S, bigs, B, 3)
    old = C._bootstrap(S, bigs, B, 3, reference=True)
    assert new.failed == old.failed == 0
    for m in ("q-model", "maxent"):
        np.testing.assert_allclose(new.lr2[m], old.lr2[m], rtol=1e-8, atol=1e-8)
    # n omega^2 depends on the parameters, which a maximum fixes to the square root of the
    # value's precision (1e-8 in log L: ~1e-4 in the parameters; the old Nelder-Mead
    # stops at its own simplex tolerance, seen 3.3e-4 relative on one of 39 replicates)
    np.testing.assert_allclose(new.omega2[("q-model", "maxent")],
                               old.omega2[("q-model", "maxent")], rtol=2e-3, atol=1e-8)
    assert np.all(new.lr2["blair"] >= old.lr2["blair"] - 1e-6)
    # Radjai-Roux's refit profiles the break at the forces; the old Nelder-Mead moves it
    # between them, where log L can be higher by a few 1e-4 (seen 5e-4 on 3 of 39
    # replicates at n = 500): below the certification's tolerance (lr2 is 2 log L)
    assert np.all(new.lr2["radjai-roux"] >= old.lr2["radjai-roux"] - 2 * OPTIMUM_LLTOL)
    if check_p:
        pn = C._pairs(names, fitted, 0.05, {"exponential": new})
        po = C._pairs(names, fitted, 0.05, {"exponential": old})
        for a, b in zip(pn, po):
            p = max(b["p_value"], 1.0 / (B + 1))
            assert abs(a["p_value"] - b["p_value"]) <= 3 * math.sqrt(p * (1 - p) / B) + 1e-12, (a, b)


def test_bootstrap_draws_are_the_old_paths():
    """The fast path draws the same data sets as the old serial loop (same seed), so the
    statistics of the forms whose old refits were exact (q-model, maxent) are equal (the
    maxima to 1e-8), and the Blair and Radjai–Roux references are never below the old ones
    (their refits never reach lower maxima). Reduced: n = 300, 9 replicates."""
    _old_vs_new(300, 9, False)


@pytest.mark.slow
def test_bootstrap_p_values_agree_with_the_old_path():
    """As above at n = 500, 39 replicates, and the p-values of every pair agree within
    their Monte-Carlo error (3 binomial standard errors of the bootstrap p)."""
    _old_vs_new(500, 39, True)


# --------------------------------------------------------------------------- executors
def test_replicates_are_the_same_on_any_executor():
    """compare(..., executor=...) with threads or processes gives the serial bootstrap's
    statistics bit for bit (the data sets are drawn in the caller, in order)."""
    x = _paper_data(300, 9)
    models = ["exponential", "q-model", "radjai-roux", "blair"]
    base = maxforce.compare(x, models, loo=False, bootstrap=19, seed=4)
    with ThreadPoolExecutor(2) as ex:
        th = maxforce.compare(x, models, loo=False, bootstrap=19, seed=4, executor=ex)
    with ProcessPoolExecutor(2) as ex:
        pr = maxforce.compare(x, models, loo=False, bootstrap=19, seed=4, executor=ex)
    nb = base.null["exponential"]
    for other in (th, pr):
        no = other.null["exponential"]
        for k in nb.lr2:
            np.testing.assert_array_equal(nb.lr2[k], no.lr2[k])
        for k in nb.omega2:
            np.testing.assert_array_equal(nb.omega2[k], no.omega2[k])
        assert other.pairs == base.pairs


def test_bootstrap_blocks_keep_the_draws(monkeypatch):
    """Drawing the data sets in blocks (bounded memory) changes nothing."""
    x = _paper_data(300, 10)
    models = ["exponential", "q-model", "maxent"]
    a = maxforce.compare(x, models, loo=False, bootstrap=19, seed=1)
    monkeypatch.setattr(C, "_DRAW_BLOCK", 2 * 300)
    b = maxforce.compare(x, models, loo=False, bootstrap=19, seed=1)
    for k in a.null["exponential"].omega2:
        np.testing.assert_array_equal(a.null["exponential"].omega2[k],
                                      b.null["exponential"].omega2[k])


@pytest.mark.slow
def test_bootstrap_size_under_the_null_is_alpha():
    """Exponential data, the default forms, B = 99: the nested Blair and Radjai–Roux tests
    reject at their level (count over 200 data sets inside the binomial 99.9 % interval;
    a data set where the form's optimum is not certified, so that compare leaves it out,
    is not a test: at most 10 of them)."""
    rng = np.random.default_rng(21)
    boot, rej = 99, {"blair": 0, "radjai-roux": 0}
    tested, left_out = dict.fromkeys(rej, 0), dict.fromkeys(rej, 0)
    for _ in range(200):
        c = maxforce.compare(rng.exponential(1.0, 1000), ["exponential", "radjai-roux", "blair"],
                             loo=False, bootstrap=boot)
        boot = c.null
        for m in rej:
            if m in c.excluded:     # an uncertified optimum is not ranked, so not tested
                left_out[m] += 1
                continue
            tested[m] += 1
            rej[m] += c.pair("exponential", m)["p_value"] < 0.05
    for m, k in rej.items():
        assert left_out[m] <= 10, (m, left_out)
        t = tested[m]
        assert stats.binom.ppf(0.0005, t, 0.05) <= k <= stats.binom.ppf(0.9995, t, 0.05), (m, k, t)


@pytest.mark.parametrize("theta", [(1.0, 1.0), (1.7, 1.02), (30.0, 0.9), (0.3, 2.0), (1e6, 1.0)])
def test_qmodel_score_is_the_derivative_of_its_loglike(theta):
    """The q-model's closed-form score (untruncated window) against central differences of
    its likelihood; with a threshold it defers to differences (None)."""
    fam = F.get("q-model")
    x = np.random.default_rng(3).gamma(1.7, 0.6, 900)
    win = fam.window(x)
    th = np.array(theta)
    ll, g = fam.loglike_score(th, win)
    assert ll == float(fam.loglike(th, win))
    for i in range(2):
        e = np.zeros(2)
        e[i] = h = 1e-6 * th[i]
        fd = (float(fam.loglike(th + e, win)) - float(fam.loglike(th - e, win))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-6, abs=1e-6 * win.n), (i, g, fd)
    assert fam.loglike_score(th, fam.window(x, 0.1))[1] is None
