r"""The protocol every force-distribution family follows, and what it shares: no family here.

A :class:`Family` is what the fits, the Bayesian layer (:mod:`maxforce.bayes`) and the
model comparison (:mod:`maxforce.comparison`) loop over. It holds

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
* :meth:`Family.rvs` (draws on the window) and :meth:`Family.default_prior`;

and declares the facts its consumers read (no consumer branches on a family's type):

* ``contains`` / ``nested_in``: ``{other family: Nesting(df, point, at)}``, where it sits
  inside another or another inside it (the reference law of the nested likelihood-ratio
  test, :data:`NESTED`);
* ``scale_family``: a one-parameter scale family (its parametric bootstrap is pivotal);
* ``base_measure`` (``"force"``: a density of the force; ``"wedge"``: of ``(fn, ft)`` on
  the wedge; ``"wedge+edge"``: on the wedge plus the length of its Coulomb edge) and
  ``edge_atom`` (mass on the edge), ``edge_tol`` (the band an edge contact is scored in);
* ``face_names``, :meth:`Family.faces` (distances to the faces of the domain) and
  ``face_advice`` (what to do when a posterior piles against each);
* :meth:`Family.default_prior` and ``sbc_prior`` (the calibration study's prior).

Families register themselves by name with the class decorator :func:`register`;
:func:`get` and :func:`available` read the registry. ``unit`` is a fixed constant (by
default the mean of the data in the window), not a parameter. The paper: V. S. Akella,
M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, *Force Distributions in
Frictional Granular Media*.

The maps between natural and reported parameters (:func:`force_natural`,
:func:`window_natural`, :func:`normalized_multipliers`, :func:`joint_normalized`) are the
ones :func:`~maxforce.fit_marginal` and :func:`~maxforce.fit_joint` use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy import optimize

from .._checks import check_count, check_forces, check_limits, check_unit, check_window  # noqa: F401  (re-exported)
from .._special import log1mexp
from ..contacts import Contacts
from ..errors import ArgumentError, FitError, MaxforceError
# the optimizer's helpers (re-exported: their home is ._optimize)
from ._optimize import (OPTIMUM_LLTOL, REFIT_GTOL, _Z_EDGE, _num_grad, _observed_cov, _open_ends,  # noqa: F401
                        _steps, certify_optimum, refit_quasi_newton)

__all__ = ["FitResult", "FormFit", "UNCERTAINTY_KINDS", "OPTIMUM_LLTOL",
           "certify_optimum", "Family", "Window", "PriorError", "Nesting", "NESTED",
           "register", "get", "available", "information_criteria", "check_window",
           "check_limits", "check_count", "refit_quasi_newton",
           "force_natural", "window_natural", "normalized_multipliers", "joint_normalized"]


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
#: what a fit's errors are (:attr:`FitResult.uncertainty`)
UNCERTAINTY_KINDS = ("hessian", "profile", "none")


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
        Kept for backward compatibility, with one meaning: the optimum is certified
        (``optimum_ok``) *and* the fit carries an uncertainty (``uncertainty`` is not
        ``"none"``). A result with ``converged`` false is not a conclusion.
    message : str
    stats : object
        What the likelihood is evaluated from (sufficient statistics or the window).
    optimum_ok : bool
        The maximum is certified: neither check finds that ``log L`` can be raised by more
        than :data:`OPTIMUM_LLTOL` (1e-3): the gradient check where the likelihood is smooth
        (the Newton gain ``g' cov g / 2`` of the score ``g``), the derivative-free probe check
        everywhere (points a step of 1e-1 and 1e-3 away in the fit's unconstrained coordinates,
        along each axis and along random directions: the simplex check that a kinked
        likelihood needs, where the gradient is not defined); and not at an open end of
        the domain (a supremum reached only in a limit is not a maximum); on a closed face
        (the maxent marginal at ``lb = 0``) the KKT condition instead (moving into the domain
        does not raise the likelihood). Constructors that do not say take ``converged``.
    uncertainty : str
        What the errors are: ``"hessian"`` (the observed information: ``cov``, ``stderr``),
        ``"profile"`` (the Hessian is not available, e.g. a kinked likelihood such as
        Radjai–Roux's or Blair's, or singular: ``intervals`` are profile-likelihood intervals
        and ``stderr`` their half-widths / 1.96) or ``"none"`` (no error available: a fit on a
        face, an uncertified optimum). Constructors that do not say get ``"hessian"`` when
        ``converged`` and ``"none"`` otherwise.
    intervals : dict or None
        ``{name: (low, high)}``: 95 % intervals of the reported parameters where the fit
        computed them (profile intervals; an end at the domain's edge is that edge).
    optimum_note : str
        Why the optimum is not certified (empty when it is).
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
    optimum_ok: bool | None = field(default=None, kw_only=True)
    uncertainty: str | None = field(default=None, kw_only=True)
    intervals: dict | None = field(default=None, kw_only=True, compare=False)
    optimum_note: str = field(default="", kw_only=True)

    def __post_init__(self):
        # the one rule for constructors that do not certify the two parts apart: the
        # optimizer's own convergence test is the optimum's, the observed information its error
        if self.optimum_ok is None:
            object.__setattr__(self, "optimum_ok", bool(self.converged))
        if self.uncertainty is None:
            object.__setattr__(self, "uncertainty", "hessian" if self.converged else "none")
        if self.uncertainty not in UNCERTAINTY_KINDS:
            raise ArgumentError(type(self).__name__, "uncertainty", self.uncertainty,
                                f"one of {', '.join(UNCERTAINTY_KINDS)}")

    @property
    def certified(self) -> bool:
        """The optimum is certified (``optimum_ok``): the fit may be ranked and concluded
        from; its errors are ``uncertainty``."""
        return bool(self.optimum_ok)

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
    """The result of :meth:`Family.fit` for the forms (:mod:`maxforce.families`).

    ``names`` the parameters, ``theta`` their values (``params`` as a dict), ``family`` its
    name, ``unit`` the fixed force unit of unit-relative parameters; ``k`` free parameters;
    ``repairs`` (a joint family's fit) the contacts beyond the Coulomb limit put on its edge
    or left out, ``{"clipped", "dropped", "edge_rounded"}`` as on :class:`~maxforce.JointFit`.
    """

    family: str = ""
    names: tuple = ()
    theta: np.ndarray = field(default=None)
    unit: float = 1.0
    upper: float | None = None
    repairs: dict | None = None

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
    ``n_excluded`` the observations outside, ``cache`` the one-pass statistics (the family's
    additive statistics, :attr:`Family.stats_type`, under ``"sums"``).

    ``count``: the observations the statistics summarize when ``x`` does not hold them all
    (a window of merged statistics, :meth:`Family.window_from_stats`: ``x`` is empty or a
    uniform subsample of them); ``None``: ``x`` is the window's data."""

    x: np.ndarray
    threshold: float
    upper: float
    unit: object
    n_excluded: int
    cache: dict = field(default_factory=dict, compare=False)
    count: int | None = field(default=None, kw_only=True)

    @property
    def n(self) -> int:
        return int(self.x.shape[0]) if self.count is None else int(self.count)

    @property
    def complete(self) -> bool:
        """``x`` holds every observation of the window (not a window of statistics)."""
        return self.count is None or self.count == self.x.shape[0]

    def subset(self, idx) -> "Window":
        """The window of observations ``idx`` only (a subsample, :mod:`maxforce.loo`): ``x``
        and every per-observation array of ``cache`` (first axis of length ``n``) taken at
        ``idx``; the window's limits, unit and the other cached numbers are kept, so a
        family's ``pointwise`` on it gives those columns of ``pointwise`` on the whole."""
        idx = np.asarray(idx, dtype=np.int64)
        n = int(self.x.shape[0])
        cache = {k: (v[idx] if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == n else v)
                 for k, v in self.cache.items()}
        return Window(self.x[idx], self.threshold, self.upper, self.unit, self.n_excluded, cache)


def _real_1d(a, who, name):
    """A float copy of one array of force magnitudes with its masked entries left out:
    ``(x, n_masked)``. Complex or non-numeric input, and arrays of more than one column
    (``(fn, ft)`` rows given to a marginal family), are an :class:`ArgumentError`."""
    m = None
    if np.ma.isMaskedArray(a):
        m = np.ma.getmaskarray(a)
        a = np.ma.getdata(a)
    v = np.asarray(a)
    if v.dtype.kind not in "iuf":
        raise ArgumentError(who, name, f"<array of dtype {v.dtype}>",
                            "an array of real force magnitudes (complex, booleans, text and "
                            "objects are refused)")
    if v.ndim > 1 and sum(d > 1 for d in v.shape) > 1:
        raise ArgumentError(who, name, f"<array of shape {v.shape}>",
                            "a 1-D array of force magnitudes (one component: for (fn, ft) rows "
                            "pass contacts.fn, or a list of 1-D arrays to pool them)")
    v = v.astype(float).ravel()
    if m is None:
        return v, 0
    m = np.broadcast_to(m, np.shape(a)).ravel()
    return v[~m], int(m.sum())


def forces_of(data, which="fn", who="family"):
    """Raw magnitudes from an array, a ``Contacts`` or a list of either, with the number of
    masked entries left out: ``(x, n_masked)`` (the one input gate of the families' windows,
    fits and so of ``bayes.sample`` and ``compare``)."""
    if isinstance(data, Contacts):
        return _real_1d(getattr(data, which), who, which)
    if isinstance(data, (list, tuple)) and data and isinstance(data[0], Contacts):
        return np.concatenate([np.asarray(getattr(c, which), dtype=float) for c in data]), 0
    if isinstance(data, (list, tuple)) and data and np.ndim(data[0]) > 0:
        parts = [_real_1d(d, who, "data") for d in data]
        return np.concatenate([p[0] for p in parts]), sum(p[1] for p in parts)
    return _real_1d(data, who, "data")


def _as_forces(data, which="fn"):
    """Raw magnitudes from an array, a ``Contacts`` or a list of either (masked entries left
    out; :func:`forces_of` also counts them)."""
    return forces_of(data, which)[0]


#: the old name of :func:`check_window`
_check_window = check_window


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

    # -- declarations (read by maxforce.comparison, maxforce.bayes, the registry) --------
    #: one line: what the model is (:func:`available`)
    description = ""
    #: ``{smaller family: Nesting}``: families that are this one at a point of its space
    contains: dict = {}
    #: ``{larger family: Nesting}``: families this one is a point of
    nested_in: dict = {}
    #: a one-parameter scale family (statistics of its fits are pivotal in the scale)
    scale_family = False
    #: what the density is with respect to: ``"force"`` (a density of the force),
    #: ``"wedge"`` (of ``(fn, ft)`` on the wedge) or ``"wedge+edge"`` (the wedge plus the
    #: length along its Coulomb edge, on which ``edge_atom`` families put mass and banded
    #: densities score an edge contact by its band of relative width ``edge_tol``)
    base_measure = "force"
    edge_atom = False
    edge_tol = None
    #: the faces of the domain :meth:`faces` measures, and what to do at each
    face_names: tuple = ()
    face_advice: dict = {}
    #: the calibration study's prior (``{name: frozen distribution}``, ``unit = 1``) or None
    sbc_prior = None
    #: the family's additive statistics (:mod:`maxforce.families._sums`; ``Type.of(x,
    #: threshold=, upper=)``, merged by ``+``): what its window caches (``cache["sums"]``),
    #: its fits and refits use and :mod:`maxforce.mapreduce` reduces; ``None`` where the
    #: family has none (its likelihood needs the observations)
    stats_type = None
    #: the statistics are exact (sufficient); ``False``: binned moments whose likelihood is
    #: accurate to :func:`~maxforce.families._sums.interpolation_bound` per observation
    stats_exact = True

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

    def faces(self, theta, win):
        """``{face: dimensionless distance}`` of rows ``theta`` to the faces of the domain
        (0 on the face, ``face_names``); none for a family whose domain has no face a
        posterior can pile against."""
        return {}

    def admissible(self, theta, win):
        """``theta`` (one row) is a member of the family: inside the domain (the joint
        families, whose normalizable domain is not a box: a finite likelihood)."""
        return bool(self.in_domain(theta))

    def comparable(self):
        """The family as :func:`maxforce.compare` fits it (the maxent marginal: on its
        closed domain, the exponential face included)."""
        return self

    def template_window(self, threshold=None, unit=1.0):
        """A window without data, for draws from the model (:func:`maxforce.bayes.calibrate`)."""
        return Window(x=np.empty(0), threshold=0.0 if threshold is None else float(threshold),
                      upper=math.inf, unit=float(unit), n_excluded=0)

    def reported(self, theta, win):
        """``{name: values}`` of the reported parameters at rows of ``theta``."""
        theta = np.asarray(theta, dtype=float)
        return {k: theta[..., i] for i, k in enumerate(self.param_names)}

    # -- data --------------------------------------------------------------------------
    def window(self, data, threshold=None, upper=None, unit=None) -> Window:
        """The observations in ``[threshold, upper)`` and their one-pass statistics."""
        x, n_masked = forces_of(data, self.which, self.name)
        t, u, xw, n_ex = check_window(x, threshold, upper, f"{self.name}", minimum=3)
        n_ex += n_masked
        mean = float(xw.mean())
        if unit is None and not mean > 0:
            raise FitError(f"{self.name}: every force in the window is 0; no scale",
                           reason="constant", n=int(xw.size))
        unit = check_unit(unit, self.name, mean)
        win = Window(x=xw, threshold=t, upper=u, unit=float(unit), n_excluded=n_ex)
        self._prepare(win)
        return win

    def _prepare(self, win):
        """One pass over the window: fill ``win.cache`` (sufficient statistics)."""

    # -- additive statistics -----------------------------------------------------------
    def stats_of(self, data, threshold=None, upper=None):
        """The family's additive statistics (:attr:`stats_type`) of the forces in
        ``[threshold, upper)`` of ``data``; they sum (``+``) across parts of a sample to those
        of the whole. An :class:`~maxforce.errors.ArgumentError` for a family with none."""
        if self.stats_type is None:
            raise ArgumentError(self.name, "stats_type", None, "a family with additive statistics",
                                message=f"{self.name}: the family has no additive statistics "
                                        "(its likelihood needs the observations)")
        x, _ = forces_of(data, self.which, self.name)
        return self.stats_type.of(x, threshold=threshold, upper=upper, what=self.name)

    def sums(self, win):
        """The window's additive statistics (``win.cache["sums"]``, built on first use from
        the window's forces)."""
        s = win.cache.get("sums")
        if s is None:
            if self.stats_type is None or not win.complete:
                raise ArgumentError(self.name, "window", "<window>", "a window with statistics",
                                    message=f"{self.name}: this window holds no statistics of "
                                            "the family")
            s = self.stats_type._inside(np.asarray(win.x, dtype=float), win.threshold,
                                        win.upper, 0)
            win.cache["sums"] = s
        return s

    def _use_stats(self, win, s):
        """Fill ``win.cache`` with what the likelihood reads from statistics ``s``."""

    def window_from_stats(self, s, *, unit=None, sample=None):
        """A window of merged statistics ``s`` (:attr:`stats_type`: e.g. reduced on a
        cluster by :mod:`maxforce.mapreduce`): its likelihood, fits and refits from ``s``
        alone (``n = s.n``); ``sample``, a uniform random subsample of the window's forces,
        is its ``x`` (what needs observations: starting points, LOO, the GOF), else none.
        ``unit``: as :meth:`window` (default the mean force of ``s``)."""
        if self.stats_type is None or not isinstance(s, self.stats_type):
            raise ArgumentError(self.name, "stats", type(s).__name__,
                                f"{getattr(self.stats_type, '__name__', 'no statistics')} of this family")
        check_count(s.n, s.threshold, s.upper, self.name, 3)
        mean = float(s.force_mean)
        if unit is None and not mean > 0:
            raise FitError(f"{self.name}: every force in the window is 0; no scale",
                           reason="constant", n=int(s.n))
        unit = check_unit(unit, self.name, mean)
        x = np.empty(0) if sample is None else np.asarray(sample, dtype=float).ravel()
        if x.size and ((x < s.threshold) | (x >= s.upper)).any():
            raise ArgumentError(self.name, "sample", "<array>", "forces inside the window")
        win = Window(x=x, threshold=float(s.threshold), upper=float(s.upper), unit=float(unit),
                     n_excluded=int(s.n_excluded), count=int(s.n))
        win.cache["sums"] = s
        self._use_stats(win, s)
        return win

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
        """Total log-likelihood at rows of ``theta`` (``-inf`` outside the domain); on a
        window of statistics (not :attr:`Window.complete`) from them
        (:meth:`binned_loglike`)."""
        if not win.complete:
            return self.binned_loglike(theta, win)
        ll = self.pointwise(theta, win).sum(axis=-1)
        return np.where(np.isnan(ll), -np.inf, ll)

    def binned_loglike(self, theta, win):
        """The log-likelihood from the window's binned moments
        (:class:`~maxforce.families._sums.BinnedSums`, ``win.cache["sums"]``): ``sum_{b,j}
        W[b, j] log p(x_{b,j}) - n log`` of the window's mass, O(bins) per row of ``theta``,
        within :func:`~maxforce.families._sums.interpolation_bound` per observation of the
        exact sum for each unit of a ``log x`` term of ``log p`` (exact for its terms
        polynomial of degree ``<= K`` in ``x``)."""
        s = self.sums(win)
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        th = np.where(ok[..., None], theta, self._safe(win))
        with np.errstate(all="ignore"):
            def lp(x):
                return self._logpdf_full(x, th[..., None, :], win.unit)
            zero = lp(np.zeros(1))[..., 0] if s.hist.zeros else None
            ll = s.logsum(lp, zero=zero) - s.n * self.log_mass(th, win.threshold, win.upper,
                                                               win.unit)
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def binned_view(self, win):
        """The window as its binned moments (a window of statistics, ``x`` empty) where the
        family's statistics are binned (``stats_exact`` false) and that is cheaper: ``n`` at
        least :data:`~maxforce.families._sums.BINNED_MIN_RATIO` times the nodes an
        evaluation visits; else ``None`` (the exact O(n) sum). What the parametric
        bootstrap's and the GOF's refits (:meth:`mle`) run on."""
        from ._sums import BINNED_MIN_RATIO
        if self.stats_exact or self.stats_type is None or not win.complete:
            return None
        if win.n < BINNED_MIN_RATIO * 64:
            return None
        s = self.sums(win)
        if win.n < BINNED_MIN_RATIO * s.nodes_count:
            return None
        return Window(x=np.empty(0), threshold=win.threshold, upper=win.upper, unit=win.unit,
                      n_excluded=win.n_excluded, cache={"sums": s}, count=win.n)

    def vectorized_loglike(self, win):
        """The total log-likelihood of all walkers at once: a function ``theta (m, k) ->
        (m,)`` with the window's statistics bound, ``-inf`` outside the domain (the
        sampler's log-density, emcee's ``vectorize=True``: :func:`maxforce.bayes.sample`).
        The generic one is :meth:`loglike`; a family whose likelihood is a closed form of
        its sufficient statistics overrides it with a tighter one giving the same numbers
        (tested against :meth:`loglike` in tests/test_bayes_speed.py)."""
        return lambda theta: self.loglike(theta, win)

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

    def rvs_many(self, theta, size, rng, win):
        """``size`` draws on the window at each row of ``theta (m, k)``: an ``(m, size)``
        array (the posterior predictive of :func:`maxforce.bayes.sample`). The generic one
        is :meth:`rvs` row by row; families override it with one vectorized draw where the
        per-row cost (a frozen scipy distribution each) dominates."""
        theta = np.asarray(theta, dtype=float)
        out = np.empty((theta.shape[0], int(size)) + np.shape(win.x)[1:])
        for j in range(theta.shape[0]):
            out[j] = self.rvs(theta[j], size, rng, win)
        return out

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

    def fit(self, data, threshold=None, upper=None, *, unit=None, profile=True):
        """Maximum likelihood on ``[threshold, upper)`` with observed-information errors.

        The optimum is found in unconstrained coordinates of the domain (Nelder–Mead,
        polished by BFGS) from the family's starting points; ``cov`` is the inverse of the numerical Hessian of the
        log-likelihood in ``param_names``. The two parts of convergence are certified apart
        (:class:`FitResult`): the optimum by :func:`certify_optimum` (gradient where the
        Hessian exists, probes everywhere), the uncertainty by the Hessian, or, where it is
        not negative definite (a kinked or flat likelihood) and ``profile`` is true, by
        profile-likelihood intervals (:meth:`profile_intervals`; families of at most three
        parameters: the forms).
        """
        win = data if isinstance(data, Window) else self.window(data, threshold, upper, unit)
        n = win.n

        def nll(z):
            th = self._from_z(z)
            v = float(self.loglike(th, win))
            return -v / n if math.isfinite(v) else 1e300

        def polish(z0):
            # the first simplex a fixed step around the start in every coordinate (scipy's
            # default is 5 % of each |z|, which makes the search depend on the data's units
            # through log(scale), so that a rescaled data set could stop at another optimum)
            simplex = z0 + np.vstack([np.zeros(z0.size), _SIMPLEX_STEP * np.eye(z0.size)])
            r = optimize.minimize(nll, z0, method="Nelder-Mead",
                                  options=dict(xatol=1e-10, fatol=1e-14, maxiter=4000,
                                               initial_simplex=simplex))
            r2 = optimize.minimize(nll, r.x, method="BFGS", options=dict(gtol=1e-10))
            return r2 if r2.fun <= r.fun else r

        best = None
        for s in self._starts(win):
            r = polish(self._to_z(np.asarray(s, dtype=float)))
            if best is None or r.fun < best.fun:
                best = r
        # a region of the domain the starts' searches do not reach, found by a cheaper
        # search of the family's own (:meth:`_searched_starts`): polished there only where it
        # is already higher than the best of the starts, and kept only where that point is
        # inside the domain and its optimum is certified (a likelihood that rises toward a
        # limit there stays a note of compare's search, as an open end of the domain does)
        how = "maximum likelihood (Nelder-Mead + BFGS)"
        found = None
        for s in self._searched_starts(win):
            z0 = self._to_z(np.asarray(s, dtype=float))
            f0 = nll(z0)
            if not f0 < best.fun:
                continue
            for cand in (polish(z0), optimize.OptimizeResult(x=z0, fun=f0)):
                if _open_ends(self.bounds, cand.x) or not cand.fun < best.fun:
                    continue
                f = self._certified_fit(win, cand.x, threshold, upper, profile, how)
                if f.optimum_ok:
                    best, found = cand, f
                    break
        if found is not None:
            return found
        return self._certified_fit(win, best.x, threshold, upper, profile, how)

    def _searched_starts(self, win):
        """Points for :meth:`fit` found by a cheap search of the family's own (none by
        default): where the likelihood has a maximum far from every one of :meth:`_starts`
        (Blair et al.'s ``b -> -inf``)."""
        return []

    def _certified_fit(self, win, z, threshold, upper, profile, how):
        """The :class:`FormFit` at the unconstrained point ``z``: its optimum certified, its
        errors from the Hessian or (``profile``) profile intervals."""
        theta = self._from_z(z)
        ll = float(self.loglike(theta, win))
        f = lambda th: float(self.loglike(th, win))   # noqa: E731
        cov, conv_h = _observed_cov(f, theta, self.in_domain, self.bounds)
        grad = _num_grad(f, theta, self.in_domain, self.bounds)
        gnorm = float(np.max(np.abs(grad * np.sqrt(np.abs(np.diag(cov)))))) if conv_h else math.inf
        gain = 0.5 * float(grad @ cov @ grad) if conv_h else None
        ok, note = certify_optimum(self, win, z, gain=gain)
        stderr = np.sqrt(np.clip(np.diag(cov), 0, None))
        kind = "hessian" if conv_h and ok else "none"
        intervals = None
        msg = (f"{how}; score x stderr {gnorm:.1e}" if conv_h else
               f"{how}; the Hessian is not negative definite")
        if ok and not conv_h and profile and self.k > _PROFILE_MAX_K:
            msg += (f"; no profile intervals for {self.k} parameters (each point re-maximizes "
                    f"{self.k - 1}; at most {_PROFILE_MAX_K}): no errors")
        elif ok and not conv_h and profile:
            intervals = self.profile_intervals(win, theta)
            stderr = np.array([(hi - lo) / (2 * _Z95) if math.isfinite(hi - lo) else math.inf
                               for lo, hi in intervals.values()])
            kind = "profile"
            msg += "; errors from profile-likelihood intervals"
        if not ok:
            msg += f"; optimum NOT certified: {note}"
        return FormFit(
            dist=self.dist(theta, win), cov=cov, stderr=stderr,
            loglike=ll, **information_criteria(ll, self.k, win.n), n=win.n,
            n_excluded=win.n_excluded, threshold=threshold, converged=bool(ok and kind != "none"),
            message=msg, stats=win, family=self.name, names=self.param_names, theta=theta,
            unit=win.unit, upper=upper, optimum_ok=ok, uncertainty=kind, intervals=intervals,
            optimum_note=note)

    def refit(self, win, fit, *, rounds=1, seed=0):
        """Try again where ``fit``'s optimum is not certified: Nelder–Mead from the family's
        starts and from points scattered around the best so far, then Powell's derivative-free
        method (for likelihoods that are not smooth) from the best; the best certified fit,
        or the best fit found when none is (``optimum_ok`` false, its ``optimum_note`` why)."""
        n = win.n

        def nll(z):
            v = float(self.loglike(self._from_z(z), win))
            return -v / n if math.isfinite(v) else 1e300

        rng = np.random.default_rng(seed)
        z_best = np.clip(self._to_z(np.asarray(self.theta_of(fit, win), dtype=float)),
                         -_Z_EDGE, _Z_EDGE)
        f_best = nll(z_best)
        pool = [self._to_z(np.asarray(s, dtype=float)) for s in self._starts(win)]
        for _ in range(rounds):
            pool += [z_best + rng.normal(scale=0.5, size=z_best.size) for _ in range(2 * self.k)]
            for z0 in pool:
                r = optimize.minimize(nll, z0, method="Nelder-Mead",
                                      options=dict(xatol=1e-10, fatol=1e-14, maxiter=4000))
                if r.fun < f_best:
                    z_best, f_best = r.x, r.fun
            r = optimize.minimize(nll, z_best, method="Powell",
                                  options=dict(xtol=1e-10, ftol=1e-14, maxiter=20000))
            if r.fun < f_best:
                z_best, f_best = r.x, r.fun
            out = self._certified_fit(win, z_best, fit.threshold, fit.upper, True,
                                      "maximum likelihood (retried: more starts, Powell)")
            if out.optimum_ok:
                return out
            pool = []
        return out

    def profile_intervals(self, win, theta, level=0.95):
        """Profile-likelihood intervals ``{name: (low, high)}`` at ``level``: where
        ``max over the other parameters of log L`` falls ``chi2_1(level)/2`` below the maximum
        (Wilks), found by bracketing and Brent's method in the fit's unconstrained coordinate of
        each parameter, the others re-maximized (Nelder–Mead) at every point. An end that is
        not reached before the domain's edge is that edge (the parameter is not bounded by the
        data on that side). For likelihoods without a Hessian (kinks) or with a flat direction."""
        from scipy import stats as _st
        theta = np.asarray(theta, dtype=float)
        n = win.n
        k = theta.size
        z0 = self._to_z(theta)
        ll_max = float(self.loglike(theta, win))
        target = ll_max - 0.5 * float(_st.chi2.ppf(level, 1))

        def ll_at(z):
            v = float(self.loglike(self._from_z(z), win))
            return v if math.isfinite(v) else -1e300

        out = {}
        for i, name in enumerate(self.param_names):
            rest = [j for j in range(k) if j != i]

            def prof(zi, i=i, rest=rest):
                z = z0.copy()
                z[i] = zi
                if not rest:
                    return ll_at(z)

                def g(y):
                    z[rest] = y
                    return -ll_at(z) / n
                r = optimize.minimize(g, z0[rest], method="Nelder-Mead",
                                      options=dict(xatol=1e-7, fatol=1e-11, maxiter=2000))
                return -r.fun * n

            ends = []
            for sign in (-1.0, 1.0):
                step, inner, end = 0.25, z0[i], None
                while True:
                    zi = z0[i] + sign * step
                    if abs(zi) > _Z_EDGE:
                        end = math.copysign(math.inf, sign)
                        break
                    if prof(zi) < target:
                        end = optimize.brentq(lambda u: prof(u) - target, inner, zi,
                                              xtol=1e-6, rtol=1e-8)
                        break
                    inner, step = zi, 2.0 * step
                ends.append(end)
            vals = []
            for e in ends:
                if math.isfinite(e):
                    zz = z0.copy()
                    zz[i] = e
                    vals.append(float(self._from_z(zz)[i]))
                else:   # the domain's edge in the direction of e
                    lo, hi = self.bounds[i]
                    up = (e > 0) != (math.isinf(lo) and not math.isinf(hi))
                    vals.append(float(hi if up else lo))
            out[name] = (min(vals), max(vals))
        return out

    def theta_of(self, fit, win):
        """The parameter vector (``param_names``) of a fit's result, in the units of ``win``."""
        return np.asarray(fit.theta, dtype=float)

    # -- the parametric bootstrap's refits (maxforce.comparison) -------------------------
    def mle(self, win, starts=()):
        """The maximum-likelihood parameters on ``win``, a parametric-bootstrap replicate
        (:func:`maxforce.compare`'s references, :func:`maxforce.gof.gof`'s null law), without what only a reported fit needs (the observed
        information, the frozen law, the convergence verdict).

        This is the family's declaration of its refit path, read by
        :mod:`maxforce.comparison`: by default :meth:`fit` itself (``starts`` unused); the
        forms search from the warm ``starts`` and their own by quasi-Newton steps on their
        log-likelihood (:func:`refit_quasi_newton`), the maxent marginal solves its moment
        equations, the exponential has its closed form.

        Parameters
        ----------
        win : Window
            The replicate's window (:meth:`window`).
        starts : sequence of ndarray
            Warm starts (the fitted values on the observed data, :meth:`rescaled`).

        Returns
        -------
        ndarray
            The parameter vector (``param_names``).
        """
        return np.asarray(self.theta_of(self.fit(win), win), dtype=float)

    def rescaled(self, theta, factor):
        """The parameters of the same law for the forces divided by ``factor`` (the warm
        start of :meth:`refit` on a standardized problem): unchanged here, where the
        parameters are relative to the window's unit; a form with a scale parameter divides
        it."""
        return np.asarray(theta, dtype=float)

    def loglike_score(self, theta, win):
        """``(log L, d log L / d theta)`` at one parameter vector, for
        :func:`refit_quasi_newton`; the gradient is ``None`` where the family has no
        analytic one (then central differences of :meth:`loglike` are taken)."""
        return float(self.loglike(theta, win)), None

    def _dtheta_dz(self, theta):
        """``d theta / d z`` of :meth:`_from_z` (the unconstrained coordinates), per
        parameter."""
        out = np.empty(len(self.bounds))
        for i, (v, (lo, hi)) in enumerate(zip(theta, self.bounds)):
            if math.isinf(lo) and math.isinf(hi):
                out[i] = 1.0
            elif math.isinf(hi):
                out[i] = v - lo
            elif math.isinf(lo):
                out[i] = -(hi - v)
            else:
                out[i] = (v - lo) * (hi - v) / (hi - lo)
        return out

    def __repr__(self):
        return f"<family {self.name!r}: {', '.join(self.param_names)}>"


#: The first Nelder–Mead simplex's step in the unconstrained coordinates of ``Family.fit``.
_SIMPLEX_STEP = 0.1
#: profile intervals replace a missing Hessian for families of at most this many parameters
#: (the forms; each profile point re-maximizes the others, so the cost grows as k^2)
_PROFILE_MAX_K = 3
#: the two-sided 95 % normal quantile (profile half-widths as standard errors)
_Z95 = 1.959963984540054
# --------------------------------------------------------------------------- criteria
def information_criteria(loglike, k, n) -> dict:
    """``{"aic": 2 k - 2 log L, "bic": k log n - 2 log L}``: the one constructor of both."""
    return {"aic": 2 * k - 2 * loglike, "bic": k * math.log(n) - 2 * loglike}


# --------------------------------------------------------------------------- nesting
class Nesting(NamedTuple):
    """How a smaller family sits inside a larger one (the values of :data:`NESTED`).

    ``df``: the extra free parameters of the larger model. ``point``: the nesting point in
    the larger model's parameter space, which sets the reference law of ``2 LR`` under the
    smaller:

    * ``"regular"``: an interior point where every parameter is identified (Wilks:
      chi-square with ``df`` degrees of freedom);
    * ``"boundary"``: one parameter on the boundary of its domain, the others interior (Self
      and Liang 1987: the chi-bar-square ``chi2_0 / 2 + chi2_df / 2``; ``df = 1`` only);
    * ``"non-regular"``: a parameter not identified there (Davies 1977) or the smaller model
      reached only in a limit: no chi-square law; a parametric bootstrap of ``2 LR`` under
      the fitted smaller model (``compare(bootstrap=...)``).

    ``at``: the parameter values of the larger model where it is the smaller (text).
    """

    df: int
    point: str = "regular"
    at: str = ""


#: ``{(smaller, larger): Nesting}``, filled by :func:`register` from the families'
#: declarations (``contains``, ``nested_in``); extend it for pairs no family declares (a
#: plain ``int`` value means ``Nesting(df, "regular")``).
NESTED: dict = {}


# --------------------------------------------------------------------------- registry
#: name -> (class, keyword arguments)
_REGISTRY: dict = {}
_ALIASES: dict = {}


def register(name=None, *, aliases=(), **kwargs):
    """Class decorator: register a :class:`Family` under ``name`` (default: its ``name``),
    built as ``cls(**kwargs)``, with ``aliases``; its ``contains``/``nested_in`` declarations
    enter :data:`NESTED`. Stack it to register one class under several names."""
    def deco(cls):
        key = name or cls.name
        if key in _REGISTRY and _REGISTRY[key][0] is not cls:
            raise ArgumentError("register", "name", key, "a name no other family has",
                                message=f"register: the family name {key!r} is taken by "
                                        f"{_REGISTRY[key][0].__name__}")
        _REGISTRY[key] = (cls, dict(kwargs))
        for a in aliases:
            _ALIASES[a] = key
        fam = cls(**kwargs)
        for small, nz in fam.contains.items():
            NESTED[(small, key)] = nz
        for big, nz in fam.nested_in.items():
            NESTED[(key, big)] = nz
        return cls
    return deco


def registered():
    """``{name: family}``: one instance of every registered family (default arguments)."""
    return {k: cls(**kw) for k, (cls, kw) in _REGISTRY.items()}


def available() -> dict[str, str]:
    """``name -> one-line description`` of every family :func:`get` knows, in registration
    order (the same type as :func:`maxforce.sources.available`)."""
    return {name: cls(**kw).description for name, (cls, kw) in _REGISTRY.items()}


def get(model) -> Family:
    """A family object from itself, its class or its registered name (``"maxent"``,
    ``"exponential"``, ``"q-model"``, ``"radjai-roux"``, ``"blair"``, ``"weibull"``,
    ``"joint"``; the joint's extensions ``"joint-log"``, ``"joint-edge"``,
    ``"joint-log-edge"`` and ``"joint-banded"``, with ``mu`` from the ``Contacts``)."""
    if isinstance(model, Family):
        return model
    if isinstance(model, type) and issubclass(model, Family):
        return model()
    key = _ALIASES.get(str(model).lower(), str(model).lower())
    if key not in _REGISTRY:
        raise ArgumentError("family", "model", model, "a family name or a Family object",
                            message=f"unknown family {model!r}; available: "
                                    f"{', '.join(available())} (or a Family object)")
    cls, kw = _REGISTRY[key]
    return cls(**kw)
