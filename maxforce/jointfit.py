r"""Maximum-likelihood fits of the Coulomb-masked joint to raw force pairs.

In force units the joint (Eq. 28) is an exponential family on the fixed support
``0 <= Ft <= mu Fn`` with sufficient statistics ``(Fn, Fn^2, Ft, Ft^2, Fn Ft)``; so

* without a threshold the MLE is moment matching on the five sample means,
  solved by :func:`maxforce.joint.solve_multipliers` (Newton on the convex dual);
* with a detection threshold on ``Fn`` the likelihood is truncated to the wedge part
  ``Fn >= threshold``: the same dual with that region's normalizer (a polar integral
  beyond the cut), again moment matching, now of the truncated model;
* when the sample moments are outside what the family attains (the family is not steep:
  its domain includes ``B(u) = 0`` along a wedge direction), the likelihood's maximum over
  the domain lies on that boundary and does not match the moments; it is returned with
  ``on_boundary = True`` (``boundary="warn"``, the default, also warns) and its covariance is
  that of the MLE restricted to the active face.

The work is done in units of the sample means (conditioning only). The reported
multipliers are the paper's: the model of ``xn = Fn/<Fn>``, ``xt = Ft/<Ft>`` with the
*model's* means, and ``slope = mu <Fn>/<Ft>``. Their covariance is the inverse observed
information (``n`` times the covariance of the sufficient statistics) carried through
that normalization by the delta method (the means depend on the multipliers).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._checks import (check_choice, check_order, check_real, check_tolerance, pow2_unit,
                      unmasked_forces)
from ._angular import log_z_many, log_z_rows_checked, raw_moments, suff_mean_cov
from ._jointdomain import PARAM_NAMES, in_domain
from ._jointrows import check_pairs, wedge_rows
from ._jointsolve import active_face, face_text
from .contacts import COULOMB_FIT_TOL
from .errors import BoundaryFitWarning, FitError, NoMaxentSolution
from .families.base import FitResult, check_limits, information_criteria, joint_normalized
from .joint import CoulombJoint, solve_multipliers
from ._multipliers import Multipliers

__all__ = ["fit_joint", "JointFit", "JointStats", "joint_loglike", "fit_joint_moments"]

_MIN_N = 10


@dataclass(frozen=True)
class JointStats:
    """Sufficient statistics in units ``(unit_n, unit_t)``: ``n`` contacts, the sample means
    ``means`` of ``T = (xn, xn^2, xt, xt^2, xn xt)``, ``slope = mu unit_n/unit_t`` and the
    threshold cut ``tau = threshold/unit_n`` (0: none)."""

    n: int
    means: tuple
    unit_n: float
    unit_t: float
    slope: float
    tau: float = 0.0


def joint_loglike(lam, stats: JointStats, *, rtol=1e-10, order=None):
    """Log-likelihood (a density in force units) of multipliers ``lam`` in the units of
    ``stats``, from the sufficient statistics alone; ``lam`` shape ``(..., 5)``.

    ``-n (log Z_cut(lam) + lam . means) - n log(unit_n unit_t)``; ``-inf`` where not
    normalizable. This is what an MCMC layer calls (one polar quadrature per row, in one
    call of the compiled kernel). ``order``: the angular nodes of the whole-wedge rule, as
    for :class:`~maxforce.joint.CoulombJoint` (the truncated likelihood, ``tau > 0``, is
    always adaptive at ``rtol``). A masked ``lam`` row gives a masked result.
    """
    if np.ma.isMaskedArray(lam):
        mask = np.ma.getmaskarray(lam).any(axis=-1)
        ll = joint_loglike(np.ma.getdata(lam), stats, rtol=rtol, order=order)
        return np.ma.masked_array(ll, mask=mask)
    rtol = check_tolerance(rtol, "joint_loglike")
    lam = np.asarray(lam, dtype=float)
    shape = lam.shape[:-1]
    L = lam.reshape(-1, 5)
    s = np.full(L.shape[0], stats.slope)
    if stats.tau > 0:
        ok = in_domain(*L.T, s)
        lz = np.full(L.shape[0], np.nan)
        if ok.any():
            n_ok = int(ok.sum())
            lz[ok] = log_z_many([*L[ok].T, s[ok]], rtol=rtol,
                                cut=(np.full(n_ok, stats.tau), 1.0, 0.0))
    else:
        lz = log_z_rows_checked(np.column_stack([L, s]), rtol, check_order(order, "joint_loglike"))
    log_units = math.log(stats.unit_n) + math.log(stats.unit_t)   # the product over/underflows
    ll = -stats.n * (lz + L @ np.asarray(stats.means)) - stats.n * log_units
    ll = np.where(np.isnan(ll), -np.inf, ll).reshape(shape)
    return ll[()] if ll.ndim == 0 else ll


@dataclass(frozen=True)
class JointFit(FitResult):
    """The result of :func:`fit_joint` (the fields shared with every fit are those of
    :class:`~maxforce.families.FitResult`).

    Attributes
    ----------
    dist : CoulombJoint
        The fitted joint of the mean-normalized forces (``<xn> = <xt> = 1`` in the model).
    multipliers : Multipliers
        ``ln, lnn, lt, ltt, lc`` (Eq. 28) of ``dist``: a read-only name -> value mapping,
        ``.values()`` in that order (``dist.multipliers``).
    slope : float
        ``mu <Fn>/<Ft>`` with the model's mean forces.
    mean_fn, mean_ft : float
        The model's mean forces (equal to the sample means without a threshold).
    names : tuple
        ``("ln", "lnn", "lt", "ltt", "lc", "slope", "mean_fn", "mean_ft")``, the order of
    cov, stderr : ndarray
        Covariance (8x8, rank 5) and standard errors from the observed information by
        the delta method.
    loglike, aic, bic : float
        Log-likelihood of the data used (density in force units, so comparable with
        :class:`~maxforce.MarginalFit` on the same forces); 5 free parameters.
    n, n_excluded : int
        Contacts used; contacts below the threshold (not used).
    repairs : dict
        ``{"clipped": k, "dropped": k}``: Coulomb violations beyond the tolerance that
        ``on_violation`` repaired (always reported), and ``"edge_rounded"``: contacts
        above the limit by less than the tolerance, put on the edge.
    converged : bool
        The optimization converged (interior: the moments are matched to ~1e-11; on the
        boundary: the constrained maximum is found, the moments are not matched).
    on_boundary : bool
        The maximum-likelihood member lies on the domain boundary (``B(u*) = 0``).
    direction : float or None
        ``u* = xt/xn`` of the boundary in the units of ``dist`` (``None`` inside the domain).
    reached : ndarray or None
        On the boundary, the model moments of ``(xn, xn^2, xt, xt^2, xn xt)`` (in units of
        the sample means) next to the sample's (``stats.means``).
    message : str
    stats : JointStats
        For :func:`joint_loglike` (with ``natural``, the multipliers in its units).
    """

    multipliers: Multipliers
    slope: float
    mean_fn: float
    mean_ft: float
    repairs: dict
    natural: np.ndarray = field(default=None)
    on_boundary: bool = False
    direction: float | None = None
    reached: np.ndarray | None = None
    names: tuple = ("ln", "lnn", "lt", "ltt", "lc", "slope", "mean_fn", "mean_ft")

    @property
    def values(self):
        return (*self.multipliers.values(), self.slope, self.mean_fn, self.mean_ft)

    def __str__(self):
        vals = self.values
        rows = [f"  {k:8s} = {v: .6g} +- {e:.2g}" for k, v, e in zip(self.names, vals, self.stderr)]
        rep = ", ".join(f"{k}={v}" for k, v in self.repairs.items() if v)
        return (f"JointFit(n={self.n}, loglike={self.loglike:.6g}, aic={self.aic:.6g}"
                + (f", repairs: {rep}" if rep else "") + ")\n" + "\n".join(rows))


def _check_options(mu, threshold, on_violation, tol, rtol, order, boundary):
    """The options of :func:`fit_joint`, before any work: ``(mu, threshold, nodes)``."""
    who = "fit_joint"
    check_choice(on_violation, who, "on_violation", ("raise", "clip", "drop"))
    check_choice(boundary, who, "boundary", ("warn", "allow", "raise"))
    check_real(tol, who, "tol", lo=0.0, hi=1.0, hi_open=True)
    check_tolerance(rtol, who)
    nodes = check_order(order, who)
    if isinstance(mu, (bool, np.bool_)) or np.ndim(mu) != 0:
        raise FitError(f"fit_joint: mu must be one friction coefficient (a real scalar > 0); "
                       f"got {mu!r} (fit each friction coefficient's contacts separately)",
                       reason="mu", mu=mu)
    try:
        mu = float(mu)
    except (TypeError, ValueError):
        raise FitError(f"fit_joint: mu must be a real number > 0; got {mu!r}", reason="mu",
                       mu=mu) from None
    check_limits(threshold, None, who)           # the families' one rule for the window
    return mu, nodes


def _validate(fn, ft, mu, threshold, on_violation, tol, c=1.0):
    # (forces in units of c; messages quote force units)
    fn = np.asarray(fn, dtype=float).ravel()
    ft = np.asarray(ft, dtype=float).ravel()
    if fn.shape != ft.shape:
        raise FitError(f"fit_joint: fn and ft must have the same length; got {fn.size} and "
                       f"{ft.size}", reason="shape", n_fn=fn.size, n_ft=ft.size)
    if not (math.isfinite(mu) and mu > 0):
        raise FitError(f"fit_joint: mu must be finite and > 0; got {mu!r}", reason="mu", mu=mu)
    check_pairs(fn, ft, "fit_joint", c)
    n_excl = 0
    if threshold is not None:
        keep = fn >= threshold
        n_excl = int((~keep).sum())
        fn, ft = fn[keep], ft[keep]
    fn, ft, repairs = wedge_rows(fn, ft, mu, tol, on_violation, "fit_joint", minimum=_MIN_N,
                                 unit=c)
    return fn, ft, n_excl, repairs


def fit_joint(fn, ft, mu, *, threshold=None, on_violation="raise", tol=COULOMB_FIT_TOL, rtol=1e-12,
              order=None, boundary="warn"):
    """Fit the Coulomb-masked joint (Eq. 28) to normal and tangential force magnitudes.

    Parameters
    ----------
    fn, ft : array_like
        Normal (``> 0``) and tangential (``>= 0``) force magnitudes, one pair per contact.
    mu : float
        Friction coefficient: the support is ``ft <= mu fn``.
    threshold : float, optional
        Detection threshold on ``fn``: contacts below are excluded (counted in
        ``n_excluded``) and the likelihood is truncated to ``fn >= threshold``.
    on_violation : {"raise", "clip", "drop"}
        Contacts with ``ft > mu fn (1 + tol)`` are bad input: raise :class:`FitError`
        (default), or put them on the Coulomb edge / drop them; the count is in ``repairs``.
    tol : float
        Relative tolerance on the Coulomb limit (rounding); such contacts go on the edge,
        counted in ``repairs["edge_rounded"]``.
    rtol : float
        Tolerance of the adaptive quadratures (the fallback, and every integral of the
        truncated likelihood when ``threshold`` is given).
    order : int, optional
        Angular nodes of the whole-wedge quadrature (the accuracy knob of
        :class:`~maxforce.joint.CoulombJoint`; ``None``: 32 nodes checked by 16, with
        fallbacks). The fit is then exact for that rule, and ``dist`` keeps it.
    boundary : {"warn", "allow", "raise"}
        When the maximum of the likelihood lies on the boundary of the domain (the data
        are broader than every member with matching moments: docs/joint.md, "Moments the
        family cannot attain"): return it with ``on_boundary=True`` and a
        :class:`~maxforce.errors.BoundaryFitWarning` (default), return it silently, or
        raise :class:`FitError` (``reason="boundary"``).

    Returns
    -------
    JointFit
    """
    # -- input validation and scaling -----------------------------------------------------
    # options first; masked pairs (masked in fn or ft) are left out and counted in
    # n_excluded; the work is done in a power-of-two unit c of the largest force (exact), so
    # nothing over- or underflows and the fit is the same in any force unit
    mu, nodes = _check_options(mu, threshold, on_violation, tol, rtol, order, boundary)
    (fn, ft), n_masked = unmasked_forces("fit_joint", fn, ft)
    c = pow2_unit(fn, ft)
    thr = None if threshold is None else float(threshold) / c
    if c != 1.0:
        fn, ft = fn / c, ft / c
    fit = _fit_unit(fn, ft, mu, thr, on_violation, tol, rtol, nodes, boundary, c)
    if c == 1.0 and not n_masked:
        return fit
    return _to_force_units(fit, c, threshold, n_masked)


def _to_force_units(fit, c, threshold, n_masked):
    """A fit of ``(fn, ft) / c`` expressed for ``(fn, ft)``: the mean forces and their
    covariance rows times ``c``, the log-likelihood minus ``2 n log c``."""
    d = np.ones(len(fit.names))
    d[[fit.names.index("mean_fn"), fit.names.index("mean_ft")]] = c
    with np.errstate(over="ignore"):
        cov = fit.cov * np.outer(d, d)
    st = fit.stats
    stats = dataclasses.replace(st, unit_n=st.unit_n * c, unit_t=st.unit_t * c)
    ll = fit.loglike - 2.0 * fit.n * math.log(c)
    k = 5
    return dataclasses.replace(
        fit, mean_fn=fit.mean_fn * c, mean_ft=fit.mean_ft * c, cov=cov, stderr=fit.stderr * d,
        loglike=ll, **information_criteria(ll, k, fit.n),
        n_excluded=fit.n_excluded + n_masked, threshold=threshold, stats=stats)


def _fit_unit(fn, ft, mu, threshold, on_violation, tol, rtol, nodes, boundary, c=1.0):
    """:func:`fit_joint` with validated options, of forces given in units of ``c``."""
    fn, ft, n_excl, repairs = _validate(fn, ft, mu, threshold, on_violation, tol, c)
    n = fn.size
    cn, ct = float(fn.mean()), float(ft.mean())
    xn, xt = fn / cn, ft / ct
    means = np.array([1.0, float(np.dot(xn, xn)) / n, 1.0, float(np.dot(xt, xt)) / n,
                      float(np.dot(xn, xt)) / n])
    return fit_joint_moments(means, n, cn, ct, mu, threshold=threshold, n_excluded=n_excl,
                             repairs=repairs, rtol=rtol, nodes=nodes, boundary=boundary,
                             stacklevel=4)


def fit_joint_moments(means, n, cn, ct, mu, *, threshold=None, n_excluded=0, repairs=None,
                      rtol=1e-12, nodes=None, boundary="warn", who="fit_joint", stacklevel=2):
    """The Coulomb-masked joint's MLE from its sufficient statistics: ``n`` contacts with
    mean forces ``cn``, ``ct`` and normalized moments ``means`` of ``(xn, xn^2, xt, xt^2,
    xn xt)`` (``xn = fn/cn``, ``xt = ft/ct``), on the wedge ``ft <= mu fn`` above
    ``threshold`` (same units as the forces). What :func:`fit_joint` does after its pass over
    the data, and what a merge of statistics from many files (:mod:`maxforce.mapreduce`)
    fits. ``repairs`` and ``n_excluded`` are recorded as given.
    """
    if repairs is None:
        repairs = {"clipped": 0, "dropped": 0, "edge_rounded": 0}
    n_excl = n_excluded
    s_c = mu * cn / ct
    tau = 0.0 if threshold is None else float(threshold) / cn
    cut = None if tau == 0.0 else (tau, 1.0, 0.0)
    try:
        lam, info = solve_multipliers(means, s_c, cut=cut, rtol=rtol, nodes=nodes,
                                      allow_boundary=True)
    except NoMaxentSolution as e:
        raise FitError(f"{who}: the likelihood maximum was not found: {e}",
                       reason="no_solution", means=means, reached=e.reached,
                       slope=s_c) from e
    on_b = bool(info["boundary"])
    if on_b:
        gaps = ", ".join(f"{k} {a:.4g} (model {b:.4g})" for k, a, b in
                         zip(("<xn^2>", "<xt^2>", "<xn xt>"), means[[1, 3, 4]],
                             info["reached"][[1, 3, 4]]))
        u = float(info["direction"])
        text = (f"{who}: the maximum-likelihood member lies on the boundary of the domain "
                f"({face_text(lam, s_c)}, in units of the sample means): the data are broader "
                f"than the family, which cannot match their moments ({gaps}). See "
                f"docs/joint.md, 'Moments the family cannot attain'.")
        if boundary == "raise":
            raise FitError(text + " (boundary='warn' or 'allow' returns that member)",
                           reason="boundary", means=means, reached=info["reached"],
                           direction=u, slope=s_c)
        if boundary == "warn":
            warnings.warn(BoundaryFitWarning(text, direction=u, moments=means,
                                             reached=info["reached"]), stacklevel=stacklevel)
    _, cov_t = suff_mean_cov((*lam, s_c), rtol, cut, nodes)
    cov_lam = _restricted_inverse(cov_t, lam, s_c) / n if on_b else np.linalg.inv(cov_t) / n
    # normalize by the (untruncated) model means
    if cut is None:
        mn = mt = 1.0
        cov_f = cov_t
    else:
        mom = raw_moments((*lam, s_c), 1, rtol, None, nodes)
        mn, mt = mom[(1, 0)], mom[(0, 1)]
        cov_f = suff_mean_cov((*lam, s_c), rtol, None, nodes)[1]
    dmn, dmt = -cov_f[0], -cov_f[2]
    ln, lnn, lt, ltt, lc = lam
    e = np.eye(5)
    J = np.array([
        mn * e[0] + ln * dmn,
        mn * mn * e[1] + 2.0 * lnn * mn * dmn,
        mt * e[2] + lt * dmt,
        mt * mt * e[3] + 2.0 * ltt * mt * dmt,
        mn * mt * e[4] + lc * (mt * dmn + mn * dmt),
        s_c * (dmn / mt - mn * dmt / mt**2),
        cn * dmn,
        ct * dmt,
    ])
    cov = J @ cov_lam @ J.T
    norm, slope = joint_normalized(lam, s_c, mn, mt)
    dist = CoulombJoint(*norm, slope, rtol=rtol, order=nodes)
    stats = JointStats(n=n, means=tuple(means), unit_n=cn, unit_t=ct, slope=s_c, tau=tau)
    ll = float(joint_loglike(lam, stats, rtol=rtol, order=nodes))
    k = 5
    return JointFit(
        dist=dist, multipliers=Multipliers(PARAM_NAMES[:5], norm.tolist(), who="JointFit.multipliers"), slope=slope,
        mean_fn=cn * mn, mean_ft=ct * mt, cov=cov, stderr=np.sqrt(np.maximum(np.diag(cov), 0)),
        loglike=ll, **information_criteria(ll, k, n), n=n, n_excluded=n_excl,
        threshold=threshold, repairs=repairs,
        converged=(bool(info["boundary"]) if on_b else
                   bool(info["converged"]) and float(info["gradient"]) <= 1e-8),
        message=(f"constrained maximum on the domain boundary (log barrier), moments "
                 f"{info['gradient']:.2g} away (relative)" if on_b else
                 f"moment matching by Newton ({info['newton_solves']} solve(s)), relative "
                 f"gradient {info['gradient']:.2g}"),
        stats=stats, natural=lam, on_boundary=on_b,
        direction=(float(info["direction"]) * mn / mt if on_b else None),
        reached=(info["reached"] if on_b else None))


def _restricted_inverse(cov_t, lam, s):
    """``P (P^T I P)^-1 P^T`` with ``P`` an orthonormal basis of the active face: the
    multipliers that keep ``B = 0`` at every wedge direction where it vanishes at ``lam``
    (:func:`maxforce._jointsolve.active_face`)."""
    P = active_face(lam, s)[1]
    return P @ np.linalg.inv(P.T @ cov_t @ P) @ P.T
