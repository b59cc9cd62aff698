r"""The literature's competing forms of the contact-force distribution.

The introduction of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and
S. Roy, *Force Distributions in Frictional Granular Media* (the paper this package
implements) lists the forms a measured force distribution is compared against. Each
is here a scipy-style distribution of the mean-normalized force ``x`` on
``[0, inf)`` (``scale=`` gives force units), and a family object following
:class:`maxforce.families.Family` (windowed likelihood, fit, Bayesian sampling):

* the exponential, ``exp(-x)`` (the maxent marginal with the mean alone):
  :data:`scipy.stats.expon`;
* the q-model (the paper's Eq. 3), ``k^k x^(k-1) exp(-k x) / Gamma(k)``: the gamma
  distribution with mean 1 (:data:`qmodel`); ``k = 1`` is the exponential;
* Radjai–Roux (the paper's Eqs. 1-2), ``x^alpha`` below 1 and ``exp(beta (1 - x))``
  above, continuous at 1 (:data:`radjai_roux`, ``alpha > -1``, ``beta > 0``); its mean
  is 1 exactly when ``beta = sqrt((alpha + 1)(alpha + 2))``;
* Blair et al. (the paper's Eq. 4), ``a (1 - b exp(-c x^2)) exp(-d x)`` with ``a`` the
  normalizer (:data:`blair`, ``b <= 1``, ``c, d > 0``); ``b = 1, c -> 0`` tends to
  ``c x^2 exp(-d x)``, the gamma with ``k = 3``, and every method stays exact there.

Closed forms (all in log space where they can cancel):

* Radjai–Roux: ``Z = 1/(alpha+1) + 1/beta``; the weights below and above 1 are
  ``w_lo = beta/(alpha+1+beta)``, ``w_hi = (alpha+1)/(alpha+1+beta)``, so
  ``cdf(x<1) = w_lo x^(alpha+1)``, ``sf(x>=1) = w_hi exp(beta(1-x))`` and
  ``<x^n> = w_lo (alpha+1)/(alpha+n+1) + w_hi sum_j n!/(n-j)! beta^-j``.
* Blair: with ``y = d/(2 sqrt c)``, ``J = sqrt(pi) erfcx(y)/(2 sqrt c) =
  int exp(-c x^2 - d x)`` and ``K = 1/d - J = g(y)/(2 sqrt c)``, ``g(y) = 1/y - sqrt(pi)
  erfcx(y)`` (an asymptotic series for ``y >= 7``, where the difference cancels),
  ``Z = (1-b)/d + b K`` for ``b >= 0`` (a sum of positive terms) and ``1/d - b J`` for
  ``b < 0``. The survival function is ``exp(-d x) [1/d - b exp(-c x^2) J(y')] / Z`` with
  ``y' = y + sqrt(c) x``, rearranged into positive terms the same way.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc
from scipy import stats

from .errors import NotNormalizable
from .marginal import maxent_marginal

__all__ = ["qmodel", "qmodel_gen", "radjai_roux", "radjai_roux_gen", "blair", "blair_gen",
           "exponential"]

#: The exponential form: scipy's own (mean 1 at ``scale=1``).
exponential = stats.expon

_SQRT_PI = math.sqrt(math.pi)
_Y_SERIES = 7.0     # from here on g(y) and the Blair moments come from their asymptotic series
_N_SERIES = 40


def _check_shapes(who, rule, ok, **shapes):
    """Invalid shape parameters raise :class:`~maxforce.errors.NotNormalizable` (the rule
    of every maxforce family, the maxent marginal's included) naming them, instead of
    scipy's ``nan``; returns the all-true array scipy's ``_argcheck`` expects."""
    if np.ma.isMaskedArray(ok) or any(np.ma.isMaskedArray(v) for v in shapes.values()):
        raise NotNormalizable(f"{who}: masked shape parameters are not supported (pass the "
                              "unmasked values, e.g. arr.compressed())", params=shapes)
    ok = np.asarray(ok, dtype=bool)
    if not ok.all():
        bad = {k: (np.broadcast_to(np.asarray(v, float), ok.shape)[~ok] if ok.ndim else float(v))
               for k, v in shapes.items()}
        bad = {k: (v.tolist() if np.ndim(v) else v) for k, v in bad.items()}
        vals = ", ".join(f"{k}={v}" for k, v in bad.items())
        raise NotNormalizable(f"{who}: {rule}; got {vals}", params=bad)
    return np.ones(ok.shape, dtype=bool)


class _CheckedFreeze:
    """Mixin: freezing checks the shapes at once (as the maxent marginal's constructor)."""

    def freeze(self, *args, **kwds):
        frozen = super().freeze(*args, **kwds)
        shapes, _, _ = self._parse_args(*args, **kwds)
        self._argcheck(*shapes)
        return frozen


# --------------------------------------------------------------------------- q-model
_STIRLING = (1.0 / 12, -1.0 / 360, 1.0 / 1260, -1.0 / 1680, 1.0 / 1188, -691.0 / 360360,
             1.0 / 156, -3617.0 / 122400)
_K_STIRLING = 10.0    # from here on k log k - gammaln(k) from Stirling's series (<= 1e-16 abs.)


def _stirling_corr(k):
    """``gammaln(k) - ((k - 1/2) log k - k + log sqrt(2 pi))`` for ``k >= 10`` (Stirling's
    series, 8 terms: the next, ``< 1e-17`` there, is the error)."""
    k = np.asarray(k, dtype=float)
    with np.errstate(over="ignore", under="ignore", divide="ignore"):
        r = 1.0 / k
        r2 = r * r
        acc = np.zeros_like(k)
        for c in reversed(_STIRLING):
            acc = acc * r2 + c
        return acc * r


def _log1pmx(t):
    """``log(1 + t) - t`` for ``t > -1``, without the cancellation near 0: for ``|t| < 1/2``
    ``-t^2/(2 + t) + 2 sum_j s^(2j+1)/(2j+1)``, ``s = t/(2 + t)`` (``log1p(t) = 2 atanh(s)``;
    ``s^2 < 1/25``, 16 terms), else the direct difference."""
    t = np.asarray(t, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        sm = np.abs(t) < 0.5
        ts = np.where(sm, t, 0.0)
        sv = ts / (2.0 + ts)
        s2 = sv * sv
        acc = np.zeros_like(ts)
        for j in range(16, 0, -1):
            acc = acc * s2 + 1.0 / (2 * j + 1)
        series = -ts * ts / (2.0 + ts) + 2.0 * sv * s2 * acc
        return np.where(sm, series, np.log1p(t) - t)


def _qmodel_norm(k):
    """``k log k - gammaln(k)`` written as ``k + (1/2) log(k / 2 pi) - corr(k)`` for ``k >= 10``
    (the direct difference cancels to ``O(log k)`` from ``O(k log k)``: 7 digits lost at
    k = 1e9), so that the density's constant is exact for every ``k``."""
    k = np.asarray(k, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        big = k >= _K_STIRLING
        kb = np.where(big, k, _K_STIRLING)
        ks = np.where(big, 1.0, k)
        return np.where(big, 0.5 * np.log(kb / (2.0 * math.pi)) - _stirling_corr(kb),
                        ks * np.log(ks) - sc.gammaln(ks) - ks), big


def _qmodel_logpdf(x, k):
    """``log p(x) = k log k - gammaln(k) + (k - 1) log x - k x`` (Eq. 3) as
    ``[k log k - gammaln(k) - k] - log x + k (log x - x + 1)``, the last bracket
    ``log1pmx(x - 1)`` (:func:`_log1pmx`): exact for ``k`` up to 1e300, where the direct
    sum of terms of size ``k log k`` cancels to O(1)."""
    x, k = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(k, dtype=float))
    c, _ = _qmodel_norm(k)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lx = np.log(x)
        # log x - x + 1: log1pmx(x - 1) near 1 (x - 1 exact there), directly elsewhere
        # (x - 1 would round x away below 1/2)
        near = np.abs(x - 1.0) < 0.5
        L = np.where(near, _log1pmx(np.where(near, x - 1.0, 0.0)), lx - x + 1.0)
        out = c - lx + k * L
        # x = 0: the density is 0, finite (k = 1) or infinite; x = inf: 0
        zero = x == 0
        out = np.where(zero, np.where(k > 1, -np.inf, np.where(k == 1, 0.0, np.inf)), out)
        return np.where(np.isposinf(x), -np.inf, out)


def _log_q_tail(x, k, iters=400):
    """``log Q(k, k x)`` for ``x > 1`` deep in the upper tail, where ``gammaincc``
    underflows: ``Q(a, y) = y^a e^{-y} / Gamma(a) / (y + 1 - a - 1(1 - a)/(y + 3 - a - ...))``
    (Legendre's continued fraction, modified Lentz), the prefactor as ``log x + log p(x)``
    (:func:`_qmodel_logpdf`, exact for every ``k``). ``nan`` where it has not converged in
    ``iters`` terms (never silently a wrong number)."""
    a, y = k, k * x
    tiny = 1e-300
    bb = y + 1.0 - a
    c = np.full_like(y, 1.0 / tiny)
    d = 1.0 / np.where(np.abs(bb) < tiny, tiny, bb)
    h = d.copy()
    done = np.zeros(y.shape, dtype=bool)
    for i in range(1, iters + 1):
        an = -i * (i - a)
        bb = bb + 2.0
        d = an * d + bb
        d = 1.0 / np.where(np.abs(d) < tiny, tiny, d)
        c = bb + an / c
        c = np.where(np.abs(c) < tiny, tiny, c)
        de = d * c
        h = np.where(done, h, h * de)
        done |= np.abs(de - 1.0) < 1e-16
        if done.all():
            break
    out = np.log(x) + _qmodel_logpdf(x, k) + np.log(h)
    return np.where(done, out, np.nan)


def _log_p_head(x, k, iters=2000):
    """``log P(k, k x)`` for ``x < 1`` deep in the lower tail, where ``gammainc``
    underflows: ``P(a, y) = y^a e^{-y} / Gamma(a + 1) sum_n y^n / ((a+1)...(a+n))`` (terms
    falling by at least ``x``), the prefactor as ``log x + log p(x) - log k``; ``nan`` where
    ``iters`` terms do not converge (``x`` within ~1/sqrt(k) of 1 at huge ``k``)."""
    a, y = k, k * x
    term = np.ones_like(y)
    acc = np.ones_like(y)
    done = np.zeros(y.shape, dtype=bool)
    for n in range(1, iters + 1):
        term = term * y / (a + n)
        acc = acc + term
        done |= term < 1e-17 * acc
        if done.all():
            break
    out = np.log(x) + _qmodel_logpdf(x, k) - np.log(k) + np.log(acc)
    return np.where(done, out, np.nan)


class qmodel_gen(_CheckedFreeze, stats.rv_continuous):
    r"""The q-model force distribution (the paper's Eq. 3): a gamma law with mean 1.

    ``p(x) = k^k x^(k-1) exp(-k x) / Gamma(k)``, ``k > 0``; variance ``1/k``. ``k = 1`` is
    the exponential; large ``k`` approaches a narrow Gaussian at 1. Sufficient statistics
    of a sample: ``sum x`` and ``sum log x``.
    """

    def _argcheck(self, k):
        return _check_shapes("qmodel", "k must be finite and > 0 (k <= 0 is not normalizable "
                             "at x = 0)", (k > 0) & np.isfinite(k), k=k)

    def _shape_info(self):
        return [stats._distn_infrastructure._ShapeInfo("k", False, (0, np.inf), (False, False))]

    def _logpdf(self, x, k):
        return _qmodel_logpdf(x, k)

    def _pdf(self, x, k):
        return np.exp(self._logpdf(x, k))

    def _cdf(self, x, k):
        return sc.gammainc(k, k * x)

    def _sf(self, x, k):
        return sc.gammaincc(k, k * x)

    def _logsf(self, x, k):
        x, k = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(k, dtype=float))
        with np.errstate(divide="ignore", over="ignore", under="ignore"):
            q = sc.gammaincc(k, k * x)
            out = np.log(q)
        deep = (q < 1e-290) & (x > 1.0) & np.isfinite(x)
        if deep.any():            # where Q underflows: Legendre's continued fraction
            out[deep] = _log_q_tail(x[deep], k[deep])
        return out

    def _logcdf(self, x, k):
        x, k = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(k, dtype=float))
        with np.errstate(divide="ignore", over="ignore", under="ignore"):
            p = sc.gammainc(k, k * x)
            out = np.log(p)
        deep = (p < 1e-290) & (x > 0) & (x < 1.0)
        if deep.any():            # where P underflows: its power series
            out[deep] = _log_p_head(x[deep], k[deep])
        return out

    def _ppf(self, q, k):
        return sc.gammaincinv(k, q) / k

    def _isf(self, q, k):
        return sc.gammainccinv(k, q) / k

    def _stats(self, k):
        return 1.0, 1.0 / k, 2.0 / np.sqrt(k), 6.0 / k

    def _munp(self, n, k):
        return np.exp(sc.gammaln(k + n) - sc.gammaln(k) - n * np.log(k))

    def _entropy(self, k):
        return k + sc.gammaln(k) + (1.0 - k) * sc.digamma(k) - np.log(k)

    def _rvs(self, k, size=None, random_state=None):
        return random_state.standard_gamma(k, size) / k


qmodel = qmodel_gen(a=0.0, name="qmodel", shapes="k")


# --------------------------------------------------------------------------- Radjai-Roux
class radjai_roux_gen(_CheckedFreeze, stats.rv_continuous):
    r"""Radjai and Roux's form (the paper's Eqs. 1-2), normalized on ``[0, inf)``.

    ``p(x) = x^alpha / Z`` for ``x < 1`` and ``exp(beta (1 - x)) / Z`` for ``x >= 1``,
    ``Z = 1/(alpha + 1) + 1/beta``; ``alpha > -1`` (integrable at 0, ``alpha < 0`` is a
    divergent but integrable density), ``beta > 0``. Continuous at 1 by construction.
    """

    def _argcheck(self, alpha, beta):
        return _check_shapes("radjai_roux", "alpha must be finite and > -1 (x^alpha is not "
                             "integrable at 0 otherwise) and beta finite and > 0",
                             (alpha > -1) & (beta > 0) & np.isfinite(alpha) & np.isfinite(beta),
                             alpha=alpha, beta=beta)

    def _shape_info(self):
        I = stats._distn_infrastructure._ShapeInfo
        return [I("alpha", False, (-1, np.inf), (False, False)),
                I("beta", False, (0, np.inf), (False, False))]

    @staticmethod
    def _logw(alpha, beta):
        a1 = alpha + 1.0
        lse = np.logaddexp(np.log(a1), np.log(beta))
        return np.log(beta) - lse, np.log(a1) - lse, np.log(a1) + np.log(beta) - lse

    def _logpdf(self, x, alpha, beta):
        _, _, mlogz = self._logw(alpha, beta)
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = sc.xlogy(alpha, x)
        return np.where(x < 1, lo, beta * (1.0 - x)) + mlogz

    def _pdf(self, x, alpha, beta):
        return np.exp(self._logpdf(x, alpha, beta))

    def _logcdf(self, x, alpha, beta):
        lw_lo, lw_hi, _ = self._logw(alpha, beta)
        with np.errstate(divide="ignore"):
            lo = lw_lo + (alpha + 1.0) * np.log(x)
            hi = np.log1p(-np.exp(lw_hi + beta * (1.0 - np.maximum(x, 1.0))))
        return np.where(x < 1, lo, hi)

    def _logsf(self, x, alpha, beta):
        lw_lo, lw_hi, _ = self._logw(alpha, beta)
        with np.errstate(divide="ignore"):
            lo = np.log1p(-np.exp(lw_lo + (alpha + 1.0) * np.log(np.minimum(x, 1.0))))
        return np.where(x < 1, lo, lw_hi + beta * (1.0 - x))

    def _cdf(self, x, alpha, beta):
        return np.exp(self._logcdf(x, alpha, beta))

    def _sf(self, x, alpha, beta):
        return np.exp(self._logsf(x, alpha, beta))

    def _ppf(self, q, alpha, beta):
        lw_lo, lw_hi, _ = self._logw(alpha, beta)
        w_lo = np.exp(lw_lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.exp((np.log(q) - lw_lo) / (alpha + 1.0))
            hi = 1.0 - (np.log1p(-q) - lw_hi) / beta
        return np.where(q < w_lo, lo, hi)

    def _isf(self, q, alpha, beta):
        lw_lo, lw_hi, _ = self._logw(alpha, beta)
        w_hi = np.exp(lw_hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = 1.0 - (np.log(q) - lw_hi) / beta
            lo = np.exp((np.log1p(-q) - lw_lo) / (alpha + 1.0))
        return np.where(q <= w_hi, hi, lo)

    def _munp(self, n, alpha, beta):
        lw_lo, lw_hi, _ = self._logw(alpha, beta)
        n = int(n)
        tail = sum(math.factorial(n) / math.factorial(n - j) * beta ** (-float(j))
                   for j in range(n + 1))
        return np.exp(lw_lo) * (alpha + 1.0) / (alpha + n + 1.0) + np.exp(lw_hi) * tail

    def _entropy(self, alpha, beta):
        # -<log p> = log Z - alpha <log x; x<1> - beta <1 - x; x>=1>
        lw_lo, lw_hi, mlogz = self._logw(alpha, beta)
        # int_0^1 x^a log x dx = -1/(a+1)^2 ; int_1^inf (1-x) e^{b(1-x)} dx = -1/b^2
        e_log = -np.exp(mlogz) / (alpha + 1.0) ** 2
        e_lin = -np.exp(mlogz) / beta**2
        return -mlogz - alpha * e_log - beta * e_lin

    def _rvs(self, alpha, beta, size=None, random_state=None):
        return self._ppf(random_state.uniform(size=size), alpha, beta)


radjai_roux = radjai_roux_gen(a=0.0, name="radjai_roux", shapes="alpha, beta")


# --------------------------------------------------------------------------- Blair et al.
# Everything in t = d x, where the form is (1 - b exp(-gamma t^2)) exp(-t) with
# gamma = c / d^2 = 1/(4 y^2) alone: d is a pure scale. For y >= _Y_SERIES every dip term is
# gamma times an asymptotic series in z2 = 1/(2 y^2) = 2 gamma (which may underflow to 0:
# then the series is exactly its first term), and gamma itself is carried as log gamma =
# log c - 2 log d, so nothing underflows as c -> 0 (the gamma-3 limit at b = 1).
def _g(y):
    """``1/y - sqrt(pi) erfcx(y)`` for ``y > 0`` (= ``2 sqrt(c) int (1 - e^{-c x^2}) e^{-d x}``)."""
    y = np.asarray(y, dtype=float)
    out = np.empty_like(y)
    big = y >= _Y_SERIES
    sm = ~big
    out[sm] = 1.0 / y[sm] - _SQRT_PI * sc.erfcx(y[sm])
    if big.any():
        yb = y[big]
        out[big] = _series_s(0.5 / (yb * yb)) * 0.5 / (yb * yb * yb)
    return out


def _series_s(z2):
    """``S = (1 - sqrt(pi) y erfcx(y)) / z2 = sum_k>=1 (-1)^(k-1) (2k-1)!! z2^(k-1)``,
    ``z2 = 1/(2 y^2)`` (the asymptotic series, ``_N_SERIES`` terms; ``S -> 1`` as ``z2 -> 0``)."""
    z2 = np.asarray(z2, dtype=float)
    term = np.ones_like(z2)
    acc = term.copy()
    for k in range(2, _N_SERIES + 1):
        term = -term * (2 * k - 1) * z2
        acc = acc + term
    return acc


def _series_a(z2):
    """``A = sqrt(pi) y erfcx(y) = 1 - z2 S`` (the same series; ``A -> 1``)."""
    return 1.0 - z2 * _series_s(z2)


def _blair_parts(b, c, d):
    """``(log d, log gamma, y, big)`` of the parameters, broadcast."""
    b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (b, c, d)))
    with np.errstate(divide="ignore", over="ignore"):
        ld = np.log(d)
        lg = np.log(c) - 2.0 * ld
        y = 0.5 * np.exp(-0.5 * lg)
    return b, c, d, ld, lg, y, y >= _Y_SERIES


def _log_dip_mass(lg, y, big):
    """``log K_t``, ``K_t = int_0^inf (1 - e^{-gamma t^2}) e^{-t} dt = g(y)/(2 sqrt gamma)``;
    ``2 gamma S(y)`` in log space for ``y >= _Y_SERIES``."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        z2 = 2.0 * np.exp(lg)
        small = math.log(2.0) + lg + np.log(_series_s(np.where(big, z2, 0.0)))
        direct = np.log(_g(np.where(big, 1.0, y))) - math.log(2.0) - 0.5 * lg
    return np.where(big, small, direct)


def _blair_logz(b, c, d):
    """``log Z`` of the form in ``x`` (the module docstring's ``Z``)."""
    b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        lk = _log_dip_mass(lg, y, big)
        zp = np.logaddexp(np.log1p(-np.minimum(b, 1.0)), np.log(np.maximum(b, 0.0)) + lk)
        # b < 0: 1 - b J_t, J_t = sqrt(pi) erfcx(y) / (2 sqrt gamma) = A(y) in the series
        jt = np.where(big, _series_a(np.where(big, 2.0 * np.exp(lg), 0.0)),
                      _SQRT_PI * sc.erfcx(np.where(big, 1.0, y)) * y)
        zn = np.log1p(-b * jt)
    return np.where(b >= 0, zp, zn) - ld


def _log_h(x, b, c):
    """``log(1 - b exp(-c x^2))`` as a sum of terms of one sign: for ``0 <= b <= 1``,
    ``log((1 - b) + b (1 - e^{-u}))`` with ``log(1 - e^{-u}) = log u`` where ``u = c x^2``
    underflows (``b = 1``, ``c -> 0``: ``2 log x + log c``)."""
    x, b, c = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, b, c)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        u = c * x * x
        lu = np.where(u > 1e-300, np.log(-np.expm1(-u)), np.log(c) + 2.0 * np.log(x))
        pos = np.logaddexp(np.log1p(-np.minimum(b, 1.0)), np.log(np.maximum(b, 0.0)) + lu)
        neg = np.log1p(-b * np.exp(-u))
    return np.where(b >= 0, pos, neg)


def _blair_h(x, b, c):
    """``1 - b exp(-c x^2)``, written as a sum of terms of one sign for ``0 <= b <= 1``."""
    return (1.0 - b) - b * np.expm1(-c * x * x)


class blair_gen(_CheckedFreeze, stats.rv_continuous):
    r"""The form of Blair et al. (the paper's Eq. 4), normalized on ``[0, inf)``.

    ``p(x) = (1 - b exp(-c x^2)) exp(-d x) / Z``, ``b <= 1`` (so the density is >= 0 at
    0), ``c > 0``, ``d > 0``; ``Z`` is the module docstring's. ``b = 1`` vanishes
    quadratically at 0; ``b = 1, c -> 0`` tends to the gamma with ``k = 3`` and rate ``d``.
    """

    def _argcheck(self, b, c, d):
        return _check_shapes("blair", "b must be finite and <= 1 (b > 1 makes the density "
                             "negative near 0), c and d finite and > 0",
                             (b <= 1) & (c > 0) & (d > 0) & np.isfinite(b) & np.isfinite(c)
                             & np.isfinite(d), b=b, c=c, d=d)

    def _shape_info(self):
        I = stats._distn_infrastructure._ShapeInfo
        return [I("b", False, (-np.inf, 1), (False, True)),
                I("c", False, (0, np.inf), (False, False)),
                I("d", False, (0, np.inf), (False, False))]

    def _logpdf(self, x, b, c, d):
        return _log_h(x, b, c) - d * x - _blair_logz(b, c, d)

    def _pdf(self, x, b, c, d):
        return np.exp(self._logpdf(x, b, c, d))

    def _logsf(self, x, b, c, d):
        x, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, b, c, d)))
        b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t = d * x
            gt = c * x / d                           # gamma t
            u = c * x * x                            # gamma t^2
            q = 1.0 + 2.0 * gt
            # the dip's tail in t: e^t int_t^inf (1 - e^{-gamma s^2}) e^{-s} ds = gamma Q
            # (small gamma: Q = 2t/q + 2 S(y1)/q^3 + A(y1) t^2 phi(u)/q, y1 = y q,
            # phi(u) = (1 - e^{-u})/u); else the direct form of the module docstring
            z21 = np.where(big, 2.0 * np.exp(lg) / (q * q), 0.0)
            phi = np.where(u > 1e-300, -np.expm1(-u) / u, 1.0)
            qs = (2.0 * t / q + 2.0 * _series_s(z21) / q**3
                  + _series_a(z21) * (t * phi) * t / q)
            lq_small = lg + np.log(qs)
            sq = np.sqrt(np.exp(lg))
            y1 = np.where(big, 1.0, y + sq * t)
            j1 = _SQRT_PI * sc.erfcx(y1) / (2.0 * sq)
            qd = 2.0 * gt / q + _g(y1) / (2.0 * sq) - j1 * np.expm1(-u)
            lq = np.where(big, lq_small, np.log(qd))
            inner_p = np.logaddexp(np.log1p(-np.minimum(b, 1.0)), np.log(np.maximum(b, 0.0)) + lq)
            # b < 0: 1 - b e^{-u} J_t(y1), J_t(y1) = A(y1)/q (series) or the direct form
            jt1 = np.where(big, _series_a(z21) / q, j1)
            inner_n = np.log1p(-b * np.exp(-u) * jt1)
            out = -t + np.where(b >= 0, inner_p, inner_n) - (_blair_logz(b, c, d) + ld)
        return np.minimum(out, 0.0)

    def _sf(self, x, b, c, d):
        return np.exp(self._logsf(x, b, c, d))

    def _cdf(self, x, b, c, d):
        return -np.expm1(self._logsf(x, b, c, d))

    def _logcdf(self, x, b, c, d):
        with np.errstate(divide="ignore"):
            return np.log(self._cdf(x, b, c, d))

    def _munp(self, n, b, c, d):
        n = int(n)
        b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
        # in t = d x: <x^n> = (num_t / Z_t) / d^n, num_t = (1-b) n! + b M_n (b >= 0) or
        # n! - b I_n (b < 0); M_n = int t^n (1 - e^{-gamma t^2}) e^{-t}, I_n = n! - M_n
        fact = math.factorial(n)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            gam = np.exp(lg)
            # small gamma: M_n = gamma sum_j>=1 (-1)^(j+1) gamma^(j-1) (n+2j)!/j!, in log space
            j = np.arange(1, _N_SERIES + 1)
            lgb = np.where(big, lg, 0.0)[..., None]
            lt = ((j - 1) * lgb + sc.gammaln(n + 2 * j + 1) - sc.gammaln(j + 1))
            series = np.sum(np.where(j % 2 == 1, 1.0, -1.0) * np.exp(lt), axis=-1)
            lm_small = lg + np.log(series)
            # otherwise M_n = n! - J_t <t^n>_maxent(1, gamma), J_t = sqrt(pi) erfcx(y)/(2 sqrt gamma)
            gd = np.where(big, 1.0, gam)
            jt = _SQRT_PI * sc.erfcx(np.where(big, 1.0, y)) / (2.0 * np.sqrt(gd))
            i_n = jt * maxent_marginal.moment(n, 1.0, gd)
            lm = np.where(big, lm_small, np.log(fact - i_n))
            in_big = fact - np.exp(lm_small)
            i_n = np.where(big, in_big, i_n)
            num_p = np.logaddexp(np.log1p(-np.minimum(b, 1.0)) + math.log(fact),
                                 np.log(np.maximum(b, 0.0)) + lm)
            num_n = np.log(fact - b * i_n)
            lnum = np.where(b >= 0, num_p, num_n)
            return np.exp(lnum - (_blair_logz(b, c, d) + ld) - n * ld)

    def _rvs(self, b, c, d, size=None, random_state=None):
        b, c, d = (float(np.ravel(v)[0]) for v in (b, c, d))
        return _blair_sample(b, c, d, int(np.prod(size)) if size is not None else 1,
                             random_state).reshape(size if size is not None else ())


