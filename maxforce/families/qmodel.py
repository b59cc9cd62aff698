r"""The q-model (the paper's Eq. 3) as a distribution and a family.

``p(x) = k^k x^(k-1) exp(-k x) / Gamma(k)``: the gamma distribution with mean 1
(:data:`qmodel`); ``k = 1`` is the exponential (declared: ``contains``, an interior point,
Wilks' chi-square). Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and
S. Roy, *Force Distributions in Frictional Granular Media*.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy import special as sc
from scipy import stats

from ._scaleform import _ScaleForm, _lognorm
from ._sums import _same_window, sums_of
from ._shapes import _CheckedFreeze, _check_shapes
from .base import Nesting, register

__all__ = ["qmodel", "qmodel_gen", "QModelFamily", "QModelSums"]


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
    ``s^2 < 1/25``, 16 terms), else the direct difference. Element by element in one
    compiled pass (:func:`_log1pmx_scalar`; numpy's 16-step Horner over whole arrays was
    20 % of compare's bootstrap at 1e6 forces), the shape of ``t`` kept."""
    t = np.asarray(t, dtype=float)
    flat = np.ascontiguousarray(t).ravel()
    return _log1pmx_flat(flat, np.empty(flat.size)).reshape(t.shape)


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


def _norm_of_rows(k):
    """:func:`_qmodel_norm`'s constant at ``k`` as scipy hands it, broadcast to the data's
    shape: one evaluation where it is one value (a frozen law, a likelihood, the bootstrap's
    pointwise terms: the gammaln and Stirling series need not run n times), else per
    element. The same numbers either way."""
    if k.size > 1:
        k0 = k.flat[0]
        if (k == k0).all():
            return np.full(k.shape, float(_qmodel_norm(k0)[0]))
    return _qmodel_norm(k)[0]


def _qmodel_logpdf(x, k):
    """``log p(x) = k log k - gammaln(k) + (k - 1) log x - k x`` (Eq. 3) as
    ``[k log k - gammaln(k) - k] - log x + k (log x - x + 1)``, the last bracket
    ``log1pmx(x - 1)`` (:func:`_log1pmx`): exact for ``k`` up to 1e300, where the direct
    sum of terms of size ``k log k`` cancels to O(1)."""
    x, k = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(k, dtype=float))
    if k.size > 64 and np.isfinite(k.flat[0]) and (k == k.flat[0]).all():
        # one shape (a likelihood's or the bootstrap's pointwise terms): one compiled pass
        k0 = float(k.flat[0])
        flat = np.ascontiguousarray(x).ravel()
        c0 = float(_qmodel_norm(k0)[0])
        return _logpdf_one_k(flat, k0, c0, np.empty(flat.size)).reshape(x.shape)
    c = _norm_of_rows(k)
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


