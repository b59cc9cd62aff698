r"""One protocol for every force-distribution family, and the shared fit-result base.

A :class:`Family` is what the fits, the Bayesian layer (:mod:`maxforce.bayes`) and the
model comparison loop over. It holds

* ``param_names`` and ``bounds``: the parameters it is fitted and sampled in, and their
  domain (``in_domain`` adds constraints that are not a box);
* :meth:`Family.window`: the observations used, ``[threshold, upper)``, and the one pass
  over them that gives the sufficient statistics where the family has them;
* :meth:`Family.logpdf` / :meth:`Family.pointwise`: the density renormalized on the window,
  ``p(x) / (S(t) - S(u))`` in force units, so every family scores the same observations;
* :meth:`Family.loglike`: the total, vectorized over rows of parameters; O(1) in the data
  after :meth:`Family.window` where sufficient statistics exist;
* :meth:`Family.fit`: maximum likelihood with observed-information errors;
* :meth:`Family.reported`: the parameters as the fits report them (for the maxent marginal
  ``la, lb, scale`` of :class:`~maxforce.MarginalFit`);
* :meth:`Family.rvs` (draws on the window) and :meth:`Family.default_prior`.

Families here: ``"maxent"`` (the maxent marginal, the paper's Eq. P; parameters
``la_s, lb_s``, its multipliers of ``F / unit``) and ``"joint"`` (the Coulomb-masked joint,
Eq. P2,a; the five multipliers of ``Fn/unit_n, Ft/unit_t``, suffix ``_s``); the
literature's forms are in :mod:`maxforce.forms`. ``unit`` is a fixed constant (by default
the mean of the data in the window), not a parameter. The paper: V. S. Akella, M. M. Bandi,
H. G. E. Hentschel, I. Procaccia and S. Roy, *Force Distributions in Frictional Granular
Media*.

The maps between natural and reported parameters (:func:`force_natural`,
:func:`window_natural`, :func:`normalized_multipliers`, :func:`joint_normalized`) are the
ones :func:`~maxforce.fit_marginal` and :func:`~maxforce.fit_joint` use.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from ._special import log1mexp
from .errors import ArgumentError, FitError, MaxforceError

__all__ = ["FitResult", "FormFit", "Family", "Window", "PriorError", "get", "available",
           "force_natural", "window_natural", "normalized_multipliers", "joint_normalized",
           "MaxentFamily", "JointFamily"]


class PriorError(MaxforceError, ValueError):
    """A prior is not a proper density inside the parameter's domain.

    Attributes
    ----------
    name : str
        The parameter.
    support : tuple
        The prior's support (``None`` for a callable).
    domain : tuple
        The parameter's domain.
    """

    def __init__(self, message, *, name, support=None, domain=None):
        super().__init__(message)
        self.name = name
        self.support = support
        self.domain = domain


# --------------------------------------------------------------------------- maps
def force_natural(a, b, unit, threshold):
    """Natural parameters of ``exp(-a g - b g^2)``, ``g = (F - t)/unit``, in force units:
    ``(A, B)`` of ``exp(-A F - B F^2)`` (the exponent differs by a constant)."""
    A = a / unit - 2.0 * b * threshold / unit**2
    B = b / unit**2
    return A, B


def window_natural(A, B, unit, threshold):
    """The inverse of :func:`force_natural`: ``(a, b)`` in units of ``g = (F - t)/unit``."""
    return (A + 2.0 * B * threshold) * unit, B * unit**2


def normalized_multipliers(A, B, mean):
    """``(la, lb) = (A mean, B mean^2)``: the multipliers of ``x = F/mean`` (Eq. Pnew)."""
    return A * mean, B * mean * mean


def joint_normalized(lam, s, mn, mt):
    """Multipliers ``lam`` of ``(xn, xt)`` in some units, with wedge slope ``s``, as the
    multipliers of ``(xn/mn, xt/mt)`` (``mn, mt`` the model means in those units), and the
    slope there: ``(ln mn, lnn mn^2, lt mt, ltt mt^2, lc mn mt)``, ``s mn/mt``."""
    ln, lnn, lt, ltt, lc = lam
    return np.array([ln * mn, lnn * mn**2, lt * mt, ltt * mt**2, lc * mn * mt]), s * mn / mt


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class FitResult:
    """What every maximum-likelihood fit reports (:class:`~maxforce.MarginalFit`,
    :class:`~maxforce.JointFit`, :class:`FormFit`).

    Attributes
    ----------
    dist : frozen distribution
        The fitted model.
    cov, stderr : ndarray
        Covariance and standard errors of the reported parameters (``names``) from the
        observed information.
    loglike, aic, bic : float
        Log-likelihood of the data used (a density in force units, so comparable across
        families on the same observations) and the information criteria.
    n, n_excluded : int
        Observations used, and outside the window.
    threshold : float or None
    converged : bool
        The optimizer's convergence test passed (checked, not assumed).
    message : str
    stats : object
        What the likelihood is evaluated from (sufficient statistics or the window).
    """

    dist: object
    cov: np.ndarray
    stderr: np.ndarray
    loglike: float
    aic: float
    bic: float
    n: int
    n_excluded: int
    threshold: float | None
    converged: bool
    message: str
    stats: object

    @property
    def values(self) -> tuple:
        """The reported parameter values, in the order of ``names``."""
        return tuple(getattr(self, k) for k in self.names)

    @property
    def params(self) -> dict:
        """``{name: value}`` of the reported parameters."""
        return dict(zip(self.names, self.values))


@dataclass(frozen=True)
class FormFit(FitResult):
    """The result of :meth:`Family.fit` for the forms of :mod:`maxforce.forms`.

    ``names`` the parameters, ``theta`` their values (``params`` as a dict), ``family`` its
    name, ``unit`` the fixed force unit of unit-relative parameters; ``k`` free parameters.
    """

    family: str = ""
    names: tuple = ()
    theta: np.ndarray = field(default=None)
    unit: float = 1.0
    upper: float | None = None

    @property
    def values(self):
        return tuple(float(v) for v in self.theta)

    def __str__(self):
        rows = [f"  {k:6s} = {v: .6g} +- {e:.2g}" for k, v, e in
                zip(self.names, self.values, self.stderr)]
        return (f"{self.family} fit, n = {self.n}, loglike = {self.loglike:.6g}, AIC = "
                f"{self.aic:.6g}\n" + "\n".join(rows) + f"\n  {self.message}")


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Window:
    """The observations a family scores: ``x`` in ``[threshold, upper)`` (force units;
    the joint: rows ``(fn, ft)`` with ``fn >= threshold``), ``unit`` the fixed force unit,
    ``n_excluded`` the observations outside, ``cache`` the one-pass statistics."""

    x: np.ndarray
    threshold: float
    upper: float
    unit: object
    n_excluded: int
    cache: dict = field(default_factory=dict, compare=False)

    @property
    def n(self) -> int:
        return int(self.x.shape[0])


def _as_forces(data, which="fn"):
    """Raw magnitudes from an array, a ``Contacts`` or a list of either."""
    from .contacts import Contacts
    if isinstance(data, Contacts):
        return np.asarray(getattr(data, which), dtype=float)
    if isinstance(data, (list, tuple)) and data and isinstance(data[0], Contacts):
        return np.concatenate([np.asarray(getattr(c, which), dtype=float) for c in data])
    if isinstance(data, (list, tuple)) and data and np.ndim(data[0]) > 0:
        return np.concatenate([np.asarray(d, dtype=float).ravel() for d in data])
    return np.asarray(data, dtype=float).ravel()


def _check_window(x, threshold, upper, who):
    t = 0.0 if threshold is None else float(threshold)
    u = math.inf if upper is None else float(upper)
    if not (math.isfinite(t) and t >= 0):
        raise FitError(f"{who}: threshold must be finite and >= 0; got {threshold!r}",
                       reason="bad_threshold", threshold=threshold)
    if not u > t:
        raise FitError(f"{who}: upper ({upper!r}) must exceed the threshold ({t!r})",
                       reason="bad_upper", upper=upper, threshold=t)
    bad = ~np.isfinite(x)
    if bad.any():
        idx = np.flatnonzero(bad)
        raise FitError(f"{who}: {idx.size} force value(s) are NaN or infinite (first at index "
                       f"{idx[0]}); remove them first", reason="nonfinite", count=int(idx.size))
    if (x < 0).any():
        idx = np.flatnonzero(x < 0)
        raise FitError(f"{who}: {idx.size} force magnitude(s) are negative (first at index "
                       f"{idx[0]}); drop them or set a threshold", reason="negative",
                       count=int(idx.size))
    keep = (x >= t) & (x < u)
    return t, u, x[keep], int((~keep).sum())


# --------------------------------------------------------------------------- protocol
class Family:
    """The protocol (and the generic parts of it) every family follows.

    Subclasses set ``name``, ``param_names``, ``bounds`` (one open interval ``(lo, hi)``
    per parameter; ``in_domain`` is overridden where an end is attained)
    and implement ``_logpdf_full(x, theta, unit)`` and ``_logsf_full(x, theta, unit)`` (the density on
    ``[0, inf)`` in force units, ``theta`` of shape ``(..., k)`` broadcasting against ``x``
    of shape ``(n,)``), ``dist``, ``_starts`` and ``default_prior``; they override
    ``loglike`` where sufficient statistics make it O(1).
    """

    name = ""
    param_names: tuple = ()
    bounds: tuple = ()
    which = "fn"

    # -- parameters --------------------------------------------------------------------
    @property
    def k(self) -> int:
        """Free parameters (for AIC/BIC)."""
        return len(self.param_names)

    @property
    def reported_names(self) -> tuple:
        return self.param_names

    def in_domain(self, theta):
        """``theta`` (shape ``(..., k)``) inside the domain."""
        theta = np.asarray(theta, dtype=float)
        ok = np.all(np.isfinite(theta), axis=-1)
        for i, (lo, hi) in enumerate(self.bounds):
            ok &= (theta[..., i] > lo) & (theta[..., i] < hi)
        return ok

    def reported(self, theta, win):
        """``{name: values}`` of the reported parameters at rows of ``theta``."""
        theta = np.asarray(theta, dtype=float)
        return {k: theta[..., i] for i, k in enumerate(self.param_names)}

    # -- data --------------------------------------------------------------------------
    def window(self, data, threshold=None, upper=None, unit=None) -> Window:
        """The observations in ``[threshold, upper)`` and their one-pass statistics."""
        x = _as_forces(data, self.which)
        t, u, xw, n_ex = _check_window(x, threshold, upper, f"{self.name}")
        if xw.size < 3:
            raise FitError(f"{self.name}: {xw.size} force(s) in the window [{t:g}, {u:g}); "
                           "need at least 3", reason="too_few", n=int(xw.size))
        if unit is None:
            unit = float(xw.mean())
            if not unit > 0:
                raise FitError(f"{self.name}: every force in the window is 0; no scale",
                               reason="constant", n=int(xw.size))
        win = Window(x=xw, threshold=t, upper=u, unit=float(unit), n_excluded=n_ex)
        self._prepare(win)
        return win

    def _prepare(self, win):
        """One pass over the window: fill ``win.cache`` (sufficient statistics)."""

    # -- densities ---------------------------------------------------------------------
    def log_mass(self, theta, t, u, unit=1.0):
        """``log(S(t) - S(u))``: the model's probability of the window."""
        ls_t = self._logsf_full(np.asarray(t, dtype=float), theta, unit) if t > 0 else 0.0
        if not math.isfinite(u):
            return ls_t + np.zeros(np.shape(theta)[:-1])
        ls_u = self._logsf_full(np.asarray(u, dtype=float), theta, unit)
        return ls_t + log1mexp(ls_u - ls_t)

    def logpdf(self, x, theta, *, threshold=0.0, upper=math.inf, unit=1.0):
        """The density renormalized on ``[threshold, upper)`` (force units), ``-inf``
        outside the window; ``theta`` shape ``(..., k)``, result ``(..., n)``. ``unit``: the
        fixed force unit of unit-relative parameters (:class:`Window`)."""
        x = np.asarray(x, dtype=float)
        theta = np.asarray(theta, dtype=float)
        t = 0.0 if threshold is None else float(threshold)
        u = math.inf if upper is None else float(upper)
        lp = (self._logpdf_full(x, theta[..., None, :], unit)
              - self.log_mass(theta, t, u, unit)[..., None])
        return np.where((x >= t) & (x < u), lp, -np.inf)

    def pointwise(self, theta, win):
        """Per-observation log-likelihood, shape ``(..., n)``."""
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        th = np.where(ok[..., None], theta, self._safe(win))
        with np.errstate(all="ignore"):
            lp = self.logpdf(win.x, th, threshold=win.threshold, upper=win.upper,
                             unit=win.unit)
        return np.where(ok[..., None], lp, -np.inf)

    def loglike(self, theta, win):
        """Total log-likelihood at rows of ``theta`` (``-inf`` outside the domain)."""
        ll = self.pointwise(theta, win).sum(axis=-1)
        return np.where(np.isnan(ll), -np.inf, ll)

    def _safe(self, win):
        return np.asarray(self._starts(win)[0], dtype=float)

    # -- draws -------------------------------------------------------------------------
    def rvs(self, theta, size, rng, win):
        """``size`` draws on the window from the model at one parameter vector."""
        d = self.dist(theta, win)
        t, u = win.threshold, win.upper
        lm = float(self.log_mass(np.asarray(theta, float), t, u, win.unit))
        if lm > math.log(0.05):   # rejection from the whole density
            out, need = [], size
            while need > 0:
                x = np.asarray(d.rvs(int(need / math.exp(lm)) + 16, random_state=rng))
                x = x[(x >= t) & (x < u)][:need]
                out.append(x)
                need -= x.size
            return np.concatenate(out)
        st, su = float(d.sf(t)), float(d.sf(u)) if math.isfinite(u) else 0.0
        return np.asarray(d.isf(st - rng.uniform(size=size) * (st - su)))

    # -- fitting -----------------------------------------------------------------------
    def _to_z(self, theta):
        z = []
        for v, (lo, hi) in zip(theta, self.bounds):
            if math.isinf(lo) and math.isinf(hi):
                z.append(v)
            elif math.isinf(hi):
                z.append(math.log(max(v - lo, 1e-300)))
            elif math.isinf(lo):
                z.append(math.log(max(hi - v, 1e-300)))
            else:
                p = min(max((v - lo) / (hi - lo), 1e-12), 1 - 1e-12)
                z.append(math.log(p / (1 - p)))
        return np.array(z)

    def _from_z(self, z):
        out = []
        for v, (lo, hi) in zip(z, self.bounds):
            if math.isinf(lo) and math.isinf(hi):
                out.append(v)
            elif math.isinf(hi):
                out.append(lo + math.exp(min(v, 700.0)))
            elif math.isinf(lo):
                out.append(hi - math.exp(min(v, 700.0)))
            else:
                out.append(lo + (hi - lo) / (1.0 + math.exp(-v)))
        return np.array(out)

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """Maximum likelihood on ``[threshold, upper)`` with observed-information errors.

        The optimum is found in unconstrained coordinates of the domain (Nelder–Mead,
        polished by BFGS) from the family's starting points; ``cov`` is the inverse of the
        numerical Hessian of the log-likelihood in ``param_names``.
        """
        win = data if isinstance(data, Window) else self.window(data, threshold, upper, unit)
        n = win.n

        def nll(z):
            th = self._from_z(z)
            v = float(self.loglike(th, win))
            return -v / n if math.isfinite(v) else 1e300

        best = None
        for s in self._starts(win):
            z0 = self._to_z(np.asarray(s, dtype=float))
            # the first simplex a fixed step around the start in every coordinate (scipy's
            # default is 5 % of each |z|, which makes the search depend on the data's units
            # through log(scale), so that a rescaled data set could stop at another optimum)
            simplex = z0 + np.vstack([np.zeros(z0.size), _SIMPLEX_STEP * np.eye(z0.size)])
            r = optimize.minimize(nll, z0, method="Nelder-Mead",
                                  options=dict(xatol=1e-10, fatol=1e-14, maxiter=4000,
                                               initial_simplex=simplex))
            r2 = optimize.minimize(nll, r.x, method="BFGS", options=dict(gtol=1e-10))
            if r2.fun <= r.fun:
                r = r2
            if best is None or r.fun < best.fun:
                best = r
        theta = self._from_z(best.x)
        ll = float(self.loglike(theta, win))
        cov, conv_h = _observed_cov(lambda th: float(self.loglike(th, win)), theta,
                                    self.in_domain)
        grad = _num_grad(lambda th: float(self.loglike(th, win)), theta, self.in_domain)
        gnorm = float(np.max(np.abs(grad * np.sqrt(np.abs(np.diag(cov)))))) if conv_h else math.inf
        converged = bool(conv_h and gnorm < 1e-3)
        k = self.k
        return FormFit(
            dist=self.dist(theta, win), cov=cov, stderr=np.sqrt(np.clip(np.diag(cov), 0, None)),
            loglike=ll, aic=2 * k - 2 * ll, bic=k * math.log(n) - 2 * ll, n=n,
            n_excluded=win.n_excluded, threshold=threshold, converged=converged,
            message=(f"maximum likelihood (Nelder-Mead + BFGS); score x stderr {gnorm:.1e}"
                     + ("" if conv_h else "; the Hessian is not negative definite")),
            stats=win, family=self.name, names=self.param_names, theta=theta,
            unit=win.unit, upper=upper)

    def theta_of(self, fit, win):
        """The parameter vector (``param_names``) of a fit's result, in the units of ``win``."""
        return np.asarray(fit.theta, dtype=float)

    def __repr__(self):
        return f"<family {self.name!r}: {', '.join(self.param_names)}>"


