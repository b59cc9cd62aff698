r"""The log-prior of all walkers at once (private; :func:`maxforce.bayes.sample` calls it
every step).

:func:`joint_log_prior` turns one log-density per parameter (scipy frozen distributions or
callables) into one function ``theta (m, k) -> (m,)``. A frozen distribution of a family
below is evaluated by its closed form in the standardized variable ``z = (v - loc)/scale``,
``log p(v) = kernel(z, *shapes) + C - log(scale)``, ``-inf`` outside the support: the
kernel is the shape-dependent part (e.g. the normal's ``-z^2/2``), the constant ``C``
is taken from scipy's own ``logpdf`` at the median, and the closed form is checked against
``logpdf`` at five quantiles (relative 1e-12) before it is used; anything else (another
distribution, a callable, a failed check) keeps its own ``logpdf``. All the closed-form
parameters of all rows are evaluated in one compiled pass (numba, :func:`_rows`): a few
microseconds where the scipy ``logpdf`` of each parameter cost tens of array operations.

Kernels (``z`` in the support): norm ``-z^2/2``; halfnorm ``-z^2/2``; truncnorm
``-z^2/2``; lognorm ``-log z - (log z)^2/(2 s^2)``; expon ``-z``; gamma
``(a - 1) log z - z``; invgamma ``-(a + 1) log z - 1/z``; beta
``(a - 1) log z + (b - 1) log(1 - z)``; uniform ``0``; cauchy and halfcauchy
``-log(1 + z^2)``; t ``-(df + 1)/2 log(1 + z^2/df)``; loguniform/reciprocal ``-log z``.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["joint_log_prior", "KERNELS"]


#: the kinds with a closed form: scipy's name -> the kernel's code in :func:`_kernel`
KERNELS = {"norm": 0, "halfnorm": 0, "truncnorm": 0, "lognorm": 1, "expon": 2, "gamma": 3,
           "invgamma": 4, "beta": 5, "uniform": 6, "cauchy": 7, "halfcauchy": 7, "t": 8,
           "loguniform": 9, "reciprocal": 9}


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _kernel(code, z, s1, s2):
    """The shape-dependent part of the standardized log-density of kind ``code`` at ``z``
    in its support (module docstring), shapes ``s1, s2``."""
    if code == 0:
        return -0.5 * z * z
    if code == 1:
        lz = math.log(z)
        return -lz - lz * lz / (2.0 * s1 * s1)
    if code == 2:
        return -z
    if code == 3:
        return (s1 - 1.0) * math.log(z) - z
    if code == 4:
        return -(s1 + 1.0) * math.log(z) - 1.0 / z
    if code == 5:
        return (s1 - 1.0) * math.log(z) + (s2 - 1.0) * math.log1p(-z)
    if code == 6:
        return 0.0
    if code == 7:
        return -math.log1p(z * z)
    if code == 8:
        return -0.5 * (s1 + 1.0) * math.log1p(z * z / s1)
    return -math.log(z)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rows(theta, cols, codes, loc, scale, lo, hi, s1, s2, const):
    """``sum_j kernel_j((theta[:, cols[j]] - loc_j)/scale_j) + const`` per row, ``-inf``
    where a value is outside ``[lo_j, hi_j]`` or the sum is not a number."""
    m = theta.shape[0]
    out = np.empty(m)
    for i in range(m):
        acc = const
        for j in range(cols.size):
            v = theta[i, cols[j]]
            if not (v >= lo[j] and v <= hi[j]):
                acc = -np.inf
                break
            acc += _kernel(codes[j], (v - loc[j]) / scale[j], s1[j], s2[j])
        out[i] = acc if acc == acc else -np.inf
    return out


def _closed_form(p):
    """``(code, s1, s2, loc, scale, lo, hi, const)`` of a frozen distribution of a kind in
    :data:`KERNELS`, its compiled form checked against its ``logpdf`` at five quantiles;
    ``None`` where there is none or the check fails."""
    try:
        code = KERNELS.get(p.dist.name)
        if code is None:
            return None
        shapes, loc, scale = p.dist._parse_args(*p.args, **p.kwds)
        shapes = [float(v) for v in shapes] + [0.0, 0.0]
        loc, scale = float(loc), float(scale)
        lo, hi = (float(v) for v in p.support())
        q = np.asarray(p.ppf([0.5, 0.05, 0.25, 0.75, 0.95]), dtype=float)
        ref = np.asarray(p.logpdf(q), dtype=float)
        one = lambda v: np.array([v])  # noqa: E731
        row = (np.zeros(1, dtype=np.int64), np.array([code], dtype=np.int64), one(loc),
               one(scale), one(lo), one(hi), one(shapes[0]), one(shapes[1]))
        core = _rows(q[:, None], *row, -math.log(scale))
        const = float(ref[0] - core[0])
        if not (np.all(np.isfinite(ref)) and math.isfinite(const)
                and np.allclose(core + const, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())):
            return None
    except Exception:   # not a scipy rv_continuous of that kind: its own logpdf
        return None
    return code, shapes[0], shapes[1], loc, scale, lo, hi, const - math.log(scale)


def joint_log_prior(priors, logps):
    """One function ``theta (m, k) -> (m,)``: the sum of the parameters' log-priors,
    ``priors[i]`` (a frozen distribution or a callable) of column ``i``: a frozen one of a
    kind in :data:`KERNELS` by its checked closed form, all of them in one compiled pass
    (:func:`_rows`), the others by ``logps[i]`` (a callable of one array); ``-inf`` where
    any is outside its support or the sum is not a number."""
    fast, slow = [], []
    for i, (p, g) in enumerate(zip(priors, logps)):
        cf = _closed_form(p) if hasattr(p, "dist") else None
        if cf is None:
            slow.append((i, g))
        else:
            fast.append((i,) + cf)
    col = lambda j, dt=float: np.array([f[j] for f in fast], dtype=dt)  # noqa: E731
    args = (col(0, np.int64), col(1, np.int64), col(4), col(5), col(6), col(7), col(2),
            col(3), float(sum(f[8] for f in fast)))

    def log_prior(theta):
        theta = np.ascontiguousarray(theta, dtype=float)
        out = _rows(theta, *args)
        for i, g in slow:
            out = out + np.asarray(g(theta[:, i]), dtype=float)
        return np.where(np.isnan(out), -np.inf, out) if slow else out

    return log_prior
