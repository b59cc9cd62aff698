"""Log-space special functions of the normal law (private): the log Mills ratio and
``log(1 - e^x)``, one definition each.

``log_mills_scalar`` is compiled (numba, cached on disk) so that the radial kernel
(:mod:`maxforce._radial`) calls it inside its loops; :func:`log_mills` is the same function
over arrays. Accuracy against mpmath: tests/test_joint_kernels.py and
tests/test_marginal_accuracy.py.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["SQRT1_2", "LOG_SQRT_HALF_PI", "LOG_SQRT_2PI", "LOG_HALF_SQRT_PI", "log_mills_scalar", "log_mills",
           "log1mexp"]

SQRT1_2 = math.sqrt(0.5)
#: ``log sqrt(pi/2)``: ``R(t) = sqrt(pi/2) erfcx(t/sqrt 2)``
LOG_SQRT_HALF_PI = 0.5 * math.log(math.pi / 2.0)
#: ``log sqrt(2 pi)``, the normal density's normalizer
LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
#: ``log(sqrt(pi)/2)``: ``int_z^inf e^{-s^2} ds = (sqrt(pi)/2) erfcx(z) e^{-z^2}``
LOG_HALF_SQRT_PI = math.log(math.sqrt(math.pi) / 2.0)
_INV_SQRT_PI = 1.0 / math.sqrt(math.pi)

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _erfcx_cf(z):
    """``erfcx(z)`` for ``z >= 1.77`` by the Laplace continued fraction
    ``erfcx(z) = 1/(sqrt(pi) (z + (1/2)/(z + (2/2)/(z + (3/2)/(z + ...)))))``, evaluated
    backward (positive terms only); the depths give <= 1 ulp (measured against mpmath)."""
    if z < 2.5:
        depth = 80
    elif z < 4.0:
        depth = 40
    elif z < 8.0:
        depth = 20
    else:
        depth = 10
    r = 0.0
    for k in range(depth, 0, -1):
        r = 0.5 * k / (z + r)
    return _INV_SQRT_PI / (z + r)


@_jit
def log_mills_scalar(t):
    """``log R(t)``, the log Mills ratio ``R(t) = Q(t)/phi(t) = sqrt(pi/2) erfcx(t/sqrt 2)``
    of the standard normal, for any real ``t`` (``nan`` for ``nan``).

    Three forms, each free of overflow and cancellation on its range: for ``t < -1``
    ``log Phi(-t) + t^2/2 + log sqrt(2 pi)`` (with ``Phi(-t) = 1 - erfc(-t/sqrt 2)/2``);
    for ``-1 <= t < 2.5`` ``exp(z^2) erfc(z)``, ``z = t/sqrt 2 < 1.77`` (exact to a few ulp
    with the C library's ``erfc``); above, the continued fraction of ``erfcx``.
    """
    z = t * SQRT1_2
    if t < -1.0:
        return math.log1p(-0.5 * math.erfc(-z)) + 0.5 * t * t + LOG_SQRT_2PI
    if t < 2.5:
        return LOG_SQRT_HALF_PI + math.log(math.exp(z * z) * math.erfc(z))
    if t >= 2.5:
        return LOG_SQRT_HALF_PI + math.log(_erfcx_cf(z))
    return t                                         # nan


@_jit
def _log_mills_many(t):
    out = np.empty(t.size)
    for i in range(t.size):
        out[i] = log_mills_scalar(t[i])
    return out


def log_mills(t):
    """:func:`log_mills_scalar` over an array (any shape; a 0-d input gives a scalar)."""
    t = np.asarray(t, dtype=float)
    out = _log_mills_many(np.ascontiguousarray(t).ravel()).reshape(t.shape)
    return out[()] if out.ndim == 0 else out


def log1mexp(x):
    """``log(1 - exp(x))`` for ``x <= 0``, accurate over the whole range (Maechler 2012)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        if x.size < 64:
            out = np.where(x > -math.log(2.0), np.log(-np.expm1(x)), np.log1p(-np.exp(x)))
        else:     # each branch only where it is taken (half the transcendental passes)
            near = x > -math.log(2.0)
            far = ~near
            out = np.empty(x.shape)
            out[near] = np.log(-np.expm1(x[near]))
            out[far] = np.log1p(-np.exp(x[far]))
    return out[()] if out.ndim == 0 else out


# -- exact products (double-double), for the mode of a Gaussian far from 0 ----------
_SPLIT = 134217729.0        # 2**27 + 1, Veltkamp's splitting constant


def _split(m):
    c = _SPLIT * m
    hi = c - (c - m)
    return hi, m - hi


def two_prod(a, b):
    """``(p, e)`` with ``p = fl(a b)`` and ``p + e = a b`` exactly (Dekker's product, on
    the mantissas so that the splitting never overflows), for finite arrays whose product
    is finite and not subnormal; ``e`` is 0 where ``p`` is not finite."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        ma, ea = np.frexp(a)
        mb, eb = np.frexp(b)
        p = ma * mb
        ah, al = _split(ma)
        bh, bl = _split(mb)
        e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
        k = ea + eb
        P = np.ldexp(p, k)
        E = np.where(np.isfinite(P), np.ldexp(e, k), 0.0)
    return P, E


def quotient_dd(h, b):
    """``(q, r)`` with ``q = fl(h / b)`` and ``q + r = h / b`` to about 2**-104 relative
    (``r`` is 0 where ``q`` is 0 or not finite): the remainder ``h - q b`` is exact by
    :func:`two_prod` and Sterbenz's lemma."""
    h = np.asarray(h, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        q = h / b
        p, e = two_prod(np.where(np.isfinite(q), q, 0.0), b)
        r = ((h - p) - e) / b
        r = np.where(np.isfinite(q) & (q != 0) & np.isfinite(r), r, 0.0)
    return q, r


__all__ += ["two_prod", "quotient_dd"]
