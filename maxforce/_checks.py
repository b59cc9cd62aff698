"""Argument checks of the distributions and fits (private): each raises
:class:`~maxforce.errors.ArgumentError` naming the caller, the argument, the value and
what it must be, before any work is done; and the handling of masked arrays and of the
force unit (exact power-of-two rescaling) shared by the fits.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ArgumentError, FitError

__all__ = ["check_tolerance", "check_positive_int", "check_choice", "check_real",
           "check_random_state", "check_order", "MAX_NODES", "MaskAware", "apply_masked", "unmasked_forces",
           "pow2_unit", "pow2_scales", "check_bool", "check_seed", "check_unit", "check_mapping", "UNIT_RANGE",
           "check_forces"]

#: the largest angular rule (``order``) a joint accepts
MAX_NODES = 1 << 16


def check_real(value, who, name, *, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False,
               allow_none=False):
    """``float(value)`` when it is a finite (unless a bound is infinite) real scalar in the
    interval; else :class:`ArgumentError`."""
    if value is None and allow_none:
        return None
    if type(value) is float and (value > lo if lo_open else value >= lo) \
            and (value < hi if hi_open else value <= hi):
        return value                                   # the common case, quickly
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    expected = f"a real number in {lb}{lo:g}, {hi:g}{rb}"
    if isinstance(value, (bool, np.bool_)) or np.ndim(value) != 0:
        raise ArgumentError(who, name, value, expected + " (a scalar)")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ArgumentError(who, name, value, expected) from None
    ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok or math.isnan(v):
        raise ArgumentError(who, name, value, expected)
    return v


def check_tolerance(value, who, name="rtol", *, lo=1e-16, hi=1.0):
    """A relative tolerance: a real number in ``[lo, hi)`` (the adaptive integrators cannot
    meet less than ``lo``; ``nan`` would never stop)."""
    return check_real(value, who, name, lo=lo, hi=hi, hi_open=True)


def check_positive_int(value, who, name, *, lo=1, hi=None):
    """An integer ``lo <= value (<= hi)`` (``bool`` refused)."""
    expected = f"an integer >= {lo}" + ("" if hi is None else f" and <= {hi}")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ArgumentError(who, name, value, expected)
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        raise ArgumentError(who, name, value, expected)
    return v


def check_order(order, who="coulomb_joint"):
    """The joint's ``order`` (angular quadrature nodes): ``None`` (automatic) or an integer
    in ``[1, MAX_NODES]``."""
    if order is None:
        return None
    if isinstance(order, (bool, np.bool_)) or not isinstance(order, numbers.Integral) \
            or not 1 <= int(order) <= MAX_NODES:
        raise ArgumentError(who, "order", order,
                            f"None (automatic) or an integer number of angular quadrature "
                            f"nodes in [1, {MAX_NODES}]")
    return int(order)


def check_choice(value, who, name, choices):
    """``value`` when it is one of ``choices`` (strings)."""
    if not isinstance(value, str) or value not in choices:
        raise ArgumentError(who, name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


def check_random_state(random_state, who):
    """A numpy ``Generator``/``RandomState`` from ``None``, a non-negative integer seed, a
    ``SeedSequence`` or a generator; anything else is an :class:`ArgumentError`."""
    if isinstance(random_state, (np.random.Generator, np.random.RandomState)):
        return random_state
    if random_state is None or isinstance(random_state, np.random.SeedSequence):
        return np.random.default_rng(random_state)
    if isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool) \
            and int(random_state) >= 0:
        return np.random.default_rng(int(random_state))
    raise ArgumentError(who, "random_state", random_state,
                        "None, a non-negative integer seed, a numpy SeedSequence or a numpy "
                        "Generator/RandomState")


def check_bool(value, who, name):
    """``value`` when it is ``True`` or ``False`` (a numpy bool too); else
    :class:`ArgumentError` (a string such as ``"no"`` is truthy: refused, not guessed)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ArgumentError(who, name, value, "True or False")


def check_seed(seed, who, name="seed"):
    """A seed as :class:`numpy.random.SeedSequence` takes it: ``None``, an integer
    ``>= 0``, a ``SeedSequence`` or a numpy ``Generator`` (returned as given); else
    :class:`ArgumentError` (``-1`` and ``1.5`` reached numpy's own errors)."""
    if seed is None or isinstance(seed, (np.random.Generator, np.random.SeedSequence)):
        return seed
    if isinstance(seed, numbers.Integral) and not isinstance(seed, (bool, np.bool_)) \
            and int(seed) >= 0:
        return int(seed)
    raise ArgumentError(who, name, seed, "None, an integer >= 0, a numpy SeedSequence or a "
                                         "numpy Generator")