def _blair_sample(b, c, d, n, rng):
    """Exact draws: a mixture of ``Exp(d)`` and the dip component, the latter by rejection."""
    sq = math.sqrt(c)
    y = d / (2.0 * sq)
    logz = float(_blair_logz(b, c, d))
    if b < 0:  # (e^{-dx} + |b| e^{-cx^2 - dx}) / Z: exponential and maxent(d, c) parts
        w_exp = math.exp(-math.log(d) - logz)
        k = rng.binomial(n, min(w_exp, 1.0))
        parts = [rng.exponential(1.0 / d, k), maxent_marginal(d, c).rvs(n - k, random_state=rng)]
        out = np.concatenate(parts)
        rng.shuffle(out)
        return out
    w_exp = math.exp(math.log1p(-b) - math.log(d) - logz) if b < 1 else 0.0
    k = rng.binomial(n, min(w_exp, 1.0))
    out = [rng.exponential(1.0 / d, k)]
    need = n - k
    gamma_prop = 2.0 * y * y >= 1.0
    while need > 0:
        m = max(16, int(need * 1.5) + 16)
        if gamma_prop:   # (1 - e^{-cx^2}) <= c x^2: propose Gamma(3, 1/d)
            x = rng.gamma(3.0, 1.0 / d, m)
            with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
                u = c * x * x             # underflows for c -> 0: accept (the gamma-3 limit)
                acc = np.where(u > 1e-300, -np.expm1(-u) / u, 1.0)
        else:            # (1 - e^{-cx^2}) <= 1: propose Exp(d)
            x = rng.exponential(1.0 / d, m)
            acc = -np.expm1(-c * x * x)
        keep = x[rng.uniform(size=m) < acc][:need]
        out.append(keep)
        need -= keep.size
    res = np.concatenate(out)
    rng.shuffle(res)
    return res


