r"""Radjai–Roux's profile likelihood at a break on every force, its best break in one
compiled pass.

The bootstrap's refit of :meth:`RadjaiRouxFamily.mle
<maxforce.families.RadjaiRouxFamily.mle>` profiles the log-likelihood over ``alpha, beta``
in closed form (:meth:`~maxforce.families.RadjaiRouxFamily._profile`) at a break ``s`` on each
sorted force and keeps the best. Vectorized, that pass is a dozen temporaries of ``n`` doubles
(0.5 s per refit at 1e6 forces); :func:`best_break` is the same formula, term for term, in
one loop with no temporaries (numba, cached on disk), and returns the first maximum as
``numpy.nanargmax`` does.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["best_break"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _best_break(xs, cumlog, cumx, n):
    best = -math.inf
    jb = -1
    total = cumx[cumx.size - 1]
    m = 0
    for i in range(1, xs.size):
        s = xs[i]
        if s != xs[i - 1]:
            m = i                     # searchsorted(xs, s, "left"): the first force >= s
        ls = math.log(s)
        A = cumlog[m] - m * ls
        B = (n - m) - (total - cumx[m]) / s
        p = -A / n
        q = -B / n
        if not (p > 0.0 and q > 0.0):
            continue
        r = math.sqrt(p * q)
        a1 = 1.0 / (r + p)
        be = 1.0 / (q + r)
        ll = ((a1 - 1.0) * A + be * B
              + n * (math.log(a1) + math.log(be) - math.log(a1 + be) - ls))
        if math.isfinite(ll) and (jb < 0 or ll > best):
            best = ll
            jb = i - 1
    return jb, best


def best_break(xs, cumlog, cumx, n):
    """``(j, log L)``: the first index ``j`` of ``xs[1:]`` where the profile
    (:meth:`~maxforce.families.RadjaiRouxFamily._profile`) is largest among its finite
    values, and that value; ``(-1, -inf)`` where none is finite. ``xs`` sorted forces,
    ``cumlog``/``cumx`` the cumulative sums of their logs and values with a leading 0."""
    return _best_break(np.ascontiguousarray(xs, dtype=float),
                       np.ascontiguousarray(cumlog, dtype=float),
                       np.ascontiguousarray(cumx, dtype=float), float(n))
