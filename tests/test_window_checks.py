"""One validator of a window (issue 19, part 2): the limits by ``families.base.check_limits``,
the forces by ``_checks.check_forces`` (marginal) or ``_checks.check_pairs`` (joint), the
count by ``check_count``. ``fit_marginal`` (both methods), ``fit_histogram``, ``fit_joint``
and every family's window raise the same :class:`FitError` (reason, numbers) for the same
bad input: a threshold that is not one number was a raw ``ValueError`` in ``fit_marginal``
and ``fit_joint``."""
import math

import numpy as np
import pytest

import maxforce
from maxforce import families
from maxforce.errors import FitError
from maxforce.histfit import fit_histogram

X = maxforce.maxent_marginal(-0.65, 0.58).rvs(300, random_state=np.random.default_rng(5))
MU = 0.5
ROWS = np.column_stack([X + 0.05, MU * (X + 0.05) * np.random.default_rng(6).uniform(0, 0.9, X.size)])
ROWS[-30:, 1] = MU * ROWS[-30:, 0]          # 30 on the Coulomb edge (the edge mixture needs some)

MARGINAL = {
    "fit_marginal": lambda x, **kw: maxforce.fit_marginal(x, **kw),
    "histogram": lambda x, **kw: maxforce.fit_marginal(x, method="histogram", **kw),
    "fit_histogram": lambda x, **kw: fit_histogram(x, **kw),
    "maxent": lambda x, **kw: families.get("maxent").window(x, **kw),
    "q-model": lambda x, **kw: families.get("q-model").fit(x, **kw),
}
#: the additive statistics (maxforce.families._sums) check their window by the same rule; an
#: empty window is a valid (zero) part of a sum there, not an error
STATS = {
    "MarginalSums": lambda x, **kw: families.MarginalSums.of(x, **kw),
    "QModelSums": lambda x, **kw: families.QModelSums.of(x, **kw),
    "BinnedSums": lambda x, **kw: families.BinnedSums.of(x, **kw),
}
JOINT = {
    "fit_joint": lambda r, **kw: maxforce.fit_joint(r[:, 0], r[:, 1], MU, **kw),
    "joint": lambda r, **kw: families.JointFamily(mu=MU).window(r, **kw),
    "joint-edge": lambda r, **kw: families.EdgeMixtureFamily(mu=MU).window(r, **kw),
}


def _raised(call):
    with pytest.raises(FitError) as e:
        call()
    return e.value


@pytest.mark.parametrize("how", sorted(MARGINAL))
@pytest.mark.parametrize("kw, reason", [
    ({"threshold": "x"}, "bad_threshold"), ({"threshold": b"1"}, "bad_threshold"),
    ({"threshold": True}, "bad_threshold"), ({"threshold": [0.1]}, "bad_threshold"),
    ({"threshold": -1.0}, "bad_threshold"), ({"threshold": math.nan}, "bad_threshold"),
    ({"threshold": math.inf}, "bad_threshold"), ({"upper": "y"}, "bad_upper"),
    ({"threshold": 2.0, "upper": 1.0}, "bad_upper"), ({"threshold": 1e9}, "too_few"),
])
def test_every_marginal_entry_point_refuses_a_bad_window_alike(how, kw, reason):
    e = _raised(lambda: MARGINAL[how](X, **kw))
    assert e.reason == reason
    name = "upper" if reason == "bad_upper" else "threshold"
    assert name in str(e) or reason == "too_few"
    if reason == "too_few":
        assert e.values["n"] == 0 and "need at least 3" in str(e)


@pytest.mark.parametrize("how", sorted(STATS))
@pytest.mark.parametrize("kw, reason", [
    ({"threshold": "x"}, "bad_threshold"), ({"threshold": True}, "bad_threshold"),
    ({"threshold": [0.1]}, "bad_threshold"), ({"threshold": math.nan}, "bad_threshold"),
    ({"threshold": -1.0}, "bad_threshold"), ({"upper": "y"}, "bad_upper"),
    ({"threshold": 2.0, "upper": 1.0}, "bad_upper"),
])
def test_the_statistics_refuse_a_bad_window_as_the_fits_do(how, kw, reason):
    """A string threshold reached ``float()`` in the statistics' own window check (a raw
    ValueError through ``MarginalSums.of``/``summarize``); ``upper <= threshold`` was
    ``bad_threshold`` there and ``bad_upper`` in every fit."""
    e = _raised(lambda: STATS[how](X, **kw))
    assert e.reason == reason
    assert ("upper" if reason == "bad_upper" else "threshold") in str(e)
    bad = X.copy()
    bad[[3, 7]] = np.nan
    e = _raised(lambda: STATS[how](bad))
    assert e.reason == "nonfinite" and e.values["count"] == 2


@pytest.mark.parametrize("how", sorted(JOINT))
@pytest.mark.parametrize("t", ["x", True, [0.1], -1.0, math.nan, math.inf])
def test_every_joint_entry_point_refuses_a_bad_threshold_alike(how, t):
    e = _raised(lambda: JOINT[how](ROWS, threshold=t))
    assert e.reason == "bad_threshold" and "threshold" in str(e)


