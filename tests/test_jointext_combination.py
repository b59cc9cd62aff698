"""The combination (edge atom + <log xn> interior) as a frozen law, the detection threshold of
the <log xn> extension, and the joint extensions by name (maxforce.families.get)."""
import math

import mpmath as mp
import numpy as np
import pytest
from scipy import integrate, stats

import maxforce
from maxforce import families
from maxforce._fracradial import log_frac_radial
from maxforce import edge_mixture, log_joint
from maxforce.families import BandedJointFamily, EdgeMixtureFamily, LogJointFamily

from test_jointext import _radial_mp   # noqa: E402  (tests/ is on sys.path under pytest)

# (w, ln, lnn, lt, ltt, lc, slope, a, b), kappa, tau: the DEM snapshots' combination fit
# (kappa ~ 0.7, w ~ 0.28) in round numbers; a diverging interior (kappa = 1.5) with a peaked
# edge law; the first with a detection threshold
COMBOS = [
    ((0.28, -0.65, 0.58, 0.64, 0.11, 0.3, 1.2, 0.5, 0.35), 0.7, 0.0),
    ((0.5, -1.32, 0.87, -2.81, 1.54, -0.4, 2.0, -1.0, 0.8), 1.5, 0.0),
    ((0.28, -0.65, 0.58, 0.64, 0.11, 0.3, 1.2, 0.5, 0.35), 0.7, 0.3),
]


def _tail_mp(nu, A, B, tau):
    """int_tau^inf x^nu exp(-A x - B x^2) dx by mpmath (tau = 0: the closed form)."""
    if tau == 0:
        return _radial_mp(nu, A, B)
    # in y = x - tau, split at multiples of the decay length (or of the peak's width)
    A2 = A + 2 * B * tau
    h = 1 / max(abs(A2), mp.sqrt(B), mp.mpf(1) / 100)
    peak = -A2 / (2 * B) if (B > 0 and A2 < 0) else 0
    # scaled to 1 at y = 0 (mpmath's convergence test is absolute)
    f = lambda y: (1 + y / tau) ** nu * mp.exp(-A2 * y - B * y * y)   # noqa: E731
    pre = tau ** nu * mp.exp(-A * tau - B * tau * tau)
    # (mpmath's tanh-sinh on [c, inf) assumes a unit length scale: cut finely out to 300 h)
    cuts = sorted({mp.mpf(0), *(c for c in (h / 10, h, 3 * h, 10 * h, 30 * h, 100 * h, 300 * h,
                                             peak, peak + h, peak + 10 * h) if c > 0)})
    return pre * mp.quad(f, cuts + [mp.inf])


def _tail_by_head_mp(nu, A, B, tau):
    """The same as the closed form minus the head ``int_0^tau`` (cheaper inside a ray
    integral; mpmath's extra digits absorb the cancellation)."""
    full = _radial_mp(nu, A, B)
    if tau == 0:
        return full
    q = 1 / (nu + 1)     # the head in y = x^(nu + 1): no singularity at 0
    return full - q * mp.quad(lambda y: mp.exp(-A * y ** q - B * y ** (2 * q)),
                              [0, tau ** (nu + 1)])


def _interior_mp(kappa, lam, s, tau, i, j):
    ln, lnn, lt, ltt, lc = (mp.mpf(v) for v in lam)
    nu = 1 - mp.mpf(kappa) + i + j
    return mp.quad(lambda u: u ** j * _tail_by_head_mp(
        nu, ln + lt * u, lnn + lc * u + ltt * u * u, mp.mpf(tau)), [0, s])


@pytest.mark.parametrize("nu", [-0.9, 0.0, 1.3])
def test_truncated_radial_kernel_against_mpmath(nu):
    mp.mp.dps = 25
    # both branches of the head (Gauss-Jacobi and direct quadrature where it is most of it)
    for A, B in ((3.0, 0.0), (-0.65, 0.58), (10.0, 1.0), (-3.0, 0.5), (40.0, 0.5)):
        for tau in (0.05, 0.5, 3.0):
            ref = mp.log(_tail_mp(mp.mpf(nu), mp.mpf(A), mp.mpf(B), mp.mpf(tau)))
            assert float(log_frac_radial(nu, A, B, tau)) == pytest.approx(float(ref),
                                                                          abs=1e-11), (A, B, tau)
    # nu = 0 has a closed form: erfc
    A, B, tau = 2.0, 0.3, 0.7
    ref = mp.log(mp.sqrt(mp.pi / (4 * B)) * mp.exp(A * A / (4 * B))
                 * mp.erfc((A + 2 * B * tau) / (2 * mp.sqrt(B))))
    assert float(log_frac_radial(0.0, A, B, tau)) == pytest.approx(float(ref), abs=1e-13)


