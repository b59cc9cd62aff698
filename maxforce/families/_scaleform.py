"""The generic part of the literature's forms as families: a scipy distribution of
``x = F/scale`` with shape parameters (:class:`ScaleForm`), and the log-normal priors."""
from __future__ import annotations

import numpy as np
from scipy import stats

from ..errors import FitError
from .base import Family

__all__ = ["ScaleForm"]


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


#: the public name of the base of the forms
ScaleForm = _ScaleForm
