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

__all__ = ["blair_sum", "blair_rows", "SumTable", "SUM_TABLE_TOL"]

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


# --------------------------------------------------------------------------- the sampler's table
#: :class:`SumTable`'s target: the interpolant's largest error in ``S`` at its check points,
#: per unit of the data's weight (``sum w``): ``log L`` then carries ~1e-13 of relative error
#: per observation, the rounding of the exact sum's terms
SUM_TABLE_TOL = 1e-13
#: the degrees (in each variable) tried in turn; a table is built once at the largest degree
#: that is needed and truncated where its coefficients are below the target
SUM_TABLE_DEGREES = (64, 96)


@_jit
def _f_rows(x2, x02, w, sig, c, out):
    """``F_r = sum_i w_i log(e^{sig_r} + q_i(c_r))``, ``q_i = e^{c x0^2} expm1(c (x_i^2 -
    x0^2)) >= 0`` (``x02 = x0^2``, the smallest squared force): :class:`SumTable`'s function
    at its nodes and check points, with ``x2`` the squared forces."""
    weighted = w.size > 0
    for r in range(sig.size):
        es = math.exp(sig[r])
        cr = c[r]
        e0 = math.exp(cr * x02)
        s = 0.0
        for i in range(x2.size):
            t = math.log(es + e0 * math.expm1(cr * (x2[i] - x02)))
            s += (w[i] * t) if weighted else t
        out[r] = s
    return out


@_jit
def _clenshaw2(t1, t2, coef_t, out):
    """The tensor Chebyshev series ``sum_ij coef_ij T_i(t1) T_j(t2)`` at each ``(t1_r,
    t2_r)``, ``coef_t`` the transposed coefficients (``coef_t[j, i] = coef_ij``): Clenshaw's
    recurrence in ``t2`` for all rows ``i`` at once (independent, so the loop over ``i``
    vectorizes), then in ``t1``."""
    n2, n1 = coef_t.shape
    b1 = np.empty(n1)
    b2 = np.empty(n1)
    for r in range(t1.size):
        y2 = 2.0 * t2[r]
        b1[:] = 0.0
        b2[:] = 0.0
        for j in range(n2 - 1, 0, -1):
            cj = coef_t[j]
            for i in range(n1):
                v = cj[i] + y2 * b1[i] - b2[i]
                b2[i] = b1[i]
                b1[i] = v
        c0 = coef_t[0]
        y1 = 2.0 * t1[r]
        a1 = 0.0
        a2 = 0.0
        for i in range(n1 - 1, 0, -1):
            a1, a2 = (c0[i] + t2[r] * b1[i] - b2[i]) + y1 * a1 - a2, a1
        out[r] = (c0[0] + t2[r] * b1[0] - b2[0]) + t1[r] * a1 - a2
    return out