#: The first Nelder–Mead simplex's step in the unconstrained coordinates of ``Family.fit``.
_SIMPLEX_STEP = 0.1


def _steps(theta, in_domain):
    h = 1e-4 * np.maximum(np.abs(theta), 1e-2)
    for i in range(theta.size):   # keep both sides inside the domain
        for _ in range(30):
            e = np.zeros_like(theta)
            e[i] = h[i]
            if in_domain(theta + e) and in_domain(theta - e):
                break
            h[i] /= 4.0
    return h


def _num_grad(f, theta, in_domain):
    h = _steps(theta, in_domain)
    g = np.empty_like(theta)
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = h[i]
        g[i] = (f(theta + e) - f(theta - e)) / (2 * h[i])
    return g


def _observed_cov(f, theta, in_domain):
    """Inverse of minus the central-difference Hessian; ``(cov, ok)``."""
    theta = np.asarray(theta, dtype=float)
    k = theta.size
    h = _steps(theta, in_domain)
    f0 = f(theta)
    H = np.empty((k, k))
    for i in range(k):
        for j in range(i, k):
            ei = np.zeros(k)
            ej = np.zeros(k)
            ei[i] = h[i]
            ej[j] = h[j]
            if i == j:
                H[i, i] = (f(theta + ei) - 2 * f0 + f(theta - ei)) / h[i] ** 2
            else:
                H[i, j] = H[j, i] = (f(theta + ei + ej) - f(theta + ei - ej)
                                     - f(theta - ei + ej) + f(theta - ei - ej)) / (4 * h[i] * h[j])
    try:
        cov = np.linalg.inv(-H)
        ok = bool(np.all(np.isfinite(cov)) and np.all(np.linalg.eigvalsh(-H) > 0))
    except np.linalg.LinAlgError:
        cov, ok = np.full((k, k), np.nan), False
    return cov, ok


