"""The edge-atom mixture (maxforce.jointext): normalizer and moments against mpmath, sampling,
the Coulomb gap's atom, fits and the comparable (banded) score of the paper's joint."""
import math

import mpmath as mp
import numpy as np
import pytest
from scipy import stats

import maxforce
from maxforce import bayes
from maxforce.errors import FitError
from maxforce.families import BandedJointFamily, EdgeMixtureFamily
from maxforce.families.edge import edge_contacts, edge_mixture

# (w, ln, lnn, lt, ltt, lc, slope, a, b): the paper's multipliers with a typical edge law;
# a peaked edge law (a < 0) with an indefinite interior form; the exponential face of the
# edge law (b = 0) with w near 0 and near 1
CASES = [
    (0.28, -0.65, 0.58, 0.64, 0.11, 0.3, 1.2, 0.5, 0.35),
    (0.5, -1.32, 0.87, -2.81, 1.54, -0.4, 2.0, -1.0, 0.8),
    (1e-9, 0.7, 0.1, 0.2, 0.05, 0.0, 0.8, 1.3, 0.0),
    (1 - 1e-9, 0.7, 0.1, 0.2, 0.05, 0.0, 0.8, 1.3, 0.0),
]


def _radial_mp(k, A, B):
    """int_0^inf x^k exp(-A x - B x^2) dx (parabolic cylinder function; B = 0: Gamma)."""
    if B == 0:
        return mp.gamma(k + 1) / A ** (k + 1)
    z = A / mp.sqrt(2 * B)
    return mp.gamma(k + 1) * (2 * B) ** (-(k + 1) / mp.mpf(2)) * mp.exp(z * z / 4) * mp.pcfd(-k - 1, z)


def _reference(case):
    """Mass and raw moments of the mixture: wedge integrals in xt = u xn (inner radial
    integral in closed form, outer by quadrature), the edge law's in closed form."""
    w, ln, lnn, lt, ltt, lc, s, a, b = (mp.mpf(v) for v in case)
    A = lambda u: ln + lt * u            # noqa: E731
    B = lambda u: lnn + ltt * u * u + lc * u   # noqa: E731
    # monomial xn^i xt^j = xn^(i+j) u^j; Jacobian xn
    J = {(i, j): mp.quad(lambda u: u ** j * _radial_mp(i + j + 1, A(u), B(u)), [0, s])
         for i, j in ((0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1))}
    E = [_radial_mp(k, a, b) for k in range(3)]
    Z2 = J[0, 0]
    e1, e2 = E[1] / E[0], E[2] / E[0]
    mom = {"xn": J[1, 0] / Z2, "xt": J[0, 1] / Z2, "xn2": J[2, 0] / Z2, "xt2": J[0, 2] / Z2,
           "xnxt": J[1, 1] / Z2}
    edge = {"xn": e1, "xt": s * e1, "xn2": e2, "xt2": s * s * e2, "xnxt": s * e2}
    return mp.log(Z2), mp.log(E[0]), {k: (1 - w) * mom[k] + w * edge[k] for k in mom}


@pytest.mark.parametrize("case", CASES)
def test_normalizer_and_moments_against_mpmath(case):
    mp.mp.dps = 30
    logz2, logz1, ref = _reference(case)
    d = edge_mixture(*case)
    assert d.joint.logZ == pytest.approx(float(logz2), abs=1e-9)
    # the edge law is normalized: its log density at x is -a x - b x^2 - log Z1
    x = np.array([0.3, 1.7])
    a, b = case[7], case[8]
    assert np.allclose(d.edge.logpdf(x), -a * x - b * x * x - float(logz1), atol=1e-12, rtol=1e-12)
    m = d.moments()
    for k, v in ref.items():
        assert m[k] == pytest.approx(float(v), rel=1e-9), k


def test_density_on_the_mixed_base_measure_integrates_to_one():
    d = edge_mixture(*CASES[0])
    s = d.slope
    # wedge part by 2-D quadrature in xt = u xn, plus the edge line integral
    from scipy import integrate
    inner = integrate.dblquad(lambda x, u: x * math.exp(float(d.logpdf(x, u * x))), 0, s * (1 - 1e-5),
                              0, 60, epsabs=1e-12, epsrel=1e-10)[0]
    # (the band within tol of the edge is the edge's: a sliver of relative width 1e-5 of u)
    sliver = integrate.dblquad(lambda x, u: x * (1 - d.w) * math.exp(float(d.joint.logpdf(x, u * x))),
                               s * (1 - 1e-5), s, 0, 60, epsabs=1e-14)[0]
    line = integrate.quad(lambda x: math.exp(float(d.logpdf(x, s * x))), 0, 60, epsabs=1e-13)[0]
    assert inner + sliver + line == pytest.approx(1.0, abs=1e-8)