class SumTable:
    r"""Blair's data sum ``S(b, c) = sum_i w_i log(1 - b e^{-c x_i^2})`` for the sampler's
    walkers as a tensor Chebyshev series on a box of ``(b, c)``, so that a walker costs a
    series evaluation instead of ``n`` exponentials and logs.

    With ``eps = 1 - b`` and ``d_i = expm1(c x_i^2)``, ``h_i = e^{-c x_i^2} (eps + d_i)``, so
    ``S = -c sum w x^2 + F``, ``F = sum_i w_i log(e^sig + q_i(c))`` in the variables ``sig =
    log(eps + d_0(c))`` (``d_0`` of the smallest force ``x_0``) and ``log c``, where ``q_i =
    d_i - d_0 >= 0``. In ``b`` itself the sum is singular just beyond the box (at ``b =
    e^{c x_0^2}``, ``1.0025`` for the forces above 0.1 at ``c = 0.25``): a series in ``b``
    converges slowly there. In ``sig`` the term of ``x_0`` is ``sig`` itself and every other
    is analytic in a strip of half-width ``pi``, so the series converges geometrically on
    the whole box, face ``b = 1`` included.

    The box is ``eps`` in ``[eps_lo, eps_hi]``, ``c`` in ``[c_lo, c_hi]`` (mapped to a
    rectangle of ``(sig, log c)``, where ``F`` is defined throughout). ``F`` is evaluated
    exactly at the first-kind Chebyshev nodes of the first degree of
    :data:`SUM_TABLE_DEGREES` (compiled, :func:`_f_rows`), its coefficients by scipy's DCT,
    truncated in each variable where the dropped coefficients sum below a quarter of the
    target, and the result checked against ``F`` at the midpoints between the nodes and the
    box's edges: kept where its largest error is at most ``tol * sum w`` (:attr:`error`), else
    the next degree is tried; where none passes :attr:`coef` is ``None`` and the caller sums
    exactly. ``tol`` is the accuracy knob (:data:`SUM_TABLE_TOL`)."""

    def __init__(self, x, w, eps_lo, eps_hi, c_lo, c_hi, tol=SUM_TABLE_TOL,
                 degrees=SUM_TABLE_DEGREES):
        from scipy import fft

        x = np.ascontiguousarray(x, dtype=np.float64)
        self._x2 = np.ascontiguousarray(x * x)
        self._w = np.ones(0) if w is None else np.ascontiguousarray(w, dtype=np.float64)
        self.sx2 = float(self._x2.sum() if w is None else self._w @ self._x2)
        self._x02 = float(self._x2.min())
        wsum = float(x.size if w is None else self._w.sum())
        self.coef, self.degree, self.error = None, None, math.inf
        self.eps_lo, self.eps_hi, self.c_lo, self.c_hi = (float(v) for v in (eps_lo, eps_hi, c_lo, c_hi))
        s_lo = self.eps_lo + math.expm1(self.c_lo * self._x02)
        if not (0.0 < s_lo and self.eps_lo < self.eps_hi and 0.0 < self.c_lo < self.c_hi):
            return
        self._r1 = (math.log(s_lo), math.log(self.eps_hi + math.expm1(self.c_hi * self._x02)))
        self._r2 = (math.log(self.c_lo), math.log(self.c_hi))
        for deg in degrees:
            t = np.cos(np.pi * (np.arange(deg) + 0.5) / deg)
            g = self._f(*np.meshgrid(t, t, indexing="ij"))
            coef = fft.dctn(g, type=2) / (deg * deg)
            coef[0, :] *= 0.5
            coef[:, 0] *= 0.5
            a = np.abs(coef)
            n1 = _kept(a.sum(axis=1), 0.25 * tol * wsum)
            n2 = _kept(a.sum(axis=0), 0.25 * tol * wsum)
            coef = np.ascontiguousarray(coef[:n1, :n2].T)
            m = np.r_[1.0, 0.5 * (t[1:] + t[:-1]), -1.0]      # between the nodes, and the ends
            m1, m2 = (v.ravel() for v in np.meshgrid(m, m, indexing="ij"))
            err = float(np.max(np.abs(_clenshaw2(m1, m2, coef, np.empty(m1.size))
                                      - self._f(m1, m2).ravel())))
            if err <= tol * wsum:
                self.coef, self.degree, self.error = coef, (n1 - 1, n2 - 1), err    # coef: transposed
                break

    def _f(self, t1, t2):
        """``F`` at the rectangle's reduced coordinates ``t1, t2`` in ``[-1, 1]``."""
        (a1, b1), (a2, b2) = self._r1, self._r2
        shape = np.shape(t1)
        sig = np.ascontiguousarray(a1 + (np.ravel(t1) + 1.0) * (0.5 * (b1 - a1)))
        c = np.exp(a2 + (np.ravel(t2) + 1.0) * (0.5 * (b2 - a2)))
        return _f_rows(self._x2, self._x02, self._w, sig, np.ascontiguousarray(c), np.empty(sig.size)).reshape(shape)

    def inside(self, b, c):
        """Which walkers ``(b, c)`` the table covers (the caller sums the others exactly)."""
        b = np.asarray(b, dtype=float)
        c = np.asarray(c, dtype=float)
        if self.coef is None:
            return np.zeros(b.shape, dtype=bool)
        eps = 1.0 - b
        return (eps >= self.eps_lo) & (eps <= self.eps_hi) & (c >= self.c_lo) & (c <= self.c_hi)

    def __call__(self, b, c):
        """``S(b, c)`` at walkers inside the box (:meth:`inside`)."""
        (a1, b1), (a2, b2) = self._r1, self._r2
        b = np.asarray(b, dtype=float).ravel()
        c = np.asarray(c, dtype=float).ravel()
        with np.errstate(all="ignore"):
            sig = np.log((1.0 - b) + np.expm1(c * self._x02))
            t1 = np.ascontiguousarray((2.0 * sig - (a1 + b1)) / (b1 - a1))
            t2 = np.ascontiguousarray((2.0 * np.log(c) - (a2 + b2)) / (b2 - a2))
        return _clenshaw2(t1, t2, self.coef, np.empty(b.size)) - c * self.sx2


def _kept(tail_of, bound):
    """How many leading coefficients to keep: the fewest whose dropped ones (``tail_of``: the
    sums of ``|coef|`` per index) add up to at most ``bound`` (at least 2)."""
    tail = np.cumsum(tail_of[::-1])[::-1]          # tail[j] = sum of indices >= j
    ok = np.nonzero(tail <= bound)[0]
    return int(max(2, ok[0])) if ok.size else int(tail_of.size)
