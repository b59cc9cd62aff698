"""The verdicts of maxforce.paper can fail: each claim's fixed criterion on counter-data built
so that the claim is false (it must not say "holds"), and on data where it is true (it must).

Data are drawn from known members of the maxent marginal and the Coulomb-masked joint, or
built from the null each criterion names (``Ft = mu Fn U`` for <xn xt>, ``lc = 0`` for the
likelihood ratio, a convergent ``N_s``...). The size of the bootstrap test of ``lc = 0`` is
calibrated on data simulated with ``lc = 0`` (a small version here, the full one slow-marked).
"""
from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy import stats

import maxforce as mf
from maxforce import paper as pp
from maxforce.contacts import Contacts
from maxforce.errors import FitError
from maxforce.paper import criteria as cr

Z = 4.0  # tolerance in standard errors for sampling checks (~1e-4 false alarms)


def judge(key, d):
    c = pp.CLAIMS[key]
    return c.judge(c, d)


def one(key, d):
    (v,) = judge(key, d)
    return v


def _joint_snaps(joints, n=3000, copies=3, seed=1, mean_exp=1.0):
    """Snapshots from joints ``{P: J}``: mean forces ``~ P**mean_exp``, mu from the slope."""
    rng = np.random.default_rng(seed)
    out = []
    for P, J in joints.items():
        mfn, mft = 0.5 * P**mean_exp, 0.1 * P**mean_exp
        for k in range(copies):
            x = J.rvs(n, random_state=rng)
            out.append(Contacts(fn=x[:, 0] * mfn, ft=x[:, 1] * mft, pressure=P * (1 + 1e-3 * k),
                                mu=J.slope * mft / mfn))
    return out


# --------------------------------------------------------------------------- <xn xt> vs the wedge
def test_wedge_alone_gives_one_plus_cv_squared():
    """Ft = mu Fn U, U uniform and independent: <xn xt> = <Fn^2>/<Fn>^2 = 1 + CV_n^2 (derived in
    maxforce.paper.criteria), checked by sampling; the excess is 0 within its s.e."""
    rng = np.random.default_rng(0)
    fn = mf.maxent_marginal(-0.5, 0.6).rvs(200_000, random_state=rng)
    ft = 0.3 * fn * rng.uniform(size=fn.size)
    cv2 = fn.var() / fn.mean() ** 2
    xnxt = np.mean(fn * ft) / (fn.mean() * ft.mean())
    d, se = cr.wedge_excess(fn, ft)
    assert d == pytest.approx(xnxt - (1 + cv2), abs=1e-12)
    assert abs(d) < Z * se and se < 0.01
    assert xnxt > 1.2                      # far from 1: "<xn xt> != 1" holds here trivially
    # the same with a non-uniform U (any law on [0, 1]): still 1 + CV^2
    d2, se2 = cr.wedge_excess(fn, 0.3 * fn * rng.beta(0.5, 2.0, fn.size))
    assert abs(d2) < Z * se2
    # the s.e. is the spread of the estimate: 40 replicates of 2000 contacts
    reps = []
    for k in range(40):
        f = mf.maxent_marginal(-0.5, 0.6).rvs(2000, random_state=rng)
        reps.append(cr.wedge_excess(f, 0.3 * f * rng.uniform(size=f.size)))
    sd = np.std([r[0] for r in reps], ddof=1)
    assert 0.6 < np.mean([r[1] for r in reps]) / sd < 1.6


def test_xnxt_wedge_null_does_not_hold():
    rng = np.random.default_rng(2)
    snaps = []
    for P in (50.0, 5.0, 0.5):
        for k in range(3):
            fn = mf.maxent_marginal(0.2, 0.4).rvs(4000, random_state=rng) * P
            ft = 0.1 * fn * rng.uniform(size=fn.size)
            snaps.append(Contacts(fn=fn, ft=ft, pressure=P * (1 + 1e-3 * k), mu=0.1))
    c = pp.correlation_vs_pressure(snaps)
    assert all(r.one_excluded for r in c.rows)          # the old criterion: "holds"
    v = one("xnxt", {"paths": {"unloading": {"correlation": c.to_dict()}}})
    assert v.holds is False
    # a maxent joint correlates beyond the wedge: the criterion holds there
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    cj = pp.correlation_vs_pressure(_joint_snaps({50.0: J, 5.0: J}))
    assert one("xnxt", {"paths": {"unloading": {"correlation": cj.to_dict()}}}).holds is True