#: ``1/(2j + 1)``, the series' coefficients (the same doubles as computed in the loop)
_INV_ODD = 1.0 / (2.0 * np.arange(17) + 1.0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _log1pmx_scalar(t):
    """:func:`_log1pmx` of one number (the same series and branch)."""
    if abs(t) < 0.5:
        sv = t / (2.0 + t)
        s2 = sv * sv
        acc = 0.0
        for j in range(16, 0, -1):
            acc = acc * s2 + _INV_ODD[j]
        return -t * t / (2.0 + t) + 2.0 * sv * s2 * acc
    return math.log1p(t) - t


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _log1pmx_flat(t, out):
    for i in range(t.size):
        out[i] = _log1pmx_scalar(t[i])
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _logpdf_one_k(x, k, c, out):
    """:func:`_qmodel_logpdf` at one shape ``k`` (its constant ``c``) for every ``x``: the
    same branches element by element, one pass."""
    for i in range(x.size):
        xi = x[i]
        if xi == 0.0:
            out[i] = -math.inf if k > 1.0 else (0.0 if k == 1.0 else math.inf)
        elif xi == math.inf:
            out[i] = -math.inf
        else:
            lx = math.log(xi)
            if abs(xi - 1.0) < 0.5:
                L = _log1pmx_scalar(xi - 1.0)
            else:
                L = lx - xi + 1.0
            out[i] = c - lx + k * L
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rows_core(theta, n, m, S1, U, sumlog):
    """:meth:`QModelFamily.loglike` without the window's mass, row by row of
    ``theta (rows, 2) = (k, s)``: ``n c(k) - sum log F + k sum_i L(F_i/s)`` with
    ``c(k) = k log k - gammaln(k) - k`` (:func:`_qmodel_norm`: Stirling's series from
    ``k = 10``, else ``lgamma``) and ``sum_i L(F_i/s) = S1 + n L(m/s) + (1 - m/s) U``;
    ``-inf`` outside ``k, s > 0`` finite or where it is not a number."""
    rows = theta.shape[0]
    out = np.empty(rows)
    for i in range(rows):
        k = theta[i, 0]
        s = theta[i, 1]
        if not (k > 0.0 and k < np.inf and s > 0.0 and s < np.inf):
            out[i] = -np.inf
            continue
        r = m / s
        if abs(r - 1.0) < 0.5:
            lr = _log1pmx_scalar(r - 1.0)
        else:
            lr = math.log(r) - r + 1.0
        sum_l = S1 + n * lr + (1.0 - r) * U
        if k >= _K_STIRLING:
            rr = 1.0 / k
            r2 = rr * rr
            acc = 0.0
            for j in range(len(_STIRLING) - 1, -1, -1):
                acc = acc * r2 + _STIRLING[j]
            c = 0.5 * math.log(k / (2.0 * math.pi)) - acc * rr
        else:
            c = k * math.log(k) - math.lgamma(k) - k
        v = n * c - sumlog + k * sum_l
        out[i] = v if v == v else -np.inf
    return out


def _L(v_minus_1):
    """``L(v) = log v - v + 1`` of ``v = 1 + (v - 1)``, cancellation-free near ``v = 1``."""
    t = float(v_minus_1)
    return float(_log1pmx(t)) if abs(t) < 0.5 else math.log1p(t) - t


@dataclass(frozen=True, eq=False)
class QModelSums:
    r"""The q-model's additive statistics of the forces in a window ``[threshold, upper)``,
    about their mean ``m`` (cancellation-free for any ``k``; the raw sums ``sum log x``,
    ``sum x`` cancel to 1 part in ``k``: the log-likelihood at ``k = 1e24`` was off by 9e8):
    ``n``, ``mean`` ``m``, ``S1 = sum L(x/m)`` with ``L(v) = log v - v + 1``, ``U = sum (x -
    m)/m`` (0 to rounding), ``sumlog = sum log x``, ``m2`` the sum of squared deviations in
    units of ``m**2`` (scale-free; the starting point), ``zeros`` forces equal to 0,
    ``n_excluded`` outside.

    Then ``sum L(x/s) = S1 + n L(m/s) + (1 - m/s) U`` for any ``s``, and two parts merge
    (Chan-style) about their merged mean ``m``: ``S1 = sum_p S1_p + n_p L(m_p/m) + (1 -
    m_p/m) U_p``, ``U = sum_p n_p (m_p - m)/m + (m_p/m) U_p``.
    """

    n: int = 0
    mean: float = 0.0
    S1: float = 0.0
    U: float = 0.0
    sumlog: float = 0.0
    m2: float = 0.0
    zeros: int = 0
    n_excluded: int = 0
    threshold: float = 0.0
    upper: float = math.inf

    @classmethod
    def of(cls, forces, *, threshold=None, upper=None, what="forces") -> "QModelSums":
        """The statistics of ``forces`` in ``[threshold, upper)`` (:func:`._sums.sums_of`)."""
        return sums_of(cls, forces, threshold, upper, what)

    @classmethod
    def _inside(cls, x, t, u, n_ex):
        n = int(x.size)
        if not n:
            return cls(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, n_ex, t, u)
        m = float(x.mean())
        with np.errstate(divide="ignore", invalid="ignore"):
            v = x / m
            near = np.abs(v - 1.0) < 0.5
            d = (x - m) / m
            L = np.log(v) - v + 1.0         # log1pmx(d) near v = 1 (each branch only where taken)
            if near.any():
                L[near] = _log1pmx(d[near])
            sumlog = float(np.log(x).sum())
        r = d if m > 0 else x
        return cls(n, m, float(L.sum()), float(r.sum()), sumlog, float(r @ r) if m > 0 else 0.0,
                   int((x == 0).sum()), n_ex, t, u)

    @property
    def total(self) -> float:
        """``sum F``."""
        return self.n * self.mean + self.mean * self.U

    @property
    def force_mean(self) -> float:
        return self.mean

    def __add__(self, o: "QModelSums") -> "QModelSums":
        if not isinstance(o, QModelSums):
            return NotImplemented
        _same_window(self, o, "q-model statistics")
        exc = self.n_excluded + o.n_excluded
        if o.n == 0 or self.n == 0:
            a = self if o.n == 0 else o
            return dataclasses.replace(a, n_excluded=exc)
        n = self.n + o.n
        delta = o.mean - self.mean
        m = self.mean + delta * (o.n / n)
        S1 = U = 0.0
        for p in (self, o):
            r1 = (p.mean - m) / m                 # m_p/m - 1
            S1 += p.S1 + p.n * _L(r1) - r1 * p.U
            U += p.n * r1 + (1.0 + r1) * p.U
        ra, rb, dr = self.mean / m, o.mean / m, delta / m      # (in units of the means)
        m2 = self.m2 * ra * ra + o.m2 * rb * rb + dr * dr * (self.n * o.n / n)
        return QModelSums(n, m, S1, U, self.sumlog + o.sumlog, m2, self.zeros + o.zeros, exc,
                          self.threshold, self.upper)



@register("q-model", aliases=("qmodel", "q_model"))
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
    vector_rvs = True     # its _rvs broadcasts over arrays of shapes (rvs_many)
    description = "the q-model, a gamma law k^k x^(k-1) exp(-k x)/Gamma(k) (Eq. 3)"
    contains = {"exponential": Nesting(1, "regular", "k = 1")}
    sbc_prior = {"k": stats.lognorm(s=0.5, scale=2.0), "scale": stats.lognorm(s=0.3, scale=1.0)}

    #: the additive statistics about the window's mean (:class:`QModelSums`)
    stats_type = QModelSums

    def _prepare(self, win):
        s = QModelSums._inside(np.asarray(win.x, dtype=float), win.threshold, win.upper, 0)
        win.cache["sums"] = s
        self._use_stats(win, s)

    def _use_stats(self, win, s):
        win.cache.update(m=s.mean, S1=s.S1, U=s.U, sumlog=s.sumlog, sum=s.total,
                         var=s.m2 / s.n if s.n else 0.0)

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

    def vectorized_loglike(self, win):
        """:meth:`loglike` of all walkers at once: the window's statistics bound, the
        ``k``-dependent constant and ``sum L(F/s)`` compiled per row (:func:`_rows_core`,
        the arithmetic of :func:`_qmodel_norm` and :func:`_log1pmx`), the window's mass
        (regularized incomplete gamma, scipy) for all rows in one call where the window
        has a limit."""
        c = win.cache
        n, t, u = win.n, win.threshold, win.upper
        args = (float(n), float(c["m"]), float(c["S1"]), float(c["U"]), float(c["sumlog"]))
        limited = t > 0 or math.isfinite(u)

        def ll(theta):
            theta = np.ascontiguousarray(theta, dtype=float)
            out = _rows_core(theta, *args)
            if limited:
                ok = np.isfinite(out)
                if ok.any():
                    with np.errstate(all="ignore"):
                        lm = self.log_mass(theta[ok], t, u, win.unit)
                    v = out[ok] - n * lm
                    out[ok] = np.where(np.isnan(v), -np.inf, v)
            return out
        return ll

    def loglike_score(self, theta, win):
        """``(log L, gradient)`` for the bootstrap's refits. On an untruncated window the
        gradient of the sufficient-statistic likelihood in closed form: ``d/dk = n (log k -
        digamma(k)) + sum L(x/s)``, ``d/ds = -k (m/s^2) (n (s/m - 1) - U)``; with a threshold
        or an upper limit ``None`` (central differences: the window's mass is an incomplete
        gamma function)."""
        ll = float(self.loglike(theta, win))
        if win.threshold > 0 or math.isfinite(win.upper) or not math.isfinite(ll):
            return ll, None
        k, s = float(theta[0]), float(theta[1])
        c, n = win.cache, win.n
        r = c["m"] / s
        Lr = float(_log1pmx(r - 1.0)) if abs(r - 1.0) < 0.5 else math.log(r) - r + 1.0
        sum_l = c["S1"] + n * Lr + (1.0 - r) * c["U"]
        gk = n * (math.log(k) - float(sc.digamma(k))) + sum_l
        # m / s^2 as (m / s) / s: s * s underflows to 0 for forces below ~1e-154
        gs = -k * (r / s) * (n * (1.0 / r - 1.0) - c["U"])
        return ll, np.array([gk, gs])

    def _starts(self, win):
        # moments of x / m (m the mean): m^2 / var overflows for forces beyond 1e154
        if win.complete:
            m = float(win.x.mean())
            v = float((win.x / m).var())
        else:      # a window of statistics: the same moments from them
            m, v = win.cache["m"], win.cache["var"]
        return [np.array([max(1.0 / v, 0.05) if v > 0 else 1e6, m])]

    def default_prior(self, win):
        """``k ~ LogNormal(median 2, sigma 1)`` (Thornton's range k = 1 to 12 inside 95%),
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"k": _lognorm(2.0, 1.0), "scale": self._scale_prior(win)}