def check_mapping(value, who, name, *, allowed=None):
    """``dict(value)`` for ``None`` (empty) or a mapping with string keys, all in ``allowed``
    when given; else :class:`ArgumentError` naming the unknown keys."""
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ArgumentError(who, name, value, "None or a dict of keyword arguments")
    if allowed is not None:
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ArgumentError(who, name, value, "keyword arguments of " + ", ".join(sorted(allowed)),
                                message=f"{who}: {name} holds {', '.join(map(repr, unknown))}, "
                                        f"not among the accepted names ({', '.join(sorted(allowed))})")
    return dict(value)


#: a fixed force unit given to a window must lie within this factor of the window's mean
#: force (per component): the unit-relative parameters are powers of ``unit/mean`` (the
#: maxent marginal's ``lb_s`` is ``lb (unit/mean)^2``), which under- or overflow far outside it,
#: and the default priors, O(1) in those parameters, mean nothing there
UNIT_RANGE = 1e6


def check_unit(unit, who, means, name="unit"):
    """A window's fixed force unit: ``None`` (the mean of the forces in the window: returned
    as ``means``), or one real (for a joint window: one or two) finite ``> 0``, each within a
    factor :data:`UNIT_RANGE` of the window's mean force ``means`` (a float or, for the
    joint, ``(mean fn, mean ft)``). Returns the unit as a float or a tuple of floats;
    otherwise :class:`ArgumentError` naming the unit, the mean and what to do."""
    pair = isinstance(means, tuple)
    if unit is None:
        return means
    try:
        u = np.asarray(unit)
        ok_kind = u.dtype.kind in "biuf" and u.dtype.kind != "b"
    except Exception:          # noqa: BLE001 - anything numpy cannot hold is not a unit
        ok_kind = False
    if not ok_kind or u.ndim > 1 or u.size not in ((1, 2) if pair else (1,)):
        raise ArgumentError(who, name, unit, "None or " + ("one or two real numbers > 0 (fn, ft)"
                                                           if pair else "a real number > 0"))
    vals = np.broadcast_to(u.astype(float).ravel(), (2,) if pair else (1,))
    ref = np.asarray(means if pair else (means,), dtype=float)
    for v, m in zip(vals, ref):
        if not (math.isfinite(v) and v > 0):
            raise ArgumentError(who, name, unit, "None or a finite force unit > 0")
        if m > 0 and not (m / UNIT_RANGE <= v <= m * UNIT_RANGE):
            raise ArgumentError(who, name, unit, f"within a factor {UNIT_RANGE:g} of the mean force",
                                message=f"{who}: unit = {v:g} is {v / m:.3g} times the mean force "
                                        f"in the window ({m:g}); the unit-relative parameters "
                                        f"(powers of unit/mean) would under- or overflow and the "
                                        f"default priors, O(1) in them, would mean nothing. Pass "
                                        f"unit=None (the mean) or a unit within a factor "
                                        f"{UNIT_RANGE:g} of it")
    return (float(vals[0]), float(vals[1])) if pair else float(vals[0])


def unmasked_forces(who, *arrays):
    """Float arrays (raveled) of ``arrays`` with every position masked in any of them left
    out; returns ``(arrays, n_masked)``. Non-numeric input is an :class:`ArgumentError`."""
    mask = None
    out = []
    for k, a in enumerate(arrays):
        if isinstance(a, np.ma.MaskedArray):
            m = np.ma.getmaskarray(a).ravel()
            mask = m if mask is None else mask | m
            a = a.data
        try:
            v = np.asarray(a)
            if v.dtype.kind == "c":
                raise TypeError
            v = v.astype(float, copy=False).ravel()
        except (TypeError, ValueError):
            raise ArgumentError(who, "forces" if len(arrays) == 1 else ("fn", "ft")[k],
                                f"<array of dtype {np.asarray(a).dtype}>",
                                "an array of real numbers") from None
        out.append(v)
    if mask is None or not mask.any():
        return out, 0
    if any(v.shape != mask.shape for v in out):
        return out, 0          # shapes differ: the caller reports it
    keep = ~mask
    return [v[keep] for v in out], int(mask.sum())


