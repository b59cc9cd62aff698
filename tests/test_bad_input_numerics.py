"""Bad input to the distributions and fits (issue 12): a result is right, or the call raises
a MaxforceError subclass naming the input -- quickly.

Property-based where it fits: hypothesis draws arrays with NaN, inf, masks, extreme
magnitudes and several dtypes. Every call runs under a hang guard (``bounded``): a call
that does not return within the bound fails the test (a guard against loops that depend on
a user's number, not a speed measurement: speed is in benchmarks/).
"""
from __future__ import annotations

import math
import signal
import warnings
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

import maxforce as mf
from maxforce import coulomb_joint, fit_joint, fit_marginal, maxent_marginal
from maxforce.errors import (ArgumentError, ConvergenceError, FitError, MaxforceError,
                             NoMaxentSolution, NotNormalizable)

#: seconds any single call may take before it counts as a hang
BOUND = 20.0


@contextmanager
def bounded(seconds=BOUND):
    def _alarm(signum, frame):
        raise TimeoutError(f"call did not return within {seconds} s (a hang)")
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def right_or_maxforce_error(f):
    """``(True, result)`` or ``(False, error)`` for a MaxforceError; anything else raises."""
    with bounded(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return True, f()
        except MaxforceError as e:
            assert str(e)                    # a message
            return False, e


# -- data ------------------------------------------------------------------------------
SAMPLE = maxent_marginal(-0.65, 0.58).rvs(600, random_state=11)
JOINT = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
PAIRS = JOINT.rvs(600, random_state=12)
FN, FT = 2.0 * PAIRS[:, 0], 0.7 * PAIRS[:, 1]
MU = 3.2 * 0.7 / 2.0 * (1 + 1e-6)              # the wedge of JOINT in these units


@st.composite
def force_arrays(draw, n=40):
    """Force magnitudes with defects: NaN, +-inf, negatives, zeros, a mask, a dtype, and a
    scale anywhere in the float range (the values themselves stay representable)."""
    base = draw(hnp.arrays(np.float64, n, elements=st.floats(0.05, 5.0)))
    scale = 10.0 ** draw(st.integers(-290, 290))
    x = base * scale
    kinds = draw(st.lists(st.sampled_from(["nan", "inf", "-inf", "neg", "zero"]), max_size=3))
    for k in kinds:
        i = draw(st.integers(0, n - 1))
        x[i] = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf, "neg": -x[i], "zero": 0.0}[k]
    dtype = draw(st.sampled_from([np.float64, np.float32, np.int64]))
    if dtype is not np.float64 and (scale > 1e30 or scale < 1e-30 or kinds):
        dtype = np.float64                                # keep the values representable
    x = x.astype(dtype) if dtype is np.float64 else (base * 10).astype(dtype)
    mask = draw(st.one_of(st.none(), hnp.arrays(np.bool_, n)))
    return np.ma.masked_array(x, mask=mask) if mask is not None else x


@settings(max_examples=60, deadline=None)
@given(force_arrays())
def test_fit_marginal_is_right_or_raises(x):
    ok, out = right_or_maxforce_error(lambda: fit_marginal(x))
    data = np.asarray(np.ma.getdata(x), float)
    mask = np.ma.getmaskarray(x) if np.ma.isMaskedArray(x) else np.zeros(x.shape, bool)
    used = data[~mask]
    if ok:
        assert np.all(np.isfinite(used)) and np.all(used >= 0)
        assert out.n == used.size and out.n_excluded == int(mask.sum())
        assert np.isfinite([out.la, out.lb, out.scale]).all()
        ref = fit_marginal(used)                          # the mask honoured = data removed
        assert out.la == ref.la and out.lb == ref.lb
    else:
        assert isinstance(out, FitError)
        if not np.all(np.isfinite(used)):
            assert out.reason == "nonfinite"