blair = blair_gen(a=0.0, name="blair", shapes="b, c, d")


# =========================================================================== families
import dataclasses  # noqa: E402

#: largest forces in this range are fitted as given; others in a power-of-two unit that
#: brings the largest into [8, 16) (a range inside it)
_FIT_RANGE = (1.0, 2.0**20)


def _pow2_of_max(x):
    """The unit the forms are fitted in: 1 when the largest finite force is in
    :data:`_FIT_RANGE` (or there is none), else the power of two that brings it into
    ``[8, 16)``. Dividing by a power of two is exact, so a fit of ``c x`` is the fit of ``x``
    in another unit: the result does not depend on the unit (the fit's steps are not all
    relative: ``families._steps`` floors them at 1e-2 of the unit, and squares them, which
    overflowed at 1e200)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        top = float(np.max(np.abs(x), initial=0.0, where=np.isfinite(x))) if x.size else 0.0
    if not top > 0 or _FIT_RANGE[0] <= top <= _FIT_RANGE[1]:
        return 1.0
    return math.ldexp(1.0, math.frexp(top)[1] - 4)


from .errors import FitError  # noqa: E402
from .families import Family  # noqa: E402
from .families import Window as _fam_Window  # noqa: E402
from .families import _as_forces  # noqa: E402


def _lognorm(median, s):
    return stats.lognorm(s=s, scale=median)


class _ScaleForm(Family):
    """A form in ``x = F/scale`` with shape parameters (``scaled=False``: the scale is the
    window's fixed ``unit`` and not a parameter)."""

    gen = None
    shape_names: tuple = ()
    scaled = True
    zero_ok = True

    @property
    def param_names(self):
        return self.shape_names + (("scale",) if self.scaled else ())

    def _split(self, theta, win_unit):
        theta = np.asarray(theta, dtype=float)
        m = len(self.shape_names)
        shapes = [theta[..., i] for i in range(m)]
        scale = theta[..., m] if self.scaled else np.full(theta.shape[:-1], float(win_unit))
        return shapes, scale

    def _logpdf_full(self, x, theta, unit):
        shapes, s = self._split(theta, unit)
        return self.gen._logpdf(x / s, *shapes) - np.log(s)

    def _logsf_full(self, x, theta, unit):
        shapes, s = self._split(theta, unit)
        return self.gen._logsf(x / s, *shapes)

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        if not self.zero_ok and win.threshold == 0 and (win.x == 0).any():
            raise FitError(f"{self.name}: {int((win.x == 0).sum())} force(s) are exactly 0, "
                           "where this form's density is 0 or infinite; drop them or set a "
                           "threshold > 0", reason="zeros", count=int((win.x == 0).sum()))
        return win

    def dist(self, theta, win):
        shapes, s = self._split(np.asarray(theta, dtype=float), win.unit)
        return self.gen(*(float(v) for v in shapes), scale=float(s))

    def _scale_prior(self, win):
        return _lognorm(win.unit, 1.0)

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """:meth:`Family.fit <maxforce.families.Family.fit>` in a power-of-two unit of the
        forces (:func:`_pow2_of_max`; :func:`~maxforce.fit_marginal` works in one too):
        dividing by a power of two is exact, so forces at 1e200 or 1e-300 are fitted as
        numbers of order 10 (the numerical Hessian's squared steps overflowed at 1e200, and
        its step floor made the convergence test depend on the unit) and the result,
        converted back, does not depend on the unit: ``scale`` and ``unit`` times the power
        of two, ``loglike`` less ``n log`` of it (a density in force units). Forces whose
        largest is in ``[1, 2^20]`` are fitted as given."""
        win = data if isinstance(data, _fam_Window) else None
        x = win.x if win is not None else _as_forces(data, self.which)
        p = _pow2_of_max(x)
        if p == 1.0:
            return super().fit(data, threshold, upper, unit=unit)
        if win is not None:
            w = self.window(win.x / p, win.threshold / p,
                            win.upper / p if math.isfinite(win.upper) else None, unit=win.unit / p)
            f = super().fit(dataclasses.replace(w, n_excluded=win.n_excluded))
        else:
            f = super().fit(x / p, None if threshold is None else threshold / p,
                            None if upper is None else upper / p,
                            unit=None if unit is None else unit / p)
        return self._unscaled(f, p, threshold if win is None else f.threshold, upper)

    def _unscaled(self, f, p, threshold, upper):
        """A fit in force units from one in units of ``p`` (a power of two)."""
        theta = np.array(f.theta, dtype=float)
        cov = np.array(f.cov, dtype=float)
        stderr = np.array(f.stderr, dtype=float)
        if self.scaled:
            theta[-1] *= p
            stderr[-1] *= p       # from the fit's own: the scale's variance may overflow
            with np.errstate(over="ignore"):
                cov[-1, :] *= p
                cov[:, -1] *= p
        ll = f.loglike - f.n * math.log(p)
        kw = dict(f.dist.kwds)
        kw["scale"] = kw.get("scale", 1.0) * p
        return dataclasses.replace(
            f, dist=self.gen(*f.dist.args, **kw), theta=theta, cov=cov, stderr=stderr, loglike=ll,
            aic=2 * self.k - 2 * ll, bic=self.k * math.log(f.n) - 2 * ll, unit=f.unit * p,
            threshold=threshold, upper=upper,
            message=f.message + f"; fitted in units of 2^{math.frexp(p)[1] - 1}")


class ExponentialFamily(_ScaleForm):
    """The exponential ``exp(-F/scale)/scale``: the maxent law with the mean alone.
    Sufficient statistic ``sum F``; on a window the likelihood is O(1)."""

    name = "exponential"
    gen = stats.expon
    bounds = ((0.0, math.inf),)

    def _logpdf_full(self, x, theta, unit):
        s = np.asarray(theta, dtype=float)[..., 0]
        return -x / s - np.log(s)

    def _logsf_full(self, x, theta, unit):
        return -x / np.asarray(theta, dtype=float)[..., 0]

    def _prepare(self, win):
        win.cache["sum"] = float(win.x.sum())

    def loglike(self, theta, win):
        s = np.asarray(theta, dtype=float)[..., 0]
        ok = self.in_domain(theta)
        s = np.where(ok, s, 1.0)
        ll = -win.cache["sum"] / s - win.n * np.log(s) - win.n * self.log_mass(
            s[..., None], win.threshold, win.upper, win.unit)
        return np.where(ok, ll, -np.inf)

    def _starts(self, win):
        return [np.array([win.unit - win.threshold if win.threshold < win.unit else win.unit])]

    def default_prior(self, win):
        """``scale ~ LogNormal(median = unit, sigma = 1)``: the mean force is positive and
        known to a factor of a few from the data's own mean (95% within a factor 7)."""
        return {"scale": self._scale_prior(win)}


class QModelFamily(_ScaleForm):
    """The q-model (the paper's Eq. 3), ``k`` and ``scale`` (its mean force). Sufficient
    statistics about the window's mean ``m`` (``sum L(F/m)``, ``sum (F - m)/m``, ``sum log F``
    with ``L(v) = log v - v + 1``, exact for any ``k``: see ``_prepare``); the window's mass
    is a regularized incomplete gamma function, so the likelihood is O(1)."""

    name = "q-model"
    gen = qmodel
    shape_names = ("k",)
    bounds = ((0.0, math.inf), (0.0, math.inf))
    zero_ok = False

    def _prepare(self, win):
        # sufficient statistics about the window's mean m, cancellation-free for any k:
        # sum_i L(x_i/s) = S1 + n L(m/s) + (1 - m/s) U with L(v) = log v - v + 1,
        # S1 = sum_i L(x_i/m), U = sum_i (x_i - m)/m (k L is the density's k-dependent part;
        # the raw sums sum log x, sum x cancel to 1 part in k: the log-likelihood at
        # k = 1e24 was off by 9e8)
        x = win.x
        m = float(x.mean())
        with np.errstate(divide="ignore", invalid="ignore"):
            v = x / m
            near = np.abs(v - 1.0) < 0.5
            L = np.where(near, _log1pmx(np.where(near, (x - m) / m, 0.0)), np.log(v) - v + 1.0)
            win.cache["sumlog"] = float(np.log(x).sum())
        win.cache.update(m=m, S1=float(L.sum()), U=float(((x - m) / m).sum()),
                         sum=float(x.sum()))

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        th = np.where(ok[..., None], theta, 1.0)
        k, s = th[..., 0], th[..., 1]
        n = win.n
        c = win.cache
        with np.errstate(all="ignore"):
            r = c["m"] / s
            near = np.abs(r - 1.0) < 0.5
            Lr = np.where(near, _log1pmx(np.where(near, r - 1.0, 0.0)), np.log(r) - r + 1.0)
            sum_l = c["S1"] + n * Lr + (1.0 - r) * c["U"]
            ll = (n * _qmodel_norm(k)[0] - c["sumlog"] + k * sum_l
                  - n * self.log_mass(th, win.threshold, win.upper, win.unit))
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def _starts(self, win):
        # moments of x / m (m the mean): m^2 / var overflows for forces beyond 1e154
        m = float(win.x.mean())
        v = float((win.x / m).var())
        return [np.array([max(1.0 / v, 0.05) if v > 0 else 1e6, m])]

    def default_prior(self, win):
        """``k ~ LogNormal(median 2, sigma 1)`` (Thornton's range k = 1 to 12 inside 95%),
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"k": _lognorm(2.0, 1.0), "scale": self._scale_prior(win)}


class RadjaiRouxFamily(_ScaleForm):
    """Radjai–Roux (the paper's Eqs. 1-2): ``alpha``, ``beta`` and ``scale``, the force
    where the power law meets the exponential (the paper's mean force). The statistics
    ``sum log F`` below and ``sum F`` above any break come from one sort and two cumulative
    sums, so the likelihood costs O(log n) per parameter set."""

    name = "radjai-roux"
    gen = radjai_roux
    shape_names = ("alpha", "beta")
    bounds = ((-1.0, math.inf), (0.0, math.inf), (0.0, math.inf))
    zero_ok = False

    def _prepare(self, win):
        xs = np.sort(win.x)
        with np.errstate(divide="ignore"):
            win.cache["xs"] = xs
            win.cache["cumlog"] = np.concatenate([[0.0], np.cumsum(np.log(xs))])
        win.cache["cumx"] = np.concatenate([[0.0], np.cumsum(xs)])

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        th = np.where(ok[..., None], theta, np.array([0.0, 1.0, win.unit]))
        al, be, s = th[..., 0], th[..., 1], th[..., 2]
        n = win.n
        m = np.searchsorted(win.cache["xs"], s, side="left")   # points below the break
        slog = win.cache["cumlog"][m]
        shi = win.cache["cumx"][-1] - win.cache["cumx"][m]
        _, _, mlogz = radjai_roux_gen._logw(al, be)
        with np.errstate(all="ignore"):
            ll = (al * (slog - m * np.log(s)) + be * ((n - m) - shi / s)
                  + n * (mlogz - np.log(s))
                  - n * self.log_mass(th, win.threshold, win.upper, win.unit))
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def _starts(self, win):
        u = win.unit
        return [np.array([0.5, 2.0, u]), np.array([0.0, 1.5, u]), np.array([1.5, 3.0, u])]

    def default_prior(self, win):
        """``alpha ~ Normal(0, 2)`` truncated to ``alpha > -1`` (the integrable range; the
        published fits have alpha of order 1), ``beta ~ LogNormal(median 2, sigma 1)``,
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"alpha": stats.truncnorm(-0.5, np.inf, loc=0.0, scale=2.0),
                "beta": _lognorm(2.0, 1.0), "scale": self._scale_prior(win)}


class BlairFamily(_ScaleForm):
    """Blair et al. (the paper's Eq. 4) in ``x = F/unit`` (``unit`` fixed, by default the
    window's mean force: the paper's mean-normalized forces), parameters ``b, c, d``;
    ``a`` is the normalizer. No sufficient statistics: the likelihood is a sum over the
    data (O(n) per parameter set)."""

    name = "blair"
    gen = blair
    shape_names = ("b", "c", "d")
    scaled = False
    bounds = ((-math.inf, 1.0), (0.0, math.inf), (0.0, math.inf))

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        b, c, d = theta[..., 0], theta[..., 1], theta[..., 2]
        return np.isfinite(b) & (b <= 1) & (c > 0) & (d > 0) & np.isfinite(c) & np.isfinite(d)

    def _starts(self, win):
        return [np.array([0.5, 1.0, 1.0]), np.array([0.9, 3.0, 1.5]), np.array([-0.3, 1.0, 1.0])]

    def default_prior(self, win):
        """``b ~ Uniform(-1, 1)`` (the dip at 0 from none, ``b = 0``, to a zero, ``b = 1``,
        and a bump of the same size), ``c ~ LogNormal(1, 1.5)``, ``d ~ LogNormal(1, 1)`` in
        units of the mean force, where the published fits have ``c, d`` of order 1."""
        return {"b": stats.uniform(-1.0, 2.0), "c": _lognorm(1.0, 1.5), "d": _lognorm(1.0, 1.0)}


__all__ += ["ExponentialFamily", "QModelFamily", "RadjaiRouxFamily", "BlairFamily"]
