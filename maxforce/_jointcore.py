"""Shared pieces of the Coulomb-masked joint (private): the domain, the cached
normalizer and moments, the closed-form 1D slices, and a safeguarded inverter.

Parameters are always ``p = (ln, lnn, lt, ltt, lc, slope)``; the sufficient statistics
are ``T = (xn, xn^2, xt, xt^2, xn xt)`` in the same order as the multipliers.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ._kernels import domain_rows, wedge_rows
from ._special import log_radial
from ._wedge import (_gl_rule, fixed_scalar, log_integrate, log_seg0, monomials,
                     polar_moments)
from .errors import NotNormalizable

__all__ = ["PARAM_NAMES", "check_domain", "in_domain", "log_z", "raw_moments", "suff_mean_cov",
           "logpdf_n", "logpdf_t", "logpdf_gap", "invert"]

PARAM_NAMES = ("ln", "lnn", "lt", "ltt", "lc", "slope")
#: (i, j) exponents of xn^i xt^j for each sufficient statistic
T_EXP = ((1, 0), (2, 0), (0, 1), (0, 2), (1, 1))


# ------------------------------------------------------------------------------------------
# Domain: B(u) = lnn + lc u + ltt u^2 > 0 on u = xt/xn in [0, slope], or B = 0 with
# A(u) = ln + lt u > 0 there.
# ------------------------------------------------------------------------------------------
def _worst_direction_scalar(ln, lnn, lt, ltt, lc, s):
    """``(u, B(u), A(u), bad)`` at the direction where normalizability is weakest, for
    Python floats (for arrays: :func:`maxforce._kernels.domain_rows`, the same logic)."""
    us = 0.0
    if ltt > 0:
        v = -lc / (2.0 * ltt)                   # Python floats: overflow gives inf, no error
        if 0.0 < v < s:
            us = v
    best = None
    worst_bad = None
    for u in (0.0, s, us):
        B = lnn + lc * u + ltt * u * u
        A = ln + lt * u
        if B < 0 or (B == 0 and not A > 0):
            if worst_bad is None or B < worst_bad[1]:
                worst_bad = (u, B, A)
        if best is None or B < best[1]:
            best = (u, B, A)
    if worst_bad is not None:
        return (*worst_bad, True)
    return (*best, False)


def _scalars(vals):
    return all(isinstance(v, (float, int)) for v in vals)


def in_domain(ln, lnn, lt, ltt, lc, s):
    """Boolean mask: finite parameters, ``0 < slope < inf``, normalizable on the wedge."""
    vals = (ln, lnn, lt, ltt, lc, s)
    if _scalars(vals):
        if not (all(math.isfinite(v) for v in vals) and s > 0):
            return False
        return not _worst_direction_scalar(*(float(v) for v in vals))[3]
    vals = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in vals))
    shape = vals[0].shape
    return domain_rows(np.column_stack([v.ravel() for v in vals])).reshape(shape)


def check_domain(ln, lnn, lt, ltt, lc, s, *, who="coulomb_joint"):
    """Raise :class:`NotNormalizable` (a ``ValueError``) naming the failing direction."""
    p = (float(ln), float(lnn), float(lt), float(ltt), float(lc), float(s))
    if math.isfinite(sum(p)) and p[5] > 0:      # inf + (-inf) = nan: caught as well
        u, B, A, bad = _worst_direction_scalar(*p)
        if not bad:
            return
    vals = dict(zip(PARAM_NAMES, p))
    if not all(math.isfinite(v) for v in vals.values()):
        raise NotNormalizable(f"{who}: all parameters must be finite; got {vals}", params=vals)
    if not vals["slope"] > 0:
        raise NotNormalizable(
            f"{who}: slope = mu <Fn>/<Ft> must be > 0; got slope={vals['slope']!r}", params=vals)
    u, B, A, bad = _worst_direction_scalar(*p)    # (again, if the finite sum overflowed)
    if bad:
        u, B, A = float(u), float(B), float(A)
        deg = math.degrees(math.atan(u))
        what = (f"the quadratic form is negative there: B = lnn + lc*u + ltt*u**2 = {B:.6g} < 0"
                if B < 0 else
                f"the quadratic form vanishes there (B = 0) and the linear part "
                f"A = ln + lt*u = {A:.6g} is not > 0")
        raise NotNormalizable(
            f"{who}: not normalizable along the direction xt/xn = u = {u:.6g} "
            f"({deg:.4g} deg from the xn axis) inside the wedge 0 <= xt/xn <= {vals['slope']:.6g}: "
            f"{what}. Increase lnn/ltt or lc (or ln/lt), or narrow the wedge.",
            params=vals, u=u, B=B, A=A)


# ------------------------------------------------------------------------------------------
# Normalizer and moments (cached per parameter set)
# ------------------------------------------------------------------------------------------
#: angular nodes of the default fixed rule, and the embedded-estimate bound above which the
#: adaptive integrator takes over (the estimate is |Q_32 - Q_16|, i.e. the error of the
#: 16-point rule; Gauss-Legendre converges geometrically, so Q_32 is then at rounding level)
AUTO_NODES = 32
AUTO_EST = 1e-8


@lru_cache(maxsize=4096)
def _moments_cached(p, order, rtol, cut, nodes):
    if cut is None:
        if nodes is None:
            # 32 nodes suffice for smooth integrands; 256 resolve angular peaks down to a
            # few hundredths of a radian; the adaptive integrator takes the rest
            for n in (AUTO_NODES, 8 * AUTO_NODES):
                lj, est = fixed_scalar(p, order, n, True)
                if est <= AUTO_EST:
                    return lj
        else:
            return fixed_scalar(p, order, nodes, False)[0]
    arrs = [np.array([v]) for v in p]
    cutarg = None if cut is None else tuple(np.array([v]) for v in cut)
    lj, _ = polar_moments(arrs, order, cut=cutarg, rtol=rtol)
    return lj[:, 0].copy()


def log_moments(p, order, rtol=1e-12, cut=None, nodes=None):
    """``log J_ij`` (unnormalized) for i + j <= order, for one parameter tuple.

    Whole-wedge integrals (``cut=None``): ``nodes=None`` is the automatic rule (32-point
    Gauss-Legendre in the angle, checked against the embedded 16-point rule; the adaptive
    integrator at ``rtol`` when the check fails); ``nodes=n`` is exactly the n-point rule,
    unchecked (the accuracy knob ``order`` of :class:`~maxforce.joint.CoulombJoint`).
    Integrals beyond a cut are always adaptive.
    """
    p = tuple(float(v) for v in p)
    cut = None if cut is None else tuple(float(v) for v in cut)
    return _moments_cached(p, int(order), float(rtol), cut, nodes)


def log_z(p, rtol=1e-12, cut=None, nodes=None):
    return float(log_moments(p, 0, rtol, cut, nodes)[0])


def log_z_rows(P, rtol=1e-12, nodes=None):
    """``log Z`` of each row of ``P`` (shape (n, 6), normalizable rows): the fixed rule on
    all rows in one call of the compiled kernel; with ``nodes=None`` the rows whose embedded
    estimate fails get 256/128 nodes, then the adaptive integrator."""
    P = np.ascontiguousarray(P, dtype=float)
    x, W = _gl_rule(AUTO_NODES if nodes is None else nodes, nodes is None)
    lj, est = wedge_rows(P, 0, x, W)
    out = lj[0]
    if nodes is not None:
        return out
    bad = ~(est <= AUTO_EST)
    if bad.any():
        Pb = P[bad]
        lj2, est2 = wedge_rows(Pb, 0, *_gl_rule(8 * AUTO_NODES, True))
        sub = lj2[0]
        worse = ~(est2 <= AUTO_EST)
        if worse.any():
            sub[worse] = polar_moments(list(Pb[worse].T), 0, rtol=rtol)[0][0]
        out[bad] = sub
    return out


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
    normalizable (:func:`maxforce._kernels.domain_rows`)."""
    P = np.ascontiguousarray(P, dtype=float)
    ok = domain_rows(P)
    out = np.full(P.shape[0], np.nan)
    if ok.all():
        out[:] = log_z_rows(P, rtol, nodes)
    elif ok.any():
        out[ok] = log_z_rows(P[ok], rtol, nodes)
    return out


