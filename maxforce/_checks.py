"""Argument checks of the distributions and fits (private): each raises
:class:`~maxforce.errors.ArgumentError` naming the caller, the argument, the value and
what it must be, before any work is done; and the handling of masked arrays and of the
force unit (exact power-of-two rescaling) shared by the fits.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ArgumentError

__all__ = ["check_tolerance", "check_positive_int", "check_choice", "check_real",
           "check_random_state", "check_order", "MAX_NODES", "MaskAware", "apply_masked", "unmasked_forces",
           "pow2_unit"]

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
