"""Quadrature kernels of the Coulomb-masked joint (private).

Three pieces, all vectorized and in log space:

* :func:`log_seg0` -- ``log int_0^L exp(-a t - b t^2) dt`` for *any* real ``a``, ``b``
  (``b < 0`` included: the wedge bounds ``xt``, so ``ltt < 0`` is allowed) and
  ``0 <= L < inf``. This is the closed form of every 1D slice of the joint
  (the ``xt``-slice at fixed ``xn`` gives the normal marginal and the conditional).
* :func:`log_integrate` -- a vectorized adaptive Gauss-Kronrod (7/15) integrator of
  positive integrands given by their logarithm, for many problems at once, with a
  peak finder that seeds breakpoints around narrow maxima.
* :func:`polar_moments` -- the wedge integrals

  ``J_ij = int_0^Theta dtheta cos^i sin^j int_{r0(theta)}^inf rho^(1+i+j) e^{-A rho - B rho^2} drho``

  with ``A(theta) = ln cos + lt sin`` and ``B(theta) = lnn cos^2 + lc cos sin + ltt sin^2``:
  the radial integral is closed-form (``maxforce._special``), the angular one adaptive.
  ``r0(theta) = c / (alpha cos + beta sin)`` (``c = 0``: the whole wedge) gives the
  tails ``P(xn > c)``, ``P(xt > c)`` and ``P(xt - s xn <= -c)`` in the same form, as sums
  of positive terms (no cancellation anywhere).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc

from ._kernels import radial_many, wedge_rows
from ._special import radial_moment_ratios

__all__ = ["log_seg0", "log_integrate", "polar_moments", "monomials", "radial_moments_fast",
           "fixed_polar_moments"]

_LOG_SQRT_PI_2 = math.log(math.sqrt(math.pi) / 2.0)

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

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


# ----------------------------------------------------------------------------------------
# log int_0^L exp(-a t - b t^2) dt
# ----------------------------------------------------------------------------------------
def _log_gl_seg(a, b, L):
    """Gauss-Legendre (10 nodes) on [0, L]: exact to rounding when the exponent is monotone
    over the interval and changes by less than 1 (error ~ 1/20! ~ 4e-19)."""
    t = 0.5 * L[..., None] * (1.0 + _GL_X)
    e = -a[..., None] * t - b[..., None] * t * t
    m = e.max(axis=-1)
    return np.log(0.5 * L) + m + np.log(np.sum(_GL_W * np.exp(e - m[..., None]), axis=-1))


def log_seg0(a, b, L):
    """``log int_0^L exp(-a t - b t**2) dt`` for real ``a``, ``b`` and ``0 <= L < inf``.

    Completing the square maps the integral to ``int_{z1}^{z2} exp(-+z^2) dz`` with
    ``z1 = a / (2 sqrt|b|)``, ``z2 = z1 + sqrt|b| L``. Intervals on one side of the
    vertex use ``erfcx`` (``b > 0``) or Dawson's function (``b < 0``) differences scaled
    so that the subtracted term is at most ``e^-1`` of the first (the integrand is
    monotone there and its exponent changes by at least 1); intervals straddling the
    vertex are sums of positive terms; shorter monotone intervals use 10-point
    Gauss-Legendre, which is exact to rounding there.
    Every path is accurate to a few ulp (tests/test_joint_kernels.py against mpmath).
    """
    a, b, L = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, L)))
    shape = a.shape
    a, b, L = a.ravel(), b.ravel(), L.ravel()
    out = np.full(a.shape, np.nan)
    with np.errstate(all="ignore"):
        sq = np.sqrt(np.abs(b))
        z1 = np.where(b != 0, a / (2.0 * sq), 0.0)
        h = sq * L
        z2 = z1 + h
        # change of the exponent over the interval; the integrand is monotone there unless
        # the interval straddles the vertex (z1 < 0 < z2), a sum of positive terms anyway
        delta = np.abs(a * L + b * L * L)
        straddle = (z1 < 0) & (z2 > 0)
        short = ((delta < 1.0) & ~straddle) | (b == 0)
        zero = L == 0
        out[zero] = -np.inf
        # b == 0 : elementary
        m = (b == 0) & ~zero
        if m.any():
            aa, LL = a[m], L[m]
            x = -np.abs(aa) * LL
            r = np.where(aa == 0, np.log(LL),
                         np.log(-np.expm1(x)) - np.log(np.abs(aa)) + np.where(aa < 0, -x, 0.0))
            out[m] = r
        m = short & (b != 0) & ~zero
        if m.any():
            out[m] = _log_gl_seg(a[m], b[m], L[m])
        rest = ~short & ~zero
        # b > 0 ----------------------------------------------------------------
        pos = rest & (b > 0)
        if pos.any():
            za, zb, hh, bb = z1[pos], z2[pos], h[pos], b[pos]
            r = np.empty(za.shape)
            right = za >= 0                       # interval right of the vertex
            if right.any():
                u1, u2, hr = za[right], zb[right], hh[right]
                r[right] = _LOG_SQRT_PI_2 + np.log(
                    sc.erfcx(u1) - sc.erfcx(u2) * np.exp(-hr * (2.0 * u1 + hr)))
            left = zb <= 0                        # interval left of the vertex
            if left.any():
                u1, u2, hl = -zb[left], -za[left], hh[left]   # 0 <= u1 < u2
                # int_{u1}^{u2} e^{-z^2} = e^{-u1^2}(...); relative to e^{-z1^2}: + z1^2 - u1^2
                r[left] = (hl * (u1 + u2) + _LOG_SQRT_PI_2
                           + np.log(sc.erfcx(u1) - sc.erfcx(u2) * np.exp(-hl * (u1 + u2))))
            mid = ~right & ~left
            if mid.any():
                u1, u2 = za[mid], zb[mid]
                r[mid] = u1 * u1 + _LOG_SQRT_PI_2 + np.log(sc.erf(u2) + sc.erf(-u1))
            out[pos] = r - 0.5 * np.log(bb)
        # b < 0 ----------------------------------------------------------------
        # -a t + c t^2 = c (t - t0)^2 - z1^2 with z = sqrt(c)(t - t0) running from -z1 to -z1 + h
        neg = rest & (b < 0)
        if neg.any():
            w1, hh, cc = -z1[neg], h[neg], -b[neg]
            w2 = w1 + hh
            r = np.empty(w1.shape)
            # int_{w1}^{w2} e^{z^2} dz, result relative to e^{-z1^2} = e^{-w1^2}
            right = w1 >= 0
            if right.any():
                u1, u2, hr = w1[right], w2[right], hh[right]
                r[right] = hr * (u1 + u2) + np.log(
                    sc.dawsn(u2) - sc.dawsn(u1) * np.exp(-hr * (u1 + u2)))
            left = w2 <= 0
            if left.any():
                u1, u2, hl = -w2[left], -w1[left], hh[left]   # 0 <= u1 < u2, e^{u2^2} = e^{w1^2}
                r[left] = np.log(sc.dawsn(u2) - sc.dawsn(u1) * np.exp(-hl * (u1 + u2)))
            mid = ~right & ~left
            if mid.any():
                u1, u2 = -w1[mid], w2[mid]
                r[mid] = np.logaddexp(np.log(sc.dawsn(u1)), np.log(sc.dawsn(u2)) + u2 * u2 - u1 * u1)
            out[neg] = r - 0.5 * np.log(cc)
    out = out.reshape(shape)
    return out[()] if out.ndim == 0 else out


# ----------------------------------------------------------------------------------------
# Vectorized adaptive Gauss-Kronrod in log space
# ----------------------------------------------------------------------------------------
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


# ----------------------------------------------------------------------------------------
# Polar wedge integrals
# ----------------------------------------------------------------------------------------
def monomials(order):
    """The (i, j) with i + j <= order, in a fixed order (a cached tuple)."""
    mons = _MONOMIALS.get(order)
    if mons is None:
        mons = _MONOMIALS[order] = tuple((i, d - i) for d in range(order + 1)
                                         for i in range(d, -1, -1))
    return mons


_MONOMIALS = {}


def _log_tail_moments(A, B, r0, kmax):
    """``log int_{r0}^inf rho^k e^{-A rho - B rho^2} drho`` for k = 0..kmax (positive sums)."""
    A2 = A + 2.0 * B * r0
    log_i0, mom = radial_moment_ratios(A2, B, kmax)
    pref = -A * r0 - B * r0 * r0 + log_i0
    out = np.empty((kmax + 1,) + np.shape(A))
    with np.errstate(divide="ignore", invalid="ignore"):
        lr = np.log(r0)
        lm = np.log(mom)
        for k in range(kmax + 1):
            # sum_j C(k, j) r0^(k-j) <w^j>
            terms = [math.log(math.comb(k, j)) + (k - j) * lr + lm[j] if j < k else lm[k]
                     for j in range(k + 1)]
            t = np.stack(np.broadcast_arrays(*terms))
            t = np.where(np.isnan(t), -np.inf, t)
            out[k] = pref + sc.logsumexp(t, axis=0)
    return out


def polar_moments(params, order=0, *, cut=None, rtol=1e-12, n_grid=33):
    """``log J_ij`` over the wedge (or its part beyond a straight cut) for i + j <= order.

    Parameters
    ----------
    params : tuple of 1d arrays (ln, lnn, lt, ltt, lc, slope), one entry per problem
        Must be normalizable (not checked here).
    order : int
        Highest total degree of the monomials ``xn^i xt^j`` (``monomials(order)``).
    cut : None or (c, alpha, beta)
        Keep only ``alpha xn + beta xt >= c`` (``c >= 0``; arrays per problem).

    Returns
    -------
    logJ : ndarray (len(monomials(order)), n)
    converged : bool
    """
    ln, lnn, lt, ltt, lc, s = (np.asarray(p, dtype=float).ravel() for p in params)
    mons = monomials(order)
    kmax = 1 + order
    ii = np.array([m[0] for m in mons])[:, None]
    jj = np.array([m[1] for m in mons])[:, None]
    if cut is not None:
        c, al, be = (np.broadcast_to(np.asarray(v, dtype=float), ln.shape) for v in cut)

    def logf(th, pid):
        co, si = np.cos(th), np.sin(th)
        A = ln[pid] * co + lt[pid] * si
        B = lnn[pid] * co * co + lc[pid] * co * si + ltt[pid] * si * si
        B = np.maximum(B, 0.0)
        if cut is None:
            log_i0, mom = radial_moment_ratios(A, B, kmax)
            with np.errstate(divide="ignore"):
                lr = log_i0 + np.log(mom[(1 + ii + jj)[:, 0]])
        else:
            proj = al[pid] * co + be[pid] * si
            with np.errstate(divide="ignore", invalid="ignore"):
                r0 = np.where(c[pid] == 0, 0.0, c[pid] / proj)
            dead = ~(r0 >= 0) | ~np.isfinite(r0)
            r0 = np.where(dead, 0.0, r0)
            lt_k = _log_tail_moments(A, B, r0, kmax)
            lr = lt_k[(1 + ii + jj)[:, 0]]
            lr = np.where(dead[None, :], -np.inf, lr)
        with np.errstate(divide="ignore"):
            return lr + ii * np.log(co)[None, :] + jj * np.log(si)[None, :]

    theta = np.arctan(s)
    return log_integrate(logf, np.zeros_like(theta), theta, rtol=rtol, n_grid=n_grid)


# ----------------------------------------------------------------------------------------
# The fast path: one fixed Gauss-Legendre rule over the opening angle
# ----------------------------------------------------------------------------------------
def radial_moments_fast(A, B, kmax):
    """``(log I_0, m)`` with ``m[k] = <x^k>`` for the weight ``exp(-A x - B x^2)`` on
    ``[0, inf)``, ``B >= 0`` (``A > 0`` where ``B == 0``), any array shape.

    The compiled kernel :func:`maxforce._kernels.radial` elementwise (Mills-ratio
    recursion below ``alpha = A/sqrt(2B) = 2.5``, Gauss-Laguerre in ``u = A x`` above it:
    no continued fraction to iterate as in :func:`maxforce._special.radial_moment_ratios`).
    Checked against mpmath in tests/test_joint_kernels.py.
    """
    A, B = np.broadcast_arrays(np.asarray(A, dtype=float), np.asarray(B, dtype=float))
    shape = A.shape
    li, m = radial_many(np.ascontiguousarray(A).ravel(), np.ascontiguousarray(B).ravel(),
                        int(kmax))
    return li.reshape(shape), m.reshape((kmax + 1,) + shape)


_GL_RULES = {}


def _gl_rule(n, embedded):
    """Nodes on [-1, 1] of the n-point Gauss-Legendre rule (followed by those of the
    ``n//2``-point rule when ``embedded``) and the weight matrix (nodes, 1 or 2)."""
    key = (int(n), bool(embedded))
    rule = _GL_RULES.get(key)
    if rule is None:
        x, w = np.polynomial.legendre.leggauss(key[0])
        if embedded:
            x2, w2 = np.polynomial.legendre.leggauss(max(key[0] // 2, 1))
            W = np.zeros((x.size + x2.size, 2))   # columns: Q_n and Q_n - Q_n/2
            W[:x.size, 0] = w
            W[:x.size, 1] = w
            W[x.size:, 1] = -w2
            x = np.concatenate([x, x2])
        else:
            W = w[:, None].copy()
        rule = _GL_RULES[key] = (x, W)
    return rule


def fixed_polar_moments(params, order=0, n=32, *, embedded=True):
    """``log J_ij`` over the whole wedge by one ``n``-point Gauss-Legendre rule in the angle.

    Parameters
    ----------
    params : six floats or 1d arrays ``(ln, lnn, lt, ltt, lc, slope)`` (normalizable; not
        checked here), one entry per problem.
    order : int
        Highest total degree of the monomials (``monomials(order)``).
    n : int
        Angular nodes: the accuracy knob. The radial integrals are closed forms, so the
        error is that of Gauss-Legendre on a smooth angular integrand: geometric in ``n``
        for the smooth cases, slow for peaks narrower than the node spacing.
    embedded : bool
        Also evaluate the ``n//2``-point rule in the same call and return the largest
        relative difference over the monomials (the error of the ``n//2`` rule: a safe
        bound for the ``n`` rule, which converges geometrically). ``nan`` otherwise.

    Returns
    -------
    logJ : ndarray (len(monomials(order)), problems)
    est : ndarray (problems,)

    Notes
    -----
    One call of the compiled :func:`maxforce._kernels.wedge_rows` (rows in a loop).
    """
    x, W = _gl_rule(n, embedded)
    P = np.column_stack(np.broadcast_arrays(*(np.asarray(v, dtype=float).ravel()
                                              for v in params)))
    return wedge_rows(P, int(order), x, W)


def fixed_scalar(params, order, n, embedded=True):
    """:func:`fixed_polar_moments` for one tuple of floats (the frozen distribution's path).
    Returns ``(logJ (monomials,), est float)``."""
    x, W = _gl_rule(n, embedded)
    logj, est = wedge_rows(np.array((params,), dtype=float), order, x, W)
    return logj[:, 0], float(est[0])
