r"""The maxent marginal (the paper's Eq. P) as a family, and its fit on the closed domain.

Parameters ``la_s, lb_s``: the multipliers of ``F / unit``; reported ``la, lb, scale`` as
on :class:`~maxforce.MarginalFit`. The distribution is :data:`maxforce.maxent_marginal`
(:mod:`maxforce.marginal` and its kernels), the sufficient statistics
:class:`~maxforce.fitting.MarginalStats` and the fit :func:`~maxforce.fit_marginal`
(:mod:`maxforce.fitting`): this module imports them. Declared here: the exponential is
this family at ``lb_s = 0``, on the boundary of its domain (:data:`~.base.NESTED`), and the
calibration study's prior (``sbc_prior``).

:class:`MaxentClosed` is the family with its MLE on the closed domain (the exponential face
``lb = 0`` included): the one :func:`maxforce.compare` fits (:meth:`MaxentFamily.comparable`).
"""
from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
from scipy import optimize, stats

from ..errors import FitError
# the module, not its names: maxforce.fitting imports families.base, so that whichever of
# the two is imported first (``import maxforce`` is lazy) the other finds it
from .. import fitting as _fitting
from .._radial import radial
from ._sums import MarginalSums
from .._marginal_math import log_sf
from ..marginal import _check_params, maxent_marginal
from .base import (OPTIMUM_LLTOL, Family, FormFit, Nesting, Window, _as_forces, check_limits,
                   forces_of, information_criteria, normalized_multipliers, register)

__all__ = ["MaxentFamily", "MaxentClosed", "maxent_face"]


def MarginalStats(**kw):  # noqa: N802  (the names of maxforce.fitting, looked up at call)
    return _fitting.MarginalStats(**kw)


def fit_marginal(*args, **kw):
    return _fitting.fit_marginal(*args, **kw)


def marginal_loglike(a, b, stats):
    return _fitting.marginal_loglike(a, b, stats)


