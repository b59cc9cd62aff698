r"""The Weibull law as a family: the worked example of adding a form (docs/families.md).

``p(F) = (k/s) (F/s)^(k-1) exp(-(F/s)^k)`` on ``[0, inf)``, shape ``k > 0`` and scale
``s > 0`` (the force at which the survival function is ``1/e``; the mean is
``s Gamma(1 + 1/k)``). The distribution is :data:`scipy.stats.weibull_min` (:data:`weibull`),
whose ``_logpdf`` and ``_logsf`` are the closed forms ``log k + (k-1) log x - x^k`` and
``-x^k`` of ``x = F/s``. ``k = 1`` is the exponential, an interior point where every
parameter is identified (declared in ``contains``: Wilks' chi-square with one degree of
freedom). It is not one of the forms the paper (V. S. Akella, M. M. Bandi, H. G. E.
Hentschel, I. Procaccia and S. Roy, *Force Distributions in Frictional Granular Media*)
lists; Weibull tails appear in fits of force networks of compressed emulsions and foams.

No sufficient statistics of fixed size (``sum F^k`` depends on ``k``): the likelihood is the
generic sum over the window, O(n) per parameter set; its statistics are binned moments
(:class:`~maxforce.families._sums.BinnedSums`), on which the bootstrap's and the GOF's refits
run in O(bins) where ``n`` is large, at the accuracy docs/compare.md states.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ._scaleform import _ScaleForm, _lognorm
from ._sums import BinnedSums
from ._weibullsum import weibull_rows
from .base import Nesting, register

__all__ = ["weibull", "WeibullFamily"]

#: The Weibull distribution: scipy's own (``c`` the shape ``k``; ``scale`` not the mean).
weibull = stats.weibull_min


@register("weibull")
class WeibullFamily(_ScaleForm):
    """The Weibull law: parameters ``k`` (shape) and ``scale``; ``k = 1`` is the
    exponential."""

    name = "weibull"
    gen = stats.weibull_min
    shape_names = ("k",)
    bounds = ((0.0, math.inf), (0.0, math.inf))
    zero_ok = False      # for k < 1 the density is infinite at 0
    vector_rvs = True     # its _rvs broadcasts over arrays of shapes (rvs_many)
    description = "the Weibull law (k/s) (F/s)^(k-1) exp(-(F/s)^k)"
    contains = {"exponential": Nesting(1, "regular", "k = 1")}
    #: binned moments (``sum F^k`` depends on ``k``): the refits' likelihood in O(bins)
    stats_type = BinnedSums
    stats_exact = False

    def _starts(self, win):
        # the exponential (k = 1) at the window's mean, and a narrower and a wider law
        m = float(win.x.mean()) if win.complete else float(self.sums(win).force_mean)
        return [np.array([1.0, m]), np.array([2.0, m]), np.array([0.6, m])]

    def loglike_score(self, theta, win):
        """``(log L, gradient)`` for the refits. On a window of binned moments without a
        threshold or an upper limit, in closed form over the bins' nodes ``x`` weighted by
        ``W`` (O(bins)): with ``v = x/s``, ``log p = log k - log s + (k - 1) log v - v^k``,
        ``d/dk = 1/k + log v - v^k log v``, ``d/ds = (k/s)(v^k - 1)``; else the generic one."""
        theta = np.asarray(theta, dtype=float)
        if win.complete or win.threshold > 0 or math.isfinite(win.upper):
            return super().loglike_score(theta, win)
        if not bool(self.in_domain(theta)):
            return -math.inf, None
        st = self.sums(win)
        c = win.cache
        if "weibull_nodes" not in c:
            nodes, W = st.occupied()
            c["weibull_nodes"], c["weibull_w"] = nodes.ravel(), W.ravel()
        k, s = float(theta[0]), float(theta[1])
        with np.errstate(all="ignore"):
            lv = np.log(c["weibull_nodes"] / s)
            vk = np.exp(k * lv)
            w = c["weibull_w"]
            ll = st.n * (math.log(k) - math.log(s)) + float(w @ ((k - 1.0) * lv - vk))
            gk = st.n / k + float(w @ (lv - vk * lv))
            gs = (k / s) * (float(w @ vk) - st.n)
        if not math.isfinite(ll):
            return -math.inf, None
        return ll, np.array([gk, gs])

    def vectorized_loglike(self, win):
        """:meth:`loglike` of all walkers at once (the sampler's log-density): ``n (log k -
        log s) + (k - 1) (sum log x - n log s) - s^-k sum x^k - n`` log of the window's mass
        (closed form, ``-(t/s)^k``), ``-inf`` outside the domain. ``sum x^k`` depends on
        ``k`` alone: for shapes within a factor of 2 of the window's maximum-likelihood one
        it is the Chebyshev interpolant of its log (:class:`._weibullsum.LogMoment`, built
        once, checked to 1e-13 in ``log sum x^k``: O(1) per walker), elsewhere (or where
        the check fails) the exact sum in one compiled call
        (:func:`._weibullsum.weibull_rows`, O(n) per walker). The same numbers as
        :meth:`loglike` to ~1e-13 relative (tests/test_bayes_speed.py); a window of
        statistics sums over its binned moments' nodes (:meth:`binned_loglike`'s sum)."""
        from ..errors import MaxforceError
        from ._weibullsum import LogMoment

        if win.complete:
            lx, w = np.log(np.asarray(win.x, dtype=float)), None
        else:
            nodes, W = self.sums(win).occupied()
            lx, w = np.log(nodes.ravel()), np.ascontiguousarray(W.ravel())
        sw = float(lx.size if w is None else w.sum())
        sl = float(lx.sum() if w is None else w @ lx)
        n, t, u, unit = win.n, win.threshold, win.upper, win.unit
        safe = self._safe(win)
        try:
            k_hat = float(self.mle(win)[0])
            lm = LogMoment(lx, w, 0.5 * k_hat, 2.0 * k_hat) if 0 < k_hat < math.inf else None
        except (MaxforceError, FloatingPointError, ValueError):
            lm = None

        def ll(theta):
            theta = np.atleast_2d(np.asarray(theta, dtype=float))
            ok = self.in_domain(theta)
            th = np.where(ok[:, None], theta, safe)
            k, s = th[:, 0], th[:, 1]
            with np.errstate(all="ignore"):
                ls = np.log(s)
                near = lm.inside(k) if lm is not None else np.zeros(k.size, dtype=bool)
                data = np.empty(k.size)
                if near.any():
                    kn, ln = k[near], ls[near]
                    data[near] = (kn - 1.0) * (sl - sw * ln) - np.exp(lm(kn) - kn * ln)
                if not near.all():
                    data[~near] = weibull_rows(lx, k[~near], ls[~near], w)
                v = n * (np.log(k) - ls) + data - n * self.log_mass(th, t, u, unit)
            return np.where(ok & ~np.isnan(v), v, -np.inf)
        return ll

    def default_prior(self, win):
        """``k ~ LogNormal(median 1, sigma 1)`` (from a divergent density at 0, ``k < 1``,
        through the exponential to a peaked law, ``k`` of a few, inside 95%),
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"k": _lognorm(1.0, 1.0), "scale": self._scale_prior(win)}
