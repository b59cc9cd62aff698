r"""Radjai and Roux's form (the paper's Eqs. 1-2) as a distribution and a family.

``x^alpha`` below 1 and ``exp(beta (1 - x))`` above, continuous at 1 (:data:`radjai_roux`,
``alpha > -1``, ``beta > 0``); its mean is 1 exactly when ``beta = sqrt((alpha + 1)(alpha +
2))``. Closed forms (in log space where they can cancel): ``Z = 1/(alpha+1) + 1/beta``; the
weights below and above 1 are ``w_lo = beta/(alpha+1+beta)``, ``w_hi =
(alpha+1)/(alpha+1+beta)``, so ``cdf(x<1) = w_lo x^(alpha+1)``, ``sf(x>=1) = w_hi
exp(beta(1-x))`` and ``<x^n> = w_lo (alpha+1)/(alpha+n+1) + w_hi sum_j n!/(n-j)! beta^-j``.
Declared: the exponential is its limit ``scale -> 0`` at fixed ``beta/scale`` (non-regular:
a parametric bootstrap). Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia
and S. Roy, *Force Distributions in Frictional Granular Media*.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc
from scipy import stats

from ._scaleform import _ScaleForm, _lognorm
from ._shapes import _CheckedFreeze, _check_shapes
from .base import Nesting, register

__all__ = ["radjai_roux", "radjai_roux_gen", "RadjaiRouxFamily"]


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


@register("radjai-roux", aliases=("radjai_roux",))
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
    vector_rvs = True     # its _rvs broadcasts over arrays of shapes (rvs_many)
    description = "Radjai-Roux: x^alpha below the break, exp(beta (1 - x)) above (Eqs. 1-2)"
    contains = {"exponential": Nesting(2, "non-regular", "scale -> 0 at fixed beta/scale")}
    #: no additive statistics of fixed size: the break moves with ``scale``, so the
    #: likelihood needs the sorted forces (the order statistics) and their cumulative sums
    stats_type = None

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

    def _profile(self, s, win):
        """The log-likelihood maximized over ``alpha, beta`` at breaks ``s`` (array) on an
        untruncated window, in closed form: with ``A = sum_{x<s} log(x/s)`` and ``B =
        sum_{x>=s} (1 - x/s)`` (from the sorted forces' cumulative sums), ``p = -A/n``,
        ``q = -B/n``, the score equations ``1/(alpha+1) - 1/(alpha+1+beta) = p`` and
        ``1/beta - 1/(alpha+1+beta) = q`` give ``alpha + 1 = 1/(sqrt(pq) + p)``, ``beta =
        1/(q + sqrt(pq))``. Returns ``(log L, alpha, beta)``; ``nan`` where ``p`` or ``q``
        is 0 (no force below or above the break: the supremum is not attained)."""
        c = win.cache
        n = win.n
        s = np.asarray(s, dtype=float)
        m = np.searchsorted(c["xs"], s, side="left")
        with np.errstate(all="ignore"):
            ls = np.log(s)
            A = c["cumlog"][m] - m * ls
            B = (n - m) - (c["cumx"][-1] - c["cumx"][m]) / s
            p, q = -A / n, -B / n
            r = np.sqrt(p * q)
            a1 = 1.0 / (r + p)
            be = 1.0 / (q + r)
            ll = ((a1 - 1.0) * A + be * B
                  + n * (np.log(a1) + np.log(be) - np.log(a1 + be) - ls))
        bad = ~((p > 0) & (q > 0) & np.isfinite(ll))
        return np.where(bad, np.nan, ll), a1 - 1.0, be

    def mle(self, win, starts=()):
        """The bootstrap's refit. On an untruncated window the exact maximum: the
        likelihood profiled over ``alpha, beta`` in closed form (:meth:`_profile`) at a
        break on every force (one vectorized pass over the sorted forces: the profile is
        smooth between forces and kinked at them, where a gradient search stalls), then
        Brent's bounded search between the best one's neighbours. With a threshold or an
        upper limit the forms' quasi-Newton search (:meth:`_ScaleForm.refit`)."""
        from scipy import optimize
        if win.threshold > 0 or math.isfinite(win.upper):
            return super().mle(win, starts)
        xs = win.cache["xs"]
        if xs.size < 3 or not xs[0] < xs[-1]:
            return super().mle(win, starts)
        from ._rrprofile import best_break
        # the profile at a break on every force, its best in one compiled pass (the numbers
        # of _profile over xs[1:] and numpy's nanargmax)
        jb, best = best_break(xs, win.cache["cumlog"], win.cache["cumx"], win.n)
        if jb < 0:
            return super().mle(win, starts)
        j = jb + 1
        lo, hi = xs[j - 1], xs[min(j + 1, xs.size - 1)]
        def nprof(v):
            val = float(self._profile(v, win)[0])
            return -val if math.isfinite(val) else 1e300

        r = optimize.minimize_scalar(nprof, bounds=(lo, hi), method="bounded",
                                     options=dict(xatol=1e-13 * hi))
        s = float(r.x) if -r.fun > best else float(xs[j])
        _, al, be = self._profile(s, win)
        return np.array([float(al), float(be), s])

    def _starts(self, win):
        u = win.unit
        return [np.array([0.5, 2.0, u]), np.array([0.0, 1.5, u]), np.array([1.5, 3.0, u])]

    def default_prior(self, win):
        """``alpha ~ Normal(0, 2)`` truncated to ``alpha > -1`` (the integrable range; the
        published fits have alpha of order 1), ``beta ~ LogNormal(median 2, sigma 1)``,
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"alpha": stats.truncnorm(-0.5, np.inf, loc=0.0, scale=2.0),
                "beta": _lognorm(2.0, 1.0), "scale": self._scale_prior(win)}
