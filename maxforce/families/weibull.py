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
generic sum over the window, O(n) per parameter set.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ._scaleform import _ScaleForm, _lognorm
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

    def _starts(self, win):
        # the exponential (k = 1) at the window's mean, and a narrower and a wider law
        m = float(win.x.mean())
        return [np.array([1.0, m]), np.array([2.0, m]), np.array([0.6, m])]

    def default_prior(self, win):
        """``k ~ LogNormal(median 1, sigma 1)`` (from a divergent density at 0, ``k < 1``,
        through the exponential to a peaked law, ``k`` of a few, inside 95%),
        ``scale ~ LogNormal(median = unit, sigma = 1)``."""
        return {"k": _lognorm(1.0, 1.0), "scale": self._scale_prior(win)}