def test_sampling_matches_the_components():
    d = edge_mixture(*CASES[0])
    n = 20000
    x = d.rvs(n, random_state=np.random.default_rng(1))
    on = x[:, 1] == d.slope * x[:, 0]
    # the edge fraction is binomial(n, w): within 4 standard errors
    assert abs(on.mean() - d.w) < 4 * math.sqrt(d.w * (1 - d.w) / n)
    assert np.all(x[~on, 1] < d.slope * x[~on, 0]) and np.all(x >= 0)
    # edge xn follows the 1-D law, interior xn the joint's normal marginal (KS at 1%)
    assert stats.kstest(x[on, 0], d.edge.cdf).pvalue > 0.01
    assert stats.kstest(x[~on, 0], d.joint.marginal("n").cdf).pvalue > 0.01


def test_coulomb_gap_has_an_atom_of_mass_w():
    d = edge_mixture(*CASES[0])
    g = d.coulomb_gap()
    assert g.atom == d.w
    assert float(g.cdf(0.0)) == 1.0
    assert float(g.cdf(-1e-300)) == pytest.approx(1 - d.w, rel=1e-9)
    m = d.moments()
    # mean gap: the atom contributes 0; equals <xt> - s <xn> of the mixture
    assert g.mean() == pytest.approx(m["xt"] - d.slope * m["xn"], rel=1e-9)
    y = g.rvs(20000, random_state=2)
    assert abs(np.mean(y == 0) - d.w) < 4 * math.sqrt(d.w * (1 - d.w) / y.size)
    assert stats.kstest(y[y < 0], d.joint.coulomb_gap().cdf).pvalue > 0.01


def _contacts(case, n, seed, mu=0.1, un=2.0):
    """Force rows from the mixture: xn = fn/un, slope = mu un/ut fixes ut."""
    d = edge_mixture(*case)
    ut = mu * un / d.slope
    x = d.rvs(n, random_state=np.random.default_rng(seed))
    return np.column_stack([x[:, 0] * un, x[:, 1] * ut]), d