def check_forces(x, who, unit=1.0):
    """Force magnitudes ``x`` (a 1-D float array) all finite and ``>= 0``: the one check of
    the data every marginal window makes (the families' :func:`check_window`,
    :func:`~maxforce.fit_marginal`, :func:`~maxforce.histfit.fit_histogram`). Two reductions
    over the data when nothing is wrong; ``x`` may be in units of ``unit`` (the messages and
    ``minimum`` quote force units). Raises :class:`~maxforce.errors.FitError`:
    ``reason="nonfinite"`` (``count``, the first 20 ``indices``) or ``"negative"`` (``count``,
    ``indices``, the smallest value ``minimum``). Returns ``sum(x)`` (the reduction made)."""
    if not x.size:
        return 0.0
    with np.errstate(invalid="ignore", over="ignore"):
        total = float(np.add.reduce(x))
    if not math.isfinite(total):
        idx = np.flatnonzero(~np.isfinite(x))
        if idx.size:                       # else a sum that overflowed: every value finite
            raise FitError(f"{who}: {idx.size} value(s) are NaN or infinite (first at "
                           f"index {idx[0]}); remove or repair them before fitting",
                           reason="nonfinite", indices=idx[:20], count=int(idx.size))
    low = float(x.min())
    if low < 0:
        low *= unit
        idx = np.flatnonzero(x < 0)
        raise FitError(f"{who}: {idx.size} force magnitude(s) are negative (smallest {low:g}, "
                       f"first at index {idx[0]}); magnitudes must be >= 0 (photoelastic "
                       "solvers produce some): drop them or set a threshold",
                       reason="negative", indices=idx[:20], count=int(idx.size), minimum=low)
    return total


#: forces whose largest magnitude lies in this range are fitted as given (their squares and
#: the fits' unit conversions are far from over- and underflow); others are rescaled
SAFE_RANGE = (1e-100, 1e100)


def pow2_unit(*arrays):
    """The unit a fit works in: 1 when the largest finite value in ``arrays`` is within
    :data:`SAFE_RANGE` (or there is none), else the power of two nearest above it. Dividing
    by a power of two is exact, so sums of squares neither overflow nor underflow for
    forces anywhere in the float range and a fit does not depend on the force unit.
    (Negative values are refused by the fits before any square is taken.)"""
    top = 0.0
    for a in arrays:
        if a.size:
            m = float(a.max())                            # one fast pass when all finite
            if not math.isfinite(m):
                with np.errstate(invalid="ignore"):
                    m = float(np.max(np.abs(a), initial=0.0, where=np.isfinite(a)))
            top = max(top, m)
    if not top > 0 or SAFE_RANGE[0] <= top <= SAFE_RANGE[1]:
        return 1.0
    return math.ldexp(1.0, math.frexp(top)[1])


def pow2_scales(theta):
    """One power of two per entry of ``theta``, the one nearest above ``|theta_i|`` (1 for
    0 or a non-finite entry): ``theta / pow2_scales(theta)`` is exact and of order 1, the
    coordinates in which a numerical Hessian or a simplex does not depend on the units of
    force-valued parameters."""
    theta = np.asarray(theta, dtype=float)
    out = np.ones(theta.shape)
    for i, v in np.ndenumerate(theta):
        if math.isfinite(v) and v != 0:
            out[i] = math.ldexp(1.0, math.frexp(abs(v))[1])
    return out


def apply_masked(fn, x, *args, **kwds):
    """``fn(x, ...)``; for a masked ``x`` a masked result with ``x``'s mask (the masked
    entries are evaluated as ``nan``, which every maxforce distribution maps to ``nan``)."""
    if not isinstance(x, np.ma.MaskedArray):
        return fn(x, *args, **kwds)
    mask = np.ma.getmaskarray(x)
    vals = fn(np.ma.filled(x.astype(float), np.nan), *args, **kwds)
    return np.ma.masked_array(vals, mask=np.broadcast_to(mask, np.shape(vals)))


class MaskAware:
    """Mixin of a distribution: a masked array passed to ``pdf``, ``logpdf``, ``cdf``,
    ``logcdf``, ``sf``, ``logsf``, ``ppf`` or ``isf`` gives a masked result with the same
    mask (:func:`apply_masked`)."""


def _mask_aware(name):
    def method(self, x, *args, **kwds):
        return apply_masked(getattr(super(MaskAware, self), name), x, *args, **kwds)
    method.__name__ = method.__qualname__ = name
    method.__doc__ = f"``{name}`` of the distribution; a masked argument keeps its mask."
    return method


