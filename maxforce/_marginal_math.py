r"""The maximum-entropy marginal's closed forms in log space, for :mod:`maxforce.marginal`.

The density ``p(x) = exp(-la x - lb x^2)/Z`` on ``[0, inf)`` (paper, Eqs. 21, 22; the
normalisation of Eq. 27 with its misprint corrected, see :mod:`maxforce.marginal`) in its two
stable representations: the standardised truncated normal with truncation point
``alpha = la / sqrt(2 lb)`` below :data:`~maxforce._radial.ALPHA_SWITCH`, and the perturbed
exponential ``exp(-u - eps u^2)``, ``u = la x``, ``eps = lb/la^2``, above it (exact at
``lb = 0``). Here: the log density, log sf and log cdf in every regime (far regimes through
exact forms of the standardised variable), the cumulants, and the equations whose roots are
the multipliers of a given variance. Vectorized and broadcasting; no argument checks (the
distribution class checks its shapes before calling in).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc

from ._radial import ALPHA_SWITCH, eps_ratios, radial_moments
from ._special import LOG_SQRT_2PI, log1mexp, log_mills, log_mills_scalar, quotient_dd

__all__ = ["log_sf", "cumulants"]

_HALF_LOG_2PIE = 0.5 * (1.0 + math.log(2.0 * math.pi))
_TAYLOR = 1e-4  # below this hazard-scaled x, log sf uses its 3-term Taylor series
_SQRT2 = math.sqrt(2.0)
_LOG2 = math.log(2.0)
#: below this alpha the density is evaluated centred on its mode (:func:`_logpdf`)
_ALPHA_CENTRED = -8.0


# -- the far regimes: exact forms of the standardised variable ------------------
def _sqrt2b(b):
    """``sqrt(2 b)`` without the overflow of ``2 b`` (``b`` up to the largest double); the
    plain ``sqrt(2 b)`` (to the bit) wherever ``2 b`` is finite."""
    with np.errstate(over="ignore"):
        out = np.sqrt(2.0 * b)
    big = np.isposinf(out) & np.isfinite(b)
    if big.any():
        out = np.where(big, _SQRT2 * np.sqrt(b), out)
    return out


def _alpha(a, b):
    """The standardised truncation point ``alpha = a / sqrt(2 b)`` (``inf`` where b = 0)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return np.where(b > 0, a / _sqrt2b(b), np.inf)


def _zscore(x, a, b):
    """``z = (x - x0) sqrt(2 b)``, ``x0 = -a/(2 b)`` the mode, for ``b > 0``.

    ``z = alpha + x sqrt(2 b)`` cancels where the mode is far inside (``alpha << 0``,
    ``x`` near ``x0``): there ``x0`` is carried as a double-double (``hi + lo``, exact to
    about 2**-104), so ``x - hi`` is exact (Sterbenz) and ``z`` has a few ulp of relative
    error for every ``x``, however large ``x0 / sigma`` is."""
    hi, lo = quotient_dd(-0.5 * a, b)
    with np.errstate(invalid="ignore", over="ignore"):
        z = ((x - hi) - lo) * _sqrt2b(b)
    return np.where(np.isposinf(x), np.inf, z)     # x = inf beyond a mode at inf


def _log_c_centered(a, b):
    """``C`` with ``log p(x) = -b (x - x0)^2 - C`` for ``b > 0``: ``C = log Z - a^2/(4 b)
    = log sigma + log sqrt(2 pi) + log Phi(-alpha)`` (``R(alpha) = Phi(-alpha) sqrt(2 pi)
    e^{alpha^2/2}``), finite where ``log Z`` itself overflows (``alpha < -1e154``)."""
    with np.errstate(divide="ignore"):
        return -0.5 * (_LOG2 + np.log(b)) + LOG_SQRT_2PI + sc.log_ndtr(-_alpha(a, b))


