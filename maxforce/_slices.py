r"""The closed-form 1D slices of the Coulomb-masked joint (private).

* :func:`log_seg0` -- ``log int_0^L exp(-a t - b t^2) dt`` for *any* real ``a``, ``b``
  (``b < 0`` included: the wedge bounds ``xt``, so ``ltt < 0`` is allowed) and
  ``0 <= L < inf``: the integral over ``xt`` at fixed ``xn`` of Eq. 28.
* :func:`logpdf_n`, :func:`logpdf_t`, :func:`logpdf_gap` -- the unnormalized log
  densities of the normal and tangential marginals and of the Coulomb gap
  ``y = xt - slope xn`` (Eq. 34): one integral of Eq. 28 done in closed form.
* :func:`log_integrate_1d` -- those densities integrated by :mod:`maxforce._adaptive`.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id).
Every path is checked against mpmath in tests/test_joint_kernels.py.
"""
from __future__ import annotations

import numpy as np
from scipy import special as sc

from ._adaptive import log_integrate
from ._radial import log_radial
from ._special import LOG_HALF_SQRT_PI

__all__ = ["log_seg0", "logpdf_n", "logpdf_t", "logpdf_gap", "log_integrate_1d"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


# ----------------------------------------------------------------------------------------
# log int_0^L exp(-a t - b t^2) dt
# ----------------------------------------------------------------------------------------
def _log_gl_seg(a, b, L):
    """Gauss-Legendre (10 nodes) on [0, L]: exact to rounding when the exponent is monotone
    over the interval and changes by less than 1 (error ~ 1/20! ~ 4e-19)."""
    t = 0.5 * L[..., None] * (1.0 + _GL_X)
    e = -a[..., None] * t - b[..., None] * t * t
    m = e.max(axis=-1)
    return np.log(0.5 * L) + m + np.log(np.sum(_GL_W * np.exp(e - m[..., None]), axis=-1))


def log_seg0(a, b, L):
    """``log int_0^L exp(-a t - b t**2) dt`` for real ``a``, ``b`` and ``0 <= L < inf``.

    Completing the square maps the integral to ``int_{z1}^{z2} exp(-+z^2) dz`` with
    ``z1 = a / (2 sqrt|b|)``, ``z2 = z1 + sqrt|b| L``. Intervals on one side of the
    vertex use ``erfcx`` (``b > 0``) or Dawson's function (``b < 0``) differences scaled
    so that the subtracted term is at most ``e^-1`` of the first (the integrand is
    monotone there and its exponent changes by at least 1); intervals straddling the
    vertex are sums of positive terms; shorter monotone intervals use 10-point
    Gauss-Legendre, which is exact to rounding there.
    Every path is accurate to a few ulp (tests/test_joint_kernels.py against mpmath).
    """
    a, b, L = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, L)))
    shape = a.shape
    a, b, L = a.ravel(), b.ravel(), L.ravel()
    out = np.full(a.shape, np.nan)
    with np.errstate(all="ignore"):
        sq = np.sqrt(np.abs(b))
        z1 = np.where(b != 0, a / (2.0 * sq), 0.0)
        h = sq * L
        z2 = z1 + h
        # change of the exponent over the interval; the integrand is monotone there unless
        # the interval straddles the vertex (z1 < 0 < z2), a sum of positive terms anyway
        delta = np.abs(a * L + b * L * L)
        straddle = (z1 < 0) & (z2 > 0)
        short = ((delta < 1.0) & ~straddle) | (b == 0)
        zero = L == 0
        out[zero] = -np.inf
        # b == 0 : elementary
        m = (b == 0) & ~zero
        if m.any():
            aa, LL = a[m], L[m]
            x = -np.abs(aa) * LL
            r = np.where(aa == 0, np.log(LL),
                         np.log(-np.expm1(x)) - np.log(np.abs(aa)) + np.where(aa < 0, -x, 0.0))
            out[m] = r
        m = short & (b != 0) & ~zero
        if m.any():
            out[m] = _log_gl_seg(a[m], b[m], L[m])
        rest = ~short & ~zero
        # b > 0 ----------------------------------------------------------------
        pos = rest & (b > 0)
        if pos.any():
            za, zb, hh, bb = z1[pos], z2[pos], h[pos], b[pos]
            r = np.empty(za.shape)
            right = za >= 0                       # interval right of the vertex
            if right.any():
                u1, u2, hr = za[right], zb[right], hh[right]
                r[right] = LOG_HALF_SQRT_PI + np.log(
                    sc.erfcx(u1) - sc.erfcx(u2) * np.exp(-hr * (2.0 * u1 + hr)))
            left = zb <= 0                        # interval left of the vertex
            if left.any():
                u1, u2, hl = -zb[left], -za[left], hh[left]   # 0 <= u1 < u2
                # int_{u1}^{u2} e^{-z^2} = e^{-u1^2}(...); relative to e^{-z1^2}: + z1^2 - u1^2
                r[left] = (hl * (u1 + u2) + LOG_HALF_SQRT_PI
                           + np.log(sc.erfcx(u1) - sc.erfcx(u2) * np.exp(-hl * (u1 + u2))))
            mid = ~right & ~left
            if mid.any():
                u1, u2 = za[mid], zb[mid]
                r[mid] = u1 * u1 + LOG_HALF_SQRT_PI + np.log(sc.erf(u2) + sc.erf(-u1))
            out[pos] = r - 0.5 * np.log(bb)
        # b < 0 ----------------------------------------------------------------
        # -a t + c t^2 = c (t - t0)^2 - z1^2 with z = sqrt(c)(t - t0) running from -z1 to -z1 + h
        neg = rest & (b < 0)
        if neg.any():
            w1, hh, cc = -z1[neg], h[neg], -b[neg]
            w2 = w1 + hh
            r = np.empty(w1.shape)
            # int_{w1}^{w2} e^{z^2} dz, result relative to e^{-z1^2} = e^{-w1^2}
            right = w1 >= 0
            if right.any():
                u1, u2, hr = w1[right], w2[right], hh[right]
                r[right] = hr * (u1 + u2) + np.log(
                    sc.dawsn(u2) - sc.dawsn(u1) * np.exp(-hr * (u1 + u2)))
            left = w2 <= 0
            if left.any():
                u1, u2, hl = -w2[left], -w1[left], hh[left]   # 0 <= u1 < u2, e^{u2^2} = e^{w1^2}
                r[left] = np.log(sc.dawsn(u2) - sc.dawsn(u1) * np.exp(-hl * (u1 + u2)))
            mid = ~right & ~left
            if mid.any():
                u1, u2 = -w1[mid], w2[mid]
                r[mid] = np.logaddexp(np.log(sc.dawsn(u1)), np.log(sc.dawsn(u2)) + u2 * u2 - u1 * u1)
            out[neg] = r - 0.5 * np.log(cc)
    out = out.reshape(shape)
    return out[()] if out.ndim == 0 else out


def logpdf_n(x, ln, lnn, lt, ltt, lc, s):
    """``log int_0^{s x} exp(-q(x, t)) dt`` (Eq. 28 integrated over xt)."""
    with np.errstate(all="ignore"):
        return -x * (ln + lnn * x) + log_seg0(lt + lc * x, ltt, s * x)


def logpdf_t(t, ln, lnn, lt, ltt, lc, s):
    """``log int_{t/s}^inf exp(-q(x, t)) dx`` (Eq. 28 integrated over xn)."""
    with np.errstate(all="ignore"):
        a = ln + lc * t
        c = t / s
        return -t * (lt + ltt * t) - c * (a + lnn * c) + log_radial(0, a + 2.0 * lnn * c, lnn)


def logpdf_gap(y, ln, lnn, lt, ltt, lc, s):
    """``log int exp(-q(x, s x + y)) dx`` over x >= c = -y/s: the density of Eq. 34, y <= 0.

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