for _name in ("pdf", "logpdf", "cdf", "logcdf", "sf", "logsf", "ppf", "isf"):
    setattr(MaskAware, _name, _mask_aware(_name))
del _name


# --------------------------------------------------------------------------- the sampler
#: the most bytes :func:`maxforce.bayes.sample`'s chains may hold (emcee keeps every step of
#: every walker: ``chains x steps x walkers x (k + 1)`` float64 numbers, ``steps`` the fixed
#: count or the cap ``max_steps``); past it the arguments are refused before any work
MAX_CHAIN_BYTES = 1 << 31
#: the most walkers per ensemble and independent ensembles (chains) :func:`sample` runs
MAX_WALKERS = 100_000
MAX_CHAINS = 1_000


def check_sample_args(k, *, walkers, steps, seed, progress, chains, max_steps, n_tau,
                      log_likelihood, predictive, draws, mle, who="sample"):
    """Every argument of :func:`maxforce.bayes.sample` that is not data (``k`` the family's
    number of parameters), before any work: an :class:`ArgumentError` naming the first bad
    one and its value. ``steps`` is ``"auto"`` or an integer ``>= 10``; ``max_steps`` an
    integer ``>= 10``; ``walkers`` ``None`` or an integer in ``[2 k, MAX_WALKERS]``;
    ``chains`` an integer in ``[1, MAX_CHAINS]``; the chains' storage at most
    :data:`MAX_CHAIN_BYTES`; ``n_tau`` a real in ``(0, 1e6]``; ``draws`` ``None`` or an
    integer ``>= 2``; ``seed`` as :func:`check_seed`; ``progress``, ``predictive`` booleans;
    ``log_likelihood`` ``"auto"`` or a boolean; ``mle`` ``None`` or ``k`` finite reals.
    Returns ``(walkers, steps)`` as the sampler uses them (walkers made even)."""
    if not (isinstance(steps, str) and steps == "auto"):
        if isinstance(steps, (bool, np.bool_)) or not isinstance(steps, numbers.Integral) \
                or int(steps) < 10:
            raise ArgumentError(who, "steps", steps, "'auto' or an integer >= 10")
        steps = int(steps)
    max_steps = check_positive_int(max_steps, who, "max_steps", lo=10)
    chains = check_positive_int(chains, who, "chains", lo=1, hi=MAX_CHAINS)
    nw = max(16, 4 * k) if walkers is None else check_positive_int(walkers, who, "walkers",
                                                                   lo=2 * k, hi=MAX_WALKERS)
    nw += nw % 2
    length = max_steps if steps == "auto" else steps
    size = chains * length * nw * (k + 1) * 8
    if size > MAX_CHAIN_BYTES:
        what = "max_steps" if steps == "auto" else "steps"
        raise ArgumentError(who, what, length, f"small enough that the chains fit in "
                            f"{MAX_CHAIN_BYTES / 2**30:g} GiB",
                            message=f"{who}: {what} = {length} with {nw} walkers, {chains} "
                                    f"chain(s) and {k} parameters would keep {size / 2**30:.3g} GiB "
                                    f"of chain (emcee stores every step); at most "
                                    f"{MAX_CHAIN_BYTES / 2**30:g} GiB: give fewer steps, walkers or "
                                    f"chains")
    check_real(n_tau, who, "n_tau", lo=0.0, lo_open=True, hi=1e6)
    if draws is not None:
        check_positive_int(draws, who, "draws", lo=2)
    check_seed(seed, who)
    check_bool(progress, who, "progress")
    check_bool(predictive, who, "predictive")
    if not (isinstance(log_likelihood, str) and log_likelihood == "auto"):
        if not isinstance(log_likelihood, (bool, np.bool_)):
            raise ArgumentError(who, "log_likelihood", log_likelihood, "'auto', True or False")
    if mle is not None:
        try:
            m = np.asarray(mle, dtype=float)
        except (TypeError, ValueError):
            m = None
        if m is None or m.shape != (k,) or not np.all(np.isfinite(m)):
            raise ArgumentError(who, "mle", mle, f"None or {k} finite real numbers")
    return nw, steps