def _logpdf(x, a, b):
    """``log p(x) = -a x - b x^2 - log Z`` (Eq. 21) for ``x >= 0``, every regime.

    With the mode far inside (``alpha < _ALPHA_CENTRED``) the three terms cancel (to
    ``O(1)`` from ``a^2/(4b) = alpha^2/2``); there the centered form ``-b (x - x0)^2 - C``
    (:func:`_log_c_centered`, ``x - x0`` exact as in :func:`_zscore`) is used: a few ulp for
    ``la`` down to -1e300. Above it the direct form loses at most ``alpha^2`` ulp (<= 1.4e-14)
    and is the faster one."""
    x, a, b = np.broadcast_arrays(np.asarray(x, float), np.asarray(a, float), np.asarray(b, float))
    shape = x.shape
    x, a, b = x.ravel(), a.ravel(), b.ravel()
    out = np.empty(x.shape)
    cen = (a < 0) & (b > 0) & (_alpha(a, b) < _ALPHA_CENTRED)
    with np.errstate(invalid="ignore", over="ignore"):
        if cen.any():
            ac, bc, xc = a[cen], b[cen], x[cen]
            hi, lo = quotient_dd(-0.5 * ac, bc)
            d = (xc - hi) - lo
            out[cen] = np.where(np.isposinf(xc), -np.inf,
                                -(bc * d) * d - _log_c_centered(ac, bc))
        dr = ~cen
        if dr.any():
            ad, bd, xd = a[dr], b[dr], x[dr]
            out[dr] = -ad * xd - bd * xd * xd - np.atleast_1d(radial_moments(ad, bd, 0)[0])
    return out.reshape(shape)


class _Regimes:
    """Per-parameter quantities shared by the methods (vectorized)."""

    __slots__ = ("a", "b", "alpha", "eps_side", "log_z")

    def __init__(self, a, b):
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        self.a, self.b = np.broadcast_arrays(a, b)
        self.alpha = _alpha(self.a, self.b)
        self.eps_side = self.alpha >= ALPHA_SWITCH
        self.log_z, _ = radial_moments(self.a, self.b, 0)
        self.log_z = np.asarray(self.log_z)


def _log1p_2eps_rho1(eps):
    """``log1p(2 eps rho_1(eps)) = -log(alpha R(alpha))`` with ``eps = 1/(2 alpha^2)``."""
    eps = np.asarray(eps, dtype=float)
    rho1 = eps_ratios(eps, 1)[0]
    return np.log1p(2.0 * eps * rho1)


def log_sf(x, a, b):
    """log P(X > x) for x >= 0, every regime (a, b broadcast with x)."""
    with np.errstate(over="ignore", invalid="ignore"):   # -inf where x (a + b x) overflows
        return _log_sf(x, a, b)


def _log_sf(x, a, b):
    a0, b0 = np.asarray(a, float), np.asarray(b, float)
    x, a, b = np.broadcast_arrays(np.asarray(x, float), a0, b0)
    shape = x.shape
    x, a, b = x.ravel(), a.ravel(), b.ravel()
    # one member for many forces (a fit's cdf on its data; scipy broadcasts the shapes to
    # the forces before they reach here): its regime and normalizer once, not per force
    if x.size > 1 and _one_member(a0, a) and _one_member(b0, b):
        return _log_sf_member(x, a[:1], b[:1]).reshape(shape)
    reg = _Regimes(a, b)
    out = np.empty_like(x)
    with np.errstate(over="ignore", invalid="ignore"):
        quad = a * x + b * x * x
    es = reg.eps_side
    if es.any():
        ae, be, xe = a[es], b[es], x[es]
        eps0 = be / ae / ae
        ap = ae + 2.0 * (be * xe)
        eps1 = be / ap / ap
        out[es] = (-quad[es] - np.log1p(2.0 * (be * xe / ae))
                   - _log1p_2eps_rho1(eps1) + _log1p_2eps_rho1(eps0))
    gs = ~es
    if gs.any():
        al = reg.alpha[gs]
        pos = al >= 0
        res = np.empty_like(al)
        if pos.any():
            w = x[gs][pos] * _sqrt2b(b[gs][pos])
            res[pos] = -quad[gs][pos] + log_mills(al[pos] + w) - log_mills(al[pos])
        neg = ~pos
        if neg.any():
            # the mode inside: z = (x - x0)/sigma, exactly where x0 is far from 0
            aln = al[neg]
            z = aln + x[gs][neg] * _sqrt2b(b[gs][neg])
            far = aln < _ALPHA_CENTRED
            if far.any():
                z[far] = _zscore(x[gs][neg][far], a[gs][neg][far], b[gs][neg][far])
            res[neg] = sc.log_ndtr(-z) - sc.log_ndtr(-aln)
        out[gs] = res
    small = _small_x(x, a, b)
    if small.any():
        out[small] = log1mexp(_logcdf_series(x[small], a[small], b[small], reg.log_z[small]))
    out[x <= 0] = 0.0
    out[x == math.inf] = -math.inf     # beyond every force (the eps side's terms gave inf - inf)
    return out.reshape(shape)


