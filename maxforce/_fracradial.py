r"""Fractional radial integrals (private) for the ``<log xn>`` extension of the joint:

    I_nu(A, B) = integral_0^inf x**nu exp(-A x - B x**2) dx,   nu > -1, B >= 0 (A > 0 at B = 0),

returned as ``log I_nu``, and the wedge integral ``log Z`` of
``xn^(nu-1) exp(-lam . T)`` over ``0 <= xt <= s xn`` in the ray variable ``u = xt/xn``.

Two representations, switched (as the integer kernel :mod:`maxforce._radial`) at
``z = A / sqrt(2 B) = ALPHA_SWITCH``:

* ``z < ALPHA_SWITCH``: ``I_nu = Gamma(nu+1) (2B)^(-(nu+1)/2) exp(z^2/4) D_{-nu-1}(z)``
  with the parabolic cylinder function ``D`` (:func:`scipy.special.pbdv`; ``log I_nu`` within 1e-12 of mpmath at the
  points of tests/test_jointext.py, -0.95 <= nu <= 2.5, both branches);
* ``z >= ALPHA_SWITCH`` (near-exponential, ``B = 0`` included): in ``u = A x``,
  ``I_nu = A^(-nu-1) integral u^nu e^-u exp(-eps u^2) du``, ``eps = B/A^2 <= 0.08``, by the
  generalized Gauss-Laguerre rule of weight ``u^nu e^-u`` (the smooth factor is entire;
  exact at ``eps = 0``).

The wedge integral ``Z = int_0^s du I_nu(A(u), B(u))``, ``A(u) = ln + lt u``,
``B(u) = lnn + lc u + ltt u^2``, is a Gauss-Legendre sum in log space, checked against the
rule of half the order; where they differ by more than ``rtol`` it is adaptive
(:func:`scipy.integrate.quad`).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy import integrate, special as sc

from ._radial import ALPHA_SWITCH

__all__ = ["log_frac_radial", "log_wedge", "N_LAG", "N_GL"]

#: generalized Gauss-Laguerre nodes of the near-exponential branch
N_LAG = 48
#: Gauss-Legendre nodes of the ray integral (checked against N_GL // 2)
N_GL = 64


@functools.lru_cache(maxsize=256)
def _genlag(nu):
    return sc.roots_genlaguerre(N_LAG, nu)


@functools.lru_cache(maxsize=4)
def _gl(n):
    return np.polynomial.legendre.leggauss(n)


def log_frac_radial(nu, A, B):
    """``log I_nu(A, B)`` for arrays ``A, B`` (broadcast) and scalar ``nu > -1``; ``nan``
    where not normalizable (``B < 0``, or ``B = 0`` with ``A <= 0``)."""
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


def _log_rays(p, nu, j, u):
    ln, lnn, lt, ltt, lc = p
    return j * np.log(np.where(u > 0, u, 1e-300)) * (j > 0) + log_frac_radial(
        nu, ln + lt * u, lnn + lc * u + ltt * u * u)


def log_wedge(p, s, nu, j=0, rtol=1e-11):
    """``log int_0^s u^j I_nu(A(u), B(u)) du`` (``p = (ln, lnn, lt, ltt, lc)``): the log of
    ``Z`` (``j = 0``, ``nu = 1 - kappa``) and of the wedge moments ``<xn^i xt^j> Z``
    (``nu = 1 - kappa + i + j``). ``nan`` where not normalizable."""
    if not nu > -1:
        return math.nan
    vals = []
    for n in (N_GL, N_GL // 2):
        x, w = _gl(n)
        u = 0.5 * s * (x + 1.0)
        lv = _log_rays(p, nu, j, u)
        if not np.all(np.isfinite(lv)):
            return math.nan
        vals.append(float(sc.logsumexp(lv, b=0.5 * s * w)))
    if abs(vals[0] - vals[1]) <= rtol:
        return vals[0]
    # adaptive, scaled by the fixed rule's estimate
    ref = vals[0]
    f = lambda v: math.exp(float(_log_rays(p, nu, j, np.array([v]))[0]) - ref)  # noqa: E731
    val, _ = integrate.quad(f, 0.0, s, epsabs=0.0, epsrel=1e-13, limit=400)
    return ref + math.log(val) if val > 0 else math.nan
