r"""The radial kernel (private): the one-sided integrals

    I_k(A, B) = integral_0^inf x**k exp(-A x - B x**2) dx,   B >= 0 (A > 0 where B = 0),

returned as ``log I_0`` and the normalized moments ``<x^k> = I_k / I_0``. They are the
partition function and the moments of the maxent marginal (Eqs. 21 and 22 of the
paper below) and, along each ray of the Coulomb wedge, the radial integrals of the joint
(Eq. 28 in polar coordinates). One compiled scalar kernel (:func:`radial`, numba, cached
on disk) serves both; :func:`radial_moments` maps it over arrays with numpy broadcasting.

Two representations, switched at the standardized truncation point
``alpha = A / sqrt(2 B) = ALPHA_SWITCH``:

* ``alpha < ALPHA_SWITCH``: the truncated normal, ``x = sigma w``, ``sigma = 1/sqrt(2B)``:
  ``I_0 = sigma R(alpha)`` with the Mills ratio ``R`` (:mod:`maxforce._special`) and the
  upward recursion ``<x^(k+1)> = sigma^2 (k <x^(k-1)> - A <x^k>)``, stable there
  (relative error <= 3e-14 up to ``<x^5>`` at the switch).
* ``alpha >= ALPHA_SWITCH`` (near-exponential, ``B = 0`` included): in ``u = A x`` the
  weight is ``exp(-u - eps u^2)``, ``eps = B/A^2 <= 0.08``, where ``(1 - A I_0)/(2B)``
  cancels. Up to ``<x^KMAX_LAG>`` a Gauss-Laguerre rule of the smooth factor
  ``u^k exp(-eps u^2)`` (12 to 40 nodes by ``eps``: :data:`LAG_NODES`) is a sum of positive
  terms accurate to 3e-15, exact at ``eps = 0``: the fast path, measured in
  benchmarks/bench_joint.py. Higher moments use the all-positive continued fraction of
  the ratios ``rho_k = <u^k>/<u^(k-1)> = k / (1 + 2 eps rho_{k+1})`` (:func:`eps_ratios`),
  which serves any order.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id).
Checked against mpmath: tests/test_joint_kernels.py,
tests/test_marginal_accuracy.py. ``NUMBA_DISABLE_JIT=1`` runs the same code as Python.
(numba's disk cache does not notice an edit of a compiled function called from another
module: after editing :mod:`maxforce._special` or this module, delete the ``*.nbi``/``*.nbc``
files in ``maxforce/__pycache__``.)
"""
from __future__ import annotations

import math

import numba
import numpy as np
from scipy import special as sc

from ._special import log_mills_scalar

__all__ = ["ALPHA_SWITCH", "EPS_SWITCH", "KMAX_LAG", "LAG_NODES", "radial", "radial_many",
           "radial_moments", "log_radial", "eps_ratios"]

#: standardized truncation point ``alpha = A/sqrt(2B)`` from which the near-exponential
#: representation is used (by the kernel, and by the marginal's cdf, sf and root solves)
ALPHA_SWITCH = 2.5
#: the same switch in ``eps = B/A^2 = 1/(2 alpha^2)`` (0.08)
EPS_SWITCH = 0.5 / ALPHA_SWITCH**2
#: highest moment the Gauss-Laguerre rules are validated for
KMAX_LAG = 5
#: (largest eps = B/A^2, Gauss-Laguerre nodes): measured against mpmath, relative error
#: <= 3e-15 for <x^k>, k <= KMAX_LAG, over 0 <= eps <= the bound
LAG_NODES = ((0.004, 12), (0.01, 16), (0.02, 24), (0.04, 30), (math.inf, 40))


def _lag_tables():
    M = max(m for _, m in LAG_NODES)
    U = np.zeros((len(LAG_NODES), M))
    W = np.zeros((len(LAG_NODES), M))
    for r, (_, m) in enumerate(LAG_NODES):
        U[r, :m], W[r, :m] = sc.roots_laguerre(m)
    bounds = np.array([b for b, _ in LAG_NODES])
    sizes = np.array([m for _, m in LAG_NODES], dtype=np.int64)
    return U, W, bounds, sizes


_LAG_U, _LAG_W, _LAG_EPS, _LAG_M = _lag_tables()
_LOG2 = math.log(2.0)

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def _cf_depth(eps):
    """Terms of the continued fraction for ~1e-16 at ``eps`` (measured against mpmath)."""
    if eps > 0.5 / 9.0:          # alpha < 3
        return 140
    if eps > 0.5 / 25.0:         # alpha < 5
        return 60
    if eps > 0.5 / 100.0:        # alpha < 10
        return 30
    return 16


@_jit
def _eps_fill(eps, kmax, rho):
    """``rho[k-1] = <u^k>/<u^(k-1)>`` for the weight ``exp(-u - eps u^2)``, k = 1..kmax,
    by the backward continued fraction (every operation adds positive numbers)."""
    r = 0.0
    for j in range(kmax + _cf_depth(eps), 0, -1):
        r = j / (1.0 + 2.0 * eps * r)
        if j <= kmax:
            rho[j - 1] = r


