r"""The q-model (the paper's Eq. 3) as a distribution and a family.

``p(x) = k^k x^(k-1) exp(-k x) / Gamma(k)``: the gamma distribution with mean 1
(:data:`qmodel`); ``k = 1`` is the exponential (declared: ``contains``, an interior point,
Wilks' chi-square). Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and
S. Roy, *Force Distributions in Frictional Granular Media*.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc
from scipy import stats

from ._scaleform import _ScaleForm, _lognorm
from .base import Nesting, register

__all__ = ["qmodel", "qmodel_gen", "QModelFamily"]


# --------------------------------------------------------------------------- q-model
class qmodel_gen(stats.rv_continuous):
    r"""The q-model force distribution (the paper's Eq. 3): a gamma law with mean 1.

    ``p(x) = k^k x^(k-1) exp(-k x) / Gamma(k)``, ``k > 0``; variance ``1/k``. ``k = 1`` is
    the exponential; large ``k`` approaches a narrow Gaussian at 1. Sufficient statistics
    of a sample: ``sum x`` and ``sum log x``.
    """

    def _argcheck(self, k):
        return (k > 0) & np.isfinite(k)

    def _shape_info(self):
        return [stats._distn_infrastructure._ShapeInfo("k", False, (0, np.inf), (False, False))]

    def _logpdf(self, x, k):
        return k * np.log(k) - sc.gammaln(k) + sc.xlogy(k - 1.0, x) - k * x

    def _pdf(self, x, k):
        return np.exp(self._logpdf(x, k))

    def _cdf(self, x, k):
        return sc.gammainc(k, k * x)

    def _sf(self, x, k):
        return sc.gammaincc(k, k * x)

    def _logsf(self, x, k):
        return np.log(sc.gammaincc(k, k * x))

    def _logcdf(self, x, k):
        return np.log(sc.gammainc(k, k * x))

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


@register("q-model", aliases=("qmodel", "q_model"))
class QModelFamily(_ScaleForm):
    """The q-model (the paper's Eq. 3), ``k`` and ``scale`` (its mean force). Sufficient
    statistics ``sum F``, ``sum log F``; the window's mass is a regularized incomplete gamma
    function, so the likelihood is O(1)."""

    name = "q-model"
    gen = qmodel
    shape_names = ("k",)
    bounds = ((0.0, math.inf), (0.0, math.inf))
    zero_ok = False
    description = "the q-model, a gamma law k^k x^(k-1) exp(-k x)/Gamma(k) (Eq. 3)"
    contains = {"exponential": Nesting(1, "regular", "k = 1")}
    sbc_prior = {"k": stats.lognorm(s=0.5, scale=2.0), "scale": stats.lognorm(s=0.3, scale=1.0)}

    def _prepare(self, win):
        with np.errstate(divide="ignore"):
            win.cache["sumlog"] = float(np.log(win.x).sum())
        win.cache["sum"] = float(win.x.sum())

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        th = np.where(ok[..., None], theta, 1.0)
        k, s = th[..., 0], th[..., 1]
        n = win.n
        with np.errstate(all="ignore"):
            ll = (n * (k * np.log(k) - sc.gammaln(k) - k * np.log(s)) + (k - 1) * win.cache["sumlog"]
                  - k * win.cache["sum"] / s
                  - n * self.log_mass(th, win.threshold, win.upper, win.unit))
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def _starts(self, win):
        m, v = float(win.x.mean()), float(win.x.var())
        return [np.array([max(m * m / v, 0.05), m])]

    def default_prior(self, win):
        """``k ~ LogNormal(median 2, sigma 1)`` (Thornton's range k = 1 to 12 inside 95%),
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"k": _lognorm(2.0, 1.0), "scale": self._scale_prior(win)}