def test_fit_is_the_component_fits_and_recovers_the_truth():
    X, d = _contacts(CASES[0], 6000, 3)
    fam = EdgeMixtureFamily(0.1)
    win = fam.window(X)
    f = fam.fit(win)
    on = edge_contacts(X[:, 0], X[:, 1], 0.1)
    assert f.n_edge == on.sum() and f.w == on.mean()
    ref = maxforce.fit_joint(X[~on, 0], X[~on, 1], 0.1, on_violation="clip")
    assert f.joint.loglike == ref.loglike
    assert f.edge.loglike == maxforce.fit_marginal(X[on, 0]).loglike
    # the likelihood sums its pointwise terms and is maximal at the fit
    th = f.theta
    assert fam.pointwise(th, win).sum() == pytest.approx(f.loglike, rel=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert fam.loglike(th + 1e-3 * rng.normal(size=th.size), win) < f.loglike
    # truth recovered: w within 4 s.e.; edge multipliers (xn in the same unit) within 4 s.e.
    assert abs(f.w - d.w) < 4 * f.w_stderr
    m = float(d.edge.mean())          # the fit reports the multipliers of fn / <fn>
    assert abs(f.edge.la - d.a * m) < 4 * f.edge.stderr[0]
    assert abs(f.edge.lb - d.b * m * m) < 4 * f.edge.stderr[1]
    assert fam.in_domain(th) and not fam.in_domain(np.r_[1.0, th[1:]])


def test_banded_joint_scores_edge_contacts_by_their_band():
    X, _ = _contacts(CASES[0], 3000, 4)
    J = maxforce.families.JointFamily(0.1, on_violation="clip")
    B = BandedJointFamily(0.1, tol=1e-6)
    wj, wb = J.window(X), B.window(X)
    th = J.theta_of(J.fit(wj), wj)
    on = edge_contacts(X[:, 0], X[:, 1], 0.1, 1e-6)
    band = np.where(on, np.log(1e-6 * 0.1 * X[:, 0]), 0.0)
    assert np.allclose(B.pointwise(th, wb), J.pointwise(th, wj) + band, rtol=1e-13)
    assert float(B.loglike(th, wb)) == pytest.approx(float(J.loglike(th, wj)) + band.sum(), rel=1e-13)


def test_compare_prefers_the_mixture_on_mixture_data_and_not_on_joint_data():
    X, d = _contacts(CASES[0], 3000, 5)
    c = maxforce.compare(X, [BandedJointFamily(0.1), EdgeMixtureFamily(0.1)], loo=False)
    assert c.best == "joint-edge" and c.pair("joint-banded", "joint-edge")["winner"] == "joint-edge"
    with pytest.warns(DeprecationWarning, match="'joint' is called 'joint-banded'"):
        assert c.pair("joint", "joint-edge") is c.pair("joint-banded", "joint-edge")   # the old name
    # data from the paper's joint have no contact on the edge: the mixture is not identified
    Y = d.joint.rvs(2000, random_state=np.random.default_rng(6))
    with pytest.raises(FitError, match="on the Coulomb edge") as e:
        EdgeMixtureFamily(0.1).window(np.column_stack([Y[:, 0], Y[:, 1] * 0.1 / d.slope]))
    assert e.value.reason == "too_few_edge" and e.value.values["n_edge"] == 0


def test_posterior_of_the_edge_fraction_is_beta():
    """The likelihood factorizes, so under w ~ Uniform(0, 1) the posterior of w is exactly
    Beta(n_e + 1, n_i + 1): posterior mean and sd within Monte Carlo error."""
    X, _ = _contacts(CASES[0], 800, 7)
    fam = EdgeMixtureFamily(0.1)
    idata = bayes.sample(fam, X, seed=1, steps=1500, progress=False, predictive=False,
                         log_likelihood=False)
    w = idata.posterior["w"].values.ravel()
    ne = int(edge_contacts(X[:, 0], X[:, 1], 0.1).sum())
    ref = stats.beta(ne + 1, X.shape[0] - ne + 1)
    ess = float(np.asarray(idata.attrs["ess_tau"])[0])
    assert abs(w.mean() - ref.mean()) < 4 * ref.std() / math.sqrt(ess)
    assert w.std() == pytest.approx(ref.std(), rel=0.15)
    # a posterior inside the domain: no face piled against (the piling case:
    # tests/test_jointext_faces.py)
    assert idata.attrs["faces"] == list(fam.face_names) and idata.attrs["piled_faces"] == []
    assert max(idata.attrs["face_fraction"]) < bayes.FACE_PILE


def test_bad_inputs():
    with pytest.raises(FitError, match="tol"):
        edge_contacts([1.0], [0.1], 0.1, tol=1.5)
    with pytest.raises(FitError, match="edge fraction"):
        edge_mixture(1.5, *CASES[0][1:])


# --------------------------------------------------------------------------- <log xn>
from maxforce._fracradial import log_frac_radial  # noqa: E402
from maxforce.families.logjoint import LogJointFamily, log_joint  # noqa: E402


def _frac_mp(nu, A, B):
    """int_0^inf x^nu exp(-A x - B x^2) dx by mpmath in y = x^(nu+1) (no singularity at 0)."""
    A, B, nu = mp.mpf(A), mp.mpf(B), mp.mpf(nu)
    q = 1 / (nu + 1)
    return mp.quad(lambda y: mp.exp(-A * y ** q - B * y ** (2 * q)), [0, 1, 5, 50, mp.inf]) / (nu + 1)


@pytest.mark.parametrize("nu", [-0.95, -0.4, 0.0, 0.7, 2.5])
def test_fractional_radial_kernel_against_mpmath(nu):
    mp.mp.dps = 30
    # both branches (z = A/sqrt(2B) below and above the switch), B = 0, a peaked case
    for A, B in ((3.0, 0.0), (3.0, 0.2), (10.0, 1.0), (-0.65, 0.58), (-3.0, 0.5), (2.0, 0.32),
                 (0.1, 1e-4), (40.0, 0.5)):
        assert float(log_frac_radial(nu, A, B)) == pytest.approx(
            float(mp.log(_frac_mp(nu, A, B))), abs=1e-12), (A, B)
    assert np.isnan(log_frac_radial(nu, -1.0, 0.0)) and np.isnan(log_frac_radial(nu, 1.0, -0.1))


def _logjoint_mp(kappa, lam, s, i, j):
    ln, lnn, lt, ltt, lc = (mp.mpf(v) for v in lam)
    nu = 1 - mp.mpf(kappa) + i + j
    # the inner radial integral by mpmath's parabolic cylinder function (the kernel itself is
    # checked against direct quadrature above)
    return mp.quad(lambda u: u ** j * _radial_mp(nu, ln + lt * u, lnn + lc * u + ltt * u * u),
                   [0, s])


@pytest.mark.parametrize("kappa,lam,s", [
    (0.8, (0.9, 0.01, -0.36, 0.001, 0.2), 1.5),        # the default scene's fit at P = 0.5
    (1.9, (-0.65, 0.58, 0.64, 0.11, 0.3), 1.2),        # near the integrability limit
    (-1.5, (-1.32, 0.87, -2.81, 1.54, -0.4), 2.0),     # a zero of the normal marginal at 0
])
def test_log_joint_normalizer_and_moments_against_mpmath(kappa, lam, s):
    mp.mp.dps = 20
    d = log_joint(kappa, *lam, s)
    Z = _logjoint_mp(kappa, lam, s, 0, 0)
    assert d.logZ == pytest.approx(float(mp.log(Z)), abs=1e-9)
    for (i, j), key in (((1, 0), "xn"), ((0, 1), "xt"), ((2, 0), "xn2")):
        assert d.moments()[key] == pytest.approx(float(_logjoint_mp(kappa, lam, s, i, j) / Z),
                                                 rel=1e-9), key
        assert d.moment(i, j) == d.moments()[key]


def test_log_joint_moments_carry_its_defining_constraint_against_mpmath():
    # <log xn>, the constraint that adds xn^-kappa: a direct double quadrature in mpmath
    mp.mp.dps = 15
    kappa, lam, s = 0.8, (0.9, 0.01, -0.36, 0.001, 0.2), 1.5
    d = log_joint(kappa, *lam, s)
    ln, lnn, lt, ltt, lc = (mp.mpf(v) for v in lam)
    nu = 1 - mp.mpf(kappa)

    def ray(u, f):
        A, B = ln + lt * u, lnn + lc * u + ltt * u * u
        return mp.quad(lambda r: f(r) * r ** nu * mp.exp(-A * r - B * r * r), [0, 1, 10, mp.inf])
    Z = mp.quad(lambda u: ray(u, lambda r: 1), [0, s])
    ref = mp.quad(lambda u: ray(u, mp.log), [0, s]) / Z
    assert d.moments()["logxn"] == pytest.approx(float(ref), rel=1e-7, abs=1e-9)


def test_log_joint_at_kappa_zero_is_the_papers_joint():
    lam, s = (-0.65, 0.58, 0.64, 0.11, 0.3), 1.2
    d, j = log_joint(0.0, *lam, s), maxforce.coulomb_joint(*lam, s)
    assert d.logZ == pytest.approx(j.logZ, abs=1e-13)
    m, mj = d.moments(), j.moments()
    assert all(m[k] == pytest.approx(mj[k], rel=1e-12) for k in mj if k != "cov")
    x = np.array([[0.5, 0.1], [1.3, 1.0], [2.0, 2.5]])
    assert np.allclose(d.logpdf(*x.T)[:2], j.logpdf(*x.T)[:2], rtol=1e-12)
    assert d.logpdf(*x.T)[2] == -np.inf
    with pytest.raises(FitError, match="kappa must be < 2"):
        log_joint(2.0, *lam, s)


def test_log_joint_family_nests_the_joint_and_its_mle():
    rng = np.random.default_rng(8)
    j = maxforce.coulomb_joint(0.9, 0.3, 0.5, 0.5, 0.1, 1.5)
    x = j.rvs(1500, random_state=rng)
    X = np.column_stack([x[:, 0] * 2.0, x[:, 1] * 2.0 * 0.1 / 1.5])   # mu = 0.1, un = 2
    L, J = LogJointFamily(0.1), maxforce.families.JointFamily(0.1, on_violation="clip")
    wl, wj = L.window(X), J.window(X)
    th = J.theta_of(J.fit(wj), wj)
    assert float(L.loglike(np.r_[0.0, th], wl)) == pytest.approx(float(J.loglike(th, wj)),
                                                                 rel=1e-12)
    f = L.fit(wl)
    assert f.loglike >= float(J.loglike(th, wj)) - 1e-6          # the larger model's MLE
    assert L.pointwise(f.theta, wl).sum() == pytest.approx(f.loglike, rel=1e-12)
    # data from the paper's joint: kappa = 0 within 3 standard errors, and no winner
    assert abs(f.theta[0]) < 3 * f.stderr[0]
    c = maxforce.compare(X, [J, L], loo=False)
    p = c.pair("joint", "joint-log")
    assert p["test"] == "nested" and (p["winner"] is None or p["p_value"] > 1e-3)


@pytest.mark.parametrize("kappa,lam,s", [
    (0.8, (0.9, 0.01, -0.36, 0.001, 0.2), 1.5),
    (1.9, (-0.65, 0.58, 0.64, 0.11, 0.3), 1.2),
    (-1.5, (-1.32, 0.87, -2.81, 1.54, -0.4), 2.0),
])
def test_log_joint_sampling_and_coulomb_gap(kappa, lam, s):
    d = log_joint(kappa, *lam, s)
    x = d.rvs(20000, random_state=np.random.default_rng(3))
    assert np.all(x[:, 0] > 0) and np.all((x[:, 1] >= 0) & (x[:, 1] <= s * x[:, 0]))
    m = d.moments()
    # sample means against the exact moments: within 4 standard errors
    for v, key in ((x[:, 0], "xn"), (x[:, 1], "xt"), (x[:, 0] ** 2, "xn2")):
        assert abs(v.mean() - m[key]) < 4 * v.std() / math.sqrt(v.size), key
    # the gap law: normalized, its mean is <xt> - s <xn>, and the draws' y fall in its bins
    from scipy import integrate
    g = d.coulomb_gap()
    y = x[:, 1] - s * x[:, 0]
    q = np.quantile(y, [0.2, 0.5, 0.8])
    cuts = [-np.inf, *q, 0.0]
    probs = [integrate.quad(lambda v: float(g.pdf(v)), a, b, limit=200, epsabs=1e-11)[0]
             for a, b in zip(cuts[:-1], cuts[1:])]
    assert sum(probs) == pytest.approx(1.0, abs=1e-7)
    counts = np.histogram(y, bins=cuts)[0]
    assert stats.chisquare(counts, np.array(probs) / sum(probs) * y.size).pvalue > 1e-3
    if kappa < 1:
        mean = integrate.quad(lambda v: v * float(g.pdf(v)), -np.inf, 0, epsabs=1e-12)[0]
        assert mean == pytest.approx(m["xt"] - s * m["xn"], rel=1e-8)
        # p_Y(y) - p_Y(0) ~ |y|^(1 - kappa): at |y| = 1e-40 a relative 1e-7 at most
        assert float(g.pdf(-1e-40)) == pytest.approx(g.pdf_at_zero(), rel=1e-6)
    else:
        assert g.pdf_at_zero() == math.inf


def test_combination_nests_the_edge_mixture_and_bands_like_the_joint():
    X, _ = _contacts(CASES[0], 1500, 10)
    E = EdgeMixtureFamily(0.1)
    C = EdgeMixtureFamily(0.1, interior="joint-log")
    assert C.name == "joint-log-edge" and C.param_names[:2] == ("w", "kappa") and C.k == E.k + 1
    we, wc = E.window(X), C.window(X)
    fe = E.fit(we)
    th0 = np.r_[fe.theta[0], 0.0, fe.theta[1:]]          # kappa = 0: the edge mixture
    assert float(C.loglike(th0, wc)) == pytest.approx(fe.loglike, rel=1e-12)
    fc = C.fit(wc)
    assert fc.loglike >= fe.loglike - 1e-6
    assert C.pointwise(fc.theta, wc).sum() == pytest.approx(fc.loglike, rel=1e-12)
    # the <log xn> family scores edge contacts by their band as the banded joint does
    L, B = LogJointFamily(0.1), BandedJointFamily(0.1)
    wl, wb = L.window(X), B.window(X)
    J = maxforce.families.JointFamily(0.1, on_violation="clip")
    th = J.theta_of(J.fit(wb), wb)
    assert np.allclose(L.pointwise(np.r_[0.0, th], wl), B.pointwise(th, wb), rtol=1e-12)
    c = maxforce.compare(X, [B, L, E, C], loo=False)
    assert c.pair("joint-edge", "joint-log-edge")["test"] == "nested"
    assert c.best in ("joint-edge", "joint-log-edge")
