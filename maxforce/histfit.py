r"""Least-squares fits of the maxent marginal to the normalized histogram: the paper's method.

The paper "fitted the best values of the Lagrange multipliers using the data and the
functional form Eq. (Pnew)" and calls the mean and variance taken from the data "inferior"
(section "Comparison"): a curve fit of

    p(x; la, lb) = exp(-la x - lb x^2) / Z(la, lb),     Z of Eq. 22,

to the histogram of the mean-normalized forces ``x = F / <F>`` (``<F>`` the sample mean),
not maximum likelihood. The fitted density has a mean and variance of its own ("the
mean and variance may deviate somewhat from their counterparts evaluated directly from the
data"), so the fitted ``(la, lb)`` are not those of a unit-mean density: they are what the
paper prints.

:func:`fit_histogram` does that fit:

* bins of width ``width`` (0.1 by default) from the threshold (0 without one) over the
  data, or given edges; the normalized histogram ``d_k = c_k / (n w_k)`` over the ``n``
  forces in the window (a force outside the histogram's range still counts in ``n``);
* the model at each bin: the density at the bin's centre (``evaluate="center"``, what a
  curve fit to the histogram's points does) or the bin's mean density
  ``(cdf(b_k) - cdf(a_k)) / w_k`` (``"average"``, free of the binning bias); with a window
  ``[t, upper)`` divided by its probability (the histogram is of the forces seen);
* unweighted least squares on ``d_k`` (``density="linear"``) or on ``log d_k``
  (``"log"``, empty bins left out and counted), by :func:`scipy.optimize.least_squares`
  with ``lb >= 0``;
* standard errors from the fit's Jacobian, ``s^2 (J^T J)^{-1}`` with
  ``s^2 = RSS / (K - 2)`` (what :func:`scipy.optimize.curve_fit` reports), and optionally
  from a nonparametric bootstrap (the whole procedure repeated on resampled forces);
* the result as a :class:`~maxforce.MarginalFit` (:class:`HistogramFit`, ``method =
  "histogram"``): ``la, lb`` are the fitted density renormalized to unit mean
  (:func:`unit_mean_multipliers`), ``scale`` its mean in force units, as the MLE reports
  them; ``la_fit, lb_fit`` the multipliers as fitted, on the axis ``x = F / <F>``.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy import optimize

from ._checks import check_choice, check_forces, check_positive_int, check_random_state, check_real, \
    pow2_unit, unmasked_forces
from ._radial import radial_moments
from ._special import log1mexp
from .errors import ArgumentError, FitError
from .families.base import check_count, check_limits, information_criteria, window_natural
from .fitting import MarginalFit, MarginalStats, fit_marginal, marginal_loglike, register_method_dispatch
from .marginal import log_sf, maxent_marginal

__all__ = ["fit_histogram", "HistogramFit", "unit_mean_multipliers", "METHODS"]

#: The fitting methods of :func:`~maxforce.fit_marginal` (``method=``).
METHODS = ("mle", "histogram")

_DEFAULT_WIDTH = 0.1
_MAX_BINS = 100_000
_OPTIONS = ("width", "bins", "range", "density", "evaluate", "bootstrap", "random_state")


def unit_mean_multipliers(la, lb):
    r"""The multipliers of a maxent marginal rescaled to unit mean, and its mean.

    If ``x`` has the density ``exp(-la x - lb x^2)/Z`` with mean ``m`` then ``y = x / m``
    has ``exp(-la m y - lb m^2 y^2)/Z'`` and mean 1 (Eq. 26 with ``<F> = m``):

        (la', lb') = (la m, lb m^2),      m = <x>(la, lb).

    This is how the paper's printed multipliers (fits whose density is not unit-mean)
    compare with unit-mean fits. Broadcasts over ``la``, ``lb``.

    Returns
    -------
    la1, lb1, m : float or ndarray
    """
    la = np.asarray(la, dtype=float)
    lb = np.asarray(lb, dtype=float)
    m = np.asarray(maxent_marginal(la, lb).mean(), dtype=float)
    out = la * m, lb * m * m, m
    return tuple(v[()] if v.ndim == 0 else v for v in out)


@dataclass(frozen=True)
class HistogramFit(MarginalFit):
    """The result of :func:`fit_histogram` (``fit_marginal(..., method="histogram")``).

    Every field of :class:`~maxforce.MarginalFit` means what it means there: ``la, lb``
    the unit-mean multipliers of the fitted density, ``scale`` its mean in force units,
    ``loglike`` the log-likelihood of the data at the fitted density (never larger than
    the MLE's), except that ``cov`` and ``stderr`` of ``(la, lb, scale)`` come from the
    least-squares Jacobian (delta method; ``scale``'s also carries the sample mean's
    variance), not from the observed information.

    Attributes
    ----------
    la_fit, lb_fit : float
        The multipliers as fitted, on the axis ``x = F / x_unit``: what the paper prints.
    cov_fit : ndarray
        2x2 covariance of ``(la_fit, lb_fit)``, ``s^2 (J^T J)^{-1}`` with ``s^2 = RSS/dof``
        (:func:`scipy.optimize.curve_fit`'s): it takes the bins' errors as independent and
        equal, which they are not.
    cov_fit_sandwich, cov_sandwich, stderr_sandwich : ndarray
        The sandwich ``H^{-1} J^T S J H^{-1}`` (``H = J^T J``, ``S`` the multinomial
        covariance of the histogram from its counts; the sample mean's own spread left out)
        for ``(la_fit, lb_fit)``, and by the delta method for ``(la, lb, scale)``.
    x_unit : float
        ``<F>`` of the window's forces (force units): the histogram is of ``F / x_unit``.
    edges, hist : ndarray
        The bin edges (in ``x``) and the normalized histogram ``c_k / (n w_k)``.
    used : ndarray of bool
        The bins in the least squares (all, or the non-empty ones with ``density="log"``).
    density, evaluate : str
        ``"linear"``/``"log"`` and ``"center"``/``"average"`` (see :func:`fit_histogram`).
    rss : float
        The residual sum of squares; ``dof`` = bins used - 2.
    on_boundary : bool
        The optimum lies on ``lb = 0`` (the exponential face): standard errors are then not
        certified.
    n_outside_range : int
        Forces in the window but outside the histogram's range (counted in its normalization).
    stderr_bootstrap, cov_bootstrap : ndarray or None
        Bootstrap standard errors and covariance of ``(la, lb, scale)``; ``None`` without
        ``bootstrap``. ``stderr_fit_bootstrap``: of ``(la_fit, lb_fit)``.
    n_bootstrap, n_bootstrap_failed : int
        Resamples drawn, and those whose fit failed (left out of the bootstrap).
    """

    la_fit: float = math.nan
    lb_fit: float = math.nan
    cov_fit: np.ndarray = field(default=None, repr=False)
    cov_fit_sandwich: np.ndarray = field(default=None, repr=False)
    cov_sandwich: np.ndarray = field(default=None, repr=False)
    stderr_sandwich: np.ndarray = field(default=None, repr=False)
    x_unit: float = math.nan
    edges: np.ndarray = field(default=None, repr=False)
    hist: np.ndarray = field(default=None, repr=False)
    used: np.ndarray = field(default=None, repr=False)
    density: str = "linear"
    evaluate: str = "center"
    rss: float = math.nan
    dof: int = 0
    on_boundary: bool = False
    n_outside_range: int = 0
    stderr_bootstrap: np.ndarray | None = field(default=None, repr=False)
    cov_bootstrap: np.ndarray | None = field(default=None, repr=False)
    stderr_fit_bootstrap: np.ndarray | None = field(default=None, repr=False)
    n_bootstrap: int = 0
    n_bootstrap_failed: int = 0
    method: ClassVar[str] = "histogram"

    @property
    def stderr_fit(self) -> np.ndarray:
        """Jacobian standard errors of ``(la_fit, lb_fit)`` (from ``cov_fit``)."""
        return np.sqrt(np.clip(np.diag(self.cov_fit), 0, None))

    @property
    def stderr_fit_sandwich(self) -> np.ndarray:
        """Sandwich standard errors of ``(la_fit, lb_fit)`` (from ``cov_fit_sandwich``)."""
        return np.sqrt(np.clip(np.diag(self.cov_fit_sandwich), 0, None))

    def __str__(self) -> str:
        se, sf = self.stderr, self.stderr_fit
        bs = self.stderr_bootstrap
        b = (lambda k: f" [bootstrap {bs[k]:.2g}]") if bs is not None else (lambda k: "")
        bf = self.stderr_fit_bootstrap
        c = (lambda k: f" [bootstrap {bf[k]:.2g}]") if bf is not None else (lambda k: "")
        lines = [
            f"maxent marginal, least squares on the {self.density} histogram "
            f"({int(self.used.sum())} bins, {self.evaluate}), n = {self.n}"
            + (f" ({self.n_excluded} outside the window)" if self.n_excluded else ""),
            f"  as fitted on x = F/{self.x_unit:.6g}: la = {self.la_fit: .6g} +/- {sf[0]:.2g}{c(0)}, "
            f"lb = {self.lb_fit: .6g} +/- {sf[1]:.2g}{c(1)}",
            f"  unit mean: la    = {self.la: .6g} +/- {se[0]:.2g}{b(0)}",
            f"             lb    = {self.lb: .6g} +/- {se[1]:.2g}{b(1)}",
            f"             <F>   = {self.scale: .6g} +/- {se[2]:.2g}{b(2)}",
            "  (+/-: the Jacobian s.e.; sandwich s.e. of (la, lb, <F>): "
            + ", ".join(f"{v:.2g}" for v in self.stderr_sandwich) + ")",
            f"  rss = {self.rss:.4g} (dof {self.dof}); loglike = {self.loglike:.6g}, AIC = {self.aic:.6g}",
            f"  {self.message}",
        ]
        return "\n".join(lines)


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class _Spec:
    width: float | None
    bins: object            # None, an int, or an ndarray of edges
    range: tuple | None
    density: str
    evaluate: str


def _check_spec(width, bins, range, density, evaluate, who) -> _Spec:
    density = check_choice(density, who, "density", ("linear", "log"))
    evaluate = check_choice(evaluate, who, "evaluate", ("center", "average"))
    if width is not None and bins is not None:
        raise ArgumentError(who, "width", width, "None when bins is given",
                            message=f"{who}: give the bin width or the bins, not both "
                                    f"(width={width!r}, bins={bins!r})")
    if width is not None:
        if not isinstance(width, numbers.Real):
            raise ArgumentError(who, "width", width, "a real number > 0 (in x = F/<F>)")
        width = check_real(width, who, "width", lo=0.0, lo_open=True)
    if bins is not None:
        if isinstance(bins, numbers.Integral) and not isinstance(bins, (bool, np.bool_)):
            bins = check_positive_int(bins, who, "bins", lo=3, hi=_MAX_BINS)
        else:
            expected = ("an integer >= 3 (equal bins over range) or an increasing 1-d array of "
                        ">= 4 finite edges >= 0 (in x = F/<F>)")
            try:
                e = np.asarray(bins, dtype=float)
            except (TypeError, ValueError):
                raise ArgumentError(who, "bins", bins, expected) from None
            if e.ndim != 1 or e.size < 4 or not np.all(np.isfinite(e)) or e[0] < 0 \
                    or not np.all(np.diff(e) > 0):
                raise ArgumentError(who, "bins", bins, expected)
            if range is not None:
                raise ArgumentError(who, "range", range, "None when bins gives the edges",
                                    message=f"{who}: bins gives the edges; range must be None "
                                            f"(got range={range!r})")
            bins = e
    if range is not None:
        expected = "None or a pair (lo, hi) of finite reals with 0 <= lo < hi (in x = F/<F>)"
        try:
            if isinstance(range, (str, bytes)) or not all(isinstance(v, numbers.Real) for v in range):
                raise TypeError
            lo, hi = (float(v) for v in range)
        except (TypeError, ValueError):
            raise ArgumentError(who, "range", range, expected) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise ArgumentError(who, "range", range, expected)
        range = (lo, hi)
    if width is None and bins is None:
        width = _DEFAULT_WIDTH
    return _Spec(width, bins, range, density, evaluate)


def _edges(spec: _Spec, xs, tx, ux, who):
    """The bin edges in ``x`` for data ``xs`` in the window ``[tx, ux)``."""
    if isinstance(spec.bins, np.ndarray):
        e = spec.bins
    else:
        lo, hi = spec.range if spec.range is not None else (tx, None)
        if hi is None:
            top = float(xs.max())
            if spec.width is not None:
                k = max(1, math.floor((top - lo) / spec.width) + 1)   # the maximum inside
                hi = lo + k * spec.width
            else:
                hi = top
            hi = min(hi, ux)
        if spec.width is not None:
            # bins of the width from lo; the last one ends at hi (narrower when hi is not
            # on the grid: a range's end, or the upper limit)
            k = max(1, math.ceil((hi - lo) / spec.width - 1e-9))
            if k > _MAX_BINS:
                raise ArgumentError(who, "width", spec.width, f"wide enough for at most {_MAX_BINS} bins",
                                    message=f"{who}: width {spec.width!r} cuts [{lo:.6g}, {hi:.6g}] "
                                            f"into {k} bins (at most {_MAX_BINS}); widen it")
            e = lo + spec.width * np.arange(k + 1)
            e[-1] = hi
        else:
            e = np.linspace(lo, hi, spec.bins + 1)
    name = "bins" if isinstance(spec.bins, np.ndarray) else "range"
    if e[0] < tx * (1 - 1e-12) or e[-1] > ux * (1 + 1e-12):
        raise ArgumentError(who, name, spec.bins if name == "bins" else spec.range,
                            f"inside the window [{tx:.6g}, {ux:.6g}) of x = F/<F>",
                            message=f"{who}: the histogram's range [{e[0]:.6g}, {e[-1]:.6g}] (in "
                                    f"x = F/<F>) reaches outside the fitted window [{tx:.6g}, "
                                    f"{ux:.6g}) set by threshold/upper; narrow {name}")
    return e


# --------------------------------------------------------------------------- the fit
def _window(x, t, u, who, c=1.0):
    """The forces in ``[t, u)`` (all in units of ``c``) after the checks every window makes
    (NaN/inf, negative, at least 3 inside; the limits were checked by the caller)."""
    check_forces(x, who, c)
    w = x[(x >= t) & (x < u)] if (t > 0 or math.isfinite(u)) else x
    check_count(w.size, t * c, u * c, who, 3)
    return w


@dataclass(frozen=True)
class _Core:
    la: float
    lb: float
    cov: np.ndarray
    cov_sandwich: np.ndarray
    unit: float
    edges: np.ndarray
    hist: np.ndarray
    used: np.ndarray
    rss: float
    dof: int
    success: bool
    on_boundary: bool
    message: str
    n_outside: int


def _log_window(la, lb, tx, ux):
    """``log P(tx <= X < ux)`` under ``maxent(la, lb)``."""
    ls_t = float(log_sf(tx, la, lb)) if tx > 0 else 0.0
    if not math.isfinite(ux):
        return ls_t
    ls_u = float(log_sf(ux, la, lb))
    return ls_t + float(log1mexp(min(ls_u - ls_t, 0.0)))


def _log_model(p, edges, tx, ux, evaluate):
    """``log`` of the model's density per bin on the window (centre or bin mean)."""
    la, lb = float(p[0]), float(p[1])
    lw = _log_window(la, lb, tx, ux)
    if evaluate == "center":
        c = 0.5 * (edges[1:] + edges[:-1])
        log_z, _ = radial_moments(la, lb, 0)
        return -la * c - lb * c * c - float(log_z) - lw
    ls = log_sf(edges, la, lb)
    with np.errstate(divide="ignore"):
        lp = ls[:-1] + log1mexp(np.minimum(ls[1:] - ls[:-1], 0.0))
    return lp - np.log(np.diff(edges)) - lw


def _start(xs, tx, ux):
    """The MLE of ``x`` (a good start); the exponential-ish ``(1, 0.1)`` when the data
    have no maxent MLE."""
    try:
        if tx == 0 and not math.isfinite(ux):
            v = float(np.var(xs))                  # mean 1: the MLE is moment matching
            return np.array(maxent_marginal.solve_multipliers(v)) if v < 1 else np.array([1.0, 0.1])
        f = fit_marginal(xs, threshold=tx if tx > 0 else None, upper=ux if math.isfinite(ux) else None)
    except FitError:
        return np.array([1.0, 0.1])
    r = 1.0 / f.scale
    return np.array([f.la * r, max(f.lb * r * r, 1e-6)])


def _core(w, t, u, spec: _Spec, who) -> _Core:
    """One histogram fit of the window's forces ``w`` (working units)."""
    n = int(w.size)
    unit = float(np.mean(w))
    if not unit > 0 or float(np.ptp(w)) <= 8 * np.finfo(float).eps * unit:
        raise FitError(f"{who}: all {n} forces in the window are equal; a maxent marginal needs "
                       "a spread", reason="constant", n=n)
    xs = w / unit
    tx, ux = t / unit, u / unit
    edges = _edges(spec, xs, tx, ux, who)
    counts = np.histogram(xs, edges)[0]
    n_out = n - int(counts.sum())
    widths = np.diff(edges)
    hist = counts / (n * widths)
    used = counts > 0 if spec.density == "log" else np.ones(counts.size, bool)
    k = int(used.sum())
    if k < 3:
        raise FitError(f"{who}: {k} histogram bin(s) to fit (of {counts.size}"
                       + (", the empty ones left out on the log scale" if spec.density == "log" else "")
                       + "); two multipliers need at least 3: use narrower bins or more data",
                       reason="too_few_bins", bins=k, n=n)
    e_used = edges
    if spec.density == "log":
        target = np.log(hist[used])

        def resid(p):
            return _log_model(p, e_used, tx, ux, spec.evaluate)[used] - target
    else:
        target = hist

        def resid(p):
            return np.exp(_log_model(p, e_used, tx, ux, spec.evaluate)) - target
    jac = "3-point"
    if spec.evaluate == "center" and tx == 0 and not math.isfinite(ux):
        cen = 0.5 * (edges[1:] + edges[:-1])[used]

        def jac(p):
            # d log p(c)/d(la, lb) = (<x> - c, <x^2> - c^2) (the full-support density)
            _, m = radial_moments(float(p[0]), float(p[1]), 2)
            dl = np.column_stack((float(m[1]) - cen, float(m[2]) - cen * cen))
            if spec.density == "log":
                return dl
            return np.exp(_log_model(p, e_used, tx, ux, spec.evaluate))[:, None] * dl
    p0 = _start(xs, tx, ux)
    res = optimize.least_squares(resid, p0, jac=jac, bounds=([-np.inf, 0.0], [np.inf, np.inf]),
                                 method="trf", x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                                 max_nfev=2000)
    la, lb = float(res.x[0]), float(res.x[1])
    on_b = bool(res.active_mask[1] != 0) or lb <= 1e-10
    dof = k - 2
    rss = float(np.dot(res.fun, res.fun))
    J = res.jac
    Hi = np.linalg.pinv(J.T @ J)
    cov = Hi * (rss / dof if dof > 0 else math.nan)
    # the sandwich: the histogram's own (multinomial) covariance instead of iid residuals
    pi = counts[used] / n
    if spec.density == "log":
        sig = (np.diag(1.0 / pi) - 1.0) / n
    else:
        wu = widths[used]
        sig = (np.diag(pi) - np.outer(pi, pi)) / (n * np.outer(wu, wu))
    cov_s = Hi @ (J.T @ sig @ J) @ Hi
    scale_txt = "log-scale" if spec.density == "log" else "linear-scale"
    msg = (f"least squares on the {scale_txt} histogram ({k} bins"
           + (f" of width {spec.width:g}" if spec.width is not None else "")
           + f", model at the bin {'centres' if spec.evaluate == 'center' else 'means'}): {res.message}")
    if on_b:
        msg += "; the optimum lies on the boundary lb = 0 (the exponential): s.e. not certified"
    return _Core(la, lb, cov, cov_s, unit, edges, hist, used, rss, dof, bool(res.success), on_b, msg,
                 n_out)


def _unit_mean(la_f, lb_f):
    """``(la, lb, m)`` and the Jacobian of ``(la, lb, m)`` in ``(la_f, lb_f)``."""
    _, m = radial_moments(la_f, lb_f, 3)
    m1, m2, m3 = float(m[1]), float(m[2]), float(m[3])
    dm = np.array([-(m2 - m1 * m1), -(m3 - m1 * m2)])     # d<x>/d(la, lb) = -Cov(x, (x, x^2))
    la, lb = la_f * m1, lb_f * m1 * m1
    J = np.array([[m1 + la_f * dm[0], la_f * dm[1]],
                  [2 * lb_f * m1 * dm[0], m1 * m1 + 2 * lb_f * m1 * dm[1]],
                  dm])
    return la, lb, m1, J


def fit_histogram(forces, *, width=None, bins=None, range=None, density="linear", evaluate="center",
                  threshold=None, upper=None, bootstrap=0, random_state=None,
                  who="fit_histogram") -> HistogramFit:
    """Fit the maxent marginal (Eq. Pnew) by least squares to the normalized histogram of
    ``x = F / <F>``: the paper's fitting method (section "Comparison").

    Parameters
    ----------
    forces : array_like
        Force magnitudes, >= 0 (masked entries left out and counted in ``n_excluded``).
    width : float, optional
        Bin width in ``x`` (default 0.1: linear bins from the threshold, 0 without one,
        over the data's range). Not with ``bins``.
    bins : int or array_like, optional
        An integer >= 3 (equal bins over ``range`` or the data's range) or the bin edges in
        ``x`` (increasing, >= 4 edges; not with ``range``).
    range : (float, float), optional
        The histogram's range in ``x`` (default from the threshold to the bin holding the
        largest force). Forces in the window but outside it count in the normalization.
    density : {"linear", "log"}
        Least squares on the density or on its logarithm (empty bins left out).
    evaluate : {"center", "average"}
        The model at the bin centre (a curve fit to the histogram's points: the paper's
        figures) or the bin's mean density (free of the binning bias).
    threshold, upper : float, optional
        A detection limit and an upper limit (force units): only forces in
        ``[threshold, upper)`` are histogrammed (``<F>`` is their mean), and the model is
        the density of Eq. Pnew on ``[0, inf)`` divided by its probability in the window,
        as the truncated likelihood of :func:`~maxforce.fit_marginal` does.
    bootstrap : int
        Nonparametric bootstrap resamples (0: none) for ``stderr_bootstrap``.
    random_state : None, int, SeedSequence or Generator
        For the bootstrap.

    Returns
    -------
    HistogramFit
        A :class:`~maxforce.MarginalFit` with ``method = "histogram"``.

    Raises
    ------
    ArgumentError
        A bad ``width``, ``bins``, ``range``, ``density``, ``evaluate``, ``bootstrap``,
        ``random_state``, or a range reaching outside the window.
    FitError
        NaN/inf or negative forces, fewer than 3 forces in the window, all equal, or fewer
        than 3 bins to fit.
    """
    spec = _check_spec(width, bins, range, density, evaluate, who)
    bootstrap = check_positive_int(bootstrap, who, "bootstrap", lo=0)
    rng = check_random_state(random_state, who) if bootstrap else None
    t, u = check_limits(threshold, upper, who)          # as fit_marginal and the families
    (x,), n_masked = unmasked_forces(who, forces)
    c = pow2_unit(x)
    if c != 1.0:
        x = x / c
    t, u = t / c, u / c
    w = _window(x, t, u, who, c)
    core = _core(w, t, u, spec, who)
    la, lb, m, Jm = _unit_mean(core.la, core.lb)
    n = int(w.size)
    var_unit = float(np.var(w)) / n

    def delta(cf):
        # (la, lb, scale) from (la_f, lb_f); scale = m unit also carries Var(unit)
        cv = Jm @ cf @ Jm.T
        cv[2, :] *= core.unit
        cv[:, 2] *= core.unit
        cv[2, 2] += m * m * var_unit
        d = np.array([1.0, 1.0, c])
        with np.errstate(over="ignore"):
            return cv * np.outer(d, d)

    cov, cov_s = delta(core.cov), delta(core.cov_sandwich)
    stderr = np.sqrt(np.clip(np.diag(cov), 0, None))
    scale = m * core.unit * c
    # the log-likelihood of the data at the fitted density, as fit_marginal computes it
    g = w - t
    gmean = float(np.mean(g))
    var_g = float(np.var(g)) / gmean**2
    A, B = core.la / core.unit, core.lb / core.unit**2
    a, b = window_natural(A, B, gmean, t)
    stats = MarginalStats(n=n, m1=1.0, m2=var_g + 1.0, unit=gmean * c,
                          threshold=0.0 if threshold is None else float(threshold),
                          upper=math.inf if upper is None else float(upper))
    ll = float(marginal_loglike(a, b, stats))
    se_b = cov_b = se_fb = None
    failed = 0
    if bootstrap:
        draws = []
        for _ in np.arange(bootstrap):
            wb = w[rng.integers(0, n, n)]
            try:
                cb = _core(wb, t, u, spec, who)
            except (FitError, ArgumentError):
                failed += 1
                continue
            lab, lbb, mb, _ = _unit_mean(cb.la, cb.lb)
            draws.append((lab, lbb, mb * cb.unit * c, cb.la, cb.lb))
        if len(draws) >= 2:
            D = np.array(draws)
            cov_b = np.cov(D[:, :3], rowvar=False)
            se_b = np.sqrt(np.diag(cov_b))
            se_fb = D[:, 3:].std(axis=0, ddof=1)
    k = 2
    return HistogramFit(
        dist=maxent_marginal(la, lb, scale=scale), la=float(la), lb=float(lb), scale=float(scale),
        cov=cov, stderr=stderr, loglike=ll, **information_criteria(ll, k, n), n=n,
        n_excluded=int(x.size - n) + n_masked, threshold=threshold, upper=upper,
        converged=core.success, message=core.message, stats=stats, natural=(float(a), float(b)),
        la_fit=core.la, lb_fit=core.lb, cov_fit=core.cov, cov_fit_sandwich=core.cov_sandwich,
        cov_sandwich=cov_s, stderr_sandwich=np.sqrt(np.clip(np.diag(cov_s), 0, None)), x_unit=core.unit * c, edges=core.edges,
        hist=core.hist, used=core.used, density=spec.density, evaluate=spec.evaluate, rss=core.rss,
        dof=core.dof, on_boundary=core.on_boundary, n_outside_range=core.n_outside,
        stderr_bootstrap=se_b, cov_bootstrap=cov_b, stderr_fit_bootstrap=se_fb,
        n_bootstrap=bootstrap, n_bootstrap_failed=failed)


def dispatch(method, forces, *, threshold=None, upper=None, options=None):
    """What :func:`~maxforce.fit_marginal` does with ``method`` and its histogram options:
    ``None`` for the MLE (after refusing histogram options given with it), else the
    :class:`HistogramFit`."""
    method = check_choice(method, "fit_marginal", "method", METHODS)
    options = dict(options or {})
    for name in options:
        if name not in _OPTIONS:
            raise ArgumentError("fit_marginal", name, options[name], "not an option",
                                message=f"fit_marginal: unknown option {name}={options[name]!r}; "
                                        f"method='histogram' takes {', '.join(_OPTIONS)}")
    if method == "mle":
        if options:
            name = next(iter(options))
            raise ArgumentError("fit_marginal", name, options[name], "given only with method='histogram'",
                                message=f"fit_marginal: {name}={options[name]!r} is an option of "
                                        "method='histogram'; the MLE takes no binning")
        return None
    return fit_histogram(forces, threshold=threshold, upper=upper, who="fit_marginal", **options)


register_method_dispatch(dispatch)
