"""The generic part of the literature's forms as families: a scipy distribution of
``x = F/scale`` with shape parameters (:class:`ScaleForm`), and the log-normal priors."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats

from .._checks import check_forces, check_real
from ..errors import FitError
from .base import Family, check_limits, forces_of, information_criteria, refit_quasi_newton
from .base import Window as _fam_Window

__all__ = ["ScaleForm"]


def _lognorm(median, s):
    return stats.lognorm(s=s, scale=median)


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

    def window_from_stats(self, s, *, unit=None, sample=None):
        zeros = getattr(s, "zeros", None)
        zeros = s.hist.zeros if zeros is None and hasattr(s, "hist") else zeros
        if not self.zero_ok and s.threshold == 0 and zeros:
            raise FitError(f"{self.name}: {zeros} force(s) are exactly 0, where this form's "
                           "density is 0 or infinite; drop them or set a threshold > 0",
                           reason="zeros", count=int(zeros))
        return super().window_from_stats(s, unit=unit, sample=sample)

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

    #: the distribution's ``_rvs`` broadcasts over arrays of shapes (Blair's draws one
    #: parameter set at a time): :meth:`rvs_many` draws every row in one call
    vector_rvs = False

    def rvs_many(self, theta, size, rng, win):
        """:meth:`~maxforce.families.Family.rvs` at every row of ``theta (m, k)``: where
        the window holds at least 5 % of a row's mass and the distribution draws arrays of
        shapes (``vector_rvs``), one draw of every such row's whole density (``gen.rvs``
        with the rows' shapes and scales, ``size / mass + 16`` per row, the largest mass
        deficit setting it) keeping the first ``size`` inside the window, as :meth:`rvs`
        does by rejection; the other rows (and any short of ``size``) by :meth:`rvs`."""
        theta = np.asarray(theta, dtype=float)
        m, size = theta.shape[0], int(size)
        if not self.vector_rvs or m < 2:
            return super().rvs_many(theta, size, rng, win)
        t, u = win.threshold, win.upper
        lm = np.asarray(self.log_mass(theta, t, u, win.unit), dtype=float)
        rej = np.flatnonzero(lm > math.log(0.05))
        out = np.empty((m, size))
        done = np.zeros(m, dtype=bool)
        if rej.size:
            shapes, s = self._split(theta[rej], win.unit)
            per = int(size / math.exp(float(lm[rej].min()))) + 16
            x = np.asarray(self.gen.rvs(*(v[:, None] for v in shapes), scale=s[:, None],
                                        size=(rej.size, per), random_state=rng), dtype=float)
            inside = (x >= t) & (x < u)
            full = inside.sum(axis=1) >= size
            order = np.argsort(~inside, axis=1, kind="stable")[:, :size]
            kept = np.take_along_axis(x, order, axis=1)
            out[rej[full]] = kept[full]
            done[rej[full]] = True
        for j in np.flatnonzero(~done):
            out[j] = self.rvs(theta[j], size, rng, win)
        return out

    def mle(self, win, starts=()):
        """The bootstrap's refit (:meth:`Family.mle <maxforce.families.Family.mle>`):
        BFGS on the log-likelihood from the warm ``starts`` and the form's own starting
        points, the best (:func:`~maxforce.families.base.refit_quasi_newton`)."""
        w = self.binned_view(win) or win     # binned moments where the form has them and n is large
        return refit_quasi_newton(self, w, list(starts) + list(self._starts(w)))

    def rescaled(self, theta, factor):
        """The same law for the forces divided by ``factor``: the scale divided (the shapes
        are dimensionless; an unscaled form's parameters are relative to the window's unit)."""
        th = np.array(theta, dtype=float)
        if self.scaled:
            th[..., -1] = th[..., -1] / factor
        return th

    def rvs(self, theta, size, rng, win):
        """:meth:`Family.rvs <maxforce.families.Family.rvs>` through the unfrozen methods of
        ``gen`` (the same draws: freezing a scipy distribution costs milliseconds, which a
        parametric bootstrap pays per replicate)."""
        shapes, s = self._split(np.asarray(theta, dtype=float), win.unit)
        args = tuple(float(v) for v in shapes)
        kw = dict(scale=float(s))
        t, u = win.threshold, win.upper
        lm = float(self.log_mass(np.asarray(theta, float), t, u, win.unit))
        if lm > math.log(0.05):   # rejection from the whole density
            out, need = [], size
            while need > 0:
                x = np.asarray(self.gen.rvs(*args, size=int(need / math.exp(lm)) + 16,
                                            random_state=rng, **kw))
                x = x[(x >= t) & (x < u)][:need]
                out.append(x)
                need -= x.size
            return np.concatenate(out)
        st = float(self.gen.sf(t, *args, **kw))
        su = float(self.gen.sf(u, *args, **kw)) if math.isfinite(u) else 0.0
        return np.asarray(self.gen.isf(st - rng.uniform(size=size) * (st - su), *args, **kw))

    def _scale_prior(self, win):
        return _lognorm(win.unit, 1.0)

    def fit(self, data, threshold=None, upper=None, *, unit=None, profile=True):
        """:meth:`Family.fit <maxforce.families.Family.fit>` in a power-of-two unit of the
        forces (:func:`_pow2_of_max`; :func:`~maxforce.fit_marginal` works in one too):
        dividing by a power of two is exact, so forces at 1e200 or 1e-300 are fitted as
        numbers of order 10 (the numerical Hessian's squared steps overflowed at 1e200, and
        its step floor made the convergence test depend on the unit) and the result,
        converted back, does not depend on the unit: ``scale`` and ``unit`` times the power
        of two, ``loglike`` less ``n log`` of it (a density in force units). Forces whose
        largest is in ``[1, 2^20]`` are fitted as given."""
        win = data if isinstance(data, _fam_Window) else None
        if unit is not None:
            unit = check_real(unit, self.name, "unit", lo=0.0, lo_open=True, hi=math.inf,
                              hi_open=True)
        x, n_masked = (win.x, 0) if win is not None else forces_of(data, self.which, self.name)
        # (a window of statistics is fitted in its own unit: its x is only a subsample)
        p = _pow2_of_max(x) if win is None or win.complete else 1.0
        if p == 1.0:
            return super().fit(data, threshold, upper, unit=unit, profile=profile)
        if win is not None:
            f = super().fit(self._scaled_window(win, p), profile=profile)
        else:
            # the window's checks before the scaling, so that they quote force units
            check_limits(threshold, upper, self.name)
            check_forces(x, self.name)
            f = super().fit(x / p, None if threshold is None else threshold / p,
                            None if upper is None else upper / p,
                            unit=None if unit is None else unit / p, profile=profile)
        if n_masked:       # (the masked entries, left out by forces_of, counted as excluded)
            f = dataclasses.replace(f, n_excluded=f.n_excluded + n_masked)
        return self._unscaled(f, p, threshold if win is None else f.threshold, upper)

    def _scaled_window(self, win, p):
        w = self.window(win.x / p, win.threshold / p,
                        win.upper / p if math.isfinite(win.upper) else None, unit=win.unit / p)
        return dataclasses.replace(w, n_excluded=win.n_excluded)

    def refit(self, win, fit, *, rounds=1, seed=0):
        """:meth:`Family.refit <maxforce.families.Family.refit>` in the power-of-two unit of
        :meth:`fit`."""
        p = _pow2_of_max(win.x) if win.complete else 1.0
        if p == 1.0:
            return super().refit(win, fit, rounds=rounds, seed=seed)
        theta = np.array(fit.theta, dtype=float)
        if self.scaled:
            theta[-1] /= p
        sw = self._scaled_window(win, p)
        f0 = dataclasses.replace(fit, theta=theta, stats=sw, unit=sw.unit)
        f = super().refit(sw, f0, rounds=rounds, seed=seed)
        return self._unscaled(f, p, fit.threshold, fit.upper)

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
        intervals = f.intervals
        if intervals and self.scaled:
            intervals = dict(intervals)
            lo, hi = intervals["scale"]
            intervals["scale"] = (lo * p, hi * p)
        kw = dict(f.dist.kwds)
        kw["scale"] = kw.get("scale", 1.0) * p
        return dataclasses.replace(
            f, dist=self.gen(*f.dist.args, **kw), theta=theta, cov=cov, stderr=stderr, loglike=ll,
            **information_criteria(ll, self.k, f.n), unit=f.unit * p,
            threshold=threshold, upper=upper, intervals=intervals,
            message=f.message + f"; fitted in units of 2^{math.frexp(p)[1] - 1}")


#: the public name of the base of the forms
ScaleForm = _ScaleForm