@_jit
def _eps_ratios_many(eps, kmax):
    out = np.empty((kmax, eps.size))
    buf = np.empty(kmax)
    for i in range(eps.size):
        _eps_fill(eps[i], kmax, buf)
        for k in range(kmax):
            out[k, i] = buf[k]
    return out


def eps_ratios(eps, kmax):
    """``rho_k = <u^k>/<u^(k-1)>``, k = 1..kmax, of ``exp(-u - eps u^2)`` on ``[0, inf)``
    for an array ``eps >= 0``: shape ``(kmax,) + eps.shape``."""
    eps = np.asarray(eps, dtype=float)
    out = _eps_ratios_many(np.ascontiguousarray(eps).ravel(), int(kmax))
    return out.reshape((int(kmax),) + eps.shape)


@_jit
def radial(A, B, kmax, m):
    """``log I_0`` of ``exp(-A x - B x^2)`` on ``[0, inf)``; fills ``m[:kmax + 1]`` with the
    normalized moments ``<x^k>``. Needs ``B >= 0``, and ``A > 0`` where ``B == 0``."""
    eps = B / A / A if A > 0.0 else math.inf   # not B/(A*A): A*A underflows for tiny A
    if eps <= EPS_SWITCH:
        if eps == 0.0:                          # the exponential: I_k = k!/A^(k+1) exactly
            m[0] = 1.0
            for k in range(1, kmax + 1):
                m[k] = m[k - 1] * k / A
            return -math.log(A)
        if kmax <= KMAX_LAG:
            r = 0
            while eps > _LAG_EPS[r]:
                r += 1
            for k in range(kmax + 1):
                m[k] = 0.0
            for j in range(_LAG_M[r]):
                u = _LAG_U[r, j]
                t = _LAG_W[r, j] * math.exp(-eps * u * u)
                for k in range(kmax + 1):
                    m[k] += t
                    t *= u
            g0 = m[0]
            f = 1.0
            for k in range(kmax + 1):
                m[k] = m[k] / g0 / f                # <x^k> = G_k / G_0 / A^k
                f *= A
            return math.log(g0 / A)
        rho = np.empty(kmax)
        _eps_fill(eps, kmax, rho)
        m[0] = 1.0
        acc = 1.0
        for k in range(1, kmax + 1):
            acc = acc * rho[k - 1] / A
            m[k] = acc
        return -math.log(A) - math.log1p(2.0 * eps * rho[0])   # I_0 = 1/(A (1 + 2 eps rho_1))
    # sigma = 1/sqrt(2B); 2B overflows past 9e307 (only there the split form, so that
    # every other result is bit-identical to the plain one)
    lsig = -0.5 * math.log(2.0 * B) if B < 8e307 else -0.5 * (_LOG2 + math.log(B))
    sig = math.exp(lsig)
    al = A * sig
    lm = log_mills_scalar(al)
    m[0] = 1.0
    if kmax >= 1:
        s2 = sig * sig
        m[1] = (math.exp(-lm) - al) * sig        # <w> = 1/R(alpha) - alpha: no cancellation
        if kmax >= 2:
            m[2] = (1.0 - A * m[1]) * s2
        for k in range(2, kmax):
            m[k + 1] = (k * m[k - 1] - A * m[k]) * s2
    return lsig + lm


@_jit
def radial_many(A, B, kmax):
    """:func:`radial` over 1d arrays: ``(log I_0 (n,), m (kmax + 1, n))``."""
    n = A.size
    li = np.empty(n)
    m = np.empty((kmax + 1, n))
    buf = np.empty(kmax + 1)
    for i in range(n):
        li[i] = radial(A[i], B[i], kmax, buf)
        for k in range(kmax + 1):
            m[k, i] = buf[k]
    return li, m


def radial_moments(A, B, kmax):
    """``(log I_0, m)`` with ``m[k] = <x^k>`` (shape ``(kmax + 1,) + broadcast shape``) for
    the weight ``exp(-A x - B x^2)`` on ``[0, inf)``; ``B >= 0``, ``A > 0`` where ``B == 0``
    (not checked here). Broadcasts like numpy; a 0-d ``log I_0`` is a scalar."""
    A, B = np.broadcast_arrays(np.asarray(A, dtype=float), np.asarray(B, dtype=float))
    shape = A.shape
    li, m = radial_many(np.ascontiguousarray(A).ravel(), np.ascontiguousarray(B).ravel(),
                        int(kmax))
    li = li.reshape(shape)
    return (li[()] if li.ndim == 0 else li), m.reshape((int(kmax) + 1,) + shape)


def log_radial(k, A, B):
    """``log I_k(A, B) = log integral_0^inf x**k exp(-A x - B x**2) dx`` (broadcasting)."""
    k = int(k)
    log_i0, m = radial_moments(A, B, k)
    with np.errstate(divide="ignore"):
        out = log_i0 + np.log(m[k])
    return out[()] if np.ndim(out) == 0 else out
