r"""The data sum of the Weibull log-likelihood for all of a sampler's walkers in one
compiled pass.

The Weibull law (:mod:`maxforce.families.weibull`) has no sufficient statistics of fixed
size: its log-likelihood holds ``sum_i (x_i/s)^k``, a sum over the data for every
parameter set ``(k, s)``. :func:`weibull_rows` returns, for every row, ``sum_i w_i ((k -
1) log v_i - v_i^k)`` with ``log v_i = log x_i - log s`` (numba, cached on disk): one loop
of one ``exp`` per force and row, from the logs of the forces taken once, with no ``(rows,
n)`` temporaries (scipy's ``weibull_min._logpdf`` takes ``xlogy`` and ``pow`` of every
force, ~10x the time). :class:`LogMoment` goes further for the sampler: ``sum_i x_i^k``
depends on ``k`` alone, so its log is interpolated once on an interval of shapes (Chebyshev,
checked to ``1e-13``) and a walker's data sum costs a series evaluation, not ``n`` exponentials.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["weibull_rows", "LogMoment", "LOG_MOMENT_TOL"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _weibull_rows(lx, w, k, ls, out):
    weighted = w.size > 0
    for r in range(k.size):
        kr, lsr = k[r], ls[r]
        s = 0.0
        for i in range(lx.size):
            lv = lx[i] - lsr
            t = (kr - 1.0) * lv - math.exp(kr * lv)
            s += (w[i] * t) if weighted else t
        out[r] = s
    return out


@_jit
def _clenshaw(t, c, out):
    """Chebyshev series ``sum_j c_j T_j(t)`` at each ``t`` (numpy's ``chebval``, whose
    Python loop over the coefficients cost 30 us a call, compiled)."""
    nc = c.size
    for r in range(t.size):
        x2 = 2.0 * t[r]
        b1 = 0.0
        b2 = 0.0
        for j in range(nc - 1, 0, -1):
            b1, b2 = c[j] + x2 * b1 - b2, b1
        out[r] = c[0] + t[r] * b1 - b2
    return out


def weibull_rows(lx, k, ls, w=None):
    """``S_r = sum_i w_i ((k_r - 1) (lx_i - ls_r) - exp(k_r (lx_i - ls_r)))`` for every row
    ``r`` of ``k, ls`` (shape ``(m,)``: the shape and the log of the scale): the data sum of
    the Weibull log-density ``log k - log s + (k - 1) log v - v^k`` (``v = x/s``) without its
    ``n (log k - log s)``. ``lx``: the logs of the forces (finite: ``x > 0``); ``w``: the
    weights (the binned moments' ``W`` at their nodes), else 1. O(m n), one ``exp`` per
    term."""
    lx = np.ascontiguousarray(lx, dtype=np.float64)
    k = np.ascontiguousarray(k, dtype=np.float64).ravel()
    ls = np.ascontiguousarray(ls, dtype=np.float64).ravel()
    w = np.ones(0) if w is None else np.ascontiguousarray(w, dtype=np.float64)
    return _weibull_rows(lx, w, k, ls, np.empty(k.size))


#: :class:`LogMoment`'s target: the interpolant's largest error in ``log S(k)`` at the check
#: points (each walker's ``sum v^k`` then carries a relative error below it, so ``log L``
#: one of ``n`` times it: ~1e-13 relative, the rounding of the exact sum's 2000 terms)
LOG_MOMENT_TOL = 1e-13
#: the interpolant's degrees tried in turn (the first whose check passes is kept)
LOG_MOMENT_DEGREES = (32, 64, 128)


class LogMoment:
    """``g(k) = log sum_i w_i exp(k lx_i)`` (``lx`` the logs of the forces, ``w`` weights or
    1): the log of the Weibull likelihood's one sum that is not a fixed-size statistic,
    ``sum_i x_i^k``, as a function of the shape ``k`` alone, interpolated on ``[lo, hi]`` by
    a Chebyshev series (:func:`numpy.polynomial.chebyshev.chebinterpolate`, ``g`` evaluated
    exactly at its nodes in log space) so that a walker's ``sum_i (x_i/s)^k = exp(g(k) - k
    log s)`` costs a series evaluation instead of ``n`` exponentials.

    ``g`` is analytic (a log-sum-exp of lines), so the series converges geometrically; the
    degree is the first of :data:`LOG_MOMENT_DEGREES` whose interpolant agrees with ``g`` to
    :data:`LOG_MOMENT_TOL` at the check points (the midpoints between its nodes and the
    ends), measured and kept as :attr:`error`. Where none does, :attr:`coef` is ``None`` and
    the caller sums exactly. The accuracy knob is ``tol``."""

    def __init__(self, lx, w, lo, hi, tol=LOG_MOMENT_TOL, degrees=LOG_MOMENT_DEGREES):
        from numpy.polynomial import chebyshev as cheb
        from scipy.special import logsumexp

        lx = np.ascontiguousarray(lx, dtype=np.float64)
        w = None if w is None else np.ascontiguousarray(w, dtype=np.float64)
        self.lo, self.hi = float(lo), float(hi)
        self.coef, self.degree, self.error = None, None, np.inf

        def g(k):
            k = np.atleast_1d(np.asarray(k, dtype=float))
            return logsumexp(k[:, None] * lx[None, :], axis=1, b=w)

        def k_of(t):
            return self.lo + (np.asarray(t) + 1.0) * (0.5 * (self.hi - self.lo))

        for deg in degrees:
            coef = cheb.chebinterpolate(lambda t: g(k_of(t)), deg)
            t = np.cos(np.pi * (np.arange(2 * deg + 2) + 0.5) / (2 * deg + 2))   # between nodes
            t = np.r_[-1.0, t, 1.0]
            coef = np.ascontiguousarray(coef, dtype=np.float64)
            err = float(np.max(np.abs(_clenshaw(t, coef, np.empty(t.size)) - g(k_of(t)))))
            if err <= tol:
                self.coef, self.degree, self.error = coef, deg, err
                break

    def __call__(self, k):
        """``g(k)`` at shapes ``k`` inside ``[lo, hi]`` (the caller sums the others)."""
        t = np.ascontiguousarray((2.0 * np.asarray(k, dtype=float).ravel() - (self.lo + self.hi))
                                 / (self.hi - self.lo))
        return _clenshaw(t, self.coef, np.empty(t.size))

    def inside(self, k):
        """Which of ``k`` the interpolant covers."""
        k = np.asarray(k, dtype=float)
        return (self.coef is not None) & (k >= self.lo) & (k <= self.hi)