def _log_sf_member(x, a, b):
    """:func:`_log_sf` of one member (``a, b`` of size 1) at many ``x``: the same operations
    element for element (the member's regime, its ``sqrt(2 b)`` and its normalizer taken
    once on the size-1 arrays, broadcast), without the masked copies of ``x`` and of the
    parameters broadcast to it (the goodness of fit's PIT of 1e6 forces per replicate: 3x)."""
    reg = _Regimes(a, b)
    out = np.empty_like(x)
    with np.errstate(over="ignore", invalid="ignore"):
        if reg.eps_side[0]:
            quad = a * x + b * x * x
            eps0 = b / a / a
            ap = a + 2.0 * (b * x)
            eps1 = b / ap / ap
            out[:] = (-quad - np.log1p(2.0 * (b * x / a))
                      - _log1p_2eps_rho1(eps1) + _log1p_2eps_rho1(eps0))
        elif reg.alpha[0] >= 0:
            quad = a * x + b * x * x
            al = reg.alpha
            out[:] = -quad + log_mills(al + x * _sqrt2b(b)) - log_mills(al)
        else:
            al = reg.alpha
            z = (_zscore(x, a, b) if al[0] < _ALPHA_CENTRED else al + x * _sqrt2b(b))
            out[:] = sc.log_ndtr(-z) - sc.log_ndtr(-al)
    small = _small_x(x, a, b)
    if small.any():
        out[small] = log1mexp(_logcdf_series(x[small], a, b, reg.log_z))
    out[x <= 0] = 0.0
    out[x == math.inf] = -math.inf
    return out


def _one_member(given, flat):
    """Whether the parameter array ``flat`` (``given`` broadcast and raveled) holds one value."""
    if given.size <= 1:
        return flat.size > 0
    return flat.size > 0 and bool(flat.min() == flat[0] == flat.max())


def _small_x(x, a, b):
    """Where x is so small against every scale that the series of the cdf is exact."""
    with np.errstate(over="ignore", invalid="ignore"):
        return x * (np.abs(a) + np.sqrt(b)) < _TAYLOR


def _logcdf_series(x, a, b, log_z):
    """log cdf(x) = -log Z + log(integral_0^x exp(-a t - b t^2) dt), 4-term series in x,
    written in ``u = a x``, ``v = b x^2`` (both small here) so that no power of ``a``
    overflows."""
    u = a * x
    v = b * x * x
    ser = -u / 2.0 + (u * u / 2.0 - v) / 3.0 + (u * v - u**3 / 6.0) / 4.0
    with np.errstate(divide="ignore"):
        return -log_z + np.log(x) + np.log1p(ser)


