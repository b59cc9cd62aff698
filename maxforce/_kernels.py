"""Compiled kernels of the Coulomb-masked joint (private; numba, cached on disk).

Two pieces, both loops over scalars where numpy would spend its time in call overhead
(a frozen :class:`~maxforce.joint.CoulombJoint` integrates over 48 angular nodes: with
numpy that is ~50 calls on 48-element arrays, here one call):

* :func:`radial` -- the closed-form radial moments ``<x^k>`` of the weight
  ``exp(-A x - B x^2)`` on ``[0, inf)`` and ``log I_0``, in two regimes:

  - ``alpha = A / sqrt(2 B) < 2.5``: the Mills ratio ``R(alpha) = sqrt(pi/2) erfcx(alpha/sqrt 2)``
    and the upward recursion ``<x^(k+1)> = sigma^2 (k <x^(k-1)> - A <x^k>)`` (stable there:
    relative error <= 3e-14 up to ``<x^4>`` at the switch). Below the switch
    ``|alpha / sqrt 2| < 1.77``, so ``erfcx(z) = exp(z^2) erfc(z)`` is exact to a few ulps with
    the C library's ``erfc`` (no overflow, no cancellation); below ``alpha = -1`` the log of
    the Mills ratio is ``log1p(-erfc(-alpha/sqrt 2)/2) + alpha^2/2 + log sqrt(2 pi)``, the
    form of ``log_ndtr`` that never overflows.
  - ``alpha >= 2.5`` (near-exponential, ``B = 0`` included): with ``u = A x`` the weight is
    ``exp(-u) exp(-eps u^2)``, ``eps = B / A^2 <= 0.08``; a Gauss-Laguerre rule (12 to 40
    nodes by ``eps``) of the smooth factor ``u^k exp(-eps u^2)`` is a sum of positive terms
    accurate to 3e-15 there (exact at ``eps = 0``), where ``(1 - A I_0)/(2B)`` cancels.

* :func:`wedge_rows` -- ``log J_ij = log int_wedge xn^i xt^j exp(-q)`` for ``i + j <= order``
  by one Gauss-Legendre rule in the polar angle over the radial closed form, with the
  embedded half-order rule's difference as an error estimate.

Checked against mpmath (tests/test_joint_kernels.py). Setting ``NUMBA_DISABLE_JIT=1``
runs the same code as Python (tested equal to rounding).

Why the marginal keeps :func:`maxforce._special.radial_moment_ratios` (its continued
fraction above ``alpha = 2``): that kernel serves *any* moment order (``moment(n)`` of the
marginal, the adaptive joint integrals of high order) and is vectorized over large arrays,
while the Gauss-Laguerre lengths here are validated only up to ``<x^5>`` (what the joint's
moments up to order 4 need). Two kernels with two contracts, each tested against mpmath.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from scipy import special as sc

__all__ = ["radial", "radial_many", "wedge_rows", "domain_rows", "EPS_LAG"]

#: standardized truncation point alpha above which the radial moments use Gauss-Laguerre
ALPHA_LAG = 2.5
EPS_LAG = 0.5 / ALPHA_LAG**2                 # the same switch in eps = B/A^2 (0.08)

_SQRT1_2 = math.sqrt(0.5)
_LOG_SQRT_PI_OVER_2 = 0.5 * math.log(math.pi / 2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)

#: (largest eps = B/A^2, Gauss-Laguerre nodes): measured against mpmath, relative error
#: <= 3e-15 for <x^k>, k <= 5, over 0 <= eps <= the bound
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

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def radial(A, B, kmax, m):
    """``log I_0`` of ``exp(-A x - B x^2)`` on ``[0, inf)``; fills ``m[:kmax + 1]`` with the
    normalized moments ``<x^k>``. Needs ``B >= 0``, and ``A > 0`` where ``B == 0``."""
    eps = B / A / A if A > 0.0 else math.inf   # not B/(A*A): A*A underflows for tiny A
    if eps <= EPS_LAG:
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
    lsig = -0.5 * math.log(2.0 * B)             # sigma = 1/sqrt(2B)
    sig = math.exp(lsig)
    al = A * sig
    z = al * _SQRT1_2
    if al >= -1.0:
        lm = _LOG_SQRT_PI_OVER_2 + math.log(math.exp(z * z) * math.erfc(z))
    else:
        lm = math.log1p(-0.5 * math.erfc(-z)) + 0.5 * al * al + _LOG_SQRT_2PI
    m[0] = 1.0
    if kmax >= 1:
        s2 = sig * sig
        m[1] = (math.exp(-lm) - al) * sig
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


@_jit
def wedge_rows(P, order, x, W):
    """``(log J (monomials, rows), est (rows,))`` over the whole wedge, one row of ``P``
    ``(rows, 6) = (ln, lnn, lt, ltt, lc, slope)`` at a time.

    ``x`` are the angular nodes on ``[-1, 1]``, ``W`` the weight matrix ``(nodes, 1 or 2)``
    of :func:`maxforce._wedge._gl_rule`: column 0 the rule, column 1 (embedded rule) its
    difference to the half-order rule. Monomials in the order of
    :func:`maxforce._wedge.monomials`. ``est`` is the largest relative difference over the
    monomials (``inf`` when not finite), ``nan`` without the embedded column.
    """
    R = P.shape[0]
    N = x.size
    two = W.shape[1] == 2
    kmax = order + 1
    nm = (order + 1) * (order + 2) // 2
    logj = np.empty((nm, R))
    est = np.empty(R)
    li = np.empty(N)
    mm = np.empty((N, kmax + 1))
    co = np.empty(N)
    si = np.empty(N)
    cp = np.empty(order + 1)
    sp = np.empty(order + 1)
    q0 = np.empty(nm)
    q1 = np.empty(nm)
    for r in range(R):
        ln, lnn, lt, ltt, lc, s = P[r, 0], P[r, 1], P[r, 2], P[r, 3], P[r, 4], P[r, 5]
        half = 0.5 * math.atan(s)
        top = -math.inf
        for j in range(N):
            th = half * (1.0 + x[j])
            c = math.cos(th)
            sn = math.sin(th)
            co[j] = c
            si[j] = sn
            A = ln * c + lt * sn
            B = (lnn * c + lc * sn) * c + ltt * sn * sn
            if B < 0.0:                          # rounding at a B = 0 boundary direction
                B = 0.0
            v = radial(A, B, kmax, mm[j])
            li[j] = v
            if v > top:
                top = v
        for k in range(nm):
            q0[k] = 0.0
            q1[k] = 0.0
        for j in range(N):
            e = math.exp(li[j] - top)
            cp[0] = 1.0
            sp[0] = 1.0
            for d in range(order):
                cp[d + 1] = cp[d] * co[j]
                sp[d + 1] = sp[d] * si[j]
            w0 = W[j, 0]
            w1 = W[j, 1] if two else 0.0
            k = 0
            for d in range(order + 1):
                f = mm[j, d + 1] * e
                for i in range(d, -1, -1):
                    val = cp[i] * sp[d - i] * f
                    q0[k] += w0 * val
                    q1[k] += w1 * val
                    k += 1
        lh = top + math.log(half)
        worst = 0.0
        for k in range(nm):
            logj[k, r] = math.log(q0[k]) + lh
            if two:
                rel = abs(q1[k]) / q0[k]
                if not rel <= worst:             # nan or larger
                    worst = rel if rel == rel else math.inf
        if two:
            est[r] = worst if worst < math.inf else math.inf
        else:
            est[r] = math.nan
    return logj, est


@_jit
def _fails(ln, lnn, lt, ltt, lc, u):
    B = lnn + lc * u + ltt * u * u
    return B < 0.0 or (B == 0.0 and not ln + lt * u > 0.0)


@_jit
def domain_rows(P):
    """Normalizability of each row ``(ln, lnn, lt, ltt, lc, slope)`` of ``P``: finite,
    ``slope > 0``, and at the candidate directions ``u`` in ``[0, slope]`` where
    ``B(u) = lnn + lc u + ltt u^2`` is smallest (the ends, and the vertex when ``ltt > 0``),
    ``B > 0``, or ``B = 0`` with ``A = ln + lt u > 0`` (the logic of
    :func:`maxforce._jointcore._worst_direction_scalar`)."""
    R = P.shape[0]
    ok = np.empty(R, dtype=np.bool_)
    for r in range(R):
        ln, lnn, lt, ltt, lc, s = P[r, 0], P[r, 1], P[r, 2], P[r, 3], P[r, 4], P[r, 5]
        good = (math.isfinite(ln) and math.isfinite(lnn) and math.isfinite(lt)
                and math.isfinite(ltt) and math.isfinite(lc) and math.isfinite(s) and s > 0.0)
        if good:
            if _fails(ln, lnn, lt, ltt, lc, 0.0) or _fails(ln, lnn, lt, ltt, lc, s):
                good = False
            elif ltt > 0.0:
                v = -lc / (2.0 * ltt)
                if 0.0 < v < s and _fails(ln, lnn, lt, ltt, lc, v):
                    good = False
        ok[r] = good
    return ok
