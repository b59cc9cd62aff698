r"""The data sum of Blair's log-likelihood and its gradient in one compiled pass.

Blair's form (the paper's Eq. 4, :mod:`maxforce.families.blair`) has no sufficient
statistics: its log-likelihood holds ``S(b, c) = sum_i log h(x_i)``, ``h(x) = 1 - b
exp(-c x^2)``, a sum over the data for every parameter set. :func:`blair_sum` returns ``S``
and ``(dS/db, dS/dc)`` in one loop (numba, cached on disk), with the numerics of
:func:`maxforce.families.blair._log_h`: ``h = (1 - b) - b expm1(-u)``, ``u = c x^2`` (a sum
of terms of one sign for ``0 <= b <= 1``), its log directly wherever ``h`` is a normal
number, else in log space (``log(1 - e^{-u}) = log c + 2 log x`` where ``u`` underflows). The
gradient is ``dS/db = -sum e^{-u}/h`` and ``dS/dc = b sum x^2 e^{-u}/h``, the ratios taken
as ``exp(-u - log h)`` so that they do not overflow where ``h`` underflows.

This is what the bootstrap's refits of :meth:`BlairFamily.mle
<maxforce.families.BlairFamily.mle>` call: one pass with no temporaries, O(n) at a few
nanoseconds per force, against numpy's dozen array passes of the reported likelihood.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["blair_sum", "blair_rows"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _logaddexp(p, q):
    m = max(p, q)
    if m == -math.inf:
        return -math.inf
    return m + math.log1p(math.exp(-abs(p - q)))


@_jit
def _blair_sum(x, b, c):
    return _blair_wsum(x, np.ones(0), b, c)


@_jit
def _log_h1(xi, b, c):
    """``(log h(x_i), u)``, ``h = 1 - b exp(-u)``, ``u = c x_i^2``: :func:`_log_h`'s numerics
    for one force."""
    u = c * xi * xi
    h = (1.0 - b) - b * math.expm1(-u)
    lh = math.log(h) if h > 0.0 else -math.inf
    if not lh > -700.0:                     # h not a normal number: _log_h's log form
        if u > 1e-300:
            lu = math.log(-math.expm1(-u))
        else:
            lu = math.log(c) + 2.0 * math.log(xi)
        if b >= 0.0:
            lo = math.log1p(-min(b, 1.0)) if b < 1.0 else -math.inf
            lh = _logaddexp(lo, math.log(b) + lu if b > 0.0 else -math.inf)
        else:
            lh = math.log1p(-b * math.exp(-u))
    return lh, u


@_jit
def _blair_wsum(x, w, b, c):
    s = 0.0
    gb = 0.0
    gc = 0.0
    weighted = w.size > 0
    for i in range(x.size):
        xi = x[i]
        wi = w[i] if weighted else 1.0
        lh, u = _log_h1(xi, b, c)
        s += wi * lh
        r = wi * math.exp(-u - lh)              # e^{-u} / h
        gb -= r
        gc += b * xi * xi * r
    return s, gb, gc


@_jit
def _blair_rows(x, w, b, c, out):
    weighted = w.size > 0
    for r in range(b.size):
        s = 0.0
        br, cr = b[r], c[r]
        for i in range(x.size):
            lh, _ = _log_h1(x[i], br, cr)
            s += (w[i] * lh) if weighted else lh
        out[r] = s
    return out


def blair_rows(x, b, c, w=None):
    """``S_r = sum_i w_i log(1 - b_r exp(-c_r x_i^2))`` for every row ``r`` of the parameter
    arrays ``b, c`` (shape ``(m,)``, each row inside the domain: ``b <= 1``, ``c > 0``): the
    value of :func:`blair_sum` for all of a sampler's walkers in one compiled call (no
    ``(m, n)`` temporaries; O(m n), a few nanoseconds per term). ``w`` as there."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64).ravel()
    c = np.ascontiguousarray(c, dtype=np.float64).ravel()
    w = np.ones(0) if w is None else np.ascontiguousarray(w, dtype=np.float64)
    return _blair_rows(x, w, b, c, np.empty(b.size))


def blair_sum(x, b, c, w=None):
    """``(S, dS/db, dS/dc)``, ``S = sum_i w_i log(1 - b exp(-c x_i^2))`` over a contiguous
    float64 array ``x`` (forces in the form's unit), at one ``(b, c)`` (``b <= 1``,
    ``c > 0``); ``S = -inf`` where some ``h(x_i) = 0`` (``b = 1`` at ``x = 0``). ``w``: the
    weights (the binned moments' ``W`` at their nodes, :class:`~._sums.BinnedSums`), else 1."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if w is None:
        return _blair_sum(x, float(b), float(c))
    return _blair_wsum(x, np.ascontiguousarray(w, dtype=np.float64), float(b), float(c))
