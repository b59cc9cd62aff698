r"""Blair's normalizer ``log Z(b, c, d)`` compiled, for many parameter rows at a time.

:func:`maxforce.families.blair._blair_logz` is the reference (numpy, the module docstring's
closed forms): ``Z = (1 - b)/d + b K`` for ``b >= 0``, ``1/d - b J`` for ``b < 0``, with ``J
= sqrt(pi) erfcx(y) / (2 sqrt c)``, ``K = g(y) / (2 sqrt c)``, ``g(y) = 1/y - sqrt(pi)
erfcx(y)``, ``y = d / (2 sqrt c)``, and for ``y >= 7`` the asymptotic series in ``z2 = 1/(2
y^2)``. Here the same formulas, term for term, in one compiled loop over the rows
(:func:`blair_logz_rows`): on the three to seven rows of a bootstrap refit's evaluation or a
sampler's walkers numpy's ~60 small array operations cost ~0.6 ms, this a microsecond.

``erfcx(y)`` for ``0 <= y < 7`` (where the series does not take over) is ``exp(y^2)
erfc(y)`` with ``y^2`` split exactly into ``hi + lo`` (Dekker's product), so that the
exponential's argument carries no rounding: within a few ulps of ``scipy.special.erfcx``
(tests/test_blair_compiled.py checks both against mpmath).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ._blairsum import _logaddexp   # the one compiled log(e^p + e^q)

__all__ = ["blair_logz_rows", "blair_logsf_rows"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

_SQRT_PI = math.sqrt(math.pi)
_LOG2 = math.log(2.0)
_Y_SERIES = 7.0      # blair._Y_SERIES
_N_SERIES = 40       # blair._N_SERIES
_SPLIT = 134217729.0  # 2^27 + 1 (Dekker's split of a double)


@_jit
def _erfcx(y):
    """``exp(y^2) erfc(y)`` for ``0 <= y < 7``, ``y^2 = hi + lo`` exactly."""
    t = _SPLIT * y
    yh = t - (t - y)
    yl = y - yh
    hi = y * y
    lo = ((yh * yh - hi) + 2.0 * yh * yl) + yl * yl
    return math.exp(hi) * math.erfc(y) * (1.0 + lo)


@_jit
def _series_s(z2):
    """blair._series_s at one ``z2``."""
    term = 1.0
    acc = 1.0
    if z2 == 0.0:
        return acc
    for k in range(2, _N_SERIES + 1):
        term = -term * (2 * k - 1) * z2
        acc = acc + term
        if not abs(term) > 1e-17 * abs(acc):
            break
    return acc


@_jit
def _logz(b, c, d):
    ld = math.log(d)
    lg = math.log(c) - 2.0 * ld
    y = 0.5 * math.exp(-0.5 * lg)
    big = y >= _Y_SERIES
    if big:
        z2 = 2.0 * math.exp(lg)
        lk = _LOG2 + lg + math.log(_series_s(z2))
        jt = 1.0 - z2 * _series_s(z2)                       # A(y)
    else:
        ex = _erfcx(y)
        lk = math.log(1.0 / y - _SQRT_PI * ex) - _LOG2 - 0.5 * lg
        jt = _SQRT_PI * ex * y
    if b >= 0.0:
        lo = math.log1p(-min(b, 1.0)) if b < 1.0 else -math.inf
        lb = math.log(b) if b > 0.0 else -math.inf
        out = _logaddexp(lo, lb + lk)
    else:
        out = math.log1p(-b * jt)
    return out - ld


@_jit
def _logz_rows(b, c, d, out):
    for r in range(b.size):
        out[r] = _logz(b[r], c[r], d[r])
    return out


def blair_logz_rows(b, c, d):
    """``log Z`` of Blair's form in ``x`` at every row of ``b, c, d`` (1-d, one length;
    inside the domain ``b <= 1``, ``c, d > 0``): :func:`~maxforce.families.blair._blair_logz`
    compiled (the module docstring)."""
    b = np.ascontiguousarray(b, dtype=np.float64).ravel()
    c = np.ascontiguousarray(c, dtype=np.float64).ravel()
    d = np.ascontiguousarray(d, dtype=np.float64).ravel()
    return _logz_rows(b, c, d, np.empty(b.size))


@_jit
def _erfcx_any(y):
    """``erfcx(y)``, ``y >= 0``: :func:`_erfcx` below ``_Y_SERIES``, else ``A(y) / (sqrt(pi)
    y)`` with ``A = 1 - z2 S(z2)``, ``z2 = 1/(2 y^2)`` (blair._series_a)."""
    if y < _Y_SERIES:
        return _erfcx(y)
    z2 = 0.5 / (y * y)
    return (1.0 - z2 * _series_s(z2)) / (_SQRT_PI * y)


@_jit
def _g(y):
    """blair._g: ``1/y - sqrt(pi) erfcx(y)``, its series from ``_Y_SERIES`` on."""
    if y < _Y_SERIES:
        return 1.0 / y - _SQRT_PI * _erfcx(y)
    return _series_s(0.5 / (y * y)) * 0.5 / (y * y * y)


@_jit
def _logsf(x, b, c, d):
    """``blair_gen._logsf`` at one point and one parameter set, term for term."""
    ld = math.log(d)
    lg = math.log(c) - 2.0 * ld
    y = 0.5 * math.exp(-0.5 * lg)
    big = y >= _Y_SERIES
    t = d * x
    gt = c * x / d
    u = c * x * x
    q = 1.0 + 2.0 * gt
    if big:
        z21 = 2.0 * math.exp(lg) / (q * q)
        phi = -math.expm1(-u) / u if u > 1e-300 else 1.0
        ss = _series_s(z21)
        aa = 1.0 - z21 * ss
        lq = lg + math.log(2.0 * t / q + 2.0 * ss / q ** 3 + aa * (t * phi) * t / q)
        jt1 = aa / q
    else:
        sq = math.sqrt(math.exp(lg))
        y1 = y + sq * t
        j1 = _SQRT_PI * _erfcx_any(y1) / (2.0 * sq)
        qd = 2.0 * gt / q + _g(y1) / (2.0 * sq) - j1 * math.expm1(-u)
        lq = math.log(qd) if qd > 0.0 else (-math.inf if qd == 0.0 else math.nan)
        jt1 = j1
    if b >= 0.0:
        lo = math.log1p(-min(b, 1.0)) if b < 1.0 else -math.inf
        lb = math.log(b) if b > 0.0 else -math.inf
        inner = _logaddexp(lo, lb + lq)
    else:
        inner = math.log1p(-b * math.exp(-u) * jt1)
    return min(-t + inner - (_logz(b, c, d) + ld), 0.0)


@_jit
def _logsf_rows(x, b, c, d, out):
    for r in range(b.size):
        out[r] = _logsf(x, b[r], c[r], d[r])
    return out


def blair_logsf_rows(x, b, c, d):
    """``log S(x)`` of Blair's form in ``x`` (one point) at every row of ``b, c, d`` (inside
    the domain): ``blair_gen._logsf`` compiled term for term (``erfcx`` and ``g`` as
    :func:`_erfcx` and the asymptotic series from ``y = 7`` on), for the window's mass in
    the sampler's log-density (numpy's broadcasting of the dip's tail cost ~0.4 ms a call
    on a sampler's 16 walkers)."""
    b = np.ascontiguousarray(b, dtype=np.float64).ravel()
    c = np.ascontiguousarray(c, dtype=np.float64).ravel()
    d = np.ascontiguousarray(d, dtype=np.float64).ravel()
    return _logsf_rows(float(x), b, c, d, np.empty(b.size))
