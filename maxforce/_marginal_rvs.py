"""Exact draws of the maxent marginal ``exp(-a x - b x^2)`` on ``[0, inf)`` (private).

Two rejection samplers, chosen by the standardized truncation point
``alpha = a / sqrt(2 b)``:

* ``alpha < 0`` (the mode inside the support): normal proposals ``N(-a/(2b), 1/(2b))``,
  accepted when ``>= 0`` (acceptance ``Q(alpha) >= 1/2``);
* ``alpha >= 0`` or ``b = 0``: exponential proposals ``x = c E`` with
  ``c = 2/(a + sqrt(a^2 + 8b))``, accepted with probability ``exp(-b c^2 (E - 1)^2)``
  (Robert 1995; exact at ``b = 0``).

With a numpy ``Generator`` and one parameter set, the normal sampler is one compiled loop
(numba drives the generator's own bit stream, under the generator's lock as numpy's
methods are, so one generator shared by threads stays consistent): a draw costs 1/Q(alpha) normal deviates
and nothing else, where the numpy formulation spent as much again on masking, index
compaction and the affine map (measured in benchmarks/bench_marginal.py). Other cases run
vectorized numpy code, rejected entries redrawn in place.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["sample", "sample_vec"]

_SQRT2 = math.sqrt(2.0)
_SQRT8 = math.sqrt(8.0)


def _sqrt2b(b):
    """``sqrt(2 b)``; past ``b = 8e307``, where ``2 b`` overflows, ``sqrt(2) sqrt(b)``."""
    return math.sqrt(2.0 * b) if b < 8e307 else _SQRT2 * math.sqrt(b)


@numba.njit(cache=True, nogil=True)
def _normal_positive(n, rng, mu, sd):
    out = np.empty(n)
    for i in range(n):
        z = rng.normal(mu, sd)
        while z < 0.0:
            z = rng.normal(mu, sd)
        out[i] = z
    return out


def sample(a, b, n, rng):
    """``n`` exact draws of the normalized variable for scalar ``(a, b)``; ``rng`` a numpy
    ``Generator`` or ``RandomState``."""
    if b > 0 and a < 0:
        r2b = _sqrt2b(b)
        sd = 1.0 / r2b
        mu = -0.5 * (a / b)
        if isinstance(rng, np.random.Generator):
            with rng.bit_generator.lock:          # numpy's own methods take the same lock
                return _normal_positive(int(n), rng, mu, sd)
        alpha = a / r2b
        z = rng.standard_normal(n)
        idx = np.flatnonzero(z < alpha)
        while idx.size:
            r = rng.standard_normal(idx.size)
            z[idx] = r
            idx = idx[r < alpha]
        z -= alpha
        z *= sd
        return z
    q = a * a + 8.0 * b
    # a^2 + 8b overflows past a = 1.3e154: there hypot (elsewhere the plain form, to the bit)
    c = 2.0 / (a + (math.sqrt(q) if q < math.inf else math.hypot(a, _SQRT8 * math.sqrt(b))))
    if b == 0.0:
        return rng.standard_exponential(n) * c
    k2 = b * c * c
    out = np.empty(n)
    filled = 0
    while filled < n:
        k = int((n - filled) * 1.35) + 16
        e = rng.standard_exponential(k)
        u = rng.random(k) if hasattr(rng, "random") else rng.random_sample(k)
        d = e - 1.0
        keep = e[np.log(u) <= -k2 * d * d][: n - filled]
        out[filled:filled + keep.size] = keep * c
        filled += keep.size
    return out


def sample_vec(a, b, rng):
    """One exact draw per ``(a[i], b[i])``: the two samplers of :func:`sample`,
    vectorized over parameters, rejected entries redrawn in place."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    out = np.empty(a.shape)
    uniform = rng.random if hasattr(rng, "random") else rng.random_sample
    with np.errstate(divide="ignore", invalid="ignore"):
        r2b = np.sqrt(2.0 * b)
        big = np.isposinf(r2b) & np.isfinite(b)
        r2b = np.where(big, _SQRT2 * np.sqrt(b), r2b)     # 2 b overflows past 9e307
        alpha = np.where(b > 0, a / r2b, np.inf)
    g = np.flatnonzero(alpha < 0)
    if g.size:
        al, sig = alpha[g], 1.0 / r2b[g]
        z = rng.standard_normal(g.size)
        bad = np.flatnonzero(z < al)
        while bad.size:
            z[bad] = rng.standard_normal(bad.size)
            bad = bad[z[bad] < al[bad]]
        out[g] = (z - al) * sig
    e_ = np.flatnonzero(alpha >= 0)
    if e_.size:
        ae, be = a[e_], b[e_]
        with np.errstate(over="ignore"):
            q = np.sqrt(ae * ae + 8.0 * be)
        q = np.where(np.isposinf(q), np.hypot(ae, _SQRT8 * np.sqrt(be)), q)
        c = 2.0 / (ae + q)
        k2 = be * c * c
        e = rng.standard_exponential(e_.size)
        bad = np.flatnonzero(np.log(uniform(e_.size)) > -k2 * (e - 1.0) ** 2)
        while bad.size:
            e[bad] = rng.standard_exponential(bad.size)
            u = uniform(bad.size)
            bad = bad[np.log(u) > -k2[bad] * (e[bad] - 1.0) ** 2]
        out[e_] = e * c
    return out