@pytest.mark.parametrize("how", sorted(MARGINAL))
def test_bad_forces_give_the_same_numbers_everywhere(how):
    """NaN/inf: the count and the first indices; negative: also the smallest value, in
    force units for forces at any scale (the fits work in a power-of-two unit)."""
    for scale in (1.0, 1e-200, 1e200):
        x = X * scale
        bad = x.copy()
        bad[[3, 17, 40]] = [np.nan, np.inf, -np.inf]
        e = _raised(lambda: MARGINAL[how](bad))
        assert e.reason == "nonfinite" and e.values["count"] == 3
        np.testing.assert_array_equal(e.values["indices"], [3, 17, 40])
        neg = x.copy()
        neg[[8, 9]] = [-0.25 * scale, -0.5 * scale]
        e = _raised(lambda: MARGINAL[how](neg))
        assert e.reason == "negative" and e.values["count"] == 2
        np.testing.assert_array_equal(e.values["indices"], [8, 9])
        assert e.values["minimum"] == -0.5 * scale


@pytest.mark.parametrize("how", sorted(JOINT))
def test_bad_rows_give_the_same_numbers_everywhere(how):
    """The joint's row check is one (it was written twice, in fit_joint and the family):
    a non-finite fn or ft, and a negative ft, with the count and indices."""
    for scale in (1.0, 1e200):
        r = ROWS * scale
        bad = r.copy()
        bad[5, 0], bad[6, 1] = np.nan, np.inf
        e = _raised(lambda: JOINT[how](bad))
        assert e.reason == "nonfinite" and e.values["count"] == 2 and "finite" in str(e)
        np.testing.assert_array_equal(e.values["indices"], [5, 6])
        neg = r.copy()
        neg[7, 1] = -0.1 * scale
        e = _raised(lambda: JOINT[how](neg))
        assert e.reason == "negative" and e.values["count"] == 1
        assert e.values["minimum"] == pytest.approx(-0.1 * scale, rel=1e-15)


def test_a_large_sum_of_finite_forces_is_not_refused():
    """check_forces' fast path sums the forces: an overflowing sum of finite forces falls
    through to the element test and passes."""
    x = np.full(10, 1.5e308)
    from maxforce._checks import check_forces
    assert math.isinf(check_forces(x, "t"))          # no error raised
    f = maxforce.fit_marginal(X * 1e307)
    assert f.scale == pytest.approx(maxforce.fit_marginal(X).scale * 1e307, rel=1e-12)


@pytest.mark.parametrize("name", ["q-model", "weibull", "exponential", "radjai-roux"])
def test_a_scaled_form_fit_checks_its_window_before_scaling(name):
    """The forms fit forces far from 1 in a power-of-two unit: a threshold of text there was
    a raw TypeError (divided before any check)."""
    e = _raised(lambda: families.get(name).fit(X * 1e200, threshold="x"))
    assert e.reason == "bad_threshold"


def test_the_fits_share_one_coulomb_tolerance():
    """One Coulomb tolerance of the fits (issue 19, part 2): ``contacts.COULOMB_FIT_TOL`` is
    the default ``tol`` of fit_joint, every joint family and the map-reduce's JointSums (no
    literal beside ``COULOMB_RTOL``, the counting threshold); a contact over the limit by
    less is put on the edge, by more refused."""
    import inspect

    from maxforce.contacts import COULOMB_FIT_TOL, COULOMB_RTOL
    from maxforce.mapreduce import JointSums

    assert COULOMB_FIT_TOL < COULOMB_RTOL
    for f in (maxforce.fit_joint, JointSums.of, families.JointFamily.__init__):
        assert inspect.signature(f).parameters["tol"].default is COULOMB_FIT_TOL
    assert families.JointFamily(mu=MU).tol == COULOMB_FIT_TOL
    r = ROWS.copy()
    r[0, 1] = MU * r[0, 0] * (1 + 0.5 * COULOMB_FIT_TOL)
    assert maxforce.fit_joint(r[:, 0], r[:, 1], MU).repairs["edge_rounded"] == 1
    assert families.JointFamily(mu=MU).window(r).cache["repairs"]["edge_rounded"] == 1
    r[0, 1] = MU * r[0, 0] * (1 + 4 * COULOMB_FIT_TOL)
    for call in (lambda: maxforce.fit_joint(r[:, 0], r[:, 1], MU),
                 lambda: families.JointFamily(mu=MU).window(r)):
        assert _raised(call).reason == "coulomb_violation"


@pytest.mark.parametrize("how", sorted(JOINT))
def test_the_wedge_rules_are_one_for_every_joint_window(how):
    """After the threshold: fn > 0 (the count, indices and the smallest fn in force units),
    then the Coulomb rule, then some ft > 0 (``_jointrows.wedge_rows``, once for fit_joint
    and the families: the family's fn <= 0 error had no indices, its frictionless check and
    fit_joint's were written twice)."""
    for scale in (1.0, 1e200):
        r = ROWS * scale
        bad = r.copy()
        bad[[2, 4], 0] = [0.0, -0.5 * scale]
        e = _raised(lambda: JOINT[how](bad))
        assert e.reason == "negative" and e.values["count"] == 2 and "fn <= 0" in str(e)
        np.testing.assert_array_equal(e.values["indices"], [2, 4])
        assert e.values["minimum_fn"] == -0.5 * scale
        assert JOINT[how](bad, threshold=0.01 * scale) is not None    # the threshold cuts them
    flat = ROWS.copy()
    flat[:, 1] = 0.0
    if how != "joint-edge":            # (the mixture refuses first: no contact on the edge)
        assert _raised(lambda: JOINT[how](flat)).reason == "constant"


def test_a_family_window_left_too_small_by_dropped_contacts_is_refused():
    """``on_violation="drop"`` can leave fewer contacts than a window needs: refused, as
    fit_joint refuses it, not fitted on two contacts."""
    r = ROWS[:4].copy()
    r[:2, 1] = 3 * MU * r[:2, 0]
    e = _raised(lambda: families.JointFamily(mu=MU, on_violation="drop").window(r))
    assert e.reason == "too_few" and e.values["n"] == 2
