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
    description = "the exponential exp(-F/scale)/scale"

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

    def mle(self, win, start=None):
        """The MLE without its errors: on ``[t, inf)`` the mean of ``F - t`` (the exponential
        forgets its past: ``F - t`` above ``t`` is the same exponential); on a bounded window
        the generic search."""
        if math.isfinite(win.upper):
            return super().mle(win, start)
        return np.array([win.cache["sum"] / win.n - win.threshold])

    def _starts(self, win):
        return [np.array([win.unit - win.threshold if win.threshold < win.unit else win.unit])]

    def default_prior(self, win):
        """``scale ~ LogNormal(median = unit, sigma = 1)``: the mean force is positive and
        known to a factor of a few from the data's own mean (95% within a factor 7)."""
        return {"scale": self._scale_prior(win)}