@settings(max_examples=25, deadline=None)
@given(st.integers(-300, 300))
def test_fit_marginal_does_not_depend_on_the_force_unit(k):
    ref = fit_marginal(SAMPLE)
    f = fit_marginal(SAMPLE * 10.0**k)
    assert f.la == pytest.approx(ref.la, rel=1e-12)
    assert f.lb == pytest.approx(ref.lb, rel=1e-12)
    assert f.scale == pytest.approx(ref.scale * 10.0**k, rel=1e-12)
    np.testing.assert_allclose(f.stderr / np.array([1, 1, 10.0**k]), ref.stderr, rtol=1e-10)
    assert f.loglike + f.n * k * math.log(10) == pytest.approx(ref.loglike, rel=1e-12)


@pytest.mark.parametrize("k", [154, -300, -160, 140, -150])
def test_fit_joint_does_not_depend_on_the_force_unit(k):
    ref = fit_joint(FN, FT, MU)
    f = fit_joint(FN * 10.0**k, FT * 10.0**k, MU)
    np.testing.assert_allclose(list(f.multipliers.values()), list(ref.multipliers.values()),
                               rtol=1e-9)
    scale = np.ones(8)
    scale[6:] = 10.0**k
    np.testing.assert_allclose(f.stderr / scale, ref.stderr, rtol=1e-8)
    assert f.mean_fn == pytest.approx(ref.mean_fn * 10.0**k, rel=1e-14)
    assert f.loglike + 2 * f.n * k * math.log(10) == pytest.approx(ref.loglike, rel=1e-10)


def test_masked_pairs_are_left_out_of_fit_joint():
    m = np.ma.masked_greater(FN, 4.0)
    ft = np.ma.masked_array(FT, mask=np.zeros(FT.size, bool))
    ft[3] = np.ma.masked
    f = fit_joint(m, ft, MU)
    keep = ~(np.ma.getmaskarray(m) | np.ma.getmaskarray(ft))
    ref = fit_joint(FN[keep], FT[keep], MU)
    assert f.n == keep.sum() and f.n_excluded == (~keep).sum()
    assert f.multipliers == ref.multipliers


def test_extreme_moments_and_parameters_of_the_marginal():
    d = maxent_marginal.from_moments(1e300, 1e300)
    assert float(d.mean()) == pytest.approx(1e300, rel=1e-12)
    assert float(d.var()) == pytest.approx(1e300, rel=1e-10)
    assert float(maxent_marginal(1e-200, 0.0).mean()) == pytest.approx(1e200, rel=1e-14)
    assert float(maxent_marginal(1e-200, 0.0).var()) == np.inf      # 1e400: not representable
    assert float(maxent_marginal(1e-100, 0.0).var()) == pytest.approx(1e200, rel=1e-14)
    d = maxent_marginal.from_moments(1e-150, 0.5e-300)
    assert float(d.mean()) == pytest.approx(1e-150, rel=1e-12)
    assert float(d.var()) == pytest.approx(0.5e-300, rel=1e-10)


# -- options: validated before any work --------------------------------------------------
@pytest.mark.parametrize("kw, name", [
    (dict(tol=np.nan), "tol"), (dict(tol=-1e-3), "tol"), (dict(tol=2.0), "tol"),
    (dict(rtol=np.nan), "rtol"), (dict(rtol=0.0), "rtol"), (dict(rtol=-1.0), "rtol"),
    (dict(order=0), "order"), (dict(order=2.5), "order"), (dict(order=True), "order"),
    (dict(on_violation="clp"), "on_violation"), (dict(boundary="wrn"), "boundary"),
])
def test_fit_joint_options(kw, name):
    # a misspelled option is refused even when nothing would use it
    with bounded(), pytest.raises(ArgumentError) as e:
        fit_joint(FN, FT, MU, **kw)
    assert e.value.name == name and (e.value.value is kw[name] or e.value.value == kw[name]
                                     or kw[name] != kw[name])


@pytest.mark.parametrize("mu", [np.array([0.6, 0.6]), "abc", np.nan, -1.0, 0.0])
def test_fit_joint_mu(mu):
    with bounded(), pytest.raises(FitError) as e:
        fit_joint(FN, FT, mu)
    assert e.value.reason == "mu"


