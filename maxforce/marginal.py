r"""The maximum-entropy marginal of a mean-normalized contact force.

Maximising the entropy on :math:`[0, \infty)` under the mean and the variance
(paper, Eqs. 21, 22) gives

.. math::

    p(x) = \frac{e^{-\lambda_a x - \lambda_b x^2}}{Z(\lambda_a, \lambda_b)},\qquad
    Z = \sqrt{\frac{\pi}{4\lambda_b}}\; e^{y^2}\operatorname{erfc}(y)
      = \sqrt{\frac{\pi}{4\lambda_b}}\,\operatorname{erfcx}(y),\quad
    y = \frac{\lambda_a}{2\sqrt{\lambda_b}},

a normal truncated at 0; ``lb = 0`` (with ``la > 0``) is the exponential.
(The paper's Eq. 27 prints :math:`\sqrt{\pi}/(4\lambda)` where Eq. 22, and the
integral, have :math:`\sqrt{\pi/(4\lambda)}`.)

Every method is computed in one of two stable representations (their closed forms in
:mod:`maxforce._marginal_math`, the special functions in
:mod:`maxforce._special`): the standardised truncated normal with truncation
point ``alpha = la / sqrt(2 lb) = sqrt(2) y`` below ``ALPHA_SWITCH``, and the
perturbed exponential ``exp(-u - eps u^2)``, ``u = la x``, ``eps = lb/la^2``,
above it, which is exact at ``lb = 0``.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import special as sc
from scipy import stats
from scipy import optimize
from scipy.optimize import elementwise as _ew
from scipy.stats._distn_infrastructure import _ShapeInfo, rv_continuous_frozen  # pinned by
#   tests/test_scipy_private_api.py

from ._marginal_math import (  # the closed forms in log space
    cumulants, log_sf, _HALF_LOG_2PIE, _LOG2, _ALPHA_CENTRED, _sqrt2b, _alpha,
    _log_c_centered, _logpdf, _logcdf, _flat, _scaled_cumulants, _h_gauss, _h_eps,
    _h_gauss_scalar, _alpha_lo, _gauss_multipliers, _eps_multipliers)
from ._marginal_rvs import sample, sample_vec
from ._multipliers import Multipliers
from ._radial import ALPHA_SWITCH, radial_moments
from ._special import log1mexp, log_mills, quotient_dd, two_prod
from ._checks import (MaskAware, apply_masked, check_positive_int, check_random_state,
                      check_real)
from .errors import ArgumentError, ConvergenceError, NotNormalizable, NoMaxentSolution

__all__ = ["maxent_marginal", "maxent_marginal_gen", "MaxentMarginalFrozen", "cumulants", "log_sf"]


def _check_params(la, lb):
    if np.ma.isMaskedArray(la) or np.ma.isMaskedArray(lb):
        raise ArgumentError("maxent_marginal", "la, lb", "<masked array>",
                            "plain arrays (masked shape parameters are not supported: pass "
                            "the unmasked values, e.g. arr.compressed())")
    la = np.asarray(la, dtype=float)
    lb = np.asarray(lb, dtype=float)

    la_b, lb_b = np.broadcast_arrays(la, lb)

    def fail(text, mask):
        # the mask is over the broadcast shape: index the broadcast arrays
        vals = {"la": la_b[mask] if la_b.ndim else la, "lb": lb_b[mask] if lb_b.ndim else lb}
        vals = {k: (v if np.ndim(v) else float(v)) for k, v in vals.items()}
        raise NotNormalizable(f"maxent_marginal: {text}; got la={vals['la']}, lb={vals['lb']}",
                              params=vals)
    bad = ~(np.isfinite(la_b) & np.isfinite(lb_b))
    if bad.any():
        fail("la and lb must be finite", bad)
    if (lb_b < 0).any():
        fail("lb must be >= 0 (lb < 0 is not normalizable on [0, inf))", lb_b < 0)
    exp_bad = (lb_b == 0) & (la_b <= 0)
    if exp_bad.any():
        fail("with lb = 0 the density is the exponential exp(-la x), which needs la > 0",
             exp_bad)


def _check_size(size, who):
    """``size`` of ``rvs``: ``None``, an integer >= 0 or a tuple of them (else an
    :class:`ArgumentError` before any draw)."""
    if size is None:
        return None
    sizes = (size,) if np.ndim(size) == 0 else tuple(np.ravel(size).tolist()) \
        if isinstance(size, np.ndarray) else tuple(size) if isinstance(size, (tuple, list)) else None
    if sizes is None or not all(isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_))
                                and k >= 0 for k in sizes):
        raise ArgumentError(who, "size", size, "None, an integer >= 0 or a tuple of them")
    return int(sizes[0]) if np.ndim(size) == 0 else tuple(int(k) for k in sizes)


def _check_root(res, what):
    if not np.all(res.success):
        raise ConvergenceError(f"{what}: the root solve did not converge (status "
                               f"{res.status}); loosen rtol or report this as a bug",
                               what=what, status=res.status)



class maxent_marginal_gen(MaskAware, stats.rv_continuous):
    r"""The maxent marginal ``p(x) = exp(-la x - lb x^2) / Z`` on ``[0, inf)`` (Eq. 21).

    A :class:`scipy.stats.rv_continuous` family with shapes ``la`` (any real when
    ``lb > 0``; ``> 0`` when ``lb == 0``) and ``lb >= 0``, and the usual ``scale``
    (force units: ``F = scale * x``). Calling it freezes a distribution with every
    scipy method (``pdf logpdf cdf logcdf sf logsf ppf isf rvs mean var std median
    moment entropy stats interval support expect``). Invalid shapes raise
    :class:`~maxforce.errors.NotNormalizable` (a :class:`~maxforce.MaxforceError`)
    instead of returning NaN; a non-positive ``scale`` of a frozen distribution and a bad
    ``random_state`` an :class:`~maxforce.errors.ArgumentError`. Masked arrays give masked
    results (``pdf``, ``cdf``, ``ppf``, ...); ``nan`` in gives ``nan`` out.

    Every method is accurate to about 1e-12 relative across the domain
    (``lb -> 0``, ``y -> +inf``, ``y -> -inf``, tails to 1e-300), tested against
    mpmath. ``ppf``/``isf`` refine a closed-form start by Newton steps on the
    log-cdf (log-sf) to relative tolerance ``rtol`` (see :meth:`with_tolerance`).

    Examples
    --------
    >>> import maxforce
    >>> d = maxforce.maxent_marginal(-0.65, 0.58)    # paper, Fig. comexp1
    >>> round(float(d.mean()), 6) != 1.0              # multipliers fitted, not normalized
    True
    >>> la, lb = maxforce.maxent_marginal.solve_multipliers(0.5)
    >>> float(maxforce.maxent_marginal(la, lb).mean())  # doctest: +ELLIPSIS
    1.0...
    """

    def __init__(self, *args, rtol=4e-16, maxiter=50, **kwds):
        super().__init__(*args, **kwds)
        self.rtol = check_real(rtol, "maxent_marginal", "rtol", lo=0.0, hi=1.0, lo_open=True,
                               hi_open=True)
        self.maxiter = check_positive_int(maxiter, "maxent_marginal", "maxiter", lo=0)

    def _updated_ctor_param(self):
        d = super()._updated_ctor_param()
        d.update(rtol=self.rtol, maxiter=self.maxiter)
        return d

    def _shape_info(self):
        return [_ShapeInfo("la", False, (-np.inf, np.inf), (False, False)),
                _ShapeInfo("lb", False, (0, np.inf), (True, False))]

    def _argcheck(self, la, lb):
        _check_params(la, lb)
        return np.ones(np.broadcast(la, lb).shape, dtype=bool)

    # -- densities ---------------------------------------------------------
    def _logpdf(self, x, la, lb):
        return _logpdf(x, la, lb)

    def _pdf(self, x, la, lb):
        return np.exp(self._logpdf(x, la, lb))

    def _logsf(self, x, la, lb):
        return log_sf(x, la, lb)

    def _sf(self, x, la, lb):
        return np.exp(log_sf(x, la, lb))

    def _logcdf(self, x, la, lb):
        return _logcdf(x, la, lb)

    def _cdf(self, x, la, lb):
        return np.exp(_logcdf(x, la, lb))

    # -- inversion -------------------------------------------------------------
    def _invert(self, logq, la, lb, upper):
        """x with log cdf(x) = logq (upper=False) or log sf(x) = logq (upper=True)."""
        logq, a, b = np.broadcast_arrays(np.asarray(logq, float), np.asarray(la, float),
                                         np.asarray(lb, float))
        shape = logq.shape
        logq, a, b = logq.ravel(), a.ravel(), b.ravel()
        # target on the sf side: T = -log sf
        t_sf = -logq if upper else -log1mexp(logq)
        log_z = np.atleast_1d(radial_moments(a, b, 0)[0])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            alpha = _alpha(a, b)
            # start: solve a x + b x^2 = T (exact for the exponential); where a^2 + 4 b T
            # overflows, 2T / (a + hypot(a, 2 sqrt(b T)))
            x = 2.0 * t_sf / (a + np.sqrt(a * a + 4.0 * b * t_sf))
            ovf = np.isposinf(a * a + 4.0 * b * t_sf)
            if ovf.any():
                x = np.where(ovf, 2.0 * t_sf / (a + np.hypot(a, 2.0 * np.sqrt(b) * np.sqrt(t_sf))),
                             x)
            gs = alpha < ALPHA_SWITCH
            if gs.any():
                al = alpha[gs]
                if upper:
                    z = -sc.ndtri_exp(sc.log_ndtr(-al) - t_sf[gs])
                else:
                    z = sc.ndtri_exp(np.logaddexp(sc.log_ndtr(al), logq[gs] + sc.log_ndtr(-al)))
                xg = (z - al) / _sqrt2b(b[gs])
                fin = al < _ALPHA_CENTRED
                if fin.any():
                    # the mode far inside: x = x0 + sigma z from the double-double mode
                    ia = np.flatnonzero(gs)[fin]
                    hi, lo = quotient_dd(-0.5 * a[ia], b[ia])
                    xg[fin] = hi + (z[fin] / _sqrt2b(b[ia]) + lo)
                x[gs] = xg
            # where the start failed: cdf(x) ~ x / Z for tiny x, else the mean scale
            bad = (~np.isfinite(x)) | (x <= 0)
            fallback = np.exp(logq + log_z) if not upper else 1.0 / (np.abs(a) + np.sqrt(b))
            x = np.where(bad, fallback, x)
            # the mode beyond the largest double: every quantile above 0 is there too
            far = np.isposinf(-0.5 * a / np.where(b > 0, b, 1.0)) & (b > 0)
            # a start beyond the largest double (the exponential at subnormal la): the
            # quantile is there too
            far |= np.isposinf(x)
        x = np.where(np.isfinite(x) & (x >= 0), x, 0.0)
        # the density's constants, once: centred where _logpdf centres it
        cen = (b > 0) & (alpha < _ALPHA_CENTRED)
        any_cen = bool(cen.any())
        if any_cen:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                mode_hi, mode_lo = quotient_dd(-0.5 * a, np.where(cen, b, 1.0))
                c_cen = np.where(cen, _log_c_centered(a, np.where(cen, b, 1.0)), 0.0)
        # the mode far inside (alpha < -40, Phi(alpha) < 1e-350): the start inverts the
        # Gaussian exactly and x0 + sigma z does not cancel, so it is the answer to the
        # rounding of ndtri_exp; Newton would only chase the float grid, which can be far
        # coarser than sigma there (x0 / sigma = |alpha|)
        done = ~np.isfinite(t_sf) | (t_sf <= 0) | far | (alpha < -40.0)
        prev = np.full(x.shape, np.inf)  # last relative step, to stop at the noise floor
        act = np.flatnonzero(~done)
        for it in range(self.maxiter):
            if act.size == 0:
                break
            xa, aa, ba = x[act], a[act], b[act]
            logp = -aa * xa - ba * xa * xa - log_z[act]
            if any_cen:
                with np.errstate(invalid="ignore", over="ignore"):
                    dc = (xa - mode_hi[act]) - mode_lo[act]
                    logp = np.where(cen[act], -(ba * dc) * dc - c_cen[act], logp)
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                if upper:
                    f = log_sf(xa, aa, ba)
                    xn = xa + (f - logq[act]) / np.exp(logp - f)  # f' = -pdf/sf
                    xn = np.where(xn > 0, xn, xa / 4.0)
                    rel = np.abs(xn - xa) / xn
                else:
                    # Newton in log x: d log cdf / d log x = x pdf / cdf (-> 1 as x -> 0)
                    f = _logcdf(xa, aa, ba)
                    du = np.clip(-(f - logq[act]) / (xa * np.exp(logp - f)), -700.0, 5.0)
                    xn = xa * np.exp(du)
                    rel = np.abs(du)
            bad = ~np.isfinite(xn)
            x[act] = np.where(bad, xa, xn)          # a failed step keeps the last iterate
            stalled = (it >= 2) & (rel >= 0.5 * prev[act])
            stop = (rel <= self.rtol) | stalled | bad
            prev[act] = rel
            act = act[~stop]
        x = np.where(np.isposinf(t_sf) | far, np.inf, x)
        x = np.where(t_sf <= 0, 0.0, x)
        return x.reshape(shape)

    def _quantile(self, q, la, lb, from_top):
        q, a, b = np.broadcast_arrays(np.asarray(q, float), np.asarray(la, float),
                                      np.asarray(lb, float))
        out = np.empty(q.shape)
        # invert the cdf below the median and the sf above it: both in log space
        lower = (q <= 0.5) != from_top
        with np.errstate(divide="ignore"):
            for side, upper in ((lower, False), (~lower, True)):
                if side.any():
                    qs = q[side]
                    logq = np.log(qs) if (from_top == upper) else np.log1p(-qs)
                    out[side] = self._invert(logq, a[side], b[side], upper=upper)
        return out

    def _ppf(self, q, la, lb):
        return self._quantile(q, la, lb, from_top=False)

    def _isf(self, q, la, lb):
        return self._quantile(q, la, lb, from_top=True)

    # -- moments -----------------------------------------------------------
    def _stats(self, la, lb, moments="mv"):
        mean, mu, s = _scaled_cumulants(la, lb, 4)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            # skewness and kurtosis from the standardized cumulants (scale-free)
            skew = mu[3] / mu[2]**1.5 if "s" in moments else None
            kurt = mu[4] / mu[2]**2 if "k" in moments else None
            s2 = s * s
            var = np.where(np.isfinite(s2) & (s2 > 0), mu[2] * s2, (mu[2] * s) * s)
            return mean * s, var, skew, kurt

    def std(self, *args, **kwds):
        """The standard deviation, ``sigma_s * s`` from the standardized variance (not
        ``sqrt(var)``, which underflows to 0 where the variance does but the sd does not:
        ``la = 1e300`` has sd 1e-300)."""
        (la, lb), loc, scale = self._parse_args(*args, **kwds)
        scale = np.asarray(scale, dtype=float)
        if not np.all(np.isfinite(scale) & (scale > 0)):
            return super().std(*args, **kwds)
        _check_params(la, lb)
        _, mu, s = _scaled_cumulants(la, lb, 2)
        with np.errstate(over="ignore"):
            out = np.sqrt(mu[2]) * s * scale
        return out[()] if out.ndim == 0 else out

    def _munp(self, n, la, lb):
        n = int(n)
        _, m = radial_moments(la, lb, n)
        return m[n]

    def _entropy(self, la, lb):
        a, b, alpha, shape = _flat(la, lb)
        out = np.empty_like(a)
        pos = alpha >= 0
        if pos.any():
            log_z, m = radial_moments(a[pos], b[pos], 2)
            out[pos] = log_z + a[pos] * m[1] + b[pos] * m[2]
        neg = ~pos
        if neg.any():
            al = alpha[neg]
            lam = np.exp(-log_mills(al))
            out[neg] = (-0.5 * (_LOG2 + np.log(b[neg])) + _HALF_LOG_2PIE + sc.log_ndtr(-al)
                        + 0.5 * al * lam)
        out = out.reshape(shape)
        return out[()] if out.ndim == 0 else out

    # -- sampling ----------------------------------------------------------
    def rvs(self, *args, **kwds):
        """scipy's ``rvs``, with ``size`` and ``random_state`` checked first (an
        :class:`~maxforce.errors.ArgumentError` naming them, as on the joint)."""
        kwds = dict(kwds)
        if "size" in kwds:
            kwds["size"] = _check_size(kwds["size"], "maxent_marginal.rvs")
        if kwds.get("random_state") is not None:
            kwds["random_state"] = check_random_state(kwds["random_state"], "maxent_marginal.rvs")
        return super().rvs(*args, **kwds)

    def _rvs(self, la, lb, size=None, random_state=None):
        rng = random_state
        la = np.broadcast_to(np.asarray(la, float), size)
        lb = np.broadcast_to(np.asarray(lb, float), size)
        out = np.empty(size)
        if la.ndim and (la.size == 0):
            return out
        flat_a, flat_b, flat = la.reshape(-1), lb.reshape(-1), out.reshape(-1)
        if flat_a.size and np.all(flat_a == flat_a[0]) and np.all(flat_b == flat_b[0]):
            flat[:] = sample(float(flat_a[0]), float(flat_b[0]), flat.size, rng)
        else:
            flat[:] = sample_vec(flat_a, flat_b, rng)
        return out

    # -- construction ------------------------------------------------------
    def freeze(self, *args, **kwds):
        return MaxentMarginalFrozen(self, *args, **kwds)

    def __call__(self, *args, **kwds):
        return self.freeze(*args, **kwds)

    def with_tolerance(self, rtol=4e-16, maxiter=50):
        """A copy of the family whose ``ppf``/``isf`` Newton refinement stops at
        relative step ``rtol`` or after ``maxiter`` steps (``maxiter=0``: the
        closed-form start alone). Iterations also stop at the noise floor of the
        log-cdf. See docs/marginal.md for the measured error against time.
        """
        rtol = check_real(rtol, "maxent_marginal.with_tolerance", "rtol", lo=0.0, hi=1.0,
                          lo_open=True, hi_open=True)
        maxiter = check_positive_int(maxiter, "maxent_marginal.with_tolerance", "maxiter", lo=0)
        return maxent_marginal_gen(a=0.0, name="maxent_marginal", shapes="la, lb",
                                   rtol=rtol, maxiter=maxiter)

    def multipliers(self, sigma2, *, rtol=1e-15):
        """Deprecated spelling of :meth:`solve_multipliers` (for one release); warns.

        ``multipliers`` now always means the values of a member's multipliers (the frozen
        distribution's ``.multipliers``)."""
        warnings.warn("maxent_marginal.multipliers(sigma2) is deprecated and goes in the next release: "
                      "use maxent_marginal.solve_multipliers(sigma2) (same arguments, same numbers)",
                      DeprecationWarning, stacklevel=2)
        return self.solve_multipliers(sigma2, rtol=rtol)

    def solve_multipliers(self, sigma2, *, rtol=1e-15):
        r"""The multipliers ``(la, lb)`` of the unit-mean maxent marginal with variance ``sigma2``.

        Solves the paper's Eq. 24 for ``y = la/(2 sqrt lb)`` and returns Eq. 25,
        ``lb = [-y + exp(-y^2)/(sqrt(pi) erfc y)]^2``, ``la = 2 y sqrt(lb)``, in a
        form that stays exact as ``sigma2 -> 1`` (``(1, 0)``, the exponential, at
        ``sigma2 == 1``) and as ``sigma2 -> 0``.

        Parameters
        ----------
        sigma2 : array_like
            Normalized variance ``var / mean**2``, in ``(0, 1]``.
        rtol : float
            Relative tolerance of the root solve (the accuracy knob: see
            docs/marginal.md for error against time).

        Raises
        ------
        NoMaxentSolution
            Where ``sigma2 > 1`` or ``sigma2 <= 0``: every member of the family is
            log-concave, so its variance cannot exceed the square of its mean; no
            maxent density on ``[0, inf)`` has those moments. ``.sigma2`` holds the
            offending values.
        """
        rtol = check_real(rtol, "maxent_marginal.solve_multipliers", "rtol", lo=0.0, hi=1.0,
                          lo_open=True, hi_open=True)
        s2 = np.asarray(sigma2, dtype=float)
        bad = ~np.isfinite(s2) | (s2 <= 0) | (s2 > 1)
        if bad.any():
            vals = s2[bad] if s2.ndim else s2
            raise NoMaxentSolution(
                f"no maxent density on [0, inf) has unit mean and variance {vals}: the variance "
                "must be in (0, 1] (sigma2 = 1 is the exponential; sigma2 > 1 would need a "
                "density less concentrated than the exponential, which this family has not)",
                sigma2=vals,
            )
        shape = s2.shape
        s2 = s2.ravel()
        la = np.ones_like(s2)
        lb = np.zeros_like(s2)
        gauss = s2 < _H_SWITCH
        expo = (~gauss) & (s2 < 1)
        le_hi = math.log(0.5 / ALPHA_SWITCH**2)
        if s2.size == 1:  # scalar: Brent's method, without the vectorized machinery
            if gauss[0]:
                t0 = math.log(s2[0])
                al = optimize.brentq(_h_gauss_scalar, float(_alpha_lo(s2[0])), ALPHA_SWITCH,
                                     args=(t0,), xtol=1e-300, rtol=max(rtol, 8.9e-16),
                                     maxiter=500)
                la[:], lb[:] = _gauss_multipliers(np.array([al]))
            elif expo[0]:
                t0 = math.log1p(-s2[0])
                le = optimize.brentq(lambda v: float(_h_eps(np.array([v]), t0)[0]), -700.0,
                                     le_hi, xtol=rtol, rtol=8.9e-16, maxiter=500)
                la[:], lb[:] = _eps_multipliers(np.array([math.exp(le)]))
        else:
            if gauss.any():
                t = np.log(s2[gauss])
                lo = _alpha_lo(s2[gauss])
                res = _ew.find_root(_h_gauss, (lo, np.full_like(lo, ALPHA_SWITCH)), args=(t,),
                                    tolerances=dict(xrtol=rtol, xatol=1e-300, fatol=0.0,
                                                    frtol=0.0))
                _check_root(res, "multipliers (Gaussian side)")
                la[gauss], lb[gauss] = _gauss_multipliers(res.x)
            if expo.any():
                t = np.log1p(-s2[expo])
                res = _ew.find_root(_h_eps, (np.full_like(t, -700.0), np.full_like(t, le_hi)),
                                    args=(t,),
                                    tolerances=dict(xrtol=0.0, xatol=rtol, fatol=0.0, frtol=0.0))
                _check_root(res, "multipliers (near-exponential side)")
                la[expo], lb[expo] = _eps_multipliers(np.exp(res.x))
        la, lb = la.reshape(shape), lb.reshape(shape)
        if la.ndim == 0:
            return float(la), float(lb)
        return la, lb

    def from_moments(self, mean, var, *, rtol=1e-15):
        """The frozen maxent marginal with the given mean and variance (``scale = mean``).

        Raises :class:`~maxforce.NoMaxentSolution` when ``var / mean**2`` is not in
        ``(0, 1]`` and :class:`~maxforce.errors.ArgumentError` when ``mean <= 0``.
        """
        mean = np.asarray(mean, dtype=float)
        var = np.asarray(var, dtype=float)
        if not np.all(np.isfinite(mean) & (mean > 0)):
            raise ArgumentError("maxent_marginal.from_moments", "mean", mean,
                                "finite and > 0 (a mean force)")
        # var / mean / mean, not var / mean**2: mean**2 overflows (underflows) for forces
        # beyond 1e154 (below 1e-154) where var / mean is still representable
        la, lb = self.solve_multipliers(var / mean / mean, rtol=rtol)
        return self(la, lb, scale=mean)


