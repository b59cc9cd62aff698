"""Log-space kernels shared by the marginal and the joint distributions.

Everything here concerns the one-sided integrals

    I_k(a, b) = integral_0^inf x**k exp(-a*x - b*x**2) dx,   b >= 0,

which are the partition function (k = 0) and the moments of the maxent
marginal, and, along each ray of the Coulomb wedge, the closed-form radial
integrals of the joint. Three regimes need three representations:

* ``b == 0`` (the exponential, ``a > 0``): ``I_k = k! / a**(k+1)`` exactly.
* ``alpha = a / sqrt(2 b) >= ALPHA_SWITCH`` (near-exponential, deep right-tail
  truncation): in ``u = a x`` the weight is ``exp(-u - eps u**2)``, ``eps = b/a**2``,
  and the moment ratios ``rho_k = <u**k>/<u**(k-1)>`` obey the all-positive
  continued fraction ``rho_k = k / (1 + 2 eps rho_{k+1})`` (exact at ``eps = 0``).
  This is where ``a - sqrt`` style cancellations ruin the textbook formulas
  (and scipy.stats.truncnorm).
* ``alpha < ALPHA_SWITCH``: the standardised truncated normal, ``x = sigma w``,
  ``sigma = 1/sqrt(2b)``, ``I_0 = sigma * R(alpha)`` with ``R`` the Mills ratio,
  and moments by the (here stable) upward recursion
  ``<w**(k+1)> = k <w**(k-1)> - alpha <w**k>``.

All functions are vectorized and broadcast like numpy ufuncs.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc

__all__ = [
    "ALPHA_SWITCH",
    "log_mills",
    "inv_mills",
    "log1mexp",
    "logdiffexp",
    "log_radial",
    "radial_moment_ratios",
]

#: Above this standardised truncation point the continued-fraction (epsilon)
#: representation is used; below it the Mills-ratio recursion. Both are
#: accurate to a few ulp at the switch (measured in tests/test_special.py).
ALPHA_SWITCH = 2.0

_LOG_SQRT_PI_2 = 0.5 * math.log(math.pi / 2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_SQRT1_2 = math.sqrt(0.5)


def log_mills(t):
    """log R(t), the log Mills ratio ``R(t) = Q(t) / phi(t)`` of the standard normal.

    ``R(t) = sqrt(pi/2) erfcx(t/sqrt 2)``; for ``t < -1`` it is evaluated as
    ``log_ndtr(-t) + t**2/2 + log sqrt(2 pi)`` so that nothing overflows.
    """
    t = np.asarray(t, dtype=float)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        hi = _LOG_SQRT_PI_2 + np.log(sc.erfcx(t * _SQRT1_2))
        lo = sc.log_ndtr(-t) + 0.5 * t * t + _LOG_SQRT_2PI
    out = np.where(t >= -1.0, hi, lo)
    return out[()] if out.ndim == 0 else out


def inv_mills(t):
    """The inverse Mills ratio ``lambda(t) = phi(t)/Q(t)``: the hazard of N(0,1) at t."""
    return np.exp(-log_mills(t))


def log1mexp(x):
    """``log(1 - exp(x))`` for ``x <= 0``, accurate over the whole range (Maechler 2012)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(x > -math.log(2.0), np.log(-np.expm1(x)), np.log1p(-np.exp(x)))
    return out[()] if out.ndim == 0 else out


def logdiffexp(a, b):
    """``log(exp(a) - exp(b))`` for ``a >= b``; ``-inf`` where they are equal."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(invalid="ignore"):
        out = a + log1mexp(np.where(np.isneginf(b), -np.inf, b - a))
    return out


def _cf_depth(alpha_min: float) -> int:
    # Terms needed for ~1e-16 in the continued fraction (measured against mpmath).
    if alpha_min < 3.0:
        return 140
    if alpha_min < 5.0:
        return 60
    if alpha_min < 10.0:
        return 30
    return 16


def _eps_ratios(eps, kmax, alpha_min):
    """``rho_k = <u^k>/<u^(k-1)>`` for the weight ``exp(-u - eps u^2)``, k = 1..kmax.

    Backward evaluation of ``rho_k = k / (1 + 2 eps rho_{k+1})`` from a depth
    where the tail no longer matters: every operation adds positive numbers.
    """
    depth = _cf_depth(alpha_min)
    r = np.zeros_like(eps)
    out = np.empty((kmax,) + np.shape(eps))
    for j in range(kmax + depth, 0, -1):
        r = j / (1.0 + 2.0 * eps * r)
        if j <= kmax:
            out[j - 1] = r
    return out


def radial_moment_ratios(a, b, kmax: int):
    """Normalised moments of the one-sided weight ``exp(-a x - b x^2)`` on ``[0, inf)``.

    Returns ``(log_I0, m)`` where ``log_I0 = log I_0(a, b)`` and ``m`` has shape
    ``(kmax + 1,) + broadcast shape`` with ``m[k] = <x**k> = I_k / I_0``.
    Requires ``b >= 0`` and, where ``b == 0``, ``a > 0`` (not checked here).
    """
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    shape = a.shape
    a = a.ravel()
    b = b.ravel()
    n = a.size
    log_i0 = np.empty(n)
    m = np.empty((kmax + 1, n))
    m[0] = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        sb = np.sqrt(2.0 * b)
        alpha = np.where(b > 0, a / sb, np.inf)
    eps_side = alpha >= ALPHA_SWITCH
    if eps_side.any():
        ae = a[eps_side]
        eps = b[eps_side] / ae / ae        # not / (ae * ae): that underflows for tiny a
        finite_alpha = alpha[eps_side]
        rho = _eps_ratios(eps, max(kmax, 1), float(finite_alpha.min()))
        # I_0 = (1/a) * 1/(1 + 2 eps rho_1)
        log_i0[eps_side] = -np.log(ae) - np.log1p(2.0 * eps * rho[0])
        acc = np.ones_like(ae)
        for k in range(1, kmax + 1):
            acc = acc * rho[k - 1] / ae
            m[k, eps_side] = acc
    gs = ~eps_side
    if gs.any():
        al = alpha[gs]
        sig = 1.0 / sb[gs]
        lm = log_mills(al)
        log_i0[gs] = np.log(sig) + lm
        if kmax >= 1:
            # <w> = lambda(alpha) - alpha: no cancellation below the switch
            w_prev, w_cur = np.ones_like(al), np.exp(-lm) - al
            scale = sig
            m[1, gs] = w_cur * scale
            for k in range(1, kmax):
                w_prev, w_cur = w_cur, k * w_prev - al * w_cur
                scale = scale * sig
                m[k + 1, gs] = w_cur * scale
    log_i0 = log_i0.reshape(shape)
    m = m.reshape((kmax + 1,) + shape)
    if log_i0.ndim == 0:
        log_i0 = log_i0[()]
    return log_i0, m


def log_radial(k: int, a, b):
    """``log integral_0^inf x**k exp(-a x - b x**2) dx``, stable in every regime.

    Parameters
    ----------
    k : int
        Non-negative power.
    a, b : array_like
        Coefficients, ``b >= 0``; where ``b == 0``, ``a > 0`` (the exponential,
        ``log(k!/a**(k+1))``).
    """
    k = int(k)
    log_i0, m = radial_moment_ratios(a, b, k)
    out = log_i0 + np.log(m[k])
    return out[()] if np.ndim(out) == 0 else out
