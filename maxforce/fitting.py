r"""Maximum-likelihood fits of the maxent marginal to raw force magnitudes.

The marginal is an exponential family in the natural parameters
``(A, B) = (la / s, lb / s**2)`` of force units, with sufficient statistics
``(sum F, sum F**2)``. So

* without a detection threshold the MLE is moment matching: one pass over the
  data, then :meth:`maxent_marginal.from_moments`;
* with a threshold ``t`` (photoelastic disks cannot resolve small forces) the
  truncated likelihood on ``[t, inf)`` is the same family in ``G = F - t`` with
  ``a' = A + 2 B t``: again moment matching, on the shifted data;
* with an upper limit the likelihood on ``[t, upper)`` is solved by Newton's
  method on the convex dual, ``log Z + A <F> + B <F^2>``, whose Hessian is the
  covariance of the sufficient statistics.

In every case the observed information equals ``n`` times that covariance
(canonical parameters of an exponential family), which gives ``cov`` and
``stderr`` by the delta method for ``(la, lb, scale)``.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import functools
import importlib
import math
import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ._multipliers import Multipliers
from ._radial import radial_moments
from ._special import log1mexp
from ._checks import check_forces, check_positive_int, check_real, pow2_unit, unmasked_forces
from .errors import ArgumentError, FitError
from .families.base import (FitResult, check_count, check_limits, information_criteria, force_natural,
                             normalized_multipliers)
from .marginal import cumulants, log_sf, maxent_marginal

__all__ = ["fit_marginal", "MarginalFit", "MarginalStats", "marginal_loglike", "fit_window_moments"]


@dataclass(frozen=True)
class MarginalStats:
    """Sufficient statistics of a (possibly windowed) sample, in units of ``unit``.

    ``n`` points in ``[threshold, upper)``; ``m1``, ``m2`` the sample means of
    ``G = (F - threshold) / unit`` and ``G**2``. A sampler evaluates the
    likelihood from these alone (:func:`marginal_loglike`).
    """

    n: int
    m1: float
    m2: float
    unit: float
    threshold: float = 0.0
    upper: float = math.inf


def marginal_loglike(a, b, stats: MarginalStats):
    """Log-likelihood of ``(a, b)`` — the natural parameters in units of ``G = (F-t)/unit`` —
    from sufficient statistics only; broadcasts over arrays of ``a``, ``b``.

    ``loglike = -n (a m1 + b m2 + log Z_window(a, b)) - n log(unit)`` (force density).
    Invalid parameters (``b < 0``, or ``b == 0`` with ``a <= 0``, or ``nan``) give ``-inf``;
    masked ``a`` or ``b`` give a masked result.
    """
    if np.ma.isMaskedArray(a) or np.ma.isMaskedArray(b):
        mask = np.ma.getmaskarray(a) | np.ma.getmaskarray(b)
        ll = marginal_loglike(np.ma.getdata(a), np.ma.getdata(b), stats)
        return np.ma.masked_array(ll, mask=np.broadcast_to(mask, np.shape(ll)))
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = (b > 0) | ((b == 0) & (a > 0))
    aa = np.where(ok, a, 1.0)
    bb = np.where(ok, b, 0.0)
    log_z, _ = radial_moments(aa, bb, 0)
    if math.isfinite(stats.upper):
        L = (stats.upper - stats.threshold) / stats.unit
        log_z = log_z + log1mexp(log_sf(L, aa, bb))
    ll = -stats.n * (aa * stats.m1 + bb * stats.m2 + log_z + math.log(stats.unit))
    return np.where(ok, ll, -np.inf)


@dataclass(frozen=True)
class MarginalFit(FitResult):
    """The result of :func:`fit_marginal` (the fields shared with every fit are those of
    :class:`~maxforce.families.FitResult`; ``names`` are ``("la", "lb", "scale")``).

    Attributes
    ----------
    dist : frozen :data:`~maxforce.maxent_marginal`
        The fitted model in force units (``scale = .scale``), on ``[0, inf)``.
    la, lb : float
        The normalized multipliers (Eq. 26): the model of ``x = F / scale``.
    scale : float
        The fitted model's mean force ``<F>`` (not the sample mean when a
        threshold cuts the data).
    cov, stderr : ndarray
        Covariance (3x3) and standard errors of ``(la, lb, scale)`` from the
        observed information.
    loglike, aic, bic : float
        Log-likelihood of the data used (a density in force units), and the
        information criteria with 2 free parameters.
    n : int
        Points used; ``n_excluded`` were outside ``[threshold, upper)``.
    converged : bool
    message : str
    self_consistency : dict
        The paper's check (computed on first access): the multipliers recomputed
        through Eq. 25 from the fitted model's own mean and variance
        (``la_eq1``, ``lb_eq1``) and their largest relative difference from
        ``la``, ``lb`` (``max_rel_diff``).
    stats : MarginalStats
        The sufficient statistics, for :func:`marginal_loglike` (Bayesian layer).
    natural : tuple
        ``(a, b)`` in units of ``stats``: the parameters ``marginal_loglike`` takes.
    """

    la: float
    lb: float
    scale: float
    upper: float | None
    natural: tuple = field(default=())
    names: ClassVar[tuple] = ("la", "lb", "scale")
    method: ClassVar[str] = "mle"   # "histogram": maxforce.histfit.HistogramFit

    @property
    def multipliers(self) -> Multipliers:
        """``la, lb`` (Eq. 26) as a read-only name -> value mapping (``dist.multipliers``)."""
        return Multipliers(("la", "lb"), (self.la, self.lb), who="MarginalFit.multipliers")

    @functools.cached_property
    def self_consistency(self) -> dict:
        # var/mean^2 of the law in its own scale (scale 1): the same in every force unit
        # (dist.var() is inf for forces at 1e300, mean**2 0 at 1e-300)
        d1 = maxent_marginal(self.la, self.lb)
        mean, var = float(d1.mean()), float(d1.var())
        la1, lb1 = maxent_marginal.solve_multipliers(var / mean / mean)
        diff = max(abs(la1 - self.la) / max(abs(self.la), 1e-300),
                   abs(lb1 - self.lb) / max(abs(self.lb), 1e-300) if self.lb else abs(lb1))
        return dict(la_eq1=la1, lb_eq1=lb1, max_rel_diff=diff)

    def __str__(self) -> str:
        se = self.stderr
        lines = [
            f"maxent marginal fit, n = {self.n}"
            + (f" ({self.n_excluded} outside the window)" if self.n_excluded else ""),
            f"  la    = {self.la: .6g} +/- {se[0]:.2g}",
            f"  lb    = {self.lb: .6g} +/- {se[1]:.2g}",
            f"  <F>   = {self.scale: .6g} +/- {se[2]:.2g}",
            f"  loglike = {self.loglike:.6g}, AIC = {self.aic:.6g}, BIC = {self.bic:.6g}",
            f"  Eq. 25 self-consistency: max rel diff {self.self_consistency['max_rel_diff']:.1e}",
            f"  {self.message}",
        ]
        return "\n".join(lines)


def _check_options(threshold, upper, rtol, maxiter):
    """The options of :func:`fit_marginal`, before any work (the window's limits by the
    families' one rule, :func:`~maxforce.families.base.check_limits`)."""
    check_real(rtol, "fit_marginal", "rtol", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    check_positive_int(maxiter, "fit_marginal", "maxiter")
    check_limits(threshold, upper, "fit_marginal")


def _validate(forces, threshold, upper, unit=1.0):
    """The window's checks (:func:`~maxforce._checks.check_forces`, the limits and at least
    3 forces inside, as every family's window), two reductions over the data when nothing
    is wrong; the forces are divided by ``unit`` (a power of two: exact)."""
    x = np.asarray(forces, dtype=float).ravel()
    if unit != 1.0:
        x = x / unit
    total = check_forces(x, "fit_marginal", unit)
    t, u = check_limits(threshold, upper, "fit_marginal")
    t, u = t / unit, u / unit
    if t > 0 or math.isfinite(u):
        g = x[(x >= t) & (x < u)] - t
        total = float(np.add.reduce(g))
    else:
        g = x
    check_count(g.size, t * unit, u * unit, "fit_marginal", 3)
    return x, g, t, u, total


#: ``fit_marginal``'s methods beyond the MLE: :mod:`maxforce.histfit` registers its dispatch
#: (``method="histogram"``) when maxforce is imported, so this module imports no consumer.
_METHODS = {"dispatch": None}


def register_method_dispatch(dispatch):
    """Make ``dispatch(method, forces, threshold=, upper=, options=)`` the handler of
    ``fit_marginal(..., method=...)`` for every method but the plain MLE (maxforce.histfit's)."""
    _METHODS["dispatch"] = dispatch


def fit_marginal(forces, *, threshold=None, upper=None, rtol=1e-13, maxiter=100, method="mle",
                 **histogram):
    """Fit the maxent marginal (Eq. 21) to raw force magnitudes by maximum likelihood
    (``method="mle"``) or, as the paper did, by least squares on the normalized histogram
    (``method="histogram"``: :func:`maxforce.histfit.fit_histogram`, whose options
    ``width, bins, range, density, evaluate, bootstrap, random_state`` pass through;
    ``rtol`` and ``maxiter`` are the MLE's).

    Parameters
    ----------
    forces : array_like
        Force magnitudes (normal or tangential), >= 0; zeros are allowed.
    threshold : float, optional
        Detection limit ``t``: only forces ``>= t`` are used, with the exact
        truncated likelihood (the model is still the density on ``[0, inf)``).
    upper : float, optional
        Upper limit of the window (forces ``>= upper`` are excluded), with the
        likelihood truncated there too.
    rtol : float
        Tolerance of the root solve / Newton iterations (the accuracy knob).
    maxiter : int
        Newton iterations allowed with ``upper`` set.
    method : {"mle", "histogram"}
        Maximum likelihood, or the paper's least-squares fit to the histogram
        (``MarginalFit.method`` records which).

    Returns
    -------
    MarginalFit

    Raises
    ------
    FitError
        NaN/inf, negative forces, fewer than 3 points in the window, all values
        equal, or a spread no maxent marginal has: coefficient of variation
        >= 1 (or, above a threshold ``t``, a variance at or beyond
        ``(mean - t)**2``). Every member of the family is log-concave, so none is
        more spread out than the exponential; such data need the exponential or a
        heavier-tailed form.
    """
    # -- input validation and scaling -----------------------------------------------------
    # masked entries are left out (counted in n_excluded); the work is done in a power-of-two
    # unit c of the largest force, so the squares neither overflow nor underflow and the
    # fit is the same in any force unit; the result is mapped back to force units at the end
    _check_options(threshold, upper, rtol, maxiter)
    if method != "mle" or histogram:
        if _METHODS["dispatch"] is None:
            # the histogram method registers itself when maxforce.histfit is imported
            # (import maxforce is lazy: a direct import of this module has not loaded it)
            importlib.import_module("maxforce.histfit")
        if _METHODS["dispatch"] is None:
            raise ArgumentError("fit_marginal", "method", method, "'mle' (no other method is registered)")
        return _METHODS["dispatch"](method, forces, threshold=threshold, upper=upper, options=histogram)
    (x,), n_masked = unmasked_forces("fit_marginal", forces)
    c = pow2_unit(x)
    fit = _fit_unit(x, threshold, upper, rtol, maxiter, c)
    if c == 1.0 and not n_masked:
        return fit
    return _to_force_units(fit, c, threshold, upper, n_masked)


def _to_force_units(fit, c, threshold, upper, n_masked):
    """A fit done on ``F / c`` expressed for ``F``: ``scale`` and its covariance row times
    ``c``, the log-likelihood (a density in force units) minus ``n log c``."""
    st = fit.stats
    stats = MarginalStats(n=st.n, m1=st.m1, m2=st.m2, unit=st.unit * c,
                          threshold=0.0 if threshold is None else float(threshold),
                          upper=math.inf if upper is None else float(upper))
    d = np.array([1.0, 1.0, c])
    with np.errstate(over="ignore"):
        cov = fit.cov * np.outer(d, d)          # Var(scale) overflows beyond ~1e154
    ll = fit.loglike - fit.n * math.log(c)
    k = 2
    return dataclasses.replace(
        fit, dist=maxent_marginal(fit.la, fit.lb, scale=fit.scale * c), scale=fit.scale * c,
        cov=cov, stderr=fit.stderr * d, loglike=ll, **information_criteria(ll, k, fit.n),
        n_excluded=fit.n_excluded + n_masked,
        threshold=threshold, upper=upper, stats=stats)


def _fit_unit(forces, threshold, upper, rtol, maxiter, c):
    """:func:`fit_marginal` of ``forces / c`` (the threshold and upper limit given in
    force units, as the user passed them; error messages quote force units)."""
    x, g, t, u, total = _validate(forces, threshold, upper, c)
    n = int(g.size)
    # sufficient statistics: sum G and sum G^2 (two-pass only when the spread is tiny)
    gmean = total / n
    var = float(np.dot(g, g)) / n - gmean * gmean
    if not var > 1e-6 * gmean * gmean:
        d = g - gmean
        var = float(np.dot(d, d)) / n
        if float(np.ptp(g)) <= 8.0 * np.finfo(float).eps * abs(gmean):
            var = 0.0                          # equal to rounding: a spread of round-off
    return fit_window_moments(n, gmean, var, int(x.size - n), t, u, threshold=threshold,
                              upper=upper, rtol=rtol, maxiter=maxiter, c=c)


def fit_window_moments(n, gmean, var, n_excluded, t, u, *, threshold=None, upper=None,
                       rtol=1e-13, maxiter=100, c=1.0, who="fit_marginal",
                       how="moment matching (exact MLE)"):
    """The maxent marginal's MLE from its sufficient statistics: ``n`` forces in the window
    ``[t, u)`` with mean ``gmean`` and (population) variance ``var`` of ``G = F - t``, all in
    units of ``c``; ``n_excluded`` forces outside. What :func:`fit_marginal` does after its
    one pass over the data, and what a merge of statistics from many files
    (:mod:`maxforce.mapreduce`) fits. ``threshold`` and ``upper`` are recorded as given.
    """
    if gmean <= 0 or var <= 0:
        raise FitError(
            f"{who}: all {n} forces in the window are equal ({(gmean + t) * c:g}); a "
            "maxent marginal needs a spread", reason="constant", value=float(gmean + t) * c,
            n=n)
    unit = gmean
    var_g = var / (gmean * gmean)  # normalized variance of G (mean 1)
    m2 = var_g + 1.0
    stats = MarginalStats(n=n, m1=1.0, m2=m2, unit=unit, threshold=t, upper=u)
    converged, message = True, how
    if not math.isfinite(u):
        if var_g >= 1.0:
            where = "" if t == 0 else f" above the threshold {t * c:g}"
            need = "variance < mean**2" if t == 0 else f"variance < (mean - {t * c:g})**2"
            raise FitError(
                f"{who}: the data{where} have coefficient of variation "
                f"{math.sqrt(var_g):.4g} >= 1 (variance {var_g * unit**2 * c * c:.6g} vs "
                f"{unit**2 * c * c:.6g}); no maxent marginal has that spread: every member is "
                f"log-concave and needs {need}. The exponential (lb = 0) is the widest "
                "member; such data need a heavier-tailed form",
                reason="cv_too_large", cv=math.sqrt(var_g), mean=(unit + t) * c,
                variance=var_g * unit**2 * c * c, threshold=t * c)
        a, b = maxent_marginal.solve_multipliers(var_g, rtol=max(rtol, 1e-16))
    else:
        a, b, converged, message = _newton_window(stats, rtol, maxiter)
    # natural parameters in G units -> force units: exponent -(a g + b g^2), g = (F - t)/unit
    A, B = force_natural(a, b, unit, t)
    cum_mean, cum = cumulants(A, B, 2)
    scale = float(cum_mean)
    la, lb = normalized_multipliers(A, B, scale)
    dist = maxent_marginal(la, lb, scale=scale)
    # observed information = n Cov(T) of the window model, T = (G, G^2) in G units
    cov_t = _window_cov(a, b, stats)
    try:
        cov_ab = np.linalg.inv(cov_t) / n
    except np.linalg.LinAlgError:
        raise FitError(
            f"{who}: the {n} forces in the window are too narrowly spread (coefficient "
            f"of variation {math.sqrt(var_g):.3g}): the covariance of (F, F^2), whose inverse "
            "gives the standard errors, is singular to working precision; a maxent marginal "
            "fit needs a wider spread", reason="constant", n=n, cv=math.sqrt(var_g)) from None
    # delta method (a, b) -> (la, lb, scale) through (A, B)
    J_AB = np.array([[1.0 / unit, -2.0 * t / unit**2], [0.0, 1.0 / unit**2]])
    _, mraw = radial_moments(A, B, 3)
    var_f = float(mraw[2] - mraw[1] ** 2)
    cov_f_f2 = float(mraw[3] - mraw[1] * mraw[2])
    ds = np.array([-var_f, -cov_f_f2])
    J = np.array([
        [scale + A * ds[0], A * ds[1]],
        [2 * B * scale * ds[0], scale**2 + 2 * B * scale * ds[1]],
        ds,
    ]) @ J_AB
    cov = J @ cov_ab @ J.T
    stderr = np.sqrt(np.clip(np.diag(cov), 0, None))
    ll = float(marginal_loglike(a, b, stats))
    k = 2
    return MarginalFit(
        dist=dist, la=float(la), lb=float(lb), scale=scale, cov=cov, stderr=stderr,
        loglike=ll, **information_criteria(ll, k, n), n=n,
        n_excluded=int(n_excluded), threshold=threshold, upper=upper, converged=converged,
        message=message, stats=stats, natural=(float(a), float(b)))


def _window_moments(a, b, L, kmax=4):
    """Raw moments <g^k>, k = 0..kmax, of exp(-a g - b g^2) on [0, L)."""
    _, m = radial_moments(a, b, kmax)
    if not math.isfinite(L):
        return m
    ls = float(log_sf(L, a, b))
    sfL = math.exp(ls)
    # the part beyond L is L + G' with G' ~ maxent(a + 2 b L, b)
    _, mt = radial_moments(a + 2 * b * L, b, kmax)
    tail = [sum(math.comb(k, j) * L ** (k - j) * mt[j] for j in range(k + 1)) for k in range(kmax + 1)]
    denom = -math.expm1(ls)
    return np.array([(m[k] - sfL * tail[k]) / denom for k in range(kmax + 1)])


def _window_cov(a, b, stats):
    L = (stats.upper - stats.threshold) / stats.unit
    m = _window_moments(float(a), float(b), L, 4)
    return np.array([[m[2] - m[1] ** 2, m[3] - m[1] * m[2]],
                     [m[3] - m[1] * m[2], m[4] - m[2] ** 2]])


def _newton_window(stats, rtol, maxiter):
    """Newton on the convex dual log Z_L + a m1 + b m2 with b > 0 (window [0, L))."""
    L = (stats.upper - stats.threshold) / stats.unit
    target = np.array([stats.m1, stats.m2])
    var = stats.m2 - stats.m1**2
    if var < 1.0:
        a, b = maxent_marginal.solve_multipliers(var)
    else:
        a, b = 1.0, 0.05
    b = max(b, 1e-6)

    def dual(a_, b_):
        return -float(marginal_loglike(a_, b_, stats)) / stats.n - math.log(stats.unit)

    f = dual(a, b)
    for it in range(1, maxiter + 1):
        m = _window_moments(a, b, L, 4)
        grad = target - m[1:3]
        H = np.array([[m[2] - m[1] ** 2, m[3] - m[1] * m[2]],
                      [m[3] - m[1] * m[2], m[4] - m[2] ** 2]])
        step = np.linalg.solve(H, grad)
        lam = 1.0
        while True:
            a_n, b_n = a - lam * step[0], b - lam * step[1]
            if b_n > 0 or (b_n == 0 and a_n > 0):
                f_n = dual(a_n, b_n)
                if f_n <= f + 1e-15 * abs(f):
                    break
            lam /= 2.0
            if lam < 1e-12:
                if b < 1e-10:
                    raise FitError(
                        "fit_marginal: the data in the window are flatter than every maxent "
                        "marginal (the likelihood maximum lies at lb < 0); widen the window or "
                        "drop `upper`", reason="no_maxent_in_window", upper=stats.upper)
                return a, b, False, f"line search stalled after {it} Newton steps"
        a, b, f = a_n, b_n, f_n
        if abs(lam * step[0]) <= rtol * max(abs(a), 1.0) and abs(lam * step[1]) <= rtol * max(b, 1e-300) + 1e-300:
            return a, b, True, f"Newton on the windowed likelihood converged in {it} steps"
        if np.max(np.abs(grad)) < 1e-15:
            return a, b, True, f"Newton on the windowed likelihood converged in {it} steps"
    return a, b, False, f"Newton did not converge in {maxiter} steps"