# --------------------------------------------------------------------------- family
@register("maxent", aliases=("maxent_marginal",))
class MaxentFamily(Family):
    """The maxent marginal (Eq. P) as a family: parameters ``la_s, lb_s``, the multipliers
    of ``F / unit``; reported ``la, lb, scale`` as on :class:`~maxforce.MarginalFit` (the
    multipliers of ``F / scale``, ``scale`` the model's mean force). The likelihood is
    :func:`~maxforce.marginal_loglike` on the window's sufficient statistics (O(1))."""

    name = "maxent"
    param_names = ("la_s", "lb_s")
    bounds = ((-math.inf, math.inf), (0.0, math.inf))
    description = "the maxent marginal exp(-la x - lb x^2) (Eq. P)"
    contains = {"exponential": Nesting(1, "boundary", "lb_s = 0")}
    sbc_prior = {"la_s": stats.norm(0.0, 0.7), "lb_s": stats.lognorm(s=0.5, scale=0.5)}

    @property
    def reported_names(self):
        return ("la", "lb", "scale")

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        la, lb = theta[..., 0], theta[..., 1]
        return np.isfinite(la) & np.isfinite(lb) & ((lb > 0) | ((lb == 0) & (la > 0)))

    #: the additive statistics: ``n``, the mean and the squared deviations of ``F - t``
    stats_type = MarginalSums

    def _prepare(self, win):
        s = MarginalSums._inside(np.asarray(win.x, dtype=float), win.threshold, win.upper, 0,
                                 defer_hist=True)
        win.cache["sums"] = s
        self._use_stats(win, s)

    def _use_stats(self, win, s):
        """``cache["stats"]``: the :class:`~maxforce.fitting.MarginalStats` of ``G = (F -
        t)/gu`` in the unit ``gu`` of the statistics' mean (``m1 = 1``, ``m2 = 1 +`` the
        variance over ``gu^2``), and of the window itself (``unit_stats``)."""
        gu = s.mean if s.mean > 0 else 1.0
        m1 = s.mean / gu
        m2 = m1 * m1 + s.rel_m2 / s.n if s.n else 0.0     # (scale-free: no square of gu)
        win.cache["stats"] = MarginalStats(n=s.n, m1=m1, m2=m2, unit=gu,
                                           threshold=win.threshold, upper=win.upper)
        L = (win.upper - win.threshold) / gu
        win.cache["unit_stats"] = MarginalStats(n=1, m1=0.0, m2=0.0, unit=1.0, threshold=0.0,
                                                upper=L)
        # the observations' G (pointwise; on a window of statistics its subsample's)
        win.cache["g"] = (np.asarray(win.x, dtype=float) - win.threshold) / gu

    # (every map below in ratios of units, never a square of one: forces at 1e200 or 1e-200
    # gave unit**2 = inf or 0, a ZeroDivisionError in force_natural)
    def _logpdf_full(self, x, theta, unit):
        theta = np.asarray(theta, dtype=float)
        return maxent_marginal.logpdf(x / unit, theta[..., 0], theta[..., 1]) - math.log(unit)

    def _logsf_full(self, x, theta, unit):
        """``log P(F > x)`` (the marginal's :func:`~maxforce._marginal_math.log_sf`, as
        ``maxent_marginal.logsf`` evaluates it for forces ``x >= 0`` and valid multipliers)
        without scipy's broadcasting of the multipliers to every force: one member's regime
        and normalizer once (the goodness of fit's PIT on 1e6 forces per replicate)."""
        theta = np.asarray(theta, dtype=float)
        la, lb = theta[..., 0], theta[..., 1]
        _check_params(la, lb)
        return log_sf(np.asarray(x, dtype=float) / unit, la, lb)

    def _ab(self, theta, win):
        """``(a, b)`` of ``g = (F - t)/gu`` (the window statistics' unit ``gu``) from the
        multipliers of ``F/unit``: :func:`~.base.window_natural` in the ratio ``gu/unit``."""
        theta = np.asarray(theta, dtype=float)
        r = win.cache["stats"].unit / win.unit
        la, lb = theta[..., 0], theta[..., 1]
        return (la + 2.0 * lb * (win.threshold / win.unit)) * r, lb * r * r

    def loglike(self, theta, win):
        a, b = self._ab(theta, win)
        return marginal_loglike(a, b, win.cache["stats"])

    def vectorized_loglike(self, win):
        """:meth:`loglike` of all walkers at once, compiled (:func:`_rows_loglike`: the
        same arithmetic as :func:`~maxforce.marginal_loglike` on the radial kernel, one
        call for every row instead of ~20 array operations); the generic path on a window
        with an upper limit."""
        st = win.cache["stats"]
        if math.isfinite(st.upper):
            return super().vectorized_loglike(win)
        # the ratios of :meth:`_ab` (no square of a unit: forces at 1e+-300 stay finite)
        args = (float(st.unit / win.unit), float(win.threshold / win.unit), float(st.n),
                float(st.m1), float(st.m2), math.log(st.unit))

        def ll(theta):
            return _rows_loglike(np.ascontiguousarray(theta, dtype=float), *args)
        return ll

    def pointwise(self, theta, win):
        a, b = self._ab(theta, win)
        st = win.cache["stats"]
        mlogz = marginal_loglike(a, b, win.cache["unit_stats"])   # -log Z_window(a, b)
        g = win.cache["g"]
        a, b, mlogz = (np.asarray(v)[..., None] for v in (a, b, mlogz))
        with np.errstate(invalid="ignore"):
            return -(a * g + b * g * g) + mlogz - math.log(st.unit)

    def reported(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        la_s, lb_s = theta[..., 0], theta[..., 1]
        m = np.asarray(maxent_marginal.mean(la_s, lb_s), dtype=float)   # mean of F/unit
        la, lb = normalized_multipliers(la_s, lb_s, m)
        return {"la": la, "lb": lb, "scale": m * win.unit}

    def dist(self, theta, win):
        r = self.reported(theta, win)
        return maxent_marginal(float(r["la"]), float(r["lb"]), scale=float(r["scale"]))

    def rvs(self, theta, size, rng, win):
        theta = np.asarray(theta, dtype=float)
        la, lb, u = float(theta[0]), float(theta[1]), win.unit
        # above t the law of (F - t)/unit is maxent(la + 2 lb t/unit, lb): exact, no rejection
        d = maxent_marginal(la + 2.0 * lb * (win.threshold / u), lb)
        if not math.isfinite(win.upper):
            return win.threshold + u * np.asarray(d.rvs(size, random_state=rng))
        su = float(d.sf((win.upper - win.threshold) / u))
        return win.threshold + u * np.asarray(d.isf(1.0 - rng.uniform(size=size) * (1.0 - su)))

    def rvs_many(self, theta, size, rng, win):
        """:meth:`rvs` at every row of ``theta (m, 2)`` without a frozen distribution per
        row: above ``t`` the law of ``F - t`` is ``maxent(A + 2 B t, B)``, drawn exactly
        by the compiled samplers of :mod:`maxforce._marginal_rvs` row by row (no upper
        limit) or by one vectorized inverse survival function over all rows (an upper
        limit)."""
        from .._marginal_rvs import sample as _draw
        theta = np.asarray(theta, dtype=float)
        # in units of the window's unit (as :meth:`rvs`): F = t + unit G, G above 0 drawn
        # from maxent(la_s + 2 lb_s t/unit, lb_s) (no square of a unit)
        u = win.unit
        a = theta[:, 0] + 2.0 * theta[:, 1] * (win.threshold / u)
        B = theta[:, 1]
        size = int(size)
        if not math.isfinite(win.upper):
            out = np.empty((theta.shape[0], size))
            for j in range(theta.shape[0]):
                out[j] = _draw(float(a[j]), float(B[j]), size, rng)
            return win.threshold + u * out
        a, B = a[:, None], B[:, None]
        su = maxent_marginal.sf((win.upper - win.threshold) / u, a, B)
        q = 1.0 - rng.uniform(size=(theta.shape[0], size)) * (1.0 - su)
        return win.threshold + u * np.asarray(maxent_marginal.isf(q, a, B))

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        # the raw forces: fit_marginal works in a power-of-two unit of the largest of them,
        # so the fit from a window takes the identical path (to the bit) as on the raw data
        win.cache["raw"] = _as_forces(data, self.which)
        return win

    def fit(self, data, threshold=None, upper=None, *, unit=None, profile=True):
        """:func:`~maxforce.fit_marginal` (exact moment matching or Newton on the window);
        ``profile`` is for :class:`MaxentClosed`'s face (an interior fit's errors are the
        observed information)."""
        if isinstance(data, Window) and not data.complete:
            # a window of merged statistics: the fit of fit_marginal_sums (the same moment
            # equations fit_marginal solves after its pass over the data)
            s = data.cache["sums"]
            return _fitting.fit_window_moments(
                s.n, s.mean, s.rel_m2 / s.n * s.mean * s.mean, s.n_excluded, s.threshold, s.upper,
                threshold=data.threshold or None,
                upper=data.upper if math.isfinite(data.upper) else None,
                who=self.name, how="moment matching (exact MLE) on merged statistics")
        if isinstance(data, Window):
            # the raw forces, so that the power-of-two unit (from the largest force) is
            # fit_marginal's own and the fit is bit-equal to it
            f = fit_marginal(data.cache.get("raw", data.x), threshold=data.threshold or None,
                             upper=data.upper if math.isfinite(data.upper) else None)
            return dataclasses.replace(f, n_excluded=data.n_excluded)
        check_limits(threshold, upper, self.name)
        if unit is not None:
            self.window(data, threshold, upper, unit)   # the unit checked (the fit does not use it)
        x, n_masked = forces_of(data, self.which, self.name)
        f = fit_marginal(x, threshold=threshold, upper=upper)
        return dataclasses.replace(f, n_excluded=f.n_excluded + n_masked) if n_masked else f

    def mle(self, win, starts=()):
        """The bootstrap's refit on the window's sufficient statistics (O(1) in ``n``): on
        ``[t, inf)`` the moment equation of ``<g^2>`` at ``<g> = 1``
        (:meth:`~maxforce.marginal.maxent_marginal_gen.solve_multipliers`, what
        :func:`~maxforce.fit_marginal` solves) without the frozen law and the observed
        information of a reported fit; with an upper limit :meth:`fit` itself. Data wider
        than every member (``cv_too_large``) raise :class:`~maxforce.errors.FitError` as
        :meth:`fit` does (:class:`MaxentClosed` refits on the face)."""
        st = win.cache["stats"]
        if math.isfinite(win.upper):
            return super().mle(win, starts)
        var = st.m2 - st.m1 * st.m1
        if not var < 1.0 or not var > 0.0:
            return super().mle(win, starts)   # fit's own errors (cv_too_large, constant)
        a, b = maxent_marginal.solve_multipliers(var / (st.m1 * st.m1), rtol=1e-13)
        # (a, b) multiply g/(m1 gu): theta = (A unit, B unit^2) of the natural parameters in
        # force units, in the ratios r = unit/(gu m1) and t/(gu m1) (no square of a unit)
        c = st.unit * st.m1
        r, tt = (win.unit / st.unit) / st.m1, win.threshold / c
        return np.array([(a - 2.0 * b * tt) * r, b * r * r])

    def theta_of(self, fit, win):
        """``(la_s, lb_s)`` of ``F/unit`` from the fit's natural ``(a, b)`` of
        ``g = (F - t)/su``: :func:`~.base.force_natural` times the unit, in the ratio
        ``unit/su`` (no square of a unit)."""
        a, b = fit.natural
        r = win.unit / fit.stats.unit
        t = fit.stats.threshold / fit.stats.unit
        return np.array([(a - 2.0 * b * t) * r, b * r * r])

    def _starts(self, win):
        return [np.array([0.0, 0.5])]

    def comparable(self):
        return MaxentClosed() if type(self) is MaxentFamily else self

    def default_prior(self, win):
        """``la_s ~ Normal(0, 5)``, ``lb_s ~ HalfNormal(5)``: the paper's multipliers of
        mean-normalized forces are O(1) (``la`` in [-0.7, 1], ``lb`` in [0.01, 0.6]); these
        are nearly flat there and allow a few times more. ``lb_s >= 0`` is the domain."""
        return {"la_s": stats.norm(0.0, 5.0), "lb_s": stats.halfnorm(scale=5.0)}


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rows_loglike(theta, r, tu, n, m1, m2, log_gu):
    """:meth:`MaxentFamily.loglike` on a window without an upper limit, row by row of
    ``theta (m, 2)``: the natural parameters of ``G = (F - t)/gu`` (:meth:`MaxentFamily._ab`,
    :func:`~.base.window_natural` in the ratios ``r = gu/unit``, ``tu = t/unit``)
    ``a = (la_s + 2 lb_s tu) r``, ``b = lb_s r^2``, and ``-n (a m1 + b m2 + log Z(a, b) +
    log gu)`` (:func:`~maxforce.marginal_loglike`, ``log Z`` from
    :func:`maxforce._radial.radial`); ``-inf`` outside the domain (``b > 0``, or ``b = 0``
    with ``a > 0``)."""
    m = theta.shape[0]
    out = np.empty(m)
    buf = np.empty(1)
    r2 = r * r
    for i in range(m):
        a = (theta[i, 0] + 2.0 * theta[i, 1] * tu) * r
        b = theta[i, 1] * r2
        if b > 0.0 or (b == 0.0 and a > 0.0):
            log_z = radial(a, b, 0, buf)
            out[i] = -n * (a * m1 + b * m2 + log_z + log_gu)
        else:
            out[i] = -np.inf
    return out


# --------------------------------------------------------------------------- the face
def maxent_face(fam, win):
    """The maxent MLE on its ``lb = 0`` face (the exponential, renormalized on the window):
    where the data's spread exceeds every interior member (``fit_marginal``'s
    ``cv_too_large``), the likelihood, concave in the natural parameters, peaks there."""

    def nll(la):
        return -float(fam.loglike(np.array([la, 0.0]), win))

    la0 = win.unit / max(float(fam.sums(win).mean), 1e-300)   # the mean of F - t
    r = optimize.minimize_scalar(nll, bracket=(0.5 * la0, la0), tol=1e-12)
    return np.array([float(r.x), 0.0])


def face_kkt(fam, win, th, ll):
    """The KKT check of a maximum on the face ``lb = 0`` (:class:`~.base.FitResult`,
    ``optimum_ok``): ``la`` stationary along the face (steps of 1e-4 and 1e-6 of it either
    way do not raise log L) and stepping into the domain (``lb`` of 1e-4 .. 1e-8 in the
    window's units) does not raise it either, each by more than
    :data:`~.base.OPTIMUM_LLTOL` in log L: ``(ok, why_not)``."""
    tol = OPTIMUM_LLTOL
    la = float(th[0])
    for h in (1e-4, 1e-6):
        for v in (la * (1 + h), la * (1 - h)):
            gain = float(fam.loglike(np.array([v, 0.0]), win)) - ll
            if gain > tol:
                return False, f"la is not stationary on the face (log L rises by {gain:.3g})"
    for lb in (1e-4, 1e-6, 1e-8):
        gain = float(fam.loglike(np.array([la, lb]), win)) - ll
        if gain > tol:
            return False, (f"log L rises by {gain:.3g} into the domain (lb = {lb:g}): the "
                           "maximum is not on the face")
    return True, ""


def face_profile(fam, win, th, ll, level=0.95):
    """Profile-likelihood intervals ``{"la_s": (lo, hi), "lb_s": (0, hi)}`` of a maximum on the
    face ``lb = 0`` (:class:`~.base.FitResult`, ``uncertainty = "profile"``): the likelihood is
    concave in ``(la_s, lb_s)`` (an exponential family in its natural parameters), so each
    profile is concave and its crossings are found by bracketing and Brent's method. ``la_s``:
    where ``max over lb_s >= 0`` falls ``chi2_1(level)/2`` below the maximum (Wilks).
    ``lb_s``: one-sided, the maximum on the boundary of its domain, so the crossing of
    ``chi2_1(2 level - 1)/2`` (the chi-bar-square ``chi2_0/2 + chi2_1/2`` of Self and Liang
    1987: 1.35 at 95 %)."""
    la0 = float(th[0])

    def ll_at(la, lb):
        v = float(fam.loglike(np.array([la, lb]), win))
        return v if math.isfinite(v) else -1e300

    def prof_la(la):      # max over lb >= 0 (the face included)
        r = optimize.minimize_scalar(lambda lb: -ll_at(la, lb), bounds=(0.0, 50.0),
                                     method="bounded", options=dict(xatol=1e-10))
        return max(-r.fun, ll_at(la, 0.0))

    def prof_lb(lb):      # max over la
        r = optimize.minimize_scalar(lambda la: -ll_at(la, lb), bracket=(0.5 * la0, la0),
                                     tol=1e-10)
        return -r.fun

    def crossing(f, x0, step, target):
        inner, x = x0, x0 + step
        for _ in range(60):
            if f(x) < target:
                return optimize.brentq(lambda v: f(v) - target, inner, x, xtol=1e-10,
                                       rtol=1e-10)
            inner, step = x, 2.0 * step
            x = x0 + step
        return math.copysign(math.inf, step)

    drop = 0.5 * float(stats.chi2.ppf(level, 1))
    d1 = 0.5 * float(stats.chi2.ppf(2 * level - 1, 1))
    h = 0.05 * abs(la0) + 1e-3
    return {"la_s": (crossing(prof_la, la0, -h, ll - drop), crossing(prof_la, la0, h, ll - drop)),
            "lb_s": (0.0, crossing(prof_lb, 0.0, 1e-3, ll - d1))}


class MaxentClosed(MaxentFamily):
    """The maxent family with its MLE on the closed domain (the exponential face ``lb = 0``
    included), so that data wider than every interior member can be fitted and sampled. A
    fit on the face is a :class:`~.base.FormFit` (``message`` says so; no observed
    information there: ``cov`` is ``nan``), its optimum certified by :func:`face_kkt`, its
    errors the profile intervals of :func:`face_profile` (``stderr`` of ``la_s`` their
    half-width / 1.96, of ``lb_s`` ``nan``: one-sided)."""

    def fit(self, data, threshold=None, upper=None, *, unit=None, profile=True):
        """The interior fit, or the face's (``profile``: its profile intervals, else no
        errors: ``uncertainty = "none"``)."""
        win = data if isinstance(data, Window) else self.window(data, threshold, upper, unit)
        try:
            return super().fit(win)
        except FitError as e:
            if getattr(e, "reason", None) not in ("cv_too_large", None):
                raise
            th = maxent_face(self, win)
            ll = float(self.loglike(th, win))
            ok, note = face_kkt(self, win, th, ll)
            iv = face_profile(self, win, th, ll) if ok and profile else None
            se = (np.array([(iv["la_s"][1] - iv["la_s"][0]) / (2 * 1.959963984540054), math.nan])
                  if iv else np.full(2, np.nan))
            return FormFit(dist=self.dist(th, win), cov=np.full((2, 2), np.nan),
                           stderr=se, loglike=ll,
                           **information_criteria(ll, self.k, win.n), n=win.n,
                           n_excluded=win.n_excluded, threshold=win.threshold or None,
                           converged=bool(iv), message="maximum likelihood on the face lb = 0 "
                           "(the exponential): the data are wider than every interior member; "
                           + ("errors from profile-likelihood intervals (lb_s one-sided)" if iv
                              else "no errors (profile=False)" if ok
                              else f"optimum NOT certified: {note}"),
                           optimum_ok=ok, uncertainty="profile" if iv else "none",
                           intervals=iv, optimum_note=note,
                           stats=win, family=self.name, names=self.param_names, theta=th,
                           unit=win.unit, upper=win.upper if math.isfinite(win.upper) else None)

    def mle(self, win, starts=()):
        """:meth:`MaxentFamily.refit`, on the face ``lb = 0`` where the data are wider than
        every interior member (:func:`maxent_face`). The face is solved at once where the
        window's sufficient statistics already say the data are that wide (``var >= 1`` in
        units of the mean, no upper limit): the generic path would run :meth:`fit`, with its
        profile intervals, only to reach the same face (72 % of the demo's bootstrap)."""
        st = win.cache.get("stats")
        if st is not None and not math.isfinite(win.upper) and st.m1 > 0:
            if not st.m2 - st.m1 * st.m1 < 1.0:
                return maxent_face(self, win)
        try:
            return super().mle(win, starts)
        except FitError as e:
            if getattr(e, "reason", None) not in ("cv_too_large", None):
                raise
            return maxent_face(self, win)

    def theta_of(self, fit, win):
        if isinstance(fit, FormFit):
            return np.asarray(fit.theta, dtype=float)
        return super().theta_of(fit, win)
