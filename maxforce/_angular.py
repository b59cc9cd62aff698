r"""The angular quadrature of the Coulomb-masked joint and its escalation (private).

Every whole-wedge integral of the joint is, in polar coordinates ``xn = rho cos(theta)``,
``xt = rho sin(theta)``,

    J_ij = int_0^Theta dtheta cos^i sin^j int_0^inf rho^(1+i+j) e^{-A rho - B rho^2} drho,

with ``Theta = arctan(slope)``, ``A(theta) = ln cos + lt sin`` and
``B(theta) = lnn cos^2 + lc cos sin + ltt sin^2``: the radial integral is closed-form
(:mod:`maxforce._radial`), the angular one is done here. ``log J_00`` is ``log Z`` of
Eq. 29 and the ``J_ij`` give the moments (Eq. 30).

* :func:`wedge_rows` (compiled, numba): one fixed Gauss-Legendre rule over the angle for
  many parameter rows, with the embedded half-order rule's difference as error estimate.
* :func:`polar_moments`: the adaptive Gauss-Kronrod integrator of
  :mod:`maxforce._adaptive` over the angle, also beyond a straight cut
  ``alpha xn + beta xt >= c`` (the tails of the marginals and of the gap).
* The escalation policy, one for every caller (:func:`whole_wedge`): the 32-point rule
  checked by its embedded 16-point rule; rows failing the check get 256 (checked by 128)
  nodes; rows failing again the adaptive integrator at ``rtol``. A fixed ``nodes`` (the
  ``order`` knob of :class:`~maxforce.joint.CoulombJoint`) is exactly that rule, unchecked.
* ``degree`` here is the highest total degree of the monomials ``xn^i xt^j``; the public
  ``order`` (angular nodes) arrives as ``nodes``.
* The cached per-parameter-set integrals (:func:`log_moments`) and the moments built from
  them (:func:`raw_moments`, :func:`suff_mean_cov`).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id).
Checked against mpmath in tests/test_joint_kernels.py. (After editing
:mod:`maxforce._radial`, delete the numba cache files in ``maxforce/__pycache__``: the
cached :func:`wedge_rows` does not notice.)
"""
from __future__ import annotations

import math
from functools import lru_cache

import numba
import numpy as np
from scipy import special as sc

from ._adaptive import log_integrate
from ._jointdomain import domain_rows
from ._radial import radial, radial_moments

__all__ = ["T_EXP", "AUTO_NODES", "AUTO_EST", "ESCALATION", "monomials", "gl_rule",
           "wedge_rows", "polar_moments", "whole_wedge", "log_moments", "log_z_rows",
           "log_z_many", "log_z_rows_checked", "raw_moments", "suff_mean_cov"]

#: (i, j) exponents of xn^i xt^j for each sufficient statistic (xn, xn^2, xt, xt^2, xn xt)
T_EXP = ((1, 0), (2, 0), (0, 1), (0, 2), (1, 1))

#: angular nodes of the default fixed rule, and the embedded-estimate bound above which the
#: rule escalates (the estimate is |Q_32 - Q_16|, i.e. the error of the 16-point rule;
#: Gauss-Legendre converges geometrically, so Q_32 is then at rounding level)
AUTO_NODES = 32
AUTO_EST = 1e-8
#: the checked rules tried in turn (32 nodes suffice for smooth integrands; 256 resolve
#: angular peaks down to a few hundredths of a radian); the adaptive integrator takes the rest
ESCALATION = (AUTO_NODES, 8 * AUTO_NODES)

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


def monomials(degree):
    """The (i, j) with i + j <= degree, in a fixed order (a cached tuple)."""
    mons = _MONOMIALS.get(degree)
    if mons is None:
        mons = _MONOMIALS[degree] = tuple((i, d - i) for d in range(degree + 1)
                                         for i in range(d, -1, -1))
    return mons


_MONOMIALS = {}


def _log_tail_moments(A, B, r0, kmax):
    """``log int_{r0}^inf rho^k e^{-A rho - B rho^2} drho`` for k = 0..kmax (positive sums)."""
    A2 = A + 2.0 * B * r0
    log_i0, mom = radial_moments(A2, B, kmax)
    pref = -A * r0 - B * r0 * r0 + log_i0
    out = np.empty((kmax + 1,) + np.shape(A))
    with np.errstate(divide="ignore", invalid="ignore"):
        lr = np.log(r0)
        lm = np.log(mom)
        for k in range(kmax + 1):
            # sum_j C(k, j) r0^(k-j) <w^j>
            terms = [math.log(math.comb(k, j)) + (k - j) * lr + lm[j] if j < k else lm[k]
                     for j in range(k + 1)]
            t = np.stack(np.broadcast_arrays(*terms))
            t = np.where(np.isnan(t), -np.inf, t)
            out[k] = pref + sc.logsumexp(t, axis=0)
    return out


