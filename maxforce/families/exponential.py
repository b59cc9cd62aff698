r"""The exponential form ``exp(-x)`` (the maxent marginal with the mean alone) as a family.

The distribution is :data:`scipy.stats.expon` (mean 1 at ``scale=1``), the family
:class:`ExponentialFamily` (parameter ``scale``, the mean force; sufficient statistic
``sum F``). Declared here: a one-parameter scale family (the parametric bootstrap under it
is pivotal, :mod:`maxforce.comparison`). Where it sits inside the other forms is declared by
them (``contains``). Paper: the introduction of V. S. Akella, M. M. Bandi, H. G. E.
Hentschel, I. Procaccia and S. Roy, *Force Distributions in Frictional Granular Media*.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ._scaleform import _ScaleForm
from ._sums import MarginalSums
from .base import register

__all__ = ["exponential", "ExponentialFamily"]

#: The exponential form: scipy's own (mean 1 at ``scale=1``).
exponential = stats.expon


@register("exponential", aliases=("exp", "expon"))
class ExponentialFamily(_ScaleForm):
    """The exponential ``exp(-F/scale)/scale``: the maxent law with the mean alone.
    Sufficient statistic ``sum F``; on a window the likelihood is O(1)."""

    name = "exponential"
    gen = stats.expon
    bounds = ((0.0, math.inf),)
    scale_family = True
    vector_rvs = True     # its _rvs broadcasts over arrays of shapes (rvs_many)
    description = "the exponential exp(-F/scale)/scale"

    def _logpdf_full(self, x, theta, unit):
        s = np.asarray(theta, dtype=float)[..., 0]
        return -x / s - np.log(s)

    def _logsf_full(self, x, theta, unit):
        return -x / np.asarray(theta, dtype=float)[..., 0]

    #: the additive statistics (``sum F = n (mean + t)`` is sufficient)
    stats_type = MarginalSums

    def _prepare(self, win):
        s = MarginalSums._inside(np.asarray(win.x, dtype=float), win.threshold, win.upper, 0,
                                 defer_hist=True)
        win.cache["sums"] = s
        self._use_stats(win, s)

    def _use_stats(self, win, s):
        win.cache["sum"] = float(s.total)

    def loglike(self, theta, win):
        s = np.asarray(theta, dtype=float)[..., 0]
        ok = self.in_domain(theta)
        s = np.where(ok, s, 1.0)
        ll = -win.cache["sum"] / s - win.n * np.log(s) - win.n * self.log_mass(
            s[..., None], win.threshold, win.upper, win.unit)
        return np.where(ok, ll, -np.inf)

    def vectorized_loglike(self, win):
        """:meth:`loglike` of all walkers at once on a window without an upper limit:
        ``-sum F / s - n log s + n t / s`` with the window's constants bound (the same
        numbers; the generic path with an upper limit)."""
        if math.isfinite(win.upper):
            return super().vectorized_loglike(win)
        S, n, t = win.cache["sum"], win.n, win.threshold

        def ll(theta):
            s = np.asarray(theta, dtype=float)[:, 0]
            ok = (s > 0.0) & (s < math.inf)
            s = np.where(ok, s, 1.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                v = -S / s - n * np.log(s) - n * (-t / s if t > 0 else 0.0)
            return np.where(ok, v, -np.inf)
        return ll

    def mle(self, win, starts=()):
        """The bootstrap's refit in closed form where the window is ``[t, inf)``: the mean of
        ``F - t`` (the exponential is memoryless, so ``sum F`` is sufficient there); else
        the forms' quasi-Newton search."""
        if math.isfinite(win.upper):
            return super().mle(win, starts)
        s = win.cache["sum"] / win.n - win.threshold
        if not s > 0:
            return super().mle(win, starts)
        return np.array([s])

    def _starts(self, win):
        return [np.array([win.unit - win.threshold if win.threshold < win.unit else win.unit])]

    def default_prior(self, win):
        """``scale ~ LogNormal(median = unit, sigma = 1)``: the mean force is positive and
        known to a factor of a few from the data's own mean (95% within a factor 7)."""
        return {"scale": self._scale_prior(win)}