def check_prior_shapes(prior, names, who="sample"):
    """``prior`` of :func:`maxforce.bayes.sample`: ``None`` or a dict whose values are
    frozen scipy distributions with scalar arguments (one law per parameter; an array of
    locations made a vector law, an ``IndexError`` later) or callables. Unknown names and
    other values are the sampler's :class:`~maxforce.families.PriorError`."""
    if prior is None or not isinstance(prior, dict):
        return
    for name, p in prior.items():
        if hasattr(p, "dist") and hasattr(p, "args"):
            shapes = [np.ndim(a) for a in getattr(p, "args", ())] + \
                     [np.ndim(v) for v in getattr(p, "kwds", {}).values()]
            if any(shapes):
                raise ArgumentError(who, f"prior[{name!r}]", p,
                                    "a frozen distribution with scalar arguments (one law of one "
                                    "parameter)",
                                    message=f"{who}: the prior of {name!r} has array arguments "
                                            f"(shapes {[np.shape(a) for a in p.args]}); give one "
                                            "scalar law per parameter")


def check_callable_priors(logps, names, starts, who="sample"):
    """Each prior log-density (callables included) evaluated at two copies of the start:
    it must give two real numbers (a callable that returns a scalar or another shape is an
    :class:`ArgumentError` naming the parameter, before the sampler broadcasts it wrongly)."""
    for g, name, v in zip(logps, names, starts):
        try:
            out = np.asarray(g(np.full(2, float(v))), dtype=float)
        except Exception as e:   # noqa: BLE001 - the user's callable: say which and what it raised
            raise ArgumentError(who, f"prior[{name!r}]", g, "a log-density of an array of values",
                                message=f"{who}: the prior of {name!r} failed on an array of two "
                                        f"values ({type(e).__name__}: {e})") from None
        if out.shape != (2,):
            raise ArgumentError(who, f"prior[{name!r}]", g, "one log-density per value",
                                message=f"{who}: the prior of {name!r} gave shape {out.shape} for "
                                        "an array of 2 values; it must return one log-density per "
                                        "value (vectorized)")


__all__ += ["check_sample_args", "check_prior_shapes", "check_callable_priors", "MAX_CHAIN_BYTES",
            "MAX_WALKERS", "MAX_CHAINS"]


# --------------------------------------------------------------- the window [threshold, upper)
def check_limits(threshold, upper, who):
    """The window's limits ``(t, u)``: ``threshold`` finite and ``>= 0`` (``None``: 0),
    ``upper > threshold`` (``None``: inf); else :class:`~maxforce.errors.FitError`."""
    t = 0.0 if threshold is None else _scalar(threshold, who, "threshold", "bad_threshold")
    u = math.inf if upper is None else _scalar(upper, who, "upper", "bad_upper")
    if not (math.isfinite(t) and t >= 0):
        raise FitError(f"{who}: threshold must be finite and >= 0; got {threshold!r}",
                       reason="bad_threshold", threshold=threshold)
    if not u > t:
        raise FitError(f"{who}: upper ({upper!r}) must exceed the threshold ({t!r})",
                       reason="bad_upper", upper=upper, threshold=t)
    return t, u


def _scalar(v, who, name, reason):
    """``float(v)`` of one real number (not a bool, string or array); else FitError."""
    if isinstance(v, (bool, np.bool_, str, bytes)) or np.ndim(v) != 0:
        raise FitError(f"{who}: {name} must be one real number; got {v!r}", reason=reason,
                       **{name: v})
    try:
        return float(v)
    except (TypeError, ValueError):
        raise FitError(f"{who}: {name} must be one real number; got {v!r}", reason=reason,
                       **{name: v}) from None


def check_count(n, t, u, who, minimum):
    """At least ``minimum`` observations in the window ``[t, u)``; else
    :class:`~maxforce.errors.FitError` (``reason="too_few"``)."""
    if n < minimum:
        raise FitError(f"{who}: {n} force(s) in the window [{t or 0:g}, {u:g}); "
                       f"need at least {minimum}", reason="too_few", n=int(n))


def check_window(x, threshold, upper, who, *, minimum=0):
    """The one validator of a window ``[threshold, upper)`` over forces ``x``: the limits
    (:func:`check_limits`), the forces (finite, ``>= 0``: :func:`check_forces`)
    and, with ``minimum``, the count inside (:func:`check_count`). Returns ``(t, u, x inside, n outside)``; raises
    :class:`~maxforce.errors.FitError` (``reason`` ``bad_threshold``, ``bad_upper``,
    ``nonfinite``, ``negative``, ``too_few``)."""
    t, u = check_limits(threshold, upper, who)
    check_forces(x, who)
    keep = (x >= t) & (x < u)
    xw = x[keep]
    check_count(xw.shape[0], t, u, who, minimum)
    return t, u, xw, int((~keep).sum())


__all__ += ["check_limits", "check_count", "check_window"]
