"""The Coulomb-masked joint: references, exact cases, domain, slices, sampling, from_moments."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate, stats

from maxforce import coulomb_joint
from maxforce._radial import log_radial
from maxforce.errors import NoMaxentSolution, NotNormalizable

REF = json.loads((Path(__file__).parent / "reference" / "joint_reference.json").read_text())
RTOL = 1e-9  # the bar; measured errors are 1e-16..1e-13 (docs/joint.md)
TIGHT = 1e-12  # logZ and moments: measured <= 7.2e-14 relative (guards against regressions)


@pytest.fixture(scope="module", params=sorted(REF))
def case(request):
    r = REF[request.param]
    return r, coulomb_joint(*r["params"])


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.max(np.abs(a - b) / np.abs(b))


def test_logz_and_moments_against_mpmath(case):
    r, J = case
    assert abs(J.logZ - r["logZ"]) <= TIGHT * max(1.0, abs(r["logZ"]))
    m = J.moments()
    for k, v in r["moments"].items():
        assert _rel(m[k], v) <= TIGHT, k
    cov = m["cov"]
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)


@pytest.mark.parametrize("which,key", [("n", "marginal_n"), ("t", "marginal_t"), ("gap", "gap")])
def test_slices_against_mpmath(case, which, key):
    r, J = case
    d = J.coulomb_gap() if which == "gap" else J.marginal(which)
    x = np.array(r[key]["x"])
    assert _rel(d.pdf(x), r[key]["pdf"]) <= RTOL
    assert _rel(d.cdf(x), r[key]["cdf"]) <= RTOL
    c = np.array(r[key]["cdf"])
    assert np.max(np.abs(d.sf(x) - (1.0 - c))) <= 1e-12   # 1 - cdf_ref is only absolute
    ok = c < 1 - 1e-6
    assert _rel(d.ppf(c[ok]), x[ok]) <= 1e-8


def test_gap_pileup_and_joint_cdf(case):
    r, J = case
    assert _rel(J.coulomb_gap().pdf(0.0), r["gap"]["pdf0"]) <= RTOL
    jc = r["joint_cdf"]
    assert _rel(J.cdf(jc["xn"], jc["xt"]), jc["cdf"]) <= RTOL


# -------------------------------------------------------------------------------------
# exact references
# -------------------------------------------------------------------------------------
@pytest.mark.parametrize("a,b,s", [(2.0, 3.0, 0.5), (0.5, 1.5, 20.0), (30.0, 30.0, 1e-3),
                                   (1.0, -0.3, 3.0), (1e-3, 2.0, 1e3)])
def test_quadratic_free_form_is_elementary(a, b, s):
    # exp(-a xn - b xt) on the wedge: Z = s / (a (a + b s)); <xn> = 1/a + 1/(a+bs); <xt> = s/(a+bs)
    J = coulomb_joint(a, 0.0, b, 0.0, 0.0, s)
    c = a + b * s
    assert abs(J.logZ - (math.log(s) - math.log(a) - math.log(c))) < 1e-13 * max(1, abs(J.logZ))
    m = J.moments()
    assert _rel(m["xn"], 1 / a + 1 / c) < 1e-13
    assert _rel(m["xt"], s / c) < 1e-13
    # the gap: y = xt - s xn has density (b/...)... check its mean instead
    assert _rel(J.coulomb_gap().mean(), s / c - s * (1 / a + 1 / c)) < 1e-12


@pytest.mark.parametrize("p", [(1.0, 0.5, 2.0, 0.3), (-3.0, 1.0, 0.5, 1e-8), (20.0, 2.0, -6.0, 1.0)])
def test_uncorrelated_full_quadrant_factorizes(p):
    ln, lnn, lt, ltt = p
    # the wedge misses ~ p_n(0) <xt> / slope of the quadrant: negligible at slope 1e15
    J = coulomb_joint(ln, lnn, lt, ltt, 0.0, 1e15)
    ref = log_radial(0, ln, lnn) + log_radial(0, lt, ltt)
    assert abs(J.logZ - ref) < 1e-12 * max(1, abs(ref))


# -------------------------------------------------------------------------------------
# the domain
# -------------------------------------------------------------------------------------
@pytest.mark.parametrize("p", [
    (1.0, 0.5, 1.0, 0.1, -0.8, 0.5),     # indefinite, normalizable on the wedge
    (1.0, 0.5, 1.0, -0.3, 0.2, 1.5),     # ltt < 0 bounded by the wedge
    (1.0, 0.0, 1.0, 0.5, 0.3, 2.0),      # lnn = 0 with ln > 0 (exponential along the xn axis)
    (1.0, 1.0, 2.0, 1.0, -2.0, 2.0),     # B = (1 - u)^2 vanishes at u = 1 where A = 3 > 0
])
def test_domain_boundaries(p):
    ln, lnn, lt, ltt, lc, s = p
    u = np.linspace(0, s, 2001)
    B, A = lnn + lc * u + ltt * u * u, ln + lt * u
    normalizable = np.all((B > 0) | ((B == 0) & (A > 0)))
    if normalizable:
        J = coulomb_joint(*p)
        assert np.isfinite(J.logZ)
        assert abs(integrate.quad(J.marginal("n").pdf, 0, np.inf, epsrel=1e-12)[0] - 1) < 1e-9
    else:
        with pytest.raises(NotNormalizable):
            coulomb_joint(*p)


@pytest.mark.parametrize("p,u", [
    ((1.0, 0.5, 1.0, -0.3, 0.2, 3.0), 3.0),     # ltt < 0 with too wide a wedge: fails at the edge
    ((0.0, 0.0, 1.0, 0.5, 0.3, 2.0), 0.0),      # lnn = ln = 0: the xn axis
    ((1.0, 0.0, 1.0, 0.5, -0.3, 2.0), None),    # lnn = 0, lc < 0: just above the axis
    ((1.0, 1.0, 1.0, 1.0, -3.0, 2.0), 1.5),     # indefinite, negative inside the wedge
    ((1.0, 1.0, -2.0, 1.0, -2.0, 2.0), 1.0),    # B = (1-u)^2 = 0 at u = 1 where A = -1 < 0
    ((1.0, 0.5, 1.0, 0.5, 0.3, -1.0), None),    # bad slope
    ((np.nan, 0.5, 1.0, 0.5, 0.3, 1.0), None),
])
def test_not_normalizable_names_the_direction(p, u):
    with pytest.raises(NotNormalizable) as ei:
        coulomb_joint(*p)
    assert isinstance(ei.value, ValueError)
    if u is not None:
        assert ei.value.u == pytest.approx(u)
        assert "direction" in str(ei.value)
    assert np.isnan(coulomb_joint.logZ(*p))


# -------------------------------------------------------------------------------------
# properties over random normalizable parameters
# -------------------------------------------------------------------------------------
@st.composite
def params(draw):
    s = draw(st.floats(0.05, 20.0))
    lnn = draw(st.floats(0.0, 3.0))
    ltt = draw(st.floats(-0.5, 3.0))
    lc = draw(st.floats(-1.5, 1.5))
    ln = draw(st.floats(-3.0, 5.0))
    lt = draw(st.floats(-3.0, 5.0))
    return ln, lnn, lt, ltt, lc, s


def _normalizable(p):
    from maxforce._jointdomain import in_domain
    ln, lnn, lt, ltt, lc, s = p
    # keep away from the boundary so that scipy's quad (the reference) converges
    u = np.linspace(0, s, 401)
    return bool(in_domain(*p)) and np.min(lnn + lc * u + ltt * u * u) > 0.02


@settings(max_examples=25, deadline=None)
@given(params())
def test_slices_integrate_to_one_and_to_the_joint(p):
    if not _normalizable(p):
        return
    J = coulomb_joint(*p)
    m = J.moments()
    mn, mt, g = J.marginal("n"), J.marginal("t"), J.coulomb_gap()
    kw = dict(epsabs=0, epsrel=1e-11, limit=200)
    sn = math.sqrt(m["cov"][0, 0])
    # Cartesian slice integrals (closed-form inner, scipy outer) against the polar normalizer
    assert abs(integrate.quad(mn.pdf, 0, m["xn"], **kw)[0]
               + integrate.quad(mn.pdf, m["xn"], np.inf, **kw)[0] - 1) < 1e-8
    assert abs(integrate.quad(mt.pdf, 0, m["xt"], **kw)[0]
               + integrate.quad(mt.pdf, m["xt"], np.inf, **kw)[0] - 1) < 1e-8
    gm = m["xt"] - p[5] * m["xn"]
    assert abs(integrate.quad(g.pdf, -np.inf, gm, **kw)[0]
               + integrate.quad(g.pdf, gm, 0, **kw)[0] - 1) < 1e-8
    # first moment of the n-slice = the polar moment
    xbar = integrate.quad(lambda x: x * mn.pdf(x), 0, m["xn"], **kw)[0] + \
        integrate.quad(lambda x: x * mn.pdf(x), m["xn"], np.inf, **kw)[0]
    assert abs(xbar - m["xn"]) < 1e-8 * m["xn"]
    # the joint cdf tends to the marginals
    x = m["xn"] + 0.5 * sn
    assert abs(J.cdf(x, 1e300) - mn.cdf(x)) < 1e-10


SAMPLING = [(1.0, 0.5, 1.0, 0.5, 0.3, 2.0), (1.0, 0.5, 1.0, 0.1, -0.8, 0.5),
            (0.1, 0.28, 0.97, 0.01, 0.2, 1.2), (1.0, 0.5, 1.0, -0.3, 0.2, 1.5)]


@pytest.mark.parametrize("p", SAMPLING)
def test_samples_match_marginals_and_gap(p):
    J = coulomb_joint(*p)
    X = J.rvs(20000, random_state=12345)
    assert X.shape == (20000, 2)
    assert np.all(X[:, 1] >= 0) and np.all(X[:, 1] <= J.slope * X[:, 0])
    for data, d in [(X[:, 0], J.marginal("n")), (X[:, 1], J.marginal("t")),
                    (X[:, 1] - J.slope * X[:, 0], J.coulomb_gap())]:
        assert stats.kstest(data, d.cdf).pvalue > 1e-3
    # conditional of xt given xn in a thin slab
    m = J.moments()
    near = np.abs(X[:, 0] - m["xn"]) < 0.02 * m["xn"]
    c = J.conditional_t(X[near, 0])
    assert stats.kstest(c.cdf(X[near, 1]), "uniform").pvalue > 1e-3


def test_logpdf_broadcasts_and_is_zero_outside():
    J = coulomb_joint(1.0, 0.5, 1.0, 0.5, 0.3, 2.0)
    xn = np.array([[0.5], [1.0]])
    xt = np.array([-0.1, 0.0, 0.5, 2.0, 2.01])
    lp = J.logpdf(xn, xt)
    assert lp.shape == (2, 5)
    assert np.isneginf(lp[:, 0]).all() and np.isneginf(lp[0, 3]) and np.isneginf(lp[1, 4])
    q = 1.0 * 1.0 + 0.5 + 1.0 * 2.0 + 0.5 * 4.0 + 0.3 * 2.0
    assert lp[1, 3] == pytest.approx(-q - J.logZ, rel=1e-15)


def test_conditional_is_the_closed_form_truncated_density():
    J = coulomb_joint(1.0, 0.5, 1.0, 0.8, 0.3, 2.0)
    xn = np.array([0.3, 1.0, 4.0])
    c = J.conditional_t(xn)
    # b = ltt > 0: a truncated normal on [0, s xn] with mean -(lt + lc xn)/(2 ltt)
    loc, sc = -(J.lt + J.lc * xn) / (2 * J.ltt), 1 / math.sqrt(2 * J.ltt)
    tn = stats.truncnorm((0 - loc) / sc, (J.slope * xn - loc) / sc, loc=loc, scale=sc)
    t = 0.37 * J.slope * xn
    np.testing.assert_allclose(c.cdf(t), tn.cdf(t), rtol=1e-12)
    np.testing.assert_allclose(c.ppf([0.1, 0.5, 0.9]), tn.ppf([0.1, 0.5, 0.9]), rtol=1e-11)
    np.testing.assert_allclose(c.mean(), tn.mean(), rtol=1e-11)
    with pytest.raises(ValueError):
        J.conditional_t(0.0)


# -------------------------------------------------------------------------------------
# multipliers from moments
# -------------------------------------------------------------------------------------
def _unit_mean(p):
    J = coulomb_joint(*p)
    m = J.moments()
    mn, mt = m["xn"], m["xt"]
    ln, lnn, lt, ltt, lc, s = p
    return (ln * mn, lnn * mn**2, lt * mt, ltt * mt**2, lc * mn * mt, s * mn / mt)


@pytest.mark.parametrize("name", sorted(REF))
def test_from_moments_round_trip(name):
    q = _unit_mean(REF[name]["params"])
    if q[5] <= 1.0:
        # <xt> = 1 <= slope <xn> = slope needs slope > 1: the closed wedge has no unit-mean member
        with pytest.raises(NoMaxentSolution):
            coulomb_joint.from_moments(1.2, 1.5, 1.1, q[5])
        return
    Jq = coulomb_joint(*q)
    m = Jq.moments()
    assert abs(m["xn"] - 1) < 1e-11 and abs(m["xt"] - 1) < 1e-11
    K = coulomb_joint.from_moments(m["xn2"], m["xt2"], m["xnxt"], q[5])
    lam, ref = np.array(K.params[:5]), np.array(q[:5])
    _, H = Jq.suffstats_mean_cov()
    d = np.sqrt(np.diag(H))
    if np.linalg.cond(H / np.outer(d, d)) < 1e8:
        assert np.max(np.abs(lam - ref) / np.maximum(1.0, np.abs(ref))) < 1e-9
    # else (mass in a thin layer along the Coulomb edge): the multipliers are not
    # identifiable to 1e-9 from moments, but the moments are
    mk = K.moments()
    for k in ("xn", "xt", "xn2", "xt2", "xnxt"):
        assert abs(mk[k] - m[k]) < 1e-10 * abs(m[k])


@pytest.mark.parametrize("mom", [
    (0.9, 1.5, 1.1, 3.0),     # Var(xn) < 0
    (1.3, 1.5, 1.1, 0.9),     # slope < 1
    (1.3, 1.5, 2.0, 3.0),     # Cauchy-Schwarz
    (1.3, 9.5, 1.2, 3.0),     # <xt^2> > slope <xn xt>
])
def test_from_moments_rejects_unattainable(mom):
    with pytest.raises(NoMaxentSolution) as ei:
        coulomb_joint.from_moments(*mom)
    assert "not attainable" in str(ei.value) or "no normalizable" in str(ei.value)


def test_paper_lc_solved_and_printed():
    A_n, A_t = 1.35, 1.9
    for C in (0.9, 1.0, 1.1, 1.2):
        lc = coulomb_joint.paper_lc(A_n, A_t, C)
        A = A_n * A_t
        # Eq. lcnew is satisfied by the solved root
        assert (1 - lc * A) / (1 - lc + 0.5 * lc**2 * A) == pytest.approx(C, rel=1e-13)
        printed = coulomb_joint.paper_lc(A_n, A_t, C, form="printed")
        assert (1 - printed * A) / (1 - printed + 0.5 * printed**2 * A) != pytest.approx(C, rel=1e-3)
    assert coulomb_joint.paper_lc(A_n, A_t, 1.0) == pytest.approx(0.0, abs=1e-15)
    assert np.isnan(coulomb_joint.paper_lc(A_n, A_t, 1.3))   # no real root of Eq. lcnew
    assert coulomb_joint.paper_lc(A_n, A_t, 1.0, form="printed") != pytest.approx(0.0, abs=1e-3)


def test_loglike_suffstats_matches_sum_of_logpdf():
    p = (1.0, 0.5, 1.0, 0.5, 0.3, 2.0)
    J = coulomb_joint(*p)
    X = J.rvs(500, random_state=1)
    T = np.array([X[:, 0].sum(), (X[:, 0] ** 2).sum(), X[:, 1].sum(), (X[:, 1] ** 2).sum(),
                  (X[:, 0] * X[:, 1]).sum()])
    ll = coulomb_joint.loglike_suffstats(np.array(p), {"n": 500, "sums": T}, rtol=1e-12)
    assert ll == pytest.approx(J.logpdf(X[:, 0], X[:, 1]).sum(), rel=1e-12)
    walkers = np.array([p, (1.0, 0.5, 1.0, -0.3, 0.2, 9.0)])  # the second is not normalizable
    out = coulomb_joint.loglike_suffstats(walkers, np.r_[500, T])
    assert out.shape == (2,) and out[0] == pytest.approx(ll, rel=1e-9) and out[1] == -np.inf


# -------------------------------------------------------------------------------------
# the accuracy knob
# -------------------------------------------------------------------------------------
def test_order_knob_costs_accuracy_and_survives_freezing():
    r = REF["gauss_inside"]          # a narrow angular peak: the fixed rule needs many nodes
    ref = r["logZ"]
    errs = {o: abs(coulomb_joint(*r["params"], order=o).logZ - ref) for o in (16, 32, 64, 256)}
    assert errs[16] > 1e-2 and errs[32] > 1e-6          # too few nodes: visibly wrong
    assert errs[64] < 1e-9 * abs(ref) and errs[256] < 1e-9 * abs(ref)
    # the default checks its 32-point rule and falls back to the adaptive integrator here
    assert abs(coulomb_joint(*r["params"]).logZ - ref) < 1e-9 * abs(ref)
    J = coulomb_joint(*r["params"], order=16)
    for d in (J.marginal("n"), J.marginal("t"), J.coulomb_gap()):
        assert d.dist.order == 16
    # the derived distributions use the same (inaccurate) rule as the joint they came from
    assert J.marginal("n").mean() == pytest.approx(J.moments()["xn"], rel=1e-13)
    assert "order=16" in repr(J)
    assert coulomb_joint.logZ(*r["params"], order=16) == pytest.approx(J.logZ, rel=1e-13)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "32"])
def test_order_must_be_a_positive_integer(bad):
    with pytest.raises((ValueError, TypeError)):
        coulomb_joint(1.0, 0.5, 1.0, 0.5, 0.3, 2.0, order=bad)


def test_gap_density_at_zero_obeys_the_edge_identities(case):
    # integrating d/dxn and d/dxt of p2 over the wedge (divergence theorem; the boundary
    # terms are the densities on the edges) gives, exactly,
    #   slope * p_Y(0) = ln + 2 lnn <xn> + lc <xt>
    #   p_Y(0) = p_t(0) - (lt + 2 ltt <xt> + lc <xn>)
    # an independent check of the gap density and the moments (docs/joint.md)
    r, J = case
    ln, lnn, lt, ltt, lc, s = J.params
    m = r["moments"]
    py0 = float(J.coulomb_gap().pdf(0.0))
    terms = np.array([ln, 2 * lnn * m["xn"], lc * m["xt"]])
    assert abs(s * py0 - terms.sum()) <= 1e-9 * np.abs(terms).sum()
    terms = np.array([lt, 2 * ltt * m["xt"], lc * m["xn"]])
    pt0 = float(J.marginal("t").pdf(0.0))
    assert abs(py0 - (pt0 - terms.sum())) <= 1e-9 * (np.abs(terms).sum() + pt0)
    # and the cone's scaling (virial) identity: the field (xn, xt) is tangent to both edges,
    # so int div((xn, xt) p2) = 0, i.e. <lambda . (xn, 2 xn^2, xt, 2 xt^2, 2 xn xt)> = 2
    mo = J.moments()
    terms = np.array([ln * mo["xn"], 2 * lnn * mo["xn2"], lt * mo["xt"], 2 * ltt * mo["xt2"],
                      2 * lc * mo["xnxt"]])
    assert abs(terms.sum() - 2.0) <= 1e-9 * np.abs(terms).sum()


@settings(max_examples=60, deadline=None)
@given(params())
def test_fast_path_agrees_with_the_adaptive_integrator(p):
    # whatever the checked fixed rule accepts must match the adaptive Gauss-Kronrod path
    from maxforce._angular import gl_rule, polar_moments, wedge_rows
    from maxforce._jointdomain import in_domain

    if not in_domain(*p) or any(0 < abs(v) < 1e-30 for v in p):
        return   # |multipliers| < 1e-30: <x^3> ~ 1/ln^3 overflows (docs/joint.md, limits)
    p = tuple(float(v) for v in p)
    lj, est = wedge_rows(np.array([p]), 2, *gl_rule(32, True))
    lj, est = lj[:, 0], est[0]
    ref = polar_moments([np.array([v]) for v in p], 2, rtol=1e-13)[0][:, 0]
    if est <= 1e-8:
        assert np.max(np.abs(lj - ref)) <= 1e-11 * max(1.0, abs(ref[0]))
    assert abs(coulomb_joint(*p).logZ - ref[0]) <= 1e-11 * max(1.0, abs(ref[0]))