@pytest.mark.parametrize("kw, err", [
    (dict(rtol=np.nan), ArgumentError), (dict(rtol=0.0), ArgumentError),
    (dict(maxiter=-1), ArgumentError), (dict(maxiter=2.5), ArgumentError),
    (dict(threshold=np.nan), FitError), (dict(threshold=[1.0, 2.0]), FitError),
    (dict(upper=-1.0), FitError),
])
def test_fit_marginal_options(kw, err):
    with bounded(), pytest.raises(err):
        fit_marginal(SAMPLE, **kw)


@pytest.mark.parametrize("call", [
    lambda: maxent_marginal(1.0, 1.0, scale=0.0),
    lambda: maxent_marginal(1.0, 1.0, scale=-1.0),
    lambda: maxent_marginal(1.0, 1.0, scale=np.nan),
    lambda: maxent_marginal(1.0, 1.0).rvs(3, random_state=1.5),
    lambda: maxent_marginal.solve_multipliers(0.5, rtol=np.nan),
    lambda: maxent_marginal.with_tolerance(np.nan),
    lambda: maxent_marginal.from_moments(-1.0, 1.0),
    lambda: coulomb_joint(*JOINT.params, rtol=0.0),
    lambda: coulomb_joint(*JOINT.params, rtol=np.nan),
    lambda: coulomb_joint(*JOINT.params, order=-3),
    lambda: JOINT.rvs(3, random_state=1.5),
    lambda: JOINT.rvs(-1),
    lambda: JOINT.marginal("x"),
    lambda: JOINT.conditional_t(0.0),
    lambda: coulomb_joint.logZ(*JOINT.params, rtol=np.nan),
    lambda: coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2, rtol=np.nan),
    lambda: coulomb_joint.paper_lc(1.3, 1.7, 1.1, form="x"),
])
def test_bad_arguments_raise_argument_errors(call):
    with bounded(), pytest.raises(ArgumentError) as e:
        call()
    assert e.value.name and e.value.expected in str(e.value)


@pytest.mark.parametrize("p", [(1.0, np.nan, 1.0, 1.0, 0.0, 1.0), (1.0, 1.0, 1.0, 1.0, 0.0, -1.0),
                               (np.array([1.0, 2.0]), 1.0, 1.0, 1.0, 0.0, 1.0),
                               ("a", 1.0, 1.0, 1.0, 0.0, 1.0)])
def test_bad_joint_parameters(p):
    with bounded(), pytest.raises(NotNormalizable):
        coulomb_joint(*p)


def test_rtol_nan_no_longer_hangs_the_joint_marginal_cdf():
    # the adaptive integrator's work is bounded whatever the tolerance
    with bounded(), pytest.raises(ArgumentError):
        coulomb_joint(*JOINT.params, rtol=np.nan).marginal("n").cdf(0.1)
    from maxforce._adaptive import log_integrate

    def f(x, pid):
        return (-x * x)[None, :]
    with bounded():
        out, converged = log_integrate(f, np.array([0.0]), np.array([3.0]), rtol=1e-300)
    assert not converged and out[0, 0] == pytest.approx(math.log(math.sqrt(math.pi) / 2
                                                                 * math.erf(3.0)), rel=1e-14)


# -- distributions: NaN in -> NaN out, masks kept ---------------------------------------
x_values = hnp.arrays(np.float64, st.integers(1, 12),
                      elements=st.one_of(st.floats(0, 50), st.just(np.nan), st.just(np.inf),
                                         st.floats(-5, 0)))


@settings(max_examples=25, deadline=None)
@given(x_values, hnp.arrays(np.bool_, 12))
def test_marginal_nan_and_masks(x, mask):
    d = maxent_marginal(-0.65, 0.58)
    dist_scale = maxent_marginal(0.4, 0.2, scale=3.0)
    for dd in (d, dist_scale):
        for meth in ("pdf", "logpdf", "cdf", "logcdf", "sf", "logsf"):
            with bounded():
                out = np.asarray(getattr(dd, meth)(x))
            assert np.array_equal(np.isnan(out), np.isnan(x)), meth
            mx = np.ma.masked_array(x, mask=mask[:x.size])
            with bounded():
                mo = getattr(dd, meth)(mx)
            assert np.array_equal(np.ma.getmaskarray(mo), mask[:x.size]), meth
            np.testing.assert_array_equal(np.ma.getdata(mo)[~mask[:x.size]],
                                          out[~mask[:x.size]])