@pytest.mark.parametrize("kappa,lam,s,tau", [
    (0.8, (0.9, 0.01, -0.36, 0.001, 0.2), 1.5, 0.2),
    (1.9, (-0.65, 0.58, 0.64, 0.11, 0.3), 1.2, 0.05),
])
def test_log_joint_with_a_threshold_against_mpmath(kappa, lam, s, tau):
    mp.mp.dps = 18
    d = log_joint(kappa, *lam, s, tau=tau)
    Z = _interior_mp(kappa, lam, s, tau, 0, 0)
    assert d.logZ == pytest.approx(float(mp.log(Z)), abs=1e-9)
    for (i, j), key in (((1, 0), "xn"), ((0, 1), "xt"), ((1, 1), "xnxt")):
        assert d.moments()[key] == pytest.approx(float(_interior_mp(kappa, lam, s, tau, i, j) / Z),
                                                 rel=1e-9), key
    assert d.logpdf(0.9 * tau, 0.0) == -np.inf and np.isfinite(d.logpdf(1.1 * tau, 0.0))
    # the edge density of the gap is finite for every kappa once xn >= tau
    A, B = lam[0] + lam[2] * s, lam[1] + lam[4] * s + lam[3] * s * s
    ref = _tail_mp(-mp.mpf(kappa), mp.mpf(A), mp.mpf(B), mp.mpf(tau)) / Z
    assert d.coulomb_gap().pdf_at_zero() == pytest.approx(float(ref), rel=1e-9)


def test_threshold_at_kappa_zero_is_the_papers_truncated_joint():
    """The <log xn> family at kappa = 0 with a threshold against the joint's own (compiled)
    truncated likelihood; draws above the threshold."""
    j = maxforce.coulomb_joint(0.9, 0.3, 0.5, 0.5, 0.1, 1.5)
    x = j.rvs(1500, random_state=np.random.default_rng(11))
    X = np.column_stack([x[:, 0] * 2.0, x[:, 1] * 2.0 * 0.1 / 1.5])
    L, J = LogJointFamily(0.1), families.JointFamily(0.1, on_violation="clip")
    wl, wj = L.window(X, threshold=0.6), J.window(X, threshold=0.6)
    assert wl.n == wj.n < len(X)
    th = J.theta_of(J.fit(wj), wj)
    assert float(L.loglike(np.r_[0.0, th], wl)) == pytest.approx(float(J.loglike(th, wj)),
                                                                 rel=1e-10)
    assert np.allclose(L.pointwise(np.r_[0.0, th], wl), J.pointwise(th, wj), rtol=1e-10)
    y = L.rvs(np.r_[0.4, th], 4000, np.random.default_rng(12), wl)
    assert y[:, 0].min() >= 0.6 and np.all(y[:, 1] <= 0.1 * y[:, 0] * (1 + 1e-12))
    d = L.dist(np.r_[0.4, th], wl)
    m = d.moments()["xn"] * wl.unit[0]
    assert abs(y[:, 0].mean() - m) < 4 * y[:, 0].std() / math.sqrt(len(y))


@pytest.mark.parametrize("case,kappa,tau", COMBOS)
def test_combination_normalizer_and_moments_against_mpmath(case, kappa, tau):
    mp.mp.dps = 18
    w, lam, s, (a, b) = case[0], case[1:6], case[6], case[7:]
    d = edge_mixture(*case, kappa=kappa, tau=tau)
    Z = _interior_mp(kappa, lam, s, tau, 0, 0)
    assert d.joint.logZ == pytest.approx(float(mp.log(Z)), abs=1e-9)
    E = [_tail_mp(k, mp.mpf(a), mp.mpf(b), mp.mpf(tau)) for k in range(3)]
    x = np.array([tau + 0.3, tau + 1.7])
    assert np.allclose(d.edge.logpdf(x), -a * x - b * x * x - float(mp.log(E[0])), atol=1e-12,
                       rtol=1e-12)
    inner = {k: _interior_mp(kappa, lam, s, tau, i, j) / Z for k, (i, j) in
             {"xn": (1, 0), "xt": (0, 1), "xn2": (2, 0), "xt2": (0, 2), "xnxt": (1, 1)}.items()}
    e1, e2 = E[1] / E[0], E[2] / E[0]
    edge = {"xn": e1, "xt": s * e1, "xn2": e2, "xt2": s * s * e2, "xnxt": s * e2}
    m = d.moments()
    for k in edge:
        assert m[k] == pytest.approx(float((1 - w) * inner[k] + w * edge[k]), rel=1e-9), k
    # the mixture's other defining constraints: the edge mass and the edge law's moments
    assert (m["w"], m["edge_xn"], m["edge_xn2"]) == pytest.approx((w, float(e1), float(e2)),
                                                                  rel=1e-9)
    assert d.moment(1, 1) == pytest.approx(m["xnxt"], rel=1e-12)