class MaxentMarginalFrozen(rv_continuous_frozen):
    """A frozen :data:`maxent_marginal`, with fast paths for scalar parameters.

    Attributes ``la``, ``lb``, ``scale`` hold the parameters; ``log_z`` the log
    partition function of the normalized variable.
    """

    def __init__(self, dist, *args, **kwds):
        super().__init__(dist, *args, **kwds)
        shapes, loc, scale = self.dist._parse_args(*self.args, **self.kwds)
        self.la, self.lb = shapes
        self.loc, self.scale = loc, scale
        _check_params(self.la, self.lb)
        if not np.all(np.isfinite(scale) & (np.asarray(scale) > 0)):
            raise ArgumentError("maxent_marginal", "scale", scale,
                                "finite and > 0 (the force unit: F = scale * x)")
        if not np.all(np.isfinite(loc)):
            raise ArgumentError("maxent_marginal", "loc", loc, "finite")
        self._scalar = np.ndim(self.la) == 0 and np.ndim(self.lb) == 0 and np.ndim(scale) == 0 \
            and np.ndim(loc) == 0
        if self._scalar:
            self.log_z = float(radial_moments(self.la, self.lb, 0)[0])
            s = float(scale)
            la_, lb_ = float(self.la), float(self.lb)
            self._A = la_ / s
            self._B = lb_ / s / s       # not / (s * s): that overflows
            # the fast path in force units needs A, B and s B representable (else the
            # generic path, which divides by the scale first)
            self._fast = (self._B > 0 or lb_ == 0) and math.isfinite(self._B) \
                and math.isfinite(self._A) and (self._A != 0 or la_ == 0)
            self._centered = la_ < 0 < lb_ and la_ / math.sqrt(2.0) / math.sqrt(lb_) < _ALPHA_CENTRED
            self._expo = lb_ == 0
            if self._centered:
                # the mode inside: log p = -B (F - F0)^2 - C with F0 = s x0 a double-double
                hi, lo = quotient_dd(-0.5 * la_, lb_)
                p, e = two_prod(hi, s)
                self._F0 = (float(p), float(e) + float(lo) * s) if math.isfinite(p) \
                    else (math.inf, 0.0)
                self._C = float(_log_c_centered(la_, lb_)) + math.log(s)
                self._fast = self._fast and math.isfinite(self._F0[0])
            else:
                self._C = self.log_z + math.log(s)
        else:
            self.log_z = radial_moments(self.la, self.lb, 0)[0]

    @property
    def multipliers(self):
        """``la, lb`` of Eq. 21 (the normalized variable ``x = (F - loc)/scale``): a
        read-only mapping name -> value, ``.values()`` in that order."""
        return Multipliers(("la", "lb"), (self.la, self.lb), who="maxent_marginal(...).multipliers")

    def logpdf(self, x):
        if not (self._scalar and self._fast):
            return super().logpdf(x)
        return apply_masked(self._logpdf_scalar, x)

    def _logpdf_scalar(self, x):
        x = np.asarray(x, dtype=float)
        scalar = x.ndim == 0
        x = np.atleast_1d(x - self.loc if self.loc else x)
        with np.errstate(over="ignore", invalid="ignore"):
            if self._centered:
                d = x - self._F0[0]             # exact near the mode (Sterbenz)
                d -= self._F0[1]
                out = d * self._B               # (B d) d: no overflow of d^2 where B is tiny
                out *= d
            elif self._expo:
                out = x * self._A               # not x * 0 + A: inf * 0 at x = inf
            else:
                out = x * self._B
                out += self._A
                out *= x
        out += self._C
        np.negative(out, out=out)
        out[x < 0] = -np.inf
        return out[0] if scalar else out

    def pdf(self, x):
        if not (self._scalar and self._fast):
            return super().pdf(x)
        return apply_masked(lambda v: np.exp(self._logpdf_scalar(v)), x)

    def rvs(self, size=None, random_state=None):
        size = _check_size(size, "maxent_marginal.rvs")
        if not self._scalar:
            return super().rvs(size=size, random_state=random_state)
        rng = self.dist.random_state if random_state is None else \
            check_random_state(random_state, "maxent_marginal.rvs")
        n = 1 if size is None else int(np.prod(size))
        x = sample(float(self.la), float(self.lb), n, rng) * float(self.scale) + float(self.loc)
        if size is None:
            return float(x[0])
        return x.reshape(size)


maxent_marginal = maxent_marginal_gen(a=0.0, name="maxent_marginal", shapes="la, lb")

# var/mean^2 at the representation switch: below it the root is sought in alpha
_m, _mu = cumulants(ALPHA_SWITCH, 0.5, 2)
_H_SWITCH = float(_mu[2] / _m**2)
del _m, _mu