def raw_moments(p, order=2, rtol=1e-12, cut=None, nodes=None):
    """``{(i, j): <xn^i xt^j>}`` for i + j <= order (normalized by Z)."""
    lj = log_moments(p, order, rtol, cut, nodes)
    return {m: math.exp(lj[k] - lj[0]) for k, m in enumerate(monomials(order))}


def suff_mean_cov(p, rtol=1e-12, cut=None, nodes=None):
    """Mean (5,) and covariance (5, 5) of ``T = (xn, xn^2, xt, xt^2, xn xt)``."""
    mom = raw_moments(p, 4, rtol, cut, nodes)
    mean = np.array([mom[e] for e in T_EXP])
    cov = np.empty((5, 5))
    for a, ea in enumerate(T_EXP):
        for b, eb in enumerate(T_EXP):
            cov[a, b] = mom[(ea[0] + eb[0], ea[1] + eb[1])] - mean[a] * mean[b]
    return mean, cov


# ------------------------------------------------------------------------------------------
# Closed-form 1D slices (unnormalized logs; subtract log Z)
# ------------------------------------------------------------------------------------------
def logpdf_n(x, ln, lnn, lt, ltt, lc, s):
    """``log int_0^{s x} exp(-q(x, t)) dt`` (Eq. P2,a integrated over xt)."""
    with np.errstate(all="ignore"):
        return -x * (ln + lnn * x) + log_seg0(lt + lc * x, ltt, s * x)