def _logcdf(x, a, b):
    """log P(X <= x) for x >= 0, relative accuracy down to the smallest x."""
    x, a, b = np.broadcast_arrays(np.asarray(x, float), np.asarray(a, float), np.asarray(b, float))
    shape = x.shape
    x, a, b = x.ravel(), a.ravel(), b.ravel()
    out = np.atleast_1d(log1mexp(log_sf(x, a, b)))
    alpha = _alpha(a, b)
    small = _small_x(x, a, b)
    # deep in the lower tail of a Gaussian centred far inside (alpha << 0):
    # Phi(z) - Phi(alpha) through Mills ratios, nothing underflows; z = (x - x0)/sigma
    # exactly (_zscore), and a x + b x^2 = x (a + b x) with a + b x in (a, a/2) there
    cand = np.flatnonzero((alpha < -5.0) & ~small)
    if cand.size:
        with np.errstate(over="ignore", invalid="ignore"):
            z = alpha[cand] + x[cand] * _sqrt2b(b[cand])
        far = alpha[cand] < _ALPHA_CENTRED
        if far.any():
            z[far] = _zscore(x[cand][far], a[cand][far], b[cand][far])
        sel = z < -5.0
        low = cand[sel]
        al, zl, xl = alpha[low], z[sel], x[low]
        with np.errstate(over="ignore", invalid="ignore"):
            d = xl * (a[low] + b[low] * xl) + log_mills(-al) - log_mills(-zl)
            v = sc.log_ndtr(zl) + log1mexp(np.minimum(d, 0.0)) - sc.log_ndtr(-al)
        # z = -inf: the mode beyond the largest double (log cdf below -1e308 at any finite x)
        out[low] = np.where(np.isneginf(zl), -np.inf, v)
    if small.any():
        log_z, _ = radial_moments(a[small], b[small], 0)
        out[small] = _logcdf_series(x[small], a[small], b[small], log_z)
    out[x <= 0] = -np.inf
    return out.reshape(shape)