# --------------------------------------------------------------------------- lc = 0
def test_restricted_fit_matches_the_four_moments():
    """The lc = 0 maximum of interior data matches <xn>, <xn^2>, <xt>, <xt^2> (the MLE of an
    exponential family), lies below the full maximum, and is the truth within its error."""
    J0 = mf.coulomb_joint(0.2, 0.4, 0.3, 0.05, 0.0, 3.0)
    x = J0.rvs(20000, random_state=np.random.default_rng(3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        f = mf.fit_joint(x[:, 0], x[:, 1], 3.0, boundary="allow")
    lam, ll = cr.restricted_joint_fit(f.stats)
    assert lam[4] == 0.0 and ll <= float(mf.joint_loglike(f.natural, f.stats)) + 1e-9
    mean, _ = mf.coulomb_joint(*lam, f.stats.slope).suffstats_mean_cov()
    np.testing.assert_allclose(np.asarray(mean)[:4], np.asarray(f.stats.means)[:4], rtol=1e-7)
    # on the face lnn = 0: the maximum has lnn = 0 and beats every interior point near it
    Jb = mf.coulomb_joint(0.5, 0.0, 0.8, 0.05, 0.0, 3.0)
    xb = Jb.rvs(5000, random_state=np.random.default_rng(4))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        fb = mf.fit_joint(xb[:, 0], xb[:, 1], 3.0, boundary="allow")
    lamb, llb = cr.restricted_joint_fit(fb.stats)
    if lamb[1] == 0.0:
        for dp in (1e-3, 1e-2):
            other = lamb + np.array([0, dp, 0, -dp / fb.stats.slope**2, 0])
            assert float(mf.joint_loglike(other, fb.stats)) <= llb + 1e-9


def _size(member, datasets, replicates, n, seed):
    x = []
    rng = np.random.default_rng(seed)
    for k in range(datasets):
        d = member.rvs(n, random_state=rng)
        x.append(cr.lc_lr_test(d[:, 0], d[:, 1], member.slope, replicates=replicates, seed=(seed, k)).p)
    return np.array(x)


@pytest.mark.parametrize("member, datasets, most", [((0.2, 0.4, 0.3, 0.05, 0.0, 3.0), 20, 9),
                                                    ((0.5, 0.0, 0.8, 0.05, 0.0, 3.0), 12, 7)],
                         ids=["interior", "face lnn=0"])
def test_lc_test_size_small(member, datasets, most):
    """Data sets with lc = 0, 4 replicates each (a 20 % Monte Carlo test: p = 0.2 when the data's
    LR exceeds all 4): rejections are Binomial(datasets, 0.2) or fewer; more than ``most``
    happen with probability below 0.003 (the face's fits are slower: fewer data sets)."""
    p = _size(mf.coulomb_joint(*member), datasets, 4, 1500, 11)
    assert set(np.round(p * 5).astype(int)) <= {1, 2, 3, 4, 5}
    assert np.count_nonzero(p <= 0.2) <= most
    assert stats.binom.sf(most, datasets, 0.2) < 0.003


@pytest.mark.slow
@pytest.mark.parametrize("member", [(0.2, 0.4, 0.3, 0.05, 0.0, 3.0), (0.5, 0.0, 0.8, 0.05, 0.0, 3.0)],
                         ids=["interior", "face lnn=0"])
def test_lc_test_size_calibrated(member):
    """100 data sets with lc = 0, the verdict's 19 replicates (a 5 % Monte Carlo test): rejections
    within Binomial(100, 0.05)'s 0.5 % tails (12 or more: probability 0.0043; 0 has 0.006),
    and the p-values uniform on {0.05, ..., 1} by a chi-square test at 0.1 %."""
    p = _size(mf.coulomb_joint(*member), 100, 19, 2000, 12)
    k = np.count_nonzero(p <= 0.05)
    assert 0 <= k <= 11, k
    counts = np.bincount(np.round(p * 20).astype(int) - 1, minlength=20)
    cells = counts.reshape(5, 4).sum(axis=1)        # 5 cells of 20 each expected
    assert stats.chisquare(cells).pvalue > 1e-3


def test_lc_zero_data_do_not_hold():
    J0 = mf.coulomb_joint(0.2, 0.4, 0.3, 0.05, 0.0, 3.0)
    c = pp.correlation_vs_pressure(_joint_snaps({50.0: J0, 5.0: J0}, n=2000), lc_test=19)
    v = one("lc", {"paths": {"unloading": {"correlation": c.to_dict()}}})
    assert v.holds is not True and "bootstrap p" in v.measured
    # lc = 0.11 (an interior member): both the bootstrap and the per-snapshot t-test reject
    # (5 snapshots: with 3 the t-test's critical value is 4.3 and lc 0.13 ± 0.03 does not pass)
    J1 = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    c1 = pp.correlation_vs_pressure(_joint_snaps({50.0: J1, 5.0: J1}, n=3000, copies=5), lc_test=19)
    assert all(r.lc_p == 0.05 and r.lc_legs == 5 for r in c1.rows)
    assert one("lc", {"paths": {"unloading": {"correlation": c1.to_dict()}}}).holds is True
    # without the test (an old saved reproduction): no statement
    c2 = pp.correlation_vs_pressure(_joint_snaps({50.0: J1}, n=500, copies=1))
    assert one("lc", {"paths": {"unloading": {"correlation": c2.to_dict()}}}).holds is None


@pytest.mark.slow
def test_lc_test_log_extension_rejects_and_accepts():
    """The <log xn> extension's test (about 5 CPU-s per replicate at 1000 contacts): lc = 0.3
    data (kappa = 0.5) are rejected (the LR exceeds all 9 replicates: p = 0.1), lc = 0 data give
    an LR below 10 (chi-square(1) exceeds 10 with probability 0.0016)."""
    from maxforce.logjoint import log_joint

    rng = np.random.default_rng(5)
    L1 = log_joint(0.5, 0.3, 0.4, 0.9, 0.05, 0.3, 3.0)
    x1 = L1.rvs(1000, random_state=rng)
    t1 = cr.lc_lr_test_log(x1[:, 0], x1[:, 1], 3.0, replicates=9, seed=2)
    assert t1.p == pytest.approx(0.1) and t1.family == "joint-log" and t1.null[5] == 0.0
    L0 = log_joint(0.5, 0.3, 0.4, 0.9, 0.05, 0.0, 3.0)
    x0 = L0.rvs(1000, random_state=rng)
    t0 = cr.lc_lr_test_log(x0[:, 0], x0[:, 1], 3.0, replicates=2, seed=1)
    assert t0.statistic < 10


# --------------------------------------------------------------------------- P2(0,0)
def test_origin_density_free_estimates_the_corner():
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)      # unit means
    x = J.rvs(200_000, random_state=np.random.default_rng(6))
    m = J.moments()
    d, se = cr.origin_density_free(x[:, 0], x[:, 1], J.slope * m["xt"] / m["xn"], h=0.3)
    # in units of the sample means (~1): p2(0,0) = exp(-logZ)
    truth = math.exp(-J.logZ) * x[:, 0].mean() * x[:, 1].mean()
    assert abs(d - truth) < Z * se and se < 0.2 * truth


def test_origin_exponent_far_from_minus_two_does_not_hold():
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    joints = {P: J for P in (80.0, 20.0, 5.0, 1.0)}
    far = pp.origin_density_exponent(_joint_snaps(joints, n=2000, mean_exp=0.75))
    assert abs(far.k + 1.5) < Z * far.k_se
    assert one("origin", {"paths": {"unloading": {"origin": far.to_dict()}}}).holds is False
    near = pp.origin_density_exponent(_joint_snaps(joints, n=2000))
    v = one("origin", {"paths": {"unloading": {"origin": near.to_dict()}}})
    assert v.holds is True and "model-free" in v.measured
    assert abs(near.k_free + 2) < Z * near.k_free_se
    # every point's error is the larger of pooled and snapshot-to-snapshot
    np.testing.assert_allclose(near.err, np.fmax(near.log_p2_se, near.log_p2_ens_se))
    # too noisy to decide: one snapshot of 300 contacts per pressure -> no statement
    noisy = pp.origin_density_exponent(_joint_snaps({80.0: J, 60.0: J, 45.0: J}, n=300, copies=2, seed=3))
    assert one("origin", {"paths": {"unloading": {"origin": noisy.to_dict()}}}).holds is None


def test_boundary_fits_bring_no_pooled_error():
    import dataclasses
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    snaps = _joint_snaps({P: J for P in (80.0, 20.0, 5.0)}, n=1500, copies=2)
    c = pp.correlation_vs_pressure(snaps)
    fits = list(c.joint_fits)
    fits[0] = dataclasses.replace(fits[0], on_boundary=True)     # as if on a face
    o = pp.origin_density_exponent(snaps, fits=fits, part_fits=c.part_fits)
    assert o.on_boundary.tolist() == [True, False, False]
    assert o.err[0] == o.log_p2_ens_se[0]                        # not the pooled s.e.
    parts = list(c.part_fits)
    parts[0] = ()                                                # and without snapshots: left out
    o2 = pp.origin_density_exponent(snaps, fits=fits, part_fits=parts)
    assert o2.used.tolist() == [False, True, True]


# --------------------------------------------------------------------------- trends along decompression
def _gap_snaps(fractions, n=6000, copies=3, seed=7):
    """Snapshots at pressures ``fractions = {P: share of contacts put on the Coulomb limit}``."""
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    rng = np.random.default_rng(seed)
    out = []
    for P, q in fractions.items():
        for k in range(copies):
            x = J.rvs(n, random_state=rng)
            fn, ft = x[:, 0] * 0.5 * P, x[:, 1] * 0.1 * P
            mu = J.slope * 0.1 / 0.5
            on = rng.random(n) < q
            ft[on] = mu * fn[on]
            out.append(Contacts(fn=fn, ft=ft, pressure=P * (1 + 1e-3 * k), mu=mu))
    return out


def test_pile_up_only_at_first_unloading_step_does_not_hold():
    """The loading top has no pile-up, every decompression stage the same (a step at the first
    unloading, flat after): the former endpoint criterion held; the trend must not."""
    flat = _gap_snaps({83.5: 0.0, 35.4: 0.08, 20.0: 0.08, 5.0: 0.08, 1.0: 0.08})
    g = pp.coulomb_gap_vs_pressure(flat)
    d = {"paths": {"unloading": {"gap": g.to_dict()}}}
    lo, hi = g.rows[-1], g.rows[0]
    assert lo.mass > hi.mass + 10 * lo.mass_se                   # the endpoints differ
    assert one("pile-up", d).holds is False
    rising = _gap_snaps({83.5: 0.0, 35.4: 0.02, 20.0: 0.04, 5.0: 0.07, 1.0: 0.10})
    d2 = {"paths": {"unloading": {"gap": pp.coulomb_gap_vs_pressure(rising).to_dict()}}}
    assert one("pile-up", d2).holds is True


def _marg_snaps(la_by_p, n=4000, copies=3, seed=8):
    rng = np.random.default_rng(seed)
    out = []
    for P, la in la_by_p.items():
        for k in range(copies):
            lb = 0.6 if la < 0 else 0.3
            fn = mf.maxent_marginal(la, lb).rvs(n, random_state=rng) * P
            ft = mf.maxent_marginal(0.8, 0.05).rvs(n, random_state=rng) * 0.02 * P
            out.append(Contacts(fn=fn, ft=ft, pressure=P * (1 + 1e-3 * k)))
    return out


def test_maximum_kept_does_not_hold():
    kept = pp.multipliers_vs_pressure(_marg_snaps({83.5: -1.0, 20.0: -0.6, 5.0: -0.5, 0.27: -0.4}))
    assert one("maximum", {"paths": {"unloading": {"multipliers": kept.to_dict()}}}).holds is False
    lost = pp.multipliers_vs_pressure(_marg_snaps({83.5: -1.0, 20.0: -0.5, 5.0: -0.1, 0.27: 0.4}))
    assert one("maximum", {"paths": {"unloading": {"multipliers": lost.to_dict()}}}).holds is True
    # the loading top alone has the maximum, the decompression stages none and no trend:
    # the endpoints (top vs bottom) would have said "holds"
    step = pp.multipliers_vs_pressure(_marg_snaps({83.5: -1.0, 20.0: 0.3, 5.0: 0.3, 0.27: 0.3}))
    assert one("maximum", {"paths": {"unloading": {"multipliers": step.to_dict()}}}).holds is not True


def test_history_only_change_does_not_hold():
    """Loading states at 83.5 and 20 alike (no change with pressure), the unloaded 20 changed:
    a change with history, not pressure, must not hold; loading states that change do."""
    same = pp.coulomb_gap_vs_pressure(_gap_snaps({83.5: 0.0, 20.0: 0.0}))
    unl = pp.coulomb_gap_vs_pressure(_gap_snaps({83.5: 0.0, 20.0: 0.08}, seed=9))
    mult = pp.multipliers_vs_pressure(_marg_snaps({83.5: -1.0, 20.0: -1.0}))
    d = {"paths": {"loading": {"gap": same.to_dict(), "multipliers": mult.to_dict()},
                   "unloading": {"gap": unl.to_dict()}}}
    v = {x.claim: x for x in judge("pressure-not-history", d)}
    pile = next(x for k, x in v.items() if "pile-up" in k)
    la = next(x for k, x in v.items() if "la" in k)
    assert pile.holds is False and la.holds is False and "unloading minus loading" in pile.measured
    grow = pp.coulomb_gap_vs_pressure(_gap_snaps({83.5: 0.0, 20.0: 0.08}, seed=10))
    mult2 = pp.multipliers_vs_pressure(_marg_snaps({83.5: -1.0, 20.0: 0.2}))
    d2 = {"paths": {"loading": {"gap": grow.to_dict(), "multipliers": mult2.to_dict()}}}
    assert all(x.holds is True for x in judge("pressure-not-history", d2))
    d3 = {"paths": {"loading": {"gap": pp.coulomb_gap_vs_pressure(_gap_snaps({83.5: 0.0, 60.0: 0.08})).to_dict()}}}
    assert judge("pressure-not-history", d3)[0].holds is None      # a factor 1.4 in P: too close


# --------------------------------------------------------------------------- N_s
def _legs(A, b, P, legs=6, noise=0.03, seed=0):
    rng = np.random.default_rng(seed)
    g = np.log(P[0] / P) if b == 0 else ((P[0] / P) ** b - 1) / b
    out = []
    for _ in range(legs):
        inc = np.diff(A * g) * (1 + noise * rng.standard_normal(P.size - 1))
        out.append((P * (1 + 1e-4 * rng.standard_normal(P.size)), np.concatenate(([0.0], np.cumsum(inc)))))
    return out


def test_convergent_slips_do_not_hold():
    P = np.geomspace(35.4, 0.27, 10)                 # 9 stages below P_max
    conv = pp.slip_count_divergence(_legs(1000.0, -0.5, P))
    d = {"n": 500, "paths": {}, "slips": conv.to_dict()}
    assert one("slips", d).holds is False
    # a logarithmic divergence is a divergence
    log = pp.slip_count_divergence(_legs(1000.0, 0.0, P, seed=2))
    assert log.preferred == "logarithm" or log.p_log > 1e-3
    v = one("slips", {"n": 500, "paths": {}, "slips": log.to_dict()})
    assert v.holds is True and "N_s/N" in v.measured
    # too coarse toward 0 (4 stages): no statement
    coarse = pp.slip_count_divergence(_legs(1000.0, 0.0, np.geomspace(35.4, 0.27, 5)))
    assert one("slips", {"n": 500, "paths": {}, "slips": coarse.to_dict()}).holds is None
    # N_s that stops growing does not hold
    flat = [(p, np.minimum(ns, ns[3])) for p, ns in _legs(1000.0, 0.0, P)]
    assert one("slips", {"n": 500, "paths": {}, "slips": pp.slip_count_divergence(flat).to_dict()}).holds is False


# --------------------------------------------------------------------------- the paper's table
def test_table_verdicts_can_fail():
    rng = np.random.default_rng(12)

    def snaps(normal, tangential):
        out = []
        for P in (83.5, 20.0, 0.27):
            for k in range(2):
                fn = mf.maxent_marginal(*normal[P]).rvs(6000, random_state=rng) * P
                ft = mf.maxent_marginal(*tangential[P]).rvs(6000, random_state=rng) * 0.02 * P
                out.append(Contacts(fn=fn, ft=ft, pressure=P * (1 + 1e-3 * k)))
        return out
    # the paper's printed values are not unit-mean fits; draws from them refit to themselves
    paper_n = {P: v["normal"] for P, v in pp.PAPER_TABLE.items()}
    paper_t = {P: v["tangential"] for P, v in pp.PAPER_TABLE.items()}
    m = pp.multipliers_vs_pressure(snaps(paper_n, paper_t))
    d = {"paths": {"unloading": {"multipliers": m.to_dict()}}}
    assert all(v.holds is True for v in judge("table", d))
    assert one("tangential-limit", d).holds is True
    other = {P: (la + 0.3, lb) for P, (la, lb) in paper_n.items()}
    other_t = {P: (0.5, 0.2) for P in paper_t}
    m2 = pp.multipliers_vs_pressure(snaps(other, other_t))
    d2 = {"paths": {"unloading": {"multipliers": m2.to_dict()}}}
    assert all(v.holds is False for v in judge("table", d2))
    assert one("tangential-limit", d2).holds is False


# --------------------------------------------------------------------------- the registry
def test_registry_one_place_per_claim():
    keys = list(pp.CLAIMS)
    assert keys[:3] == ["maximum", "tangential-limit", "xnxt"] and len(keys) == len(set(keys))
    for c in pp.CLAIMS.values():
        assert c.criterion and c.reason and c.paper and c.counter.startswith("tests/")
        name = c.counter.split("::")[1]
        assert name in globals(), name                  # its counter-data test exists here

    @pp.claim("extra", title="an added claim", paper="p", criterion="c", reason="r")
    def _extra(c, d):
        return c.verdict("measured", None)
    try:
        got = pp.verdicts({"paths": {}})
        assert [v.key for v in got] == ["extra"] and got[0].reason == "r"
        with pytest.raises(ValueError, match="already registered"):
            pp.claim("extra", title="", paper="", criterion="", reason="")(_extra)
    finally:
        del pp.CLAIMS["extra"]
    json.dumps([v.to_dict() for v in pp.verdicts({"paths": {}})])


def test_figure_grid_follows_the_panels(tmp_path):
    from maxforce.reporting import _paper

    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    snaps = _joint_snaps({20.0: J, 5.0: J}, n=800, copies=1)
    pc = pp.protocol._path_claims("unloading", snaps, 0.05)
    d = {"n": 10, "legs": 1, "paths": {"unloading": pc.to_dict()}, "slips": None}
    fig = _paper.reproduction_figure(d)
    vis = [a for a in fig.axes if a.get_visible()]
    assert len(vis) == len(_paper.PANELS) - 1             # no slips: that panel is left out
    assert vis[0].get_title().startswith("(a)")

    @_paper.panel("an added panel")
    def _extra(a, d):
        a.plot([0, 1], [0, 1])
        return True
    try:
        fig2 = _paper.reproduction_figure(d)
        assert len([a for a in fig2.axes if a.get_visible()]) == len(_paper.PANELS) - 1
        assert any("an added panel" in a.get_title() for a in fig2.axes)
    finally:
        _paper.PANELS.pop()


# --------------------------------------------------------------------------- undershoots
def test_evaluate_leaves_undershoots_out_and_counts_them():
    from maxforce.ensemble import Run

    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    scene = mf.scenes.default(protocol={"compress": [20.0], "decompress": [5.0, 1.0]},
                              measure=["forces", "stress", "walls"])
    runs = []
    for seed in range(3):
        snaps = _joint_snaps({20.0: J, 5.0: J, 1.0: J}, n=800, copies=1, seed=seed)
        if seed == 0:    # this packing ended its P = 5 stage at 4.0: an undershoot
            s = snaps[1]
            snaps[1] = Contacts(fn=s.fn * 0.8, ft=s.ft * 0.8, pressure=4.0, mu=s.mu)
        stages = {"phase": np.array(["compress", "decompress", "decompress"]),
                  "target": np.array([20.0, 5.0, 1.0]), "pressure_walls": np.array([20.0, 5.0, 1.0])}
        runs.append(Run(scene, stages, snaps, (0, 1, 2)))
    keep, left = pp.undershoots(runs)
    assert left == 1 and keep[0] == {0, 2} and keep[1] == {0, 1, 2}
    rep = pp.evaluate(runs, lc_test=0)
    assert rep.undershoots == 1 and "undershoot" in str(rep)
    rows = {round(r.pressure): r for r in rep.paths["unloading"].correlation.rows}
    assert sorted(rows) == [1, 5, 20] and rows[5].n == 1600 and rows[20].n == 2400
    raw = pp.evaluate(runs, lc_test=0, undershoot_rtol=None)
    assert raw.undershoots == 0
    assert sorted(round(r.pressure) for r in raw.paths["unloading"].correlation.rows) == [1, 4, 5, 20]
    # no packing at its target: all kept (one packing's undershoot is still its state)
    for r in runs[1:]:
        r.snapshots[1] = Contacts(fn=r.snapshots[1].fn, ft=r.snapshots[1].ft, pressure=4.0, mu=r.snapshots[1].mu)
    assert pp.undershoots(runs)[1] == 0


def test_the_papers_numbers_have_one_home():
    """The literals still written elsewhere (in cli.py, compare.py, scenes.py, which this change
    does not own) agree with maxforce.paper.numbers, until they read it."""
    import importlib

    from maxforce import cli, scenes

    assert cli.POOL_RTOL == pp.UNDERSHOOT_RTOL
    assert cli.PAPER_NORMAL == pp.PAPER_TABLE[83.5]["normal"]
    assert cli.PAPER_TANGENTIAL == pp.PAPER_TABLE[83.5]["tangential"]
    ref = importlib.import_module("maxforce.compare").paper_truths(n=10, forms=())["maxent"]
    x = np.array([0.1, 1.0, 2.5])
    np.testing.assert_allclose(ref.pdf(x), mf.maxent_marginal(*pp.EXPERIMENT_TABLE[(0.4, 76.0)]["normal"]).pdf(x))
    sc = scenes.paper()
    assert sc.protocol.compress[-1] == pp.TOP_PRESSURE and tuple(sc.protocol.decompress) == pp.UNLOADING
    assert sc.physics.mu == pp.SIMULATION_MU and sc.packing.n == pp.SIMULATION_N
    assert sc.physics.slip_reset == pp.SLIP_RESET and tuple(sc.packing.diameters) == pp.DIAMETERS
    assert pp.PAPER_PRESSURES == tuple(sorted({pp.TOP_PRESSURE, *pp.LOADING, *pp.UNLOADING}))
    ps = pp.protocol_scene(n=10).protocol
    assert tuple(ps.decompress) == pp.UNLOADING and tuple(ps.compress) == (*pp.LOADING, pp.TOP_PRESSURE)


@pytest.mark.parametrize("fn, ft, reason", [
    ([1.0, 2.0, np.nan, 3.0], [0.1, 0.2, 0.3, 0.4], "nonfinite"),
    ([1.0, 2.0, 3.0, 4.0], [0.1, np.inf, 0.3, 0.4], "nonfinite"),
    ([1.0, -2.0, 3.0, 4.0], [0.1, 0.2, 0.3, 0.4], "negative"),
    ([1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0, 0.0], "zero_mean"),
])
def test_wedge_excess_refuses_bad_forces(fn, ft, reason):
    """NaN, infinite or negative magnitudes, or a zero mean, are a FitError naming them
    (the excess was NaN or a division by zero)."""
    with pytest.raises(FitError) as e:
        cr.wedge_excess(fn, ft)
    assert e.value.reason == reason
