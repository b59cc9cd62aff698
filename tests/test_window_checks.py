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
ROWS = np.column_stack([X + 0.05, 0.3 * MU * (X + 0.05)])

MARGINAL = {
    "fit_marginal": lambda x, **kw: maxforce.fit_marginal(x, **kw),
    "histogram": lambda x, **kw: maxforce.fit_marginal(x, method="histogram", **kw),
    "fit_histogram": lambda x, **kw: fit_histogram(x, **kw),
    "maxent": lambda x, **kw: families.get("maxent").window(x, **kw),
    "q-model": lambda x, **kw: families.get("q-model").fit(x, **kw),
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