def _flat(a, b):
    """Broadcast and flatten ``(a, b)``; also the standardised truncation point
    ``alpha = a / sqrt(2 b)`` (``inf`` for the exponential, ``b == 0``)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    shape = a.shape
    a, b = a.ravel(), b.ravel()
    return a, b, _alpha(a, b), shape


def cumulants(a, b, kmax=4):
    """Mean and cumulants kappa_2..kappa_kmax (kmax <= 4) of x, stable in every regime."""
    mean, mu, s = _scaled_cumulants(a, b, kmax)
    with np.errstate(over="ignore", invalid="ignore"):
        mean = mean * s
        for k in range(2, kmax + 1):
            sk = s**k
            ok = np.isfinite(sk) & (sk > 0)
            if ok.all():
                mu[k] = mu[k] * sk
            else:                       # s^k alone over/underflows where kappa_k may not
                rep = mu[k].copy()
                for _ in range(k):
                    rep = rep * s
                mu[k] = np.where(ok, mu[k] * sk, rep)
    return mean, mu


def _scaled_cumulants(a, b, kmax=4):
    """``(mean/s, kappa_k/s^k, s)`` with ``s`` the distribution's own scale (``1/a`` near
    the exponential, ``sigma = 1/sqrt(2b)`` otherwise): the standardized values are O(1)
    and never over- or underflow, so skewness and kurtosis come from them even where
    ``s^k`` does (``la = 1e300``: the variance underflows, the skewness is still 2)."""
    a, b, alpha, shape = _flat(a, b)
    mean = np.empty_like(a)
    mu = np.zeros((kmax + 1, a.size))
    scale = np.empty_like(a)
    expo = b == 0
    if expo.any():
        # the exponential: mean 1/a, cumulants (k-1)!/a^k (inf, not nan, for subnormal a)
        with np.errstate(divide="ignore", over="ignore"):
            scale[expo] = 1.0 / a[expo]
        mean[expo] = 1.0
        for k in range(2, kmax + 1):
            mu[k, expo] = math.factorial(k - 1)
    pos = (alpha >= 0) & ~expo
    if pos.any():
        # moments of x / s with s the distribution's own scale (1/a near the exponential,
        # sigma = 1/sqrt(2b) otherwise: both O(1) there)
        ap, bp = a[pos], b[pos]
        with np.errstate(divide="ignore", over="ignore"):
            s = np.where(alpha[pos] >= ALPHA_SWITCH, 1.0 / ap, 1.0 / _sqrt2b(bp))
        _, m = radial_moments(ap * s, bp * s * s, kmax)
        m1 = m[1]
        mean[pos] = m1
        scale[pos] = s
        for k in range(2, kmax + 1):
            c = sum(math.comb(k, j) * m[j] * (-m1) ** (k - j) for j in range(k + 1))
            if k == 4:
                c = c - 3.0 * mu[2, pos] ** 2
            mu[k, pos] = c
    neg = ~pos & ~expo
    if neg.any():
        # cumulants of z > alpha: k1 = lam, k2 = 1 - lam', k3 = lam'', k4 = -lam'''
        # (lam the inverse Mills ratio, r = lam - alpha): exact, and no cancellation
        # for alpha < 0, where they are exponentially small beyond the variance
        al = alpha[neg]
        sig = 1.0 / _sqrt2b(b[neg])
        lam = np.exp(-log_mills(al))
        r = lam - al
        scale[neg] = sig
        with np.errstate(over="ignore", invalid="ignore"):
            mean[neg] = r
            # k3, k4 ~ exp(-alpha^2/2): 0 where lam underflows (alpha < -38), where
            # r^3 alone would overflow for |alpha| > ~1e100 (and k2 is 1)
            tiny = lam == 0.0
            k2 = np.where(tiny, 1.0, 1.0 - lam * r)
            cum = [None, None, k2,
                   np.where(tiny, 0.0, lam * (r * r + lam * r - 1.0)),
                   np.where(tiny, 0.0, -lam * (r**3 + 4.0 * lam * r * r + lam * lam * r
                                               - 3.0 * r - lam))]
            for k in range(2, kmax + 1):
                mu[k, neg] = cum[k]
    return mean.reshape(shape), mu.reshape((kmax + 1,) + shape), scale.reshape(shape)


# -- the root of Eq. 24, in two stable variables -------------------------------
def _h_gauss(al, t):
    """log(var/mean^2) - t of the standardised truncated normal at truncation alpha."""
    m, mu = cumulants(al, 0.5, 2)
    return np.log(mu[2]) - 2.0 * np.log(m) - t


def _h_eps(le, t):
    """log(1 - var/mean^2) - t of exp(-u - eps u^2), eps = exp(le), cancellation-free:
    1 - sigma2 = 4 eps (rho3 (1 + 2 eps rho3) - 2) / (1 + 2 eps rho3)^2."""
    eps = np.exp(le)
    r3 = eps_ratios(eps, 3)[2]
    q = 1.0 + 2.0 * eps * r3
    return np.log(4.0 * eps) + np.log(r3 * q - 2.0) - 2.0 * np.log(q) - t


def _h_gauss_scalar(al, t):
    """Scalar twin of :func:`_h_gauss` (the same formulas, without array overhead)."""
    lam = math.exp(-log_mills_scalar(al))
    r = lam - al
    v = 1.0 - lam * r if al < 0 else (1.0 - al * r) - r * r
    return math.log(v) - 2.0 * math.log(r) - t


def _alpha_lo(s2):
    return np.minimum(-2.0 / np.sqrt(s2) - 10.0, -10.0)


def _gauss_multipliers(al):
    """Eq. 25 at alpha = sqrt(2) y: la = alpha r, lb = r^2/2 with r = lambda(alpha) - alpha."""
    m, _ = cumulants(al, 0.5, 1)
    return al * m, 0.5 * m * m


def _eps_multipliers(eps):
    rho1 = eps_ratios(eps, 1)[0]
    return rho1, eps * rho1 * rho1