_GL_RULES = {}


def gl_rule(n, embedded):
    """Nodes on [-1, 1] of the n-point Gauss-Legendre rule (followed by those of the
    ``n//2``-point rule when ``embedded``) and the weight matrix (nodes, 1 or 2)."""
    key = (int(n), bool(embedded))
    rule = _GL_RULES.get(key)
    if rule is None:
        x, w = np.polynomial.legendre.leggauss(key[0])
        if embedded:
            x2, w2 = np.polynomial.legendre.leggauss(max(key[0] // 2, 1))
            W = np.zeros((x.size + x2.size, 2))   # columns: Q_n and Q_n - Q_n/2
            W[:x.size, 0] = w
            W[:x.size, 1] = w
            W[x.size:, 1] = -w2
            x = np.concatenate([x, x2])
        else:
            W = w[:, None].copy()
        rule = _GL_RULES[key] = (x, W)
    return rule


@_jit
def wedge_rows(P, degree, x, W):
    """``(log J (monomials, rows), est (rows,))`` over the whole wedge, one row of ``P``
    ``(rows, 6) = (ln, lnn, lt, ltt, lc, slope)`` at a time.

    ``x`` are the angular nodes on ``[-1, 1]``, ``W`` the weight matrix ``(nodes, 1 or 2)``
    of :func:`gl_rule`: column 0 the rule, column 1 (embedded rule) its
    difference to the half-order rule. Monomials in the order of
    :func:`monomials`. ``est`` is the largest relative difference over the
    monomials (``inf`` when not finite), ``nan`` without the embedded column.
    """
    R = P.shape[0]
    N = x.size
    two = W.shape[1] == 2
    kmax = degree + 1
    nm = (degree + 1) * (degree + 2) // 2
    logj = np.empty((nm, R))
    est = np.empty(R)
    li = np.empty(N)
    mm = np.empty((N, kmax + 1))
    co = np.empty(N)
    si = np.empty(N)
    cp = np.empty(degree + 1)
    sp = np.empty(degree + 1)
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
            for d in range(degree):
                cp[d + 1] = cp[d] * co[j]
                sp[d + 1] = sp[d] * si[j]
            w0 = W[j, 0]
            w1 = W[j, 1] if two else 0.0
            k = 0
            for d in range(degree + 1):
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
            est[r] = worst
        else:
            est[r] = math.nan
    return logj, est


def polar_moments(params, degree=0, *, cut=None, rtol=1e-12, n_grid=33):
    """``log J_ij`` over the wedge (or its part beyond a straight cut) for i + j <= degree.

    Parameters
    ----------
    params : tuple of 1d arrays (ln, lnn, lt, ltt, lc, slope), one entry per problem
        Must be normalizable (not checked here).
    degree : int
        Highest total degree of the monomials ``xn^i xt^j`` (``monomials(degree)``).
    cut : None or (c, alpha, beta)
        Keep only ``alpha xn + beta xt >= c`` (``c >= 0``; arrays per problem).

    Returns
    -------
    logJ : ndarray (len(monomials(degree)), n)
    converged : bool
    """
    ln, lnn, lt, ltt, lc, s = (np.asarray(p, dtype=float).ravel() for p in params)
    mons = monomials(degree)
    kmax = 1 + degree
    ii = np.array([m[0] for m in mons])[:, None]
    jj = np.array([m[1] for m in mons])[:, None]
    if cut is not None:
        c, al, be = (np.broadcast_to(np.asarray(v, dtype=float), ln.shape) for v in cut)

    def logf(th, pid):
        co, si = np.cos(th), np.sin(th)
        A = ln[pid] * co + lt[pid] * si
        B = lnn[pid] * co * co + lc[pid] * co * si + ltt[pid] * si * si
        B = np.maximum(B, 0.0)
        if cut is None:
            log_i0, mom = radial_moments(A, B, kmax)
            with np.errstate(divide="ignore"):
                lr = log_i0 + np.log(mom[(1 + ii + jj)[:, 0]])
        else:
            proj = al[pid] * co + be[pid] * si
            with np.errstate(divide="ignore", invalid="ignore"):
                r0 = np.where(c[pid] == 0, 0.0, c[pid] / proj)
            dead = ~(r0 >= 0) | ~np.isfinite(r0)
            r0 = np.where(dead, 0.0, r0)
            lt_k = _log_tail_moments(A, B, r0, kmax)
            lr = lt_k[(1 + ii + jj)[:, 0]]
            lr = np.where(dead[None, :], -np.inf, lr)
        with np.errstate(divide="ignore"):
            return lr + ii * np.log(co)[None, :] + jj * np.log(si)[None, :]

    theta = np.arctan(s)
    return log_integrate(logf, np.zeros_like(theta), theta, rtol=rtol, n_grid=n_grid)


def whole_wedge(P, degree, rtol=1e-12, nodes=None):
    """``log J_ij`` (monomials of total degree <= ``degree``, rows) over the whole wedge for
    the normalizable rows of ``P`` (n, 6), by the escalation policy of this module
    (``nodes=None``) or exactly the ``nodes``-point rule."""
    if nodes is not None:
        return wedge_rows(P, degree, *gl_rule(nodes, False))[0]
    lj, est = wedge_rows(P, degree, *gl_rule(ESCALATION[0], True))
    if P.shape[0] == 1:                           # one parameter set: no array bookkeeping
        if est[0] <= AUTO_EST:
            return lj
        pending = np.array([0])
    else:
        pending = np.flatnonzero(~(est <= AUTO_EST))
        if pending.size == 0:
            return lj
    for n in ESCALATION[1:]:
        lj2, est2 = wedge_rows(np.ascontiguousarray(P[pending]), degree, *gl_rule(n, True))
        ok = est2 <= AUTO_EST
        lj[:, pending[ok]] = lj2[:, ok]
        pending = pending[~ok]
        if pending.size == 0:
            return lj
    lj[:, pending] = polar_moments(list(P[pending].T), degree, rtol=rtol)[0]
    return lj


@lru_cache(maxsize=4096)
def _moments_cached(p, degree, rtol, cut, nodes):
    if cut is None:
        return whole_wedge(np.array((p,), dtype=float), degree, rtol, nodes)[:, 0]
    arrs = [np.array([v]) for v in p]
    lj, _ = polar_moments(arrs, degree, cut=tuple(np.array([v]) for v in cut), rtol=rtol)
    return lj[:, 0].copy()


def log_moments(p, degree, rtol=1e-12, cut=None, nodes=None):
    """``log J_ij`` (unnormalized) for i + j <= degree, for one parameter tuple (cached).

    Whole-wedge integrals (``cut=None``) by :func:`whole_wedge`; integrals beyond a cut
    ``(c, alpha, beta)`` always adaptive at ``rtol``. The returned array is shared by the
    cache: do not modify it.
    """
    # (numpy and Python floats hash and compare alike: no conversion needed for the key)
    cut = None if cut is None else tuple(map(float, cut))
    return _moments_cached(tuple(p), int(degree), float(rtol), cut, nodes)


def log_z_rows(P, rtol=1e-12, nodes=None):
    """``log Z`` of each row of ``P`` (shape (n, 6), normalizable rows) in one pass of the
    compiled kernel over all rows (escalated where the check fails)."""
    return whole_wedge(np.ascontiguousarray(P, dtype=float), 0, rtol, nodes)[0]


def log_z_many(P, rtol=1e-12, cut=None, nodes=None):
    """Vectorized ``log Z`` over parameter rows ``P`` (six arrays, shape (n,) each); with a
    cut, cut arrays per row (always adaptive). Without: :func:`log_z_rows`."""
    P = [np.asarray(v, dtype=float).ravel() for v in P]
    if cut is None:
        return log_z_rows(np.column_stack(P), rtol, nodes)
    lj, _ = polar_moments(P, 0, cut=cut, rtol=rtol)
    return lj[0]


def log_z_rows_checked(P, rtol=1e-12, nodes=None):
    """:func:`log_z_rows` with ``nan`` for the rows of ``P`` (n, 6) that are not
    normalizable (:func:`maxforce._jointdomain.domain_rows`)."""
    P = np.ascontiguousarray(P, dtype=float)
    ok = domain_rows(P)
    out = np.full(P.shape[0], np.nan)
    if ok.all():
        out[:] = log_z_rows(P, rtol, nodes)
    elif ok.any():
        out[ok] = log_z_rows(P[ok], rtol, nodes)
    return out


def raw_moments(p, degree=2, rtol=1e-12, cut=None, nodes=None):
    """``{(i, j): <xn^i xt^j>}`` for i + j <= degree (normalized by Z)."""
    lj = log_moments(p, degree, rtol, cut, nodes)
    return {m: math.exp(lj[k] - lj[0]) for k, m in enumerate(monomials(degree))}


def suff_mean_cov(p, rtol=1e-12, cut=None, nodes=None):
    """Mean (5,) and covariance (5, 5) of ``T = (xn, xn^2, xt, xt^2, xn xt)``."""
    mom = raw_moments(p, 4, rtol, cut, nodes)
    mean = np.array([mom[e] for e in T_EXP])
    cov = np.empty((5, 5))
    for a, ea in enumerate(T_EXP):
        for b, eb in enumerate(T_EXP):
            cov[a, b] = mom[(ea[0] + eb[0], ea[1] + eb[1])] - mean[a] * mean[b]
    return mean, cov


log_moments.cache_clear = _moments_cached.cache_clear   # benchmarks time cold evaluations
