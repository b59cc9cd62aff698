"""The paper's claims (maxforce.paper) on constructed snapshots whose answers are known.

Snapshots are sampled from known members of the maxent marginal and the Coulomb-masked
joint at known pressures; each function must recover the known multipliers, correlation,
exponent, gap mass or slip law within a stated number of its own standard errors.
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import maxforce as mf
from maxforce import paper as pp
from maxforce.contacts import Contacts

Z = 4.0  # tolerance in standard errors: a correct estimator fails this ~1e-4 of the time


def _marginal_snapshots(truth, n=4000, copies=2, seed=0):
    """Normal and tangential forces from maxent marginals ``truth[P] = ((la_n, lb_n), (la_t, lb_t))``,
    mean forces proportional to P (independent components)."""
    rng = np.random.default_rng(seed)
    snaps = []
    for P, ((an, bn), (at, bt)) in truth.items():
        for k in range(copies):
            fn = mf.maxent_marginal(an, bn).rvs(n, random_state=rng) * 0.7 * P
            ft = mf.maxent_marginal(at, bt).rvs(n, random_state=rng) * 0.02 * P
            snaps.append(Contacts(fn=fn, ft=ft, pressure=P * (1 + 1e-3 * k)))
    return snaps


def _joint_snapshots(joints, n=3000, copies=2, seed=1, mean_exp=1.0):
    """Snapshots from known joints ``joints[P]``; mean forces ``~ P**mean_exp`` and mu fixed by the slope."""
    rng = np.random.default_rng(seed)
    snaps = []
    for P, J in joints.items():
        mfn, mft = 0.5 * P**mean_exp, 0.1 * P**mean_exp
        for k in range(copies):
            x = J.rvs(n, random_state=rng)
            snaps.append(Contacts(fn=x[:, 0] * mfn, ft=x[:, 1] * mft, pressure=P * (1 + 1e-3 * k),
                                  mu=J.slope * mft / mfn))
    return snaps


def test_multipliers_recovered_and_maximum_lost():
    truth = {80.0: ((-1.0, 0.7), (0.65, 0.10)), 1.0: ((0.1, 0.28), (0.9, 0.02))}
    t = pp.multipliers_vs_pressure(_marginal_snapshots(truth))
    assert len(t.rows) == 4
    for P, ((an, bn), (at, bt)) in truth.items():
        for comp, (a, b) in (("normal", (an, bn)), ("tangential", (at, bt))):
            r = t.get(P, comp)
            assert r.n == 8000 and r.n_snapshots == 2
            assert abs(r.la - a) < Z * r.la_se and abs(r.lb - b) < Z * r.lb_se, (P, comp, r)
            assert r.la_se < 0.1 and r.la_ens_se > 0
    assert t.get(80, "normal").has_maximum and not t.get(1, "normal").has_maximum
    d = t.to_dict()
    json.dumps(d)
    assert d["rows"][0]["component"] == "normal"
    assert "no" in str(t) and "80" in str(t)
    text = pp.paper_comparison(t)
    assert "(-0.99, 0.69)" in text
    row20 = next(ln for ln in text.splitlines() if ln.split()[:2] == ["20", "normal"])
    assert row20.split()[-2:] == ["-", "-"]  # P = 20 was not measured


def test_no_maxent_marginal_is_a_row_not_a_failure():
    rng = np.random.default_rng(3)
    fn = mf.maxent_marginal(0.2, 0.3).rvs(2000, random_state=rng)
    ft = rng.lognormal(0.0, 1.2, 2000)  # CV ~ 1.9: beyond every maxent member
    t = pp.multipliers_vs_pressure([Contacts(fn=fn, ft=ft, pressure=0.27)])
    r = t.get(0.27, "tangential")
    assert math.isnan(r.la) and r.reason and r.cv > 1.5 and r.has_maximum is None
    assert "coefficient of variation" in r.reason
    assert t.get(0.27, "normal").reason is None
    assert "none: CV" in pp.paper_comparison({"a": t, "b": t})


def test_correlation_and_lc_recovered():
    J1 = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    J2 = mf.coulomb_joint.from_moments(1.4, 1.9, 1.22, 3.0)
    snaps = _joint_snapshots({50.0: J1, 2.0: J2})
    c = pp.correlation_vs_pressure(snaps)
    for r, J in zip(c.rows, (J1, J2)):
        assert abs(r.xnxt - J.moments()["xnxt"]) < Z * r.xnxt_se
        assert abs(r.lc - J.lc) < Z * r.lc_se
        assert r.one_excluded and r.lc_nonzero
        assert r.xnxt_lo < r.xnxt < r.xnxt_hi
    json.dumps(c.to_dict())


def test_uncorrelated_data_keep_one_inside():
    # independent exponentials far from the Coulomb limit: <xn xt> = 1
    rng = np.random.default_rng(5)
    fn = rng.exponential(1.0, 20000) + 1.0
    ft = rng.uniform(0, 1e-3, 20000)
    c = pp.correlation_vs_pressure([Contacts(fn=fn, ft=ft, pressure=1.0, mu=1.0)])
    assert not c.rows[0].one_excluded


def test_origin_exponent_minus_two_and_not():
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    joints = {P: J for P in (80.0, 20.0, 5.0, 1.0)}
    o = pp.origin_density_exponent(_joint_snapshots(joints, copies=1))
    assert abs(o.k + 2.0) < Z * o.k_se and o.minus_two_inside
    assert o.k_se < 0.05
    # expected log P2(0,0): -logZ - log<Fn> - log<Ft>, each within its own error
    for P, v, e in zip(o.pressures, o.log_p2, o.log_p2_se):
        assert abs(v - (-J.logZ - math.log(0.5 * P) - math.log(0.1 * P))) < Z * e
    # mean forces ~ P^0.75: exponent -1.5, and -2 is far outside
    o2 = pp.origin_density_exponent(_joint_snapshots(joints, copies=1, mean_exp=0.75))
    assert abs(o2.k + 1.5) < Z * o2.k_se and not o2.minus_two_inside
    assert "exponent k" in str(o2)
    with pytest.raises(pp.ClaimError, match="at least 2 pressures") as e:
        pp.origin_density_exponent(_joint_snapshots({1.0: J}, copies=1))
    assert e.value.values["n_pressures"] == 1
    # a fit without a covariance (NaN s.e., as on a face of the domain) is left out of the
    # line, not allowed to turn the exponent into NaN and the verdict into "outside"
    snaps = _joint_snapshots(joints, copies=1)
    fits = list(pp.correlation_vs_pressure(snaps).joint_fits)
    fits[1] = dataclasses.replace(fits[1], cov=np.full_like(np.asarray(fits[1].cov), np.nan))
    o3 = pp.origin_density_exponent(snaps, fits=fits)
    assert o3.used.tolist() == [True, False, True, True] and o3.dof == 1
    assert abs(o3.k + 2.0) < Z * o3.k_se and o3.minus_two_inside
    assert "left out (no s.e.): P = 20" in str(o3)
    fits[0] = fits[2] = dataclasses.replace(fits[1])
    o4 = pp.origin_density_exponent(snaps, fits=fits)
    assert o4.minus_two_inside is None and math.isnan(o4.k) and "fewer than 2" in str(o4)


def test_coulomb_gap_mass_and_pile_up():
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    snaps = _joint_snapshots({10.0: J}, n=20000, copies=1)
    # a low-pressure snapshot with 15% of its contacts put on the Coulomb limit (a pile-up)
    rng = np.random.default_rng(9)
    x = J.rvs(20000, random_state=rng)
    fn, ft = x[:, 0] * 0.05, x[:, 1] * 0.01
    mu = J.slope * 0.01 / 0.05
    on = rng.random(fn.size) < 0.15
    ft[on] = mu * fn[on]
    snaps.append(Contacts(fn=fn, ft=ft, pressure=0.1, mu=mu))
    g = pp.coulomb_gap_vs_pressure(snaps, band=0.05)
    hi, lo = g.rows
    assert hi.pressure > lo.pressure
    truth = float(J.coulomb_gap().sf(-0.05))
    assert abs(hi.mass - truth) < Z * hi.mass_se
    assert abs(hi.mass_pred - truth) < 0.2 * truth  # the fit's prediction, from 20000 contacts
    assert hi.at_limit < 0.01 and abs(lo.at_limit - 0.15) < 0.01
    assert lo.mass > hi.mass + 10 * lo.mass_se and lo.density0 > hi.density0
    assert lo.mass > 2 * lo.mass_pred  # the smooth joint cannot carry the pile-up
    # the prediction at 0 is the fitted joint's: the exact edge identity with unit means
    fit = pp.correlation_vs_pressure(snaps).joint_fits[0]
    m = fit.multipliers
    assert hi.density0_pred == pytest.approx((m["ln"] + 2 * m["lnn"] + m["lc"]) / fit.slope, rel=1e-6)
    # the histogram is a density on [y_min, 0]
    c = snaps[0]
    y = (c.ft - c.mu * c.fn) / c.ft.mean()
    assert np.sum(hi.hist * np.diff(hi.edges)) == pytest.approx(np.mean(y >= hi.edges[0]), rel=1e-12)
    mid = slice(5, 35)  # away from the band edges: the histogram follows the fitted joint
    se = np.sqrt(hi.hist[mid] / (hi.n * 0.05))
    assert np.all(np.abs(hi.hist[mid] - hi.pdf_pred[mid]) < Z * se + 0.02)
    assert hi.pdf_pred.shape == hi.hist.shape
    json.dumps(g.to_dict())
    assert math.isnan(hi.mass_ens_se)   # one snapshot: no snapshot-to-snapshot s.e.
    # four independent snapshots at one pressure: the snapshot-to-snapshot s.e. of the mass
    # is the binomial one's size (contacts here are independent), and the pooled mass the mean
    four = _joint_snapshots({10.0: J}, n=5000, copies=4, seed=4)
    (r,) = pp.coulomb_gap_vs_pressure(four, band=0.05).rows
    per = []
    for c in four:
        y = (c.ft - c.mu * c.fn) / np.mean(np.concatenate([d.ft * 10.0 / d.pressure for d in four]))
        per.append(np.mean(y * 10.0 / c.pressure > -0.05))
    assert r.mass_ens_se == pytest.approx(np.std(per, ddof=1) / 2, rel=1e-9)
    assert 0.2 < r.mass_ens_se / r.mass_se < 3.5
    with pytest.raises(pp.ClaimError, match="band"):
        pp.coulomb_gap_vs_pressure(snaps, band=0)


def _legs(A, b, P, legs=6, noise=0.03, seed=0):
    rng = np.random.default_rng(seed)
    g = np.log(P[0] / P) if b == 0 else ((P[0] / P) ** b - 1) / b
    out = []
    for _ in range(legs):
        inc = np.diff(A * g) * (1 + noise * rng.standard_normal(P.size - 1))
        out.append((P * (1 + 1e-4 * rng.standard_normal(P.size)), np.concatenate(([0.0], np.cumsum(inc)))))
    return out


def test_slip_divergence_power_law_recovered():
    P = np.geomspace(35.4, 0.27, 9)
    s = pp.slip_count_divergence(_legs(1000.0, 0.5, P))
    assert s.legs == 6 and s.grows
    assert abs(s.power.b - 0.5) < Z * s.power.b_se and s.power.b_se < 0.1
    assert s.preferred == "power law" and s.p_log < 1e-6
    assert s.se[0] == 0 and np.all(s.se[1:] > 0)
    # the fitted curve is the model: A ((Pmax/P)^b - 1)/b
    q = s.pressure
    np.testing.assert_allclose(s.curve(q), s.power.A * ((q[0] / q) ** s.power.b - 1) / s.power.b,
                               rtol=1e-12, atol=1e-9)
    assert s.curve(q, "logarithm")[0] == 0.0
    with pytest.raises(pp.ClaimError, match="model must be"):
        s.curve(P, "cubic")
    json.dumps(s.to_dict())
    assert "power law" in str(s)


def test_slip_divergence_logarithm_preferred_for_log_data():
    P = np.geomspace(35.4, 0.27, 9)
    s = pp.slip_count_divergence(_legs(1000.0, 0.0, P, seed=2))
    assert abs(s.power.b) < Z * s.power.b_se
    assert s.p_log > 1e-4
    assert abs(s.log.A - 1000) < Z * s.log.A_se


def test_slip_divergence_input_errors():
    P = np.geomspace(10, 1, 4)
    with pytest.raises(pp.ClaimError, match="different numbers of stages"):
        pp.slip_count_divergence([(P, np.arange(4.0)), (P[:3], np.arange(3.0))])
    one = pp.slip_count_divergence([(P, np.array([0.0, 10, 25, 50]))])
    assert "Poisson" in one.note


def test_grouping_rescales_and_checks():
    a = Contacts(fn=np.array([1.0, 2.0]), ft=np.array([0.1, 0.2]), pressure=10.0, mu=0.5)
    b = Contacts(fn=np.array([2.0, 0.0]), ft=np.array([0.2, 0.0]), pressure=10.2, mu=0.5)
    c = Contacts(fn=np.array([1.0]), ft=np.array([0.1]), pressure=1.0, mu=0.5)
    g = pp.group_by_pressure([c, b, a])
    assert [len(x.parts) for x in g] == [2, 1] and g[0].n_dropped == 1
    assert g[0].pressure == pytest.approx(10.1)
    np.testing.assert_allclose(g[0].fn, [2.0 * 10.1 / 10.2, 1.0 * 10.1 / 10, 2.0 * 10.1 / 10])
    with pytest.raises(pp.ClaimError, match="positive pressure"):
        pp.group_by_pressure([Contacts(fn=np.ones(2), ft=np.zeros(2))])
    with pytest.raises(pp.ClaimError, match="different mu"):
        pp.group_by_pressure([a, Contacts(fn=np.ones(2), ft=np.zeros(2), pressure=10.0, mu=0.3)])
    with pytest.raises(pp.ClaimError, match="unknown; pass mu"):
        pp.correlation_vs_pressure([Contacts(fn=np.ones(5) + np.arange(5), ft=np.ones(5), pressure=1.0)])


def test_evaluate_on_constructed_runs_splits_paths_and_reports_missing_slips():
    from maxforce.ensemble import Run
    J = mf.coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    scene = mf.scenes.default(protocol={"compress": [5.0, 20.0], "decompress": [5.0]},
                              measure=["forces", "stress", "walls"])
    runs = []
    for seed in range(2):
        snaps = _joint_snapshots({5.0: J, 20.0: J}, n=1500, copies=1, seed=seed)
        back = _joint_snapshots({5.0: J}, n=1500, copies=1, seed=10 + seed)
        stages = {"phase": np.array(["compress", "compress", "decompress"]),
                  "target": np.array([5.0, 20.0, 5.0]), "pressure_walls": np.array([5.0, 20.0, 5.0])}
        runs.append(Run(scene, stages, [snaps[0], snaps[1], back[0]], (0, 1, 2)))
    split = pp.split_paths(runs)
    assert len(split["loading"]) == 4 and len(split["unloading"]) == 4  # the 20 stage is in both
    rep = pp.evaluate(runs, lc_test=0)
    assert rep.slips is None and "slips" in rep.note
    assert [round(r.pressure) for r in rep.paths["unloading"].correlation.rows] == [20, 5]
    assert rep.legs == 2 and "(-0.99, 0.69)" in rep.table()
    json.dumps(rep.to_dict())
