"""``multipliers`` has one meaning: the values of a member's Lagrange multipliers, a
read-only name -> value mapping on distributions and fits alike; the marginal's solver is
``maxent_marginal.solve_multipliers``. The old spellings work for one release and warn."""
from __future__ import annotations

import pickle
import warnings
from collections.abc import Mapping

import numpy as np
import pytest

import maxforce as mf
from maxforce import coulomb_joint, maxent_marginal

JOINT = (0.8, 0.6, 1.1, 0.4, -0.3, 1.2)  # ln, lnn, lt, ltt, lc, slope: inside the domain


def test_old_solver_spelling_warns_and_gives_the_same_numbers():
    s2 = np.array([0.05, 0.3, 0.5, 0.77, 1.0])
    new = maxent_marginal.solve_multipliers(s2)
    with pytest.warns(DeprecationWarning, match=r"maxent_marginal\.solve_multipliers"):
        old = maxent_marginal.multipliers(s2)
    np.testing.assert_array_equal(old, new)          # to the bit
    # and they are the multipliers: unit mean, variance sigma2 (independent check)
    for (la, lb), v in zip(np.transpose(new), s2):
        d = maxent_marginal(la, lb)
        assert d.mean() == pytest.approx(1.0, rel=1e-12)
        assert d.var() == pytest.approx(v, rel=1e-10)


def test_joint_multipliers_are_a_read_only_mapping_in_suffstat_order():
    J = coulomb_joint(*JOINT)
    m = J.multipliers
    assert isinstance(m, Mapping)
    assert list(m) == ["ln", "lnn", "lt", "ltt", "lc"]
    assert list(m.values()) == list(JOINT[:5])
    assert m == dict(zip(["ln", "lnn", "lt", "ltt", "lc"], JOINT[:5]))
    with pytest.raises(TypeError):
        m["ln"] = 0.0
    with pytest.raises(AttributeError):
        m.other = 1
    assert pickle.loads(pickle.dumps(m)) == m


def test_joint_multipliers_as_an_array_warns_and_gives_the_same_numbers():
    J = coulomb_joint(*JOINT)
    lam = np.array(JOINT[:5])
    mean = np.array([1.0, 1.4, 1.0, 1.6, 0.9])
    with pytest.warns(DeprecationWarning, match="np.array"):
        a = np.asarray(J.multipliers)
    np.testing.assert_array_equal(a, lam)
    with pytest.warns(DeprecationWarning):
        assert J.multipliers @ mean == lam @ mean
    with pytest.warns(DeprecationWarning):
        np.testing.assert_array_equal(J.multipliers * 2.0, lam * 2.0)
    with pytest.warns(DeprecationWarning):
        assert J.multipliers[4] == JOINT[4]


def test_marginal_distribution_and_fit_have_the_same_mapping():
    d = maxent_marginal(-0.65, 0.58)
    assert d.multipliers == {"la": -0.65, "lb": 0.58}
    x = maxent_marginal(-0.65, 0.58, scale=3.0).rvs(4000, random_state=1)
    f = mf.fit_marginal(x)
    assert list(f.multipliers) == ["la", "lb"]
    assert f.multipliers == {"la": f.la, "lb": f.lb} == f.dist.multipliers


def test_joint_fit_multipliers_are_its_distributions():
    J = coulomb_joint(*JOINT)
    xn, xt = J.rvs(3000, random_state=2).T
    # forces in newtons: fn = 2 xn, ft = 0.5 xt; the wedge xt <= slope xn is ft <= (slope / 4) fn
    F = mf.fit_joint(2.0 * xn, 0.5 * xt, JOINT[5] / 4)
    assert type(F.multipliers) is type(J.multipliers)
    assert list(F.multipliers) == ["ln", "lnn", "lt", "ltt", "lc"]
    np.testing.assert_allclose(list(F.multipliers.values()), F.dist.params[:5], rtol=1e-14)
    assert F.values[:5] == tuple(F.multipliers.values())


def _order_calls():
    from maxforce.jointfit import JointStats, joint_loglike

    st = JointStats(n=1000, means=(1, 1.35, 1, 1.8, 1.17), unit_n=1.0, unit_t=1.0, slope=JOINT[5])
    fn, ft = np.array([1.0, 2.0, 0.5, 1.5]), np.array([0.2, 0.1, 0.3, 0.4])
    return {
        "coulomb_joint": lambda o: coulomb_joint(*JOINT, order=o),
        "coulomb_joint.logZ": lambda o: coulomb_joint.logZ(*JOINT, order=o),
        "coulomb_joint.from_moments": lambda o: coulomb_joint.from_moments(1.35, 1.8, 1.17, JOINT[5], order=o),
        "coulomb_joint.loglike_suffstats": lambda o: coulomb_joint.loglike_suffstats(
            JOINT, {"n": 1000, "sums": 1000 * np.array(st.means)}, order=o),
        "joint_loglike": lambda o: joint_loglike(np.array(JOINT[:5]), st, order=o),
        "fit_joint": lambda o: mf.fit_joint(fn, ft, 1.0, order=o),
    }


@pytest.mark.parametrize("name", list(_order_calls()))
def test_order_means_angular_nodes_everywhere(name):
    call = _order_calls()[name]
    for bad in (0, 2.5, True):
        with pytest.raises(mf.errors.ArgumentError, match="angular quadrature nodes") as e:
            call(bad)
        assert (e.value.name, e.value.value) == ("order", bad)


def test_log_joint_multipliers_are_a_mapping_and_lam_is_deprecated():
    """One word for the multipliers' values: the <log xn> law has ``.multipliers`` (kappa,
    the <log xn> constraint's, first; then the joint's, as ``coulomb_joint``'s), its old
    ``lam`` array warns and gives the same numbers; the edge mixture's ``params`` read them."""
    from maxforce.families.edge import EdgeMixture
    from maxforce.families.logjoint import LogJoint

    vals = (0.8, 0.6, 0.5, 0.4, 0.3)
    d = LogJoint(0.4, *vals, 0.5)
    assert list(d.multipliers) == ["kappa", "ln", "lnn", "lt", "ltt", "lc"]
    assert d.multipliers == {"kappa": 0.4, **dict(zip(["ln", "lnn", "lt", "ltt", "lc"], vals))}
    assert type(d.multipliers) is type(coulomb_joint(*vals, 0.5).multipliers)
    with pytest.warns(DeprecationWarning, match=r"LogJoint\.multipliers"):
        lam = d.lam
    np.testing.assert_array_equal(lam, vals)
    lam[0] = 99.0                                   # a copy: the law is unchanged
    assert d.multipliers["ln"] == 0.8
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)   # no internal use of .lam
        E = EdgeMixture(0.2, *vals, 0.5, 1.0, 0.3, kappa=0.4, tau=0.1)
        assert E.params == (0.2, *vals, 0.5, 1.0, 0.3)
        d.logpdf(np.array([1.0]), np.array([0.2]))
        d.moments()
        d.coulomb_gap().pdf_at_zero()
        d.rvs(5, random_state=1)