def test_joint_nan_and_masks():
    xn = np.array([0.5, np.nan, 1.0, 2.0, np.inf])
    xt = np.array([0.2, 0.1, np.nan, 0.5, 1.0])
    for meth in ("pdf", "logpdf", "cdf"):
        out = getattr(JOINT, meth)(xn, xt)
        assert np.array_equal(np.isnan(out), np.isnan(xn) | np.isnan(xt)), meth
        assert np.isnan(getattr(JOINT, meth)(np.nan, 0.1)), meth
        m = np.ma.masked_array(xn, mask=[False, False, False, True, False])
        mo = getattr(JOINT, meth)(m, xt)
        assert mo.mask.tolist() == [False, False, False, True, False]
        np.testing.assert_array_equal(mo.data[[0, 4]], out[[0, 4]])
    assert JOINT.cdf(np.inf, np.inf) == 1.0
    mn = JOINT.marginal("n")
    assert np.isnan(mn.cdf(np.nan)) and np.isnan(mn.pdf(np.nan))
    mo = mn.cdf(np.ma.masked_array([0.5, 1.0], mask=[True, False]))
    assert mo.mask.tolist() == [True, False] and mo[1] == pytest.approx(float(mn.cdf(1.0)))


def test_loglike_functions_never_raise_on_bad_parameters():
    stats = fit_marginal(SAMPLE).stats
    ll = mf.marginal_loglike(np.array([np.nan, 1.0, -1.0]), np.array([1.0, -1.0, 0.0]), stats)
    assert np.all(ll == -np.inf) or np.all(np.isneginf(ll[1:]))
    js = fit_joint(FN, FT, MU).stats
    lam = np.array([[np.nan] * 5, [1.0, -1.0, 1.0, -1.0, 0.0]])
    assert np.all(np.isneginf(mf.joint_loglike(lam, js)))


def test_error_classes():
    assert issubclass(ArgumentError, MaxforceError) and issubclass(ArgumentError, ValueError)
    assert issubclass(ConvergenceError, RuntimeError) and issubclass(ConvergenceError,
                                                                     MaxforceError)
    with pytest.raises(NoMaxentSolution) as e:
        maxent_marginal.solve_multipliers(1.5)
    assert e.value.sigma2 == 1.5 and e.value.moments is None and e.value.multipliers is None
    with pytest.raises(NoMaxentSolution) as e:
        coulomb_joint.from_moments(1.2, 1.5, 1.1, 0.5)
    assert e.value.sigma2 is None and e.value.moments is not None
    with pytest.raises(NotNormalizable) as e:
        maxent_marginal(-1.0, 0.0)
    assert e.value.params == {"la": -1.0, "lb": 0.0}


@pytest.mark.parametrize("v", [5e98, 1 / 3, 7e-90, 5.0])
def test_equal_forces_at_any_magnitude_are_constant(v):
    # equal to rounding (total / n need not be exactly v): FitError, not a singular matrix
    with pytest.raises(FitError) as e:
        fit_marginal(np.full(40, v))
    assert e.value.reason == "constant"


def test_one_generator_shared_by_threads_gives_distinct_exact_draws():
    # the compiled sampler holds the generator's lock, as numpy's own methods do
    import threading

    from scipy import stats

    d = maxent_marginal(-0.65, 0.58)
    rng = np.random.default_rng(0)
    out = []

    def work():
        for _ in range(5):
            out.append(d.rvs(20000, random_state=rng))
    threads = [threading.Thread(target=work) for _ in range(4)]
    with bounded():
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    x = np.concatenate(out)
    assert np.unique(x).size == x.size                 # no state reused across threads
    assert stats.kstest(x, d.cdf).pvalue > 1e-4        # fails with probability 1e-4


def test_broadcast_shape_parameters_name_the_bad_value():
    """A bad ``lb`` broadcast against a shorter ``la`` is a NotNormalizable naming it (the
    mask is over the broadcast shape), not an IndexError."""
    with pytest.raises(mf.errors.NotNormalizable, match="-1"):
        mf.maxent_marginal(np.array([1.0]), np.array([0.1, -1.0, 0.2]))
