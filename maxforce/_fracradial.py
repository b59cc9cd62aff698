r"""Fractional radial integrals (private) for the ``<log xn>`` extension of the joint:

    I_nu(A, B; tau) = integral_tau^inf x**nu exp(-A x - B x**2) dx,
    nu > -1, B >= 0 (A > 0 at B = 0), tau >= 0 (a detection threshold on xn),

returned as ``log I_nu``, and the wedge integral ``log Z`` of
``xn^(nu-1) exp(-lam . T)`` over ``0 <= xt <= s xn``, ``xn >= tau``, in the ray variable
``u = xt/xn`` (the threshold cuts every ray at the same ``xn = tau``).

Two representations, switched (as the integer kernel :mod:`maxforce._radial`) at
``z = A / sqrt(2 B) = ALPHA_SWITCH``:

* ``z < ALPHA_SWITCH``: ``I_nu = Gamma(nu+1) (2B)^(-(nu+1)/2) exp(z^2/4) D_{-nu-1}(z)``
  with the parabolic cylinder function ``D`` (:func:`scipy.special.pbdv`; ``log I_nu`` within 1e-12 of mpmath at the
  points of tests/test_jointext.py, -0.95 <= nu <= 2.5, both branches);
* ``z >= ALPHA_SWITCH`` (near-exponential, ``B = 0`` included): in ``u = A x``,
  ``I_nu = A^(-nu-1) integral u^nu e^-u exp(-eps u^2) du``, ``eps = B/A^2 <= 0.08``, by the
  generalized Gauss-Laguerre rule of weight ``u^nu e^-u`` (the smooth factor is entire;
  exact at ``eps = 0``).

With a threshold, ``I_nu(tau) = I_nu(0) - L``, the head
``L = tau^(nu+1) int_0^1 t^nu exp(-A tau t - B tau^2 t^2) dt`` by the Gauss-Jacobi rule of
weight ``t^nu`` (entire smooth factor), checked against the rule of half the order; where they
differ by more than 1e-13 relative or the head is more than 0.99 of ``I_nu(0)`` (the
cancellation would cost more than two digits),
the tail is integrated directly (:func:`scipy.integrate.quad`, in ``x - tau``).

The wedge integral ``Z = int_0^s du I_nu(A(u), B(u))``, ``A(u) = ln + lt u``,
``B(u) = lnn + lc u + ltt u^2``, is a Gauss-Legendre sum in log space, checked against the
rule of half the order; where they differ by more than ``rtol`` it is adaptive
(:func:`_log_wedge_adaptive`: panels halved where their 16- and 8-node rules disagree,
vectorized over the panels of a level).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy import integrate, special as sc

from ._radial import ALPHA_SWITCH

__all__ = ["ray_coefficients", "log_frac_radial", "log_wedge", "N_LAG", "N_GL", "N_JAC"]

#: generalized Gauss-Laguerre nodes of the near-exponential branch
N_LAG = 48
#: Gauss-Legendre nodes of the ray integral (checked against N_GL // 2)
N_GL = 64
#: Gauss-Jacobi nodes of the head below a threshold (checked against N_JAC // 2)
N_JAC = 40


def ray_coefficients(lam, u):
    """``A(u) = ln + lt u`` and ``B(u) = lnn + lc u + ltt u^2``: the radial exponent
    ``-A xn - B xn^2`` of ``lam . (xn, xn^2, xt, xt^2, xn xt)`` on the ray ``xt = u xn``
    (``lam = (ln, lnn, lt, ltt, lc)``, ``u`` any array)."""
    ln, lnn, lt, ltt, lc = lam
    return ln + lt * u, lnn + lc * u + ltt * u * u


@functools.lru_cache(maxsize=256)
def _genlag(nu):
    return sc.roots_genlaguerre(N_LAG, nu)


@functools.lru_cache(maxsize=4)
def _gl(n):
    return np.polynomial.legendre.leggauss(n)


@functools.lru_cache(maxsize=256)
def _jacobi(n, nu):
    """Nodes ``t`` in [0, 1] and weights of ``int_0^1 t^nu f(t) dt``."""
    x, w = sc.roots_jacobi(n, 0.0, nu)
    return 0.5 * (x + 1.0), w * 2.0 ** (-nu - 1.0)


def log_frac_radial(nu, A, B, tau=0.0):
    """``log I_nu(A, B; tau)`` for arrays ``A, B`` (broadcast), scalar ``nu > -1`` and
    threshold ``tau >= 0``; ``nan`` where not normalizable (``B < 0``, or ``B = 0`` with
    ``A <= 0``)."""
    full = _log_frac_radial0(nu, A, B)
    if not tau > 0:
        return full
    return _log_tail(nu, np.broadcast_to(np.asarray(A, dtype=float), full.shape),
                     np.broadcast_to(np.asarray(B, dtype=float), full.shape), float(tau), full)


def _log_tail(nu, A, B, tau, full):
    """``log (I_nu(0) - L)`` (the module's notes), direct quadrature where that is unsafe."""
    a, b = A * tau, B * tau * tau
    heads = []
    for n in (N_JAC, N_JAC // 2):
        t, w = _jacobi(n, float(nu))
        with np.errstate(over="ignore"):
            heads.append(np.log(np.exp(-a[..., None] * t - b[..., None] * t * t) @ w)
                         + (nu + 1.0) * math.log(tau))
    lh = heads[0]
    with np.errstate(invalid="ignore"):
        frac = np.exp(lh - full)
        ok = np.isfinite(full) & (np.abs(heads[0] - heads[1]) <= 1e-13) & (frac <= 0.99)
        out = np.where(ok, full + np.log1p(-np.where(ok, frac, 0.0)), np.nan)
    out = np.array(out)
    for i in np.argwhere(np.isfinite(full) & ~ok):
        out[tuple(i)] = _log_tail_quad(nu, float(A[tuple(i)]), float(B[tuple(i)]), tau)
    return out


def _log_tail_quad(nu, A, B, tau):
    """``log int_tau^inf x^nu exp(-A x - B x^2) dx`` by adaptive quadrature in ``y = x - tau``,
    scaled by the integrand's maximum on the tail (found by a bounded scalar search)."""
    from scipy import optimize
    A2 = A + 2.0 * B * tau          # x^nu e^(-A x - B x^2) = tau^nu e^(-A tau - B tau^2) e^f(y)
    f = lambda y: nu * math.log1p(y / tau) - A2 * y - B * y * y   # noqa: E731
    scale = 1.0 / math.sqrt(2.0 * B) if B > 0 else 1.0 / A2
    ypk = -A2 / (2.0 * B) if (B > 0 and A2 < 0) else 0.0
    r = optimize.minimize_scalar(lambda y: -f(y), bounds=(0.0, ypk + 10.0 * scale + 10.0 * tau),
                                 method="bounded", options=dict(xatol=1e-10 * (scale + tau)))
    ym = float(r.x)
    fmax = max(f(ym), f(0.0))
    cuts = [0.0] + [c for c in (ym - 2 * scale, ym, ym + 2 * scale, ym + 8 * scale) if c > 0]
    cuts = sorted(set(cuts)) + [ym + 80.0 * scale + 80.0 * tau]
    val = sum(integrate.quad(lambda y: math.exp(f(y) - fmax), lo, hi, epsabs=0.0,
                             epsrel=1e-13, limit=400)[0] for lo, hi in zip(cuts, cuts[1:]))
    return math.log(val) + fmax + nu * math.log(tau) - A * tau - B * tau * tau


def _log_frac_radial0(nu, A, B):
    A, B = np.broadcast_arrays(np.asarray(A, dtype=float), np.asarray(B, dtype=float))
    out = np.full(A.shape, np.nan)
    ok = (B > 0) | ((B == 0) & (A > 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(B > 0, A / np.sqrt(2.0 * np.where(B > 0, B, 1.0)), np.inf)
    lag = ok & (z >= ALPHA_SWITCH)
    pcf = ok & ~lag
    if lag.any():
        a, b = A[lag], B[lag]
        eps = b / (a * a)
        u, w = _genlag(float(nu))
        s = np.log(np.exp(-eps[:, None] * u[None, :] ** 2) @ w)
        out[lag] = s - (nu + 1.0) * np.log(a)
    if pcf.any():
        zz, b = z[pcf], B[pcf]
        d, _ = sc.pbdv(-nu - 1.0, zz)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[pcf] = (sc.gammaln(nu + 1.0) - 0.5 * (nu + 1.0) * np.log(2.0 * b)
                        + 0.25 * zz * zz + np.log(d))
    return out


def _log_rays(p, nu, j, u, tau=0.0):
    return j * np.log(np.where(u > 0, u, 1e-300)) * (j > 0) + log_frac_radial(
        nu, *ray_coefficients(p, u), tau)


def log_wedge(p, s, nu, j=0, rtol=1e-11, tau=0.0):
    """``log int_0^s u^j I_nu(A(u), B(u); tau) du`` (``p = (ln, lnn, lt, ltt, lc)``): the log
    of ``Z`` (``j = 0``, ``nu = 1 - kappa``) and of the wedge moments ``<xn^i xt^j> Z``
    (``nu = 1 - kappa + i + j``), on ``xn >= tau``. ``nan`` where not normalizable."""
    if not nu > -1:
        return math.nan
    vals = []
    for n in (N_GL, N_GL // 2):
        x, w = _gl(n)
        u = 0.5 * s * (x + 1.0)
        lv = _log_rays(p, nu, j, u, tau)
        if not np.all(np.isfinite(lv)):
            return math.nan
        vals.append(float(sc.logsumexp(lv, b=0.5 * s * w)))
    if abs(vals[0] - vals[1]) <= rtol:
        return vals[0]
    return _log_wedge_adaptive(p, s, nu, j, tau, rtol)


def _log_wedge_adaptive(p, s, nu, j, tau, rtol, levels=40):
    """The ray integral by vectorized adaptive Gauss-Legendre: 8 panels, each integrated by
    the 16-node rule and checked against the 8-node rule; a panel whose two estimates differ
    by more than ``rtol / 4`` of the running total is halved (all panels of one level in one
    array call of the kernel)."""
    x16, w16 = _gl(16)
    x8, w8 = _gl(8)
    lo = np.linspace(0.0, s, 9)[:-1]
    hi = lo + s / 8
    kept = []
    for _ in range(levels):
        mid, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        l16 = _log_rays(p, nu, j, mid[:, None] + h[:, None] * x16, tau)
        l8 = _log_rays(p, nu, j, mid[:, None] + h[:, None] * x8, tau)
        if not (np.all(np.isfinite(l16)) and np.all(np.isfinite(l8))):
            return math.nan
        i16 = sc.logsumexp(l16, b=h[:, None] * w16, axis=1)
        i8 = sc.logsumexp(l8, b=h[:, None] * w8, axis=1)
        total = float(sc.logsumexp(np.concatenate(kept + [i16])))
        err = np.abs(np.exp(i16 - total) - np.exp(i8 - total))
        ok = (err <= 0.25 * rtol) | (h <= 1e-15 * s)
        kept.append(i16[ok])
        if ok.all():
            break
        lo, hi = lo[~ok], hi[~ok]
        mid = 0.5 * (lo + hi)
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
    return float(sc.logsumexp(np.concatenate(kept)))