@pytest.mark.parametrize("case,kappa,tau", [COMBOS[0],
                                            pytest.param(*COMBOS[2], marks=pytest.mark.slow)])
def test_combination_sampling_and_coulomb_gap(case, kappa, tau):
    """Draws: the edge count binomial (4 s.e.), edge xn against the edge law (KS at 1 %),
    interior means within 4 s.e. and its gaps in the gap law's quartile bins (chi-square at
    0.1 %); the gap law: atom w plus (1 - w) the interior's density integrates to 1."""
    d = edge_mixture(*case, kappa=kappa, tau=tau)
    n = 20000
    x = d.rvs(n, random_state=np.random.default_rng(13))
    on = x[:, 1] == d.slope * x[:, 0]
    assert abs(on.mean() - d.w) < 4 * math.sqrt(d.w * (1 - d.w) / n)
    assert x[:, 0].min() >= tau and np.all(x[~on, 1] < d.slope * x[~on, 0])
    assert stats.kstest(x[on, 0], d.edge.cdf).pvalue > 0.01
    m = d.joint.moments()
    for v, key in ((x[~on, 0], "xn"), (x[~on, 1], "xt")):
        assert abs(v.mean() - m[key]) < 4 * v.std() / math.sqrt(v.size), key
    g = d.coulomb_gap()
    y = x[:, 1] - d.slope * x[:, 0]
    cuts = [-np.inf, *np.quantile(y[~on], [0.25, 0.5, 0.75]), 0.0]
    probs = [integrate.quad(lambda v: float(g.pdf(v)), lo, hi, limit=200, epsabs=1e-11)[0]
             for lo, hi in zip(cuts[:-1], cuts[1:])]
    assert g.atom + sum(probs) == pytest.approx(1.0, abs=1e-7)
    counts = np.histogram(y[~on], bins=cuts)[0]
    assert stats.chisquare(counts, np.array(probs) / sum(probs) * counts.sum()).pvalue > 1e-3
    assert float(g.cdf(0.0)) == 1.0 and float(g.cdf(-1e-300)) == pytest.approx(1 - d.w)
    # its moments: the mixture's <xt> - s <xn>, and <Y^2> against quadrature of the density
    mm = d.moments()
    assert g.mean() == pytest.approx(mm["xt"] - d.slope * mm["xn"], rel=1e-12)
    y2 = integrate.quad(lambda v: v * v * float(g.pdf(v)), -np.inf, 0, epsabs=1e-12)[0]
    assert g.moment(2) == pytest.approx(y2, rel=1e-8)


def _mixture_contacts(n=1500, seed=14, mu=0.1, un=2.0):
    d = edge_mixture(*COMBOS[0][0], kappa=0.7)
    x = d.rvs(n, random_state=np.random.default_rng(seed))
    ut = mu * un / d.slope
    return maxforce.Contacts(fn=x[:, 0] * un, ft=x[:, 1] * ut, mu=mu), d


def test_the_combination_family_has_its_law_and_draws():
    c, d = _mixture_contacts()
    C = EdgeMixtureFamily(interior="joint-log")            # mu from the Contacts
    win = C.window(c)
    f = C.fit(win)
    assert isinstance(f.dist, maxforce.families.edge.EdgeMixture) and f.dist.kappa == f.theta[1]
    assert abs(f.theta[1] - d.kappa) < 0.25                 # kappa recovered (n = 1500)
    y = C.rvs(f.theta, 3000, np.random.default_rng(15), win)
    on = y[:, 1] >= 0.1 * y[:, 0] * (1 - 1e-12)
    assert abs(on.mean() - f.w) < 4 * math.sqrt(f.w * (1 - f.w) / 3000)


