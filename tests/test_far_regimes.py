"""The maxent marginal in its far regimes (issue 22, part 3), against mpmath.

``la`` from -1e300 to +1e300 through the subnormals, ``lb`` from 0 and subnormal to 1.7e308:
``logpdf logsf logcdf`` to 1e-12 (relative, absolute below 1 in magnitude), ``pdf sf cdf mean
var`` to 1e-12 relative wherever the exact value is a normal double (``inf`` where it
overflows), quantiles consistent with the cdf. References: tests/reference/far_marginal.py
(closed forms at up to ~2000 digits), stored for a grid by tests/reference/make_far_refs.py
and computed on the fly for the hypothesis sweeps over exponents.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maxforce import maxent_marginal
from maxforce.errors import ArgumentError

sys.path.insert(0, str(Path(__file__).parent / "reference"))
from far_marginal import Ref, as_float  # noqa: E402

REF = json.loads((Path(__file__).parent / "reference" / "marginal_far_mpmath.json").read_text())
CASES = REF["cases"]
IDS = [f"la={c['la']:g},lb={c['lb']:g}" for c in CASES]
TOL = 1e-12
TINY = 2.2250738585072014e-308        # the smallest normal double
LOG_MAX = math.log(1.7976931348623157e308)


def check_log(got, ref, what):
    got, ref = np.atleast_1d(np.asarray(got, float)), np.atleast_1d(np.asarray(ref, float))
    assert not np.isnan(got).any(), f"{what}: nan in {got}"
    inf = np.isinf(ref)
    assert np.array_equal(got[inf], ref[inf]), f"{what}: {got[inf]} where the exact is {ref[inf]}"
    err = np.abs(got[~inf] - ref[~inf]) / np.maximum(1.0, np.abs(ref[~inf]))
    assert np.all(err <= TOL), f"{what}: error {err.max():.2e} at ref {ref[~inf][err.argmax()]}"


def check_value(got, ref, what):
    """``ref`` an mpf (or str): relative TOL where it is a normal double, inf where it
    overflows, and anything below the smallest normal double where it is below it."""
    got = float(got)
    r = mp.mpf(ref) if not isinstance(ref, str) or ref not in ("inf", "-inf") else mp.mpf(ref)
    assert not math.isnan(got), f"{what}: nan (exact {r})"
    if mp.isinf(r) or abs(r) > mp.mpf(1.7976931348623157e308):
        assert got == math.copysign(math.inf, float(mp.sign(r))), f"{what}: {got} for {r}"
    elif abs(r) < TINY:
        assert abs(got) <= 2 * TINY, f"{what}: {got} where the exact is {r}"
    else:
        assert abs(got - float(r)) <= TOL * abs(float(r)), f"{what}: {got} vs {mp.nstr(r, 17)}"


def check_exp(got, logref, what):
    """A probability (density) against ``exp`` of its log reference."""
    lr = mp.mpf(logref) if logref not in ("inf", "-inf") else mp.mpf(logref)
    if mp.isinf(lr):
        assert float(got) == (0.0 if lr < 0 else math.inf), f"{what}: {got} for log {lr}"
        return
    check_value(got, mp.exp(lr), what)


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_far_grid_log_densities(c):
    x = np.array(c["x"])
    la, lb = c["la"], c["lb"]
    d = maxent_marginal(la, lb)
    for name in ("logpdf", "logsf", "logcdf"):
        ref = [float(v) if v not in ("inf", "-inf") else float(v) for v in c[name]]
        check_log(getattr(d, name)(x), ref, f"frozen {name}")
        check_log(getattr(maxent_marginal, name)(x, la, lb), ref, f"{name}")
    # scalar calls take the frozen fast path too
    check_log(d.logpdf(float(x[0])), [float(c["logpdf"][0])], "scalar logpdf")


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_far_grid_values_and_moments(c):
    x = np.array(c["x"])
    d = maxent_marginal(c["la"], c["lb"])
    for name, key in (("pdf", "logpdf"), ("sf", "logsf"), ("cdf", "logcdf")):
        got = getattr(d, name)(x)
        for g, lr, xi in zip(got, c[key], x):
            check_exp(g, lr, f"{name}({xi!r})")
    check_value(d.mean(), c["mean"], "mean")
    check_value(d.var(), c["var"], "var")
    check_value(d.std(), c["sd"], "std")
    m, v = maxent_marginal.stats(c["la"], c["lb"], moments="mv")
    check_value(m, c["mean"], "stats mean")
    check_value(v, c["var"], "stats var")
    s, k = d.stats("sk")
    assert np.isfinite(s) and np.isfinite(k), (s, k)


@pytest.mark.parametrize("c", CASES, ids=IDS)
def test_far_grid_quantiles(c):
    d = maxent_marginal(c["la"], c["lb"])
    q = np.array([1e-10, 0.1, 0.5, 0.9, 1 - 1e-10])
    for name, inv, fwd in (("ppf", d.ppf, d.cdf), ("isf", d.isf, d.sf)):
        x = inv(q)
        assert not np.isnan(x).any(), f"{name}: {x}"
        # inf exactly where the quantile lies beyond the largest double
        top = fwd(np.array([1.7976931348623157e308]))[0]
        beyond = q > top if name == "ppf" else q < top
        assert np.array_equal(np.isinf(x), beyond), f"{name}: {x} (F(max double) = {top})"
        x, q = x[~beyond], q[~beyond]
        assert np.all(x >= 0), f"{name}: {x}"
        assert np.all(np.diff(x) * (1 if name == "ppf" else -1) >= 0), f"{name}: not monotone {x}"
        # x is the quantile to 1e-12 relative: the (mpmath-checked) cdf/sf brackets q
        # between x (1 - 1e-12) and x (1 + 1e-12) (where sigma is below the float spacing
        # of x the whole law lies between two doubles and this still holds)
        below, above = fwd(x * (1 - TOL)), fwd(x * (1 + TOL))
        if name == "isf":
            below, above = above, below
        assert np.all(below <= q * (1 + 1e-13)) and np.all(above >= q * (1 - 1e-13)), \
            f"{name}: {x}: {below} / {above} around {q}"


@pytest.mark.parametrize("la,lb", [(-1e10, 3.0), (-1e300, 1.0), (1e300, 1e300), (1.0, 1e308),
                                   (5e-324, 0.0), (1e-310, 0.0), (-3e150, 7e-3)])
def test_far_quantiles_against_mpmath(la, lb):
    """ppf/isf bracket the exact quantile: F_exact(x (1 - 1e-12)) <= q <= F_exact(x (1 + 1e-12))."""
    R = Ref(la, lb)
    d = maxent_marginal(la, lb)
    top = 1.7976931348623157e308
    for q in (1e-6, 0.3, 0.97):
        x = float(d.ppf(q))
        if x == math.inf:                    # the exact quantile beyond the largest double
            assert R.logcdf(top) < mp.log(q), (q, x)
        else:
            lo, hi = R.logcdf(x * (1 - TOL)), R.logcdf(x * (1 + TOL))
            assert lo <= mp.log(q) <= hi, (q, x)
        x = float(d.isf(q))
        if x == math.inf:
            assert R.logsf(top) > mp.log(q), (q, x)
        else:
            lo, hi = R.logsf(x * (1 + TOL)), R.logsf(x * (1 - TOL))
            assert lo <= mp.log(q) <= hi, (q, x)


@pytest.mark.parametrize("la,lb,s", [(-1e10, 3.0, 3.0), (-1e300, 1.0, 0.1), (-2.5, 1e300, 7.0),
                                     (1e300, 1.0, 1e-5)])
def test_far_scaled(la, lb, s):
    """A frozen scale: log p_F(F) = log p(F/s) - log s, with F/s exact in mpmath."""
    R = Ref(la, lb)
    d = maxent_marginal(la, lb, scale=s)
    with mp.workdps(R.dps):
        xs = [R.mean + t * R.sd for t in (-2, 0, 1, 3)]
    F = np.array([as_float(x * s) for x in xs if x > 0])
    F = F[np.isfinite(F) & (F > 0)]
    ref = []
    for f in F:
        with mp.workdps(R.dps + 20):
            ref.append(as_float(R.logpdf(mp.mpf(f) / mp.mpf(s)) - mp.log(mp.mpf(s))))
    check_log(d.logpdf(F), ref, "scaled logpdf")


# --- hypothesis sweeps over the exponents --------------------------------------------------
def _param(mant, exp_):
    v = mant * 10.0 ** exp_ if exp_ > -300 else mant * 1e-300 * 10.0 ** (exp_ + 300)
    return v


la_st = st.builds(lambda sgn, m, e: sgn * _param(m, e), st.sampled_from([-1.0, 1.0]),
                  st.floats(1.0, 9.99), st.integers(-323, 300))
lb_st = st.one_of(st.just(0.0), st.builds(_param, st.floats(1.0, 9.99), st.integers(-323, 307)))


def _sweep(la, lb):
    if not (lb > 0 or la > 0) or not math.isfinite(lb):
        return
    R = Ref(la, lb)
    d = maxent_marginal(la, lb)
    check_value(d.mean(), R.mean, "mean")
    check_value(d.var(), R.var, "var")
    with mp.workdps(R.dps):
        xs = [as_float(R.mean + t * R.sd) for t in (-1.5, 0.0, 2.0)]
    xs = [x for x in xs if 0 < x < math.inf]
    for x in xs:
        check_log(d.logpdf(x), [as_float(R.logpdf(x))], f"logpdf({x!r})")
        check_log(d.logsf(x), [as_float(R.logsf(x))], f"logsf({x!r})")
        check_log(d.logcdf(x), [as_float(R.logcdf(x))], f"logcdf({x!r})")


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(la_st, lb_st)
def test_far_sweep(la, lb):
    _sweep(la, lb)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(la_st, lb_st)
def test_far_sweep_long(la, lb):
    _sweep(la, lb)


# --- draws --------------------------------------------------------------------------------
@pytest.mark.parametrize("la,lb", [(-1e300, 1.0), (1e300, 1.0), (1.0, 1.7e308), (-1e10, 3.0),
                                   (1e200, 0.0)])
def test_far_rvs_follow_the_law(la, lb):
    """Draws in the far regimes: finite, positive, and distributed as the (mpmath-checked)
    cdf says (Kolmogorov-Smirnov, 4000 draws, p > 1e-3); where the law is narrower than the
    float spacing at its mean, every draw is the mean to 1e-15."""
    from scipy import stats
    d = maxent_marginal(la, lb)
    m = d.mean()
    for x in (d.rvs(4000, random_state=1),
              maxent_marginal.rvs(np.full(4000, la), lb, random_state=2)):
        assert np.all(np.isfinite(x) & (x > 0))
        if d.std() < 4 * np.spacing(m):
            assert np.all(np.abs(x / m - 1) <= 1e-15)
        else:
            assert stats.kstest(x, d.cdf).pvalue > 1e-3


@pytest.mark.parametrize("size", [-1, 2.5, (2, -1), "a", True])
def test_rvs_bad_size_is_an_argument_error(size):
    for call in (lambda: maxent_marginal(0.5, 0.5).rvs(size),
                 lambda: maxent_marginal([0.5, 1.0], 0.5).rvs(size),
                 lambda: maxent_marginal.rvs(0.5, 0.5, size=size)):
        with pytest.raises(ArgumentError, match="size"):
            call()
    with pytest.raises(ArgumentError, match="random_state"):
        maxent_marginal.rvs(0.5, 0.5, size=3, random_state="x")


# --- the log-joint's arguments (issue 22: checked before any quadrature) ------------------
_LAM = (0.9, 0.3, 0.5, 0.5, 0.1)


@pytest.mark.parametrize("kw,name", [
    (dict(kappa=-math.inf), "kappa"), (dict(kappa=math.nan), "kappa"), (dict(kappa="a"), "kappa"),
    (dict(kappa=[0.5, 1.0]), "kappa"), (dict(ln=math.inf), "ln"), (dict(lc=math.nan), "lc"),
    (dict(slope=-1.0), "slope"), (dict(slope=math.inf), "slope"), (dict(tau=math.nan), "tau"),
    (dict(rtol=0.0), "rtol"), (dict(rtol=math.nan), "rtol")])
def test_log_joint_bad_arguments_are_argument_errors(kw, name):
    from maxforce.logjoint import log_joint
    args = dict(kappa=0.5, ln=_LAM[0], lnn=_LAM[1], lt=_LAM[2], ltt=_LAM[3], lc=_LAM[4], slope=1.5)
    args.update(kw)
    opts = {k: args.pop(k) for k in ("tau", "rtol") if k in args}
    with pytest.raises(ArgumentError) as e:
        log_joint(*args.values(), **opts)
    assert e.value.name == name


def test_log_joint_rvs_arguments():
    from maxforce.logjoint import log_joint
    d = log_joint(0.5, *_LAM, 1.5)
    for size in (-1, 2.5, "3", True):
        with pytest.raises(ArgumentError, match="size"):
            d.rvs(size)
    with pytest.raises(ArgumentError, match="random_state"):
        d.rvs(3, random_state="x")
    assert d.rvs(0, random_state=1).shape == (0, 2)
    x = d.rvs(5, random_state=np.random.default_rng(1))
    assert x.shape == (5, 2) and np.all(x[:, 1] <= 1.5 * x[:, 0])
