"""Vectorized adaptive Gauss-Kronrod (7/15) quadrature in log space (private).

:func:`log_integrate` integrates positive integrands given by their logarithm, for many
problems at once, with a peak finder that seeds breakpoints around narrow maxima; its work
is bounded (bisection rounds and pieces), whatever the tolerance. Used by the joint's
angular integrals beyond a cut (:mod:`maxforce._angular`) and by its 1D slices
(:mod:`maxforce._slices`); checked against mpmath in tests/test_joint_kernels.py.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["log_integrate"]

# Gauss-Kronrod 7/15 on [-1, 1] (QUADPACK qk15).
_XK = np.array([
    -0.991455371120812639206854697526329, -0.949107912342758524526189684047851,
    -0.864864423359769072789712788640926, -0.741531185599394439863864773280788,
    -0.586087235467691130294144845693013, -0.405845151377397166906606412076961,
    -0.207784955007898467600689403773245, 0.0,
    0.207784955007898467600689403773245, 0.405845151377397166906606412076961,
    0.586087235467691130294144845693013, 0.741531185599394439863864773280788,
    0.864864423359769072789712788640926, 0.949107912342758524526189684047851,
    0.991455371120812639206854697526329])
_WK = np.array([
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714,
    0.204432940075298892414161999234649, 0.190350578064785409913256402421014,
    0.169004726639267902826583426598550, 0.140653259715525918745189590510238,
    0.104790010322250183839876322541518, 0.063092092629978553290700663189204,
    0.022935322010529224963732008058970])
_WG = np.zeros(15)
_WG[1::2] = [0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
             0.381830050505118944950369775488975, 0.417959183673469387755102040816327,
             0.381830050505118944950369775488975, 0.279705391489276667901467771423780,
             0.129484966168869693270611432679082]
_LOG_WK = np.log(_WK)
with np.errstate(divide="ignore"):
    _LOG_WG = np.log(_WG)


def _seed_breaks(logf, lo, hi, n_grid):
    """Breakpoints around the maximum of each problem's log-integrand.

    A grid of ``n_grid`` points per problem locates the maximum; a parabola through the
    three grid values around it gives the vertex and the width ``w = 1/sqrt(curvature)``
    (exact for Gaussian-like peaks however narrow); breakpoints at vertex + w*{0, +-1,
    +-3, +-8} (clipped) let the adaptive stage resolve peaks far narrower than the grid.
    """
    n = lo.size
    g = np.linspace(0.0, 1.0, n_grid)
    x = lo[:, None] + (hi - lo)[:, None] * g[None, :]
    pid = np.repeat(np.arange(n), n_grid)
    with np.errstate(all="ignore"):
        v = logf(x.ravel(), pid)
        v = np.max(v.reshape(v.shape[0], n, n_grid), axis=0)   # over integrands
        v = np.where(np.isnan(v), -np.inf, v)
        i = np.argmax(v, axis=1)
        i = np.clip(i, 1, n_grid - 2)
        r = np.arange(n)
        f0, f1, f2 = v[r, i - 1], v[r, i], v[r, i + 1]
        dx = (hi - lo) / (n_grid - 1)
        curv = -(f0 - 2.0 * f1 + f2) / (dx * dx)
        slope = (f2 - f0) / (2.0 * dx)
        ok = np.isfinite(curv) & (curv > 0)
        vert = np.where(ok, x[r, i] + slope / np.where(ok, curv, 1.0), x[r, np.argmax(v, axis=1)])
        w = np.where(ok, 1.0 / np.sqrt(np.where(ok, curv, 1.0)), dx)
        w = np.where(np.isfinite(w) & (w > 0), w, dx)
        vert = np.clip(np.where(np.isfinite(vert), vert, x[r, i]), lo, hi)
    offs = np.array([-8.0, -3.0, -1.0, 0.0, 1.0, 3.0, 8.0])
    b = np.clip(vert[:, None] + w[:, None] * offs[None, :], lo[:, None], hi[:, None])
    return b


def log_integrate(logf, lo, hi, *, rtol=1e-12, n_init=4, n_grid=33, max_iter=60,
                  max_pieces=None):
    """``log int_lo^hi exp(logf(x))`` for many problems and several integrands at once.

    Parameters
    ----------
    logf : callable
        ``logf(x, pid) -> (m, len(x))``: the logs of ``m`` positive integrands at the
        points ``x`` of problems ``pid``.
    lo, hi : 1d arrays
        Finite limits per problem (``lo <= hi``).
    rtol : float
        An interval is accepted when ``|K15 - G7| <= rtol * (current total)`` for every
        integrand (the true error of K15 is typically orders of magnitude smaller).
    n_init, n_grid : int
        Initial uniform pieces, and the grid of the peak finder (``n_grid=0``: none).
    max_iter, max_pieces : int
        Bounds of the work: bisection rounds, and pieces under refinement at once
        (default ``max(2**15, 64 n)``); reaching either accepts every piece and returns
        ``converged=False`` (a tolerance below the rounding level of the estimate would
        otherwise double the pieces every round).

    Returns
    -------
    logI : ndarray, shape (m, n)
    converged : bool
    """
    lo = np.asarray(lo, dtype=float).ravel()
    hi = np.asarray(hi, dtype=float).ravel()
    n = lo.size
    u = np.linspace(0.0, 1.0, n_init + 1)
    breaks = lo[:, None] + (hi - lo)[:, None] * u[None, :]
    if n_grid:
        breaks = np.concatenate([breaks, _seed_breaks(logf, lo, hi, n_grid)], axis=1)
    breaks = np.sort(breaks, axis=1)
    a = breaks[:, :-1].ravel()
    b = breaks[:, 1:].ravel()
    pid = np.repeat(np.arange(n), breaks.shape[1] - 1)
    keep = b > a
    a, b, pid = a[keep], b[keep], pid[keep]
    acc = None
    log_rtol = math.log(rtol)
    converged = True
    if max_pieces is None:
        max_pieces = max(1 << 15, 64 * n)
    for it in range(max_iter):
        half = 0.5 * (b - a)
        mid = 0.5 * (a + b)
        x = (mid[:, None] + half[:, None] * _XK[None, :]).ravel()
        with np.errstate(all="ignore"):
            lv = logf(x, np.repeat(pid, 15))
            m_int = lv.shape[0]
            lv = lv.reshape(m_int, a.size, 15)
            lv = np.where(np.isnan(lv), -np.inf, lv)
            mx = lv.max(axis=2)
            fin = np.isfinite(mx)
            mxs = np.where(fin, mx, 0.0)
            e = np.exp(lv - mxs[..., None])
            k = e @ _WK
            gsum = e @ _WG
            lhalf = np.log(half)
            logk = np.where(fin, mxs + np.log(k) + lhalf, -np.inf)
            logerr = np.where(fin, mxs + np.log(np.abs(k - gsum)) + lhalf, -np.inf)
        if acc is None:
            acc = np.full((m_int, n), -np.inf)
        total = acc.copy()
        for j in range(m_int):
            np.logaddexp.at(total[j], pid, logk[j])
        ok = np.all(logerr <= log_rtol + total[:, pid], axis=0) | (half <= 1e-15 * np.abs(mid))
        if it == max_iter - 1 or 2 * int((~ok).sum()) > max_pieces:
            ok[:] = True
            converged = False
        for j in range(m_int):
            np.logaddexp.at(acc[j], pid[ok], logk[j, ok])
        if ok.all():
            break
        bad = ~ok
        a0, b0, p0 = a[bad], b[bad], pid[bad]
        m0 = 0.5 * (a0 + b0)
        a = np.concatenate([a0, m0])
        b = np.concatenate([m0, b0])
        pid = np.concatenate([p0, p0])
    return acc, converged
