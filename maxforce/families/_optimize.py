"""The optimizer's helpers of :class:`~maxforce.families.base.Family`: the certificate of a
maximum (:func:`certify_optimum`: gradient, probe and domain-edge checks, docs/compare.md
"What converged means"), the quasi-Newton refit of the bootstrap and of ``Family.mle``
(:func:`refit_quasi_newton`), and the central-difference score and observed information
(:func:`_observed_cov`). No family is imported here; :mod:`.base` re-exports every name.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from ..errors import FitError

__all__ = ["OPTIMUM_LLTOL", "REFIT_GTOL", "certify_optimum", "refit_quasi_newton"]

#: a certified optimum: no check finds that log L can be raised by more than this (the
#: gradient check: the Newton gain ``g' cov g / 2``; the probe check: any probe point); far
#: below what moves a comparison (LOO standard errors are of order 1)
OPTIMUM_LLTOL = 1e-3
#: an unconstrained coordinate beyond this (``|z|``) is at an open end of the domain
_Z_EDGE = 25.0


#: the probe steps of :func:`certify_optimum`, in the fit's unconstrained coordinates
_PROBE_STEPS = (1e-1, 1e-3)


def _open_ends(bounds, z):
    """Indices of the unconstrained coordinates ``z`` at an open end of the domain
    (``|z| > 25`` for a parameter with a finite bound)."""
    return [i for i, (v, (lo, hi)) in enumerate(zip(z, bounds))
            if abs(v) > _Z_EDGE and not (math.isinf(lo) and math.isinf(hi))]


def certify_optimum(fam, win, z, *, gain=None, seed=0):
    """Certify that the unconstrained point ``z`` of ``fam``'s fit is a maximum of the
    likelihood on ``win``: ``(ok, why_not)``.

    Three checks (:class:`FitResult`, ``optimum_ok``): no coordinate at an open end of the
    domain (``|z| > 25``: a supremum reached only in a limit, e.g. Radjai–Roux's break at
    ``scale -> 0``); the gradient check where the Hessian exists (``gain``, the Newton gain
    ``g' cov g / 2``, at most :data:`OPTIMUM_LLTOL`); the probe check (the simplex check a
    kinked likelihood needs): along each axis and ``k`` random directions (seeded), at steps
    1e-1 and 1e-3, no point higher than ``z`` by more than :data:`OPTIMUM_LLTOL` in log L.
    """
    z = np.asarray(z, dtype=float)
    names = fam.param_names
    edge = [names[i] for i in _open_ends(fam.bounds, z)]
    if edge:
        return False, (f"{', '.join(edge)} at the edge of the domain: the likelihood rises "
                       "toward a limit it does not attain (no maximum inside)")
    if gain is not None and not gain <= OPTIMUM_LLTOL:
        return False, (f"the gradient says log L can rise by {gain:.3g} (a Newton step; more "
                       f"than {OPTIMUM_LLTOL:g})")
    ll0 = float(fam.loglike(fam._from_z(z), win))
    if not math.isfinite(ll0):
        return False, "the log-likelihood at the optimum is not finite"
    rng = np.random.default_rng(seed)
    dirs = np.vstack([np.eye(z.size), rng.normal(size=(z.size, z.size))])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    rise, at = 0.0, None
    for h in _PROBE_STEPS:
        for d in dirs:
            for sgn in (-1.0, 1.0):
                v = float(fam.loglike(fam._from_z(z + sgn * h * d), win))
                if math.isfinite(v) and v - ll0 > rise:
                    rise, at = v - ll0, h
    if rise > OPTIMUM_LLTOL:
        return False, (f"a point {at:g} away (unconstrained coordinates) is higher by "
                       f"{rise:.3g} in log L")
    return True, ""

#: :func:`refit_quasi_newton`'s BFGS tolerance on the gradient of ``-log L / n`` in the
#: unconstrained coordinates: the value's error is second order in it (~1e-12 relative; the
#: maxima agree with ``Family.fit``'s to 1e-8 relative, tests/test_compare_bootstrap.py)
REFIT_GTOL = 1e-6


def refit_quasi_newton(fam, win, starts):
    """The maximum of ``fam``'s log-likelihood on ``win`` by BFGS in the unconstrained
    coordinates of the domain (:meth:`Family._from_z`), from each of ``starts``: the best.

    The objective is ``-log L / n`` with its gradient from :meth:`Family.loglike_score`
    (analytic where the family has one, chained through ``d theta / d z``; else central
    differences of :meth:`Family.loglike` with steps ``1e-5 max(1, |z|)``). What
    :meth:`Family.refit` of the forms runs: no Nelder–Mead, no observed information, so a
    bootstrap replicate costs a few dozen likelihood evaluations per start, each O(1) in
    ``n`` where the family has sufficient statistics.

    Raises
    ------
    FitError
        ``reason="refit"``: no start reached a finite log-likelihood.
    """
    n = win.n

    def fg(z):
        th = fam._from_z(z)
        ll, g = fam.loglike_score(th, win)
        if not math.isfinite(ll):
            return 1e300, np.zeros_like(z)
        if g is None or not np.all(np.isfinite(g)):
            g = np.empty_like(z)
            for i in range(z.size):
                h = 1e-5 * max(1.0, abs(z[i]))
                e = np.zeros_like(z)
                e[i] = h
                lp = float(fam.loglike(fam._from_z(z + e), win))
                lm = float(fam.loglike(fam._from_z(z - e), win))
                g[i] = (lp - lm) / (2.0 * h) if math.isfinite(lp) and math.isfinite(lm) else 0.0
        else:
            g = np.asarray(g, dtype=float) * fam._dtheta_dz(th)
        return -ll / n, -g / n

    best = None
    for s in starts:
        z0 = fam._to_z(np.asarray(s, dtype=float))
        if not np.all(np.isfinite(z0)):
            continue
        with np.errstate(all="ignore"):
            r = optimize.minimize(fg, z0, jac=True, method="BFGS",
                                  options=dict(gtol=REFIT_GTOL, maxiter=1000))
        if math.isfinite(r.fun) and r.fun < 1e299 and (best is None or r.fun < best.fun):
            best = r
    if best is None:
        raise FitError(f"{fam.name}: no start of the bootstrap refit reached a finite "
                       f"log-likelihood ({len(starts)} start(s), n = {n})", reason="refit",
                       n=int(n))
    return fam._from_z(best.x)


def _steps(theta, in_domain, bounds=None):
    """Central-difference steps: ``1e-4`` of ``max(|theta_i|, 1e-2)``, or of the distance to
    a finite bound of ``bounds`` (``(lo, hi)`` per parameter) where that is smaller (the
    likelihood varies on the scale of that distance there: Blair's ``log(1 - b ...)`` at
    ``b -> 1``, where steps of ``1e-4 |b|`` made the Hessian wrong by a factor of two and the
    gradient by 700x); then halved by fours until both sides are inside the domain."""
    base = np.maximum(np.abs(theta), 1e-2)
    for i, (lo, hi) in enumerate(bounds or ()):
        dist = min(abs(theta[i] - lo), abs(hi - theta[i]))
        if 0.0 < dist < base[i]:
            base[i] = dist
    h = 1e-4 * base
    for i in range(theta.size):   # keep both sides inside the domain
        for _ in range(30):
            e = np.zeros_like(theta)
            e[i] = h[i]
            if in_domain(theta + e) and in_domain(theta - e):
                break
            h[i] /= 4.0
    return h


def _num_grad(f, theta, in_domain, bounds=None):
    h = _steps(theta, in_domain, bounds)
    g = np.empty_like(theta)
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = h[i]
        g[i] = (f(theta + e) - f(theta - e)) / (2 * h[i])
    return g


def _observed_cov(f, theta, in_domain, bounds=None):
    """Inverse of minus the central-difference Hessian; ``(cov, ok)`` (steps by
    :func:`_steps`)."""
    theta = np.asarray(theta, dtype=float)
    k = theta.size
    h = _steps(theta, in_domain, bounds)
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