def logpdf_t(t, ln, lnn, lt, ltt, lc, s):
    """``log int_{t/s}^inf exp(-q(x, t)) dx`` (Eq. P2,a integrated over xn)."""
    with np.errstate(all="ignore"):
        a = ln + lc * t
        c = t / s
        return -t * (lt + ltt * t) - c * (a + lnn * c) + log_radial(0, a + 2.0 * lnn * c, lnn)


def logpdf_gap(y, ln, lnn, lt, ltt, lc, s):
    """``log int exp(-q(x, s x + y)) dx`` over x >= c = -y/s: the density of Eq. Py, y <= 0.

    The line ``xt = s xn + y`` enters the wedge at ``(c, 0)`` on the xn axis; from there
    ``q(c + w, s w) = q(c, 0) + A' w + B_e w^2`` with ``B_e = lnn + lc s + ltt s^2`` (the
    form along the Coulomb edge) and ``A' = ln + lt s + c (2 lnn + lc s)``: no large terms
    cancel, however steep the wedge.
    """
    with np.errstate(all="ignore"):
        c = -y / s
        be = lnn + lc * s + ltt * s * s
        a1 = ln + lt * s + c * (2.0 * lnn + lc * s)
        return -c * (ln + lnn * c) + log_radial(0, a1, be)


def log_integrate_1d(logdens, lo, hi, params, rtol):
    """``log int_lo^hi exp(logdens(x, *params))`` elementwise (params: 1d arrays per problem)."""
    def f(x, pid):
        return logdens(x, *(q[pid] for q in params))[None, :]
    out, _ = log_integrate(f, lo, hi, rtol=rtol)
    return out[0]


# ------------------------------------------------------------------------------------------
# Safeguarded Newton inversion of a monotone cdf
# ------------------------------------------------------------------------------------------
def invert(fun, lo, hi, x0=None, *, xtol=1e-15, maxiter=200):
    """Solve ``r(x) = 0`` (``r`` increasing in x) on brackets ``[lo, hi]`` elementwise.

    ``fun(x, idx) -> (r, dr/dx)`` for the elements ``idx``. Newton steps that leave the
    current bracket become bisections, so the iteration always converges.
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    x = 0.5 * (lo + hi) if x0 is None else np.clip(np.array(x0, dtype=float), lo, hi)
    active = np.arange(x.size)
    for _ in range(maxiter):
        if active.size == 0:
            break
        xa = x[active]
        r, d = fun(xa, active)
        neg = r < 0
        lo[active] = np.where(neg, xa, lo[active])
        hi[active] = np.where(neg, hi[active], xa)
        with np.errstate(all="ignore"):
            xn = xa - r / d
        la, ha = lo[active], hi[active]
        bis = ~((xn > la) & (xn < ha) & np.isfinite(xn))
        xn = np.where(r == 0, xa, np.where(bis, 0.5 * (la + ha), xn))
        x[active] = xn
        done = (r == 0) | (np.abs(xn - xa) <= xtol * np.maximum(np.abs(xn), 1e-300)) \
            | (ha - la <= xtol * np.maximum(np.abs(ha), 1e-300))
        active = active[~done]
    return x
