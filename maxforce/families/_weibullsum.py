r"""The data sum of the Weibull log-likelihood for all of a sampler's walkers in one
compiled pass.

The Weibull law (:mod:`maxforce.families.weibull`) has no sufficient statistics of fixed
size: its log-likelihood holds ``sum_i (x_i/s)^k``, a sum over the data for every
parameter set ``(k, s)``. :func:`weibull_rows` returns, for every row, ``sum_i w_i ((k -
1) log v_i - v_i^k)`` with ``log v_i = log x_i - log s`` (numba, cached on disk): one loop
of one ``exp`` per force and row, from the logs of the forces taken once, with no ``(rows,
n)`` temporaries (scipy's ``weibull_min._logpdf`` takes ``xlogy`` and ``pow`` of every
force, ~10x the time).
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["weibull_rows"]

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