# --------------------------------------------------------------------------- maxent
class MaxentFamily(Family):
    """The maxent marginal (Eq. P) as a family: parameters ``la_s, lb_s``, the multipliers
    of ``F / unit``; reported ``la, lb, scale`` as on :class:`~maxforce.MarginalFit` (the
    multipliers of ``F / scale``, ``scale`` the model's mean force). The likelihood is
    :func:`~maxforce.marginal_loglike` on the window's sufficient statistics (O(1))."""

    name = "maxent"
    param_names = ("la_s", "lb_s")
    bounds = ((-math.inf, math.inf), (0.0, math.inf))

    @property
    def reported_names(self):
        return ("la", "lb", "scale")

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        la, lb = theta[..., 0], theta[..., 1]
        return np.isfinite(la) & np.isfinite(lb) & ((lb > 0) | ((lb == 0) & (la > 0)))

    def _prepare(self, win):
        from .fitting import MarginalStats
        g = win.x - win.threshold
        gu = float(g.mean()) if g.mean() > 0 else 1.0
        gg = g / gu
        win.cache["stats"] = MarginalStats(n=win.n, m1=float(gg.mean()),
                                           m2=float(np.dot(gg, gg)) / win.n, unit=gu,
                                           threshold=win.threshold, upper=win.upper)
        L = (win.upper - win.threshold) / gu
        win.cache["unit_stats"] = MarginalStats(n=1, m1=0.0, m2=0.0, unit=1.0, threshold=0.0,
                                                upper=L)
        win.cache["g"] = gg

    def _logpdf_full(self, x, theta, unit):
        from .marginal import maxent_marginal
        theta = np.asarray(theta, dtype=float)
        return maxent_marginal.logpdf(x, theta[..., 0] / unit, theta[..., 1] / unit**2)

    def _logsf_full(self, x, theta, unit):
        from .marginal import maxent_marginal
        theta = np.asarray(theta, dtype=float)
        return maxent_marginal.logsf(x, theta[..., 0] / unit, theta[..., 1] / unit**2)

    def _ab(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        A, B = theta[..., 0] / win.unit, theta[..., 1] / win.unit**2
        return window_natural(A, B, win.cache["stats"].unit, win.threshold)

    def loglike(self, theta, win):
        from .fitting import marginal_loglike
        a, b = self._ab(theta, win)
        return marginal_loglike(a, b, win.cache["stats"])

    def pointwise(self, theta, win):
        from .fitting import marginal_loglike
        a, b = self._ab(theta, win)
        st = win.cache["stats"]
        mlogz = marginal_loglike(a, b, win.cache["unit_stats"])   # -log Z_window(a, b)
        g = win.cache["g"]
        a, b, mlogz = (np.asarray(v)[..., None] for v in (a, b, mlogz))
        with np.errstate(invalid="ignore"):
            return -(a * g + b * g * g) + mlogz - math.log(st.unit)

    def reported(self, theta, win):
        from .marginal import maxent_marginal
        theta = np.asarray(theta, dtype=float)
        A, B = theta[..., 0] / win.unit, theta[..., 1] / win.unit**2
        mean = np.asarray(maxent_marginal.mean(A, B), dtype=float)
        la, lb = normalized_multipliers(A, B, mean)
        return {"la": la, "lb": lb, "scale": mean}

    def dist(self, theta, win):
        r = self.reported(theta, win)
        from .marginal import maxent_marginal
        return maxent_marginal(float(r["la"]), float(r["lb"]), scale=float(r["scale"]))

    def rvs(self, theta, size, rng, win):
        from .marginal import maxent_marginal
        theta = np.asarray(theta, dtype=float)
        A, B = theta[0] / win.unit, theta[1] / win.unit**2
        # above t the law of F - t is maxent(A + 2 B t, B) (force units): exact, no rejection
        d = maxent_marginal(A + 2.0 * B * win.threshold, B)
        if not math.isfinite(win.upper):
            return win.threshold + np.asarray(d.rvs(size, random_state=rng))
        su = float(d.sf(win.upper - win.threshold))
        return win.threshold + np.asarray(d.isf(1.0 - rng.uniform(size=size) * (1.0 - su)))

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        # the raw forces: fit_marginal works in a power-of-two unit of the largest of them,
        # so the fit from a window takes the identical path (to the bit) as on the raw data
        win.cache["raw"] = _as_forces(data, self.which)
        return win

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """:func:`~maxforce.fit_marginal` (exact moment matching or Newton on the window)."""
        from .fitting import fit_marginal
        if isinstance(data, Window):
            # the raw forces, so that the power-of-two unit (from the largest force) is
            # fit_marginal's own and the fit is bit-equal to it
            f = fit_marginal(data.cache.get("raw", data.x), threshold=data.threshold or None,
                             upper=data.upper if math.isfinite(data.upper) else None)
            return dataclasses.replace(f, n_excluded=data.n_excluded)
        return fit_marginal(_as_forces(data, self.which), threshold=threshold, upper=upper)

    def theta_of(self, fit, win):
        a, b = fit.natural
        A, B = force_natural(a, b, fit.stats.unit, fit.stats.threshold)
        return np.array([A * win.unit, B * win.unit**2])

    def _starts(self, win):
        return [np.array([0.0, 0.5])]

    def default_prior(self, win):
        """``la_s ~ Normal(0, 5)``, ``lb_s ~ HalfNormal(5)``: the paper's multipliers of
        mean-normalized forces are O(1) (``la`` in [-0.7, 1], ``lb`` in [0.01, 0.6]); these
        are nearly flat there and allow a few times more. ``lb_s >= 0`` is the domain."""
        return {"la_s": stats.norm(0.0, 5.0), "lb_s": stats.halfnorm(scale=5.0)}


# --------------------------------------------------------------------------- joint
class JointFamily(Family):
    """The Coulomb-masked joint (Eq. P2,a) of ``(fn, ft)`` with friction ``mu``.

    Parameters ``ln_s, lnn_s, lt_s, ltt_s, lc_s``: the multipliers of
    ``(Fn/unit_n, Ft/unit_t)`` on the wedge ``Ft <= mu Fn`` (slope ``mu unit_n/unit_t``);
    reported as on :class:`~maxforce.JointFit` (normalized by the model's mean forces):
    ``ln, lnn, lt, ltt, lc, slope, mean_fn, mean_ft``. The likelihood is
    :func:`~maxforce.joint_loglike` (one compiled quadrature per row, O(1) in the data).
    ``mu=None`` takes ``mu`` from the ``Contacts``. Contacts beyond the Coulomb limit by
    more than ``tol`` (relative) are an error unless ``on_violation="clip"``.
    """

    name = "joint"
    param_names = ("ln_s", "lnn_s", "lt_s", "ltt_s", "lc_s")
    bounds = ((-math.inf, math.inf),) * 5

    def __init__(self, mu=None, *, on_violation="raise", tol=1e-9):
        self.mu = mu
        self.on_violation = on_violation
        self.tol = tol

    @property
    def reported_names(self):
        return ("ln", "lnn", "lt", "ltt", "lc", "slope", "mean_fn", "mean_ft")

    def _pairs(self, data):
        from .contacts import Contacts
        mu = self.mu
        if isinstance(data, Contacts):
            data = [data]
        if isinstance(data, (list, tuple)) and data and isinstance(data[0], Contacts):
            mus = {c.mu for c in data}
            if mu is None:
                if len(mus) != 1 or None in mus:
                    raise FitError("joint: the Contacts do not carry one friction coefficient "
                                   f"(mu = {sorted(map(str, mus))}); pass "
                                   "JointFamily(mu=...)", reason="mu")
                mu = mus.pop()
            fn = np.concatenate([c.fn for c in data])
            ft = np.concatenate([c.ft for c in data])
        else:
            arr = np.asarray(data, dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise FitError(f"joint: data must be Contacts or an (n, 2) array of (fn, ft); "
                               f"got shape {arr.shape}", reason="shape")
            fn, ft = arr[:, 0], arr[:, 1]
        if mu is None:
            raise FitError("joint: raw (fn, ft) arrays need JointFamily(mu=...)", reason="mu")
        return fn, ft, float(mu)

    def window(self, data, threshold=None, upper=None, unit=None):
        if upper is not None:
            raise FitError("joint: an upper window limit is not supported (threshold only)",
                           reason="bad_upper", upper=upper)
        fn, ft, mu = self._pairs(data)
        n0 = fn.size
        if threshold is not None:
            keep = fn >= threshold
            fn, ft = fn[keep], ft[keep]
        over = ft > mu * fn * (1 + self.tol)
        if over.any() and self.on_violation != "clip":
            raise FitError(f"joint: {int(over.sum())} contact(s) exceed the Coulomb limit; "
                           "pass JointFamily(mu, on_violation='clip')",
                           reason="coulomb_violation", count=int(over.sum()))
        ft = np.minimum(ft, mu * fn)
        if (fn <= 0).any():
            raise FitError("joint: contacts with fn <= 0 in the data; drop them or set a "
                           "threshold", reason="negative", count=int((fn <= 0).sum()))
        if unit is None:
            unit = (float(fn.mean()), float(ft.mean()))
        un, ut = (float(v) for v in np.broadcast_to(np.asarray(unit, dtype=float), (2,)))
        x = np.column_stack([fn, ft])
        win = Window(x=x, threshold=0.0 if threshold is None else float(threshold),
                     upper=math.inf, unit=(un, ut), n_excluded=int(n0 - fn.size))
        from .jointfit import JointStats
        xn, xt = fn / un, ft / ut
        T = np.column_stack([xn, xn * xn, xt, xt * xt, xn * xt])
        s = mu * un / ut
        tau = win.threshold / un
        win.cache.update(mu=mu, T=T, slope=s, stats=JointStats(
            n=fn.size, means=tuple(T.mean(axis=0)), unit_n=un, unit_t=ut, slope=s, tau=tau),
            unit_stats=JointStats(n=1, means=(0.0,) * 5, unit_n=1.0, unit_t=1.0, slope=s,
                                  tau=tau))
        return win

    def in_domain(self, theta):
        # the normalizable domain is not a box: the likelihood says (-inf outside)
        return np.all(np.isfinite(np.asarray(theta, dtype=float)), axis=-1)

    def loglike(self, theta, win):
        from .jointfit import joint_loglike
        theta = np.asarray(theta, dtype=float)
        return np.asarray(joint_loglike(theta, win.cache["stats"]))

    def pointwise(self, theta, win):
        from .jointfit import joint_loglike
        theta = np.asarray(theta, dtype=float)
        mlogz = np.asarray(joint_loglike(theta, win.cache["unit_stats"]))
        un, ut = win.unit
        return -(theta @ win.cache["T"].T) + mlogz[..., None] - math.log(un * ut)

    def reported(self, theta, win):
        from .joint import coulomb_joint
        theta = np.asarray(theta, dtype=float)
        rows = theta.reshape(-1, 5)
        s = win.cache["slope"]
        out = np.empty((rows.shape[0], 8))
        un, ut = win.unit
        for i, lam in enumerate(rows):
            m = coulomb_joint(*lam, s).moments()
            norm, slope = joint_normalized(lam, s, m["xn"], m["xt"])
            out[i] = [*norm, slope, un * m["xn"], ut * m["xt"]]
        out = out.reshape(theta.shape[:-1] + (8,))
        return {k: out[..., i] for i, k in enumerate(self.reported_names)}

    def dist(self, theta, win):
        r = self.reported(np.asarray(theta, dtype=float), win)
        from .joint import coulomb_joint
        return coulomb_joint(*(float(r[k]) for k in self.reported_names[:6]))

    def rvs(self, theta, size, rng, win):
        from .joint import coulomb_joint
        d = coulomb_joint(*np.asarray(theta, dtype=float), win.cache["slope"])
        un, ut = win.unit
        tau = win.threshold / un
        out, need = [], size
        while need > 0:
            x = d.rvs(need + 16 if tau == 0 else 2 * need + 64, random_state=rng)
            x = x[x[:, 0] >= tau][:need]
            out.append(x)
            need -= x.shape[0]
        x = np.concatenate(out)
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    def fit(self, data, threshold=None, upper=None, *, unit=None, boundary="allow"):
        """:func:`~maxforce.fit_joint` (moment matching; boundary maxima flagged)."""
        from .jointfit import fit_joint
        if isinstance(data, Window):
            fn, ft = data.x.T
            f = fit_joint(fn, ft, data.cache["mu"], threshold=data.threshold or None,
                          boundary=boundary, on_violation="clip")
            return dataclasses.replace(f, n_excluded=data.n_excluded)
        fn, ft, mu = self._pairs(data)
        return fit_joint(fn, ft, mu, threshold=threshold, boundary=boundary,
                         on_violation="clip" if self.on_violation == "clip" else "raise")

    def theta_of(self, fit, win):
        lam = np.asarray(fit.natural, dtype=float)
        rn = win.unit[0] / fit.stats.unit_n
        rt = win.unit[1] / fit.stats.unit_t
        return lam * np.array([rn, rn * rn, rt, rt * rt, rn * rt])

    def _starts(self, win):
        return [np.array([0.5, 0.5, 0.5, 0.5, 0.0])]

    def default_prior(self, win):
        """``Normal(0, 10)`` on each multiplier of the sample-mean-normalized forces,
        truncated to the normalizable domain (the likelihood is ``-inf`` outside, so the
        truncation is part of the prior): the paper's multipliers are O(1); 10 is flat there."""
        return {k: stats.norm(0.0, 10.0) for k in self.param_names}


# --------------------------------------------------------------------------- registry
_NAMES = {"maxent": "MaxentFamily", "joint": "JointFamily", "exponential": "ExponentialFamily",
          "q-model": "QModelFamily", "radjai-roux": "RadjaiRouxFamily",
          "blair": "BlairFamily"}
#: the joint's extensions (maxforce.jointext, maxforce.logjoint): name -> (class, keywords).
#: "joint-banded" is the paper's joint scored on the edge mixture's base measure (named
#: "joint" in a comparison): compare it, not "joint", with the edge families.
_JOINT_EXT = {"joint-log": ("LogJointFamily", {}), "joint-edge": ("EdgeMixtureFamily", {}),
              "joint-log-edge": ("EdgeMixtureFamily", {"interior": "joint-log"}),
              "joint-banded": ("BandedJointFamily", {})}
_ALIASES = {"qmodel": "q-model", "q_model": "q-model", "radjai_roux": "radjai-roux",
            "exp": "exponential", "expon": "exponential", "maxent_marginal": "maxent",
            "joint_log": "joint-log", "joint_edge": "joint-edge",
            "joint_log_edge": "joint-log-edge", "joint_banded": "joint-banded"}


def available() -> tuple:
    """The family names :func:`get` knows."""
    return tuple(_NAMES) + tuple(_JOINT_EXT)


def get(model) -> Family:
    """A family object from itself or its name (``"maxent"``, ``"exponential"``,
    ``"q-model"``, ``"radjai-roux"``, ``"blair"``, ``"joint"``; the joint's extensions
    ``"joint-log"``, ``"joint-edge"``, ``"joint-log-edge"`` and ``"joint-banded"``, with
    ``mu`` from the ``Contacts``)."""
    if isinstance(model, Family):
        return model
    if isinstance(model, type) and issubclass(model, Family):
        return model()
    key = _ALIASES.get(str(model).lower(), str(model).lower())
    if key in _JOINT_EXT:
        from . import jointext
        cls, kw = _JOINT_EXT[key]
        return getattr(jointext, cls)(**kw)
    if key not in _NAMES:
        raise ArgumentError("family", "model", model, "a family name or a Family object",
                            message=f"unknown family {model!r}; available: "
                                    f"{', '.join(available())} (or a Family object)")
    from . import forms
    cls = globals().get(_NAMES[key]) or getattr(forms, _NAMES[key])
    return cls()