def test_the_joint_extensions_by_name():
    names = ("joint-log", "joint-edge", "joint-log-edge", "joint-banded")
    assert set(names) <= set(families.available())
    kinds = [families.get(k) for k in names]
    assert [type(f) for f in kinds] == [LogJointFamily, EdgeMixtureFamily, EdgeMixtureFamily,
                                        BandedJointFamily]
    assert [f.name for f in kinds] == list(names)      # the registry name is the family's name
    assert families.get("JOINT_LOG_EDGE").interior == "joint-log"
    with pytest.raises(maxforce.errors.MaxforceError, match="joint-log-edge"):
        families.get("joint-logg")
    # compare by names, with a threshold applied to all alike: the same fits as the families'
    c, _ = _mixture_contacts(800, 16)
    cmp = maxforce.compare(c, ["joint-banded", "joint-edge", "joint-log-edge"], threshold=0.3,
                           loo=False)
    assert {r["model"] for r in cmp.rows} == {"joint-banded", "joint-edge", "joint-log-edge"}
    assert cmp.n == int((c.fn >= 0.3).sum()) < len(c)
    ll = {r["model"]: r["loglike"] for r in cmp.rows}
    E, B = EdgeMixtureFamily(), BandedJointFamily()
    assert ll["joint-edge"] == pytest.approx(E.fit(c, threshold=0.3).loglike, rel=1e-12)
    wb = B.window(c, threshold=0.3)
    assert ll["joint-banded"] == pytest.approx(float(B.loglike(B.theta_of(B.fit(wb), wb), wb)),
                                        rel=1e-12)
    assert ll["joint-log-edge"] >= ll["joint-edge"] - 1e-6       # it nests the edge mixture
    assert cmp.best in ("joint-edge", "joint-log-edge")


def test_wedge_integral_of_a_sharp_ray_peak_against_mpmath():
    """The <log xn> fit to a LIGGGHTS snapshot with 26 % of its contacts on the edge: the ray
    density peaks sharply at the edge, the fixed rules disagree and the adaptive panels
    carry the integral."""
    from maxforce import _fracradial as fr
    kappa, lam, s = 1.37587621, (-0.06746487, 0.02899494, -1.90839609, -0.27637186,
                                 1.27193397), 1.7072203164258553
    lv = [float(np.log(np.sum(np.exp(fr._log_rays(np.array(lam), 1 - kappa, 0, 0.5 * s * (x + 1)))
                              * 0.5 * s * w))) for x, w in (fr._gl(fr.N_GL), fr._gl(fr.N_GL // 2))]
    assert abs(lv[0] - lv[1]) > 1e-11
    mp.mp.dps = 20
    ln, lnn, lt, ltt, lc = (mp.mpf(v) for v in lam)
    for j in (0, 1):
        nu = 1 - mp.mpf(kappa) + j
        ref = mp.log(mp.quad(lambda u: u ** j * _radial_mp(nu, ln + lt * u, lnn + lc * u + ltt * u * u),
                             mp.linspace(0, s, 20)))
        assert fr.log_wedge(np.array(lam), s, float(nu), j) == pytest.approx(float(ref), abs=1e-10)


def test_compare_refuses_mixed_base_measures():
    """A density on the wedge against a mixture with an atom on the edge is not a comparison of
    likelihoods (they differ by log(tol mu fn) per edge contact): refused before any fit, with
    what to use instead; different edge tolerances likewise."""
    from maxforce.comparison import CompareError, compare
    from maxforce.families import EdgeMixtureFamily, LogJointFamily

    c = maxforce.Contacts(fn=np.ones(50), ft=np.full(50, 0.1), mu=0.1)
    with pytest.raises(CompareError, match="different base measures.*joint-banded") as e:
        compare(c, ["joint", "joint-edge"], loo=False)
    assert e.value.model == "joint"
    with pytest.raises(CompareError, match="different base measures"):
        compare(c, [LogJointFamily(0.1, tol=None), EdgeMixtureFamily(0.1)], loo=False)
    with pytest.raises(CompareError, match="edge tolerances differ"):
        compare(c, [LogJointFamily(0.1, tol=1e-4), EdgeMixtureFamily(0.1, tol=1e-6)], loo=False)
