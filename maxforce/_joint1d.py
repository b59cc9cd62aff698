"""The 1D distributions derived from the Coulomb-masked joint (private module).

All are ``scipy.stats.rv_continuous`` subclasses with the joint's six shapes
``(ln, lnn, lt, ltt, lc, slope)`` (the conditional: ``(a, b, L)``), so every scipy method
works; the ones overridden here are exact or quadrature-accurate:

* densities are closed forms (one slice integral done analytically, Eq. 28);
* lower tails are adaptive integrals of the closed-form density, upper tails (or, for the
  gap, the lower tail) are polar wedge integrals beyond a straight cut, all sums of
  positive terms; each is used on the side of the mean where it is the small one;
* ``ppf`` inverts them by safeguarded Newton.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import stats
from scipy.stats._distn_infrastructure import _ShapeInfo   # pinned: tests/test_scipy_private_api.py

from ._checks import MaskAware, check_order, check_tolerance
from ._angular import log_moments, monomials, polar_moments
from ._jointdomain import in_domain
from ._jointrvs import WedgeSampler
from ._slices import log_integrate_1d, log_seg0, logpdf_gap, logpdf_n, logpdf_t
from ._special import log1mexp

__all__ = ["joint_marginal_n_gen", "joint_marginal_t_gen", "coulomb_gap_gen", "quadexp_segment",
           "invert"]

_SAMPLERS = {}   # parameter tuple -> WedgeSampler (the 1D objects are re-created freely)


# Safeguarded Newton inversion of a monotone cdf (ppf, isf)
def invert(fun, lo, hi, x0=None, *, xtol=1e-15, maxiter=200):
    """Solve ``r(x) = 0`` (``r`` increasing in x) on brackets ``[lo, hi]`` elementwise.

    ``fun(x, idx) -> (r, dr/dx)`` for the elements ``idx``. Newton steps that leave the
    current bracket become bisections, so the iteration always converges.
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    x = 0.5 * (lo + hi) if x0 is None else np.clip(np.array(x0, dtype=float), lo, hi)
    active = np.arange(x.size)
    for _ in range(maxiter):
        if active.size == 0:
            break
        xa = x[active]
        r, d = fun(xa, active)
        neg = r < 0
        lo[active] = np.where(neg, xa, lo[active])
        hi[active] = np.where(neg, hi[active], xa)
        with np.errstate(all="ignore"):
            xn = xa - r / d
        la, ha = lo[active], hi[active]
        bis = ~((xn > la) & (xn < ha) & np.isfinite(xn))
        xn = np.where(r == 0, xa, np.where(bis, 0.5 * (la + ha), xn))
        x[active] = xn
        done = (r == 0) | (np.abs(xn - xa) <= xtol * np.maximum(np.abs(xn), 1e-300)) \
            | (ha - la <= xtol * np.maximum(np.abs(ha), 1e-300))
        active = active[~done]
    return x


def _rows(*shapes):
    """Unique parameter rows of broadcast shape arrays -> (unique rows (6, k), inverse)."""
    S = np.stack([np.asarray(s, dtype=float).ravel() for s in shapes])
    uniq, inv = np.unique(S, axis=1, return_inverse=True)
    return uniq, inv.ravel()


class _SliceGen(MaskAware, stats.rv_continuous):
    """Common machinery: per-parameter-set log Z and moments, rtol knob."""

    _kind = ""  # "n", "t" or "gap"

    def __init__(self, *args, rtol=1e-12, order=None, **kwds):
        super().__init__(*args, **kwds)
        self.rtol = check_tolerance(rtol, self.name or "coulomb_joint")
        self.order = check_order(order, self.name or "coulomb_joint")

    def _updated_ctor_param(self):
        d = super()._updated_ctor_param()
        d["rtol"] = self.rtol
        d["order"] = self.order
        return d

    def _shape_info(self):
        inf = np.inf
        return [_ShapeInfo("ln", False, (-inf, inf), (False, False)),
                _ShapeInfo("lnn", False, (0, inf), (True, False)),
                _ShapeInfo("lt", False, (-inf, inf), (False, False)),
                _ShapeInfo("ltt", False, (-inf, inf), (False, False)),
                _ShapeInfo("lc", False, (-inf, inf), (False, False)),
                _ShapeInfo("slope", False, (0, inf), (False, False))]

    def _argcheck(self, *p):
        return in_domain(*p)

    def _per_row(self, p, fn):
        """Evaluate ``fn(row_tuple) -> float`` once per unique parameter set; broadcast back."""
        shape = np.broadcast(*p).shape
        uniq, inv = _rows(*np.broadcast_arrays(*p))
        vals = np.array([fn(tuple(uniq[:, k])) for k in range(uniq.shape[1])])
        return vals[inv].reshape(shape)

    def _logz(self, p):
        return self._per_row(p, lambda r: float(log_moments(r, 0, self.rtol, None, self.order)[0]))

    def _mono_moment(self, p, i, j):
        degree = i + j
        idx = monomials(degree).index((i, j))

        def f(r):
            lj = log_moments(r, degree, self.rtol, None, self.order)
            return math.exp(lj[idx] - lj[0])
        return self._per_row(p, f)

    def _split(self, p):
        """Where the lower-tail formula hands over to the upper-tail one: the mean."""
        raise NotImplementedError

    # rv_continuous hooks -------------------------------------------------------------
    def _logpdf(self, x, *p):
        return self._log_unnorm(x, *p) - self._logz(p)

    def _pdf(self, x, *p):
        return np.exp(self._logpdf(x, *p))

    def _cdf(self, x, *p):
        return np.exp(self._logcdf(x, *p))

    def _sf(self, x, *p):
        return np.exp(self._logsf(x, *p))

    def _logcdf(self, x, *p):
        x, *p = np.broadcast_arrays(x, *p)
        lower = x <= self._split(p)
        out = np.empty(x.shape)
        if lower.any():
            out[lower] = self._log_lower(x[lower], [q[lower] for q in p])
        if (~lower).any():
            up = ~lower
            out[up] = log1mexp(self._log_upper(x[up], [q[up] for q in p]))
        return out

    def _logsf(self, x, *p):
        x, *p = np.broadcast_arrays(x, *p)
        lower = x <= self._split(p)
        out = np.empty(x.shape)
        if lower.any():
            out[lower] = log1mexp(self._log_lower(x[lower], [q[lower] for q in p]))
        if (~lower).any():
            up = ~lower
            out[up] = self._log_upper(x[up], [q[up] for q in p])
        return out

    def _ppf(self, q, *p):
        return self._invert(np.log(q), np.log1p(-q), *p)

    def _isf(self, q, *p):
        return self._invert(np.log1p(-q), np.log(q), *p)

    def _invert(self, logq, logqc, *p):
        logq, logqc, *p = np.broadcast_arrays(logq, logqc, *p)
        shape = logq.shape
        logq, logqc = logq.ravel(), logqc.ravel()
        p = [np.asarray(v, dtype=float).ravel() for v in p]
        upper = logqc < logq       # q > 1/2: solve on the upper tail
        mean = self._split(p)
        sd = np.sqrt(np.maximum(self._var(p), 0.0))
        lo, hi = self._bracket(logq, logqc, upper, mean, sd, p)

        def fun(x, i):
            pi = [v[i] for v in p]
            u = upper[i]
            lp = self._logpdf(x, *pi)
            r = np.empty(x.shape)
            d = np.empty(x.shape)
            # increasing in x: log F(x) - log q (slope f/F), or log(1-q) - log S(x) (slope f/S)
            if (~u).any():
                lf = self._logcdf(x[~u], *[v[~u] for v in pi])
                r[~u] = lf - logq[i][~u]
                d[~u] = np.exp(lp[~u] - lf)
            if u.any():
                ls = self._logsf(x[u], *[v[u] for v in pi])
                r[u] = logqc[i][u] - ls
                d[u] = np.exp(lp[u] - ls)
            return r, d
        x = invert(fun, lo, hi, np.clip(mean, lo, hi), xtol=4e-16)
        return x.reshape(shape)

    def _var(self, p):
        raise NotImplementedError

    def _bracket(self, logq, logqc, upper, mean, sd, p):
        raise NotImplementedError

    def _rvs(self, *p, size=None, random_state=None):
        """Exact draws through the joint's rejection sampler (:mod:`maxforce._jointrvs`) when
        the shapes are one parameter set; scipy's inversion otherwise."""
        rows = np.unique(np.stack([np.ravel(v) for v in np.broadcast_arrays(*p)]), axis=1)
        if rows.shape[1] != 1:
            return super()._rvs(*p, size=size, random_state=random_state)
        key = tuple(float(v) for v in rows[:, 0])
        sampler = _SAMPLERS.get(key)
        if sampler is None:
            if len(_SAMPLERS) > 64:
                _SAMPLERS.clear()
            sampler = _SAMPLERS[key] = WedgeSampler(key)
        shape = () if size is None else ((size,) if np.ndim(size) == 0 else tuple(size))
        n = math.prod(shape)
        x, u = sampler.sample_xu(n, random_state)
        out = {"n": x, "t": x * u, "gap": -x * (key[5] - u)}[self._kind]
        return out.reshape(shape)

    def _stats(self, *p, moments="mv"):
        p = np.broadcast_arrays(*p)
        m = self._split(p)
        v = self._var(p)
        return m, v, None, None


class _PositiveSlice(_SliceGen):
    """Common bracket for the [0, inf) marginals: expand the upper end until it covers q."""

    def _bracket(self, logq, logqc, upper, mean, sd, p):
        lo = np.zeros_like(logq)
        hi = np.maximum(mean + 4.0 * sd, 1e-300)
        for _ in range(200):
            ls = self._logsf(hi, *p)
            short = ls > logqc
            if not short.any():
                break
            hi = np.where(short, 2.0 * hi + sd, hi)
        return lo, hi


class joint_marginal_n_gen(_PositiveSlice):
    r"""Marginal of the normalized normal force under the Coulomb-masked joint.

    ``p_n(x) = e^{-ln x - lnn x^2} int_0^{slope x} e^{-(lt + lc x) t - ltt t^2} dt / Z``
    (Eq. 28 integrated over ``xt``; the inner integral is closed-form for any sign of
    ``ltt``). It vanishes at ``x = 0``: the wedge has zero width there.
    """

    _kind = "n"

    def _log_unnorm(self, x, *p):
        return logpdf_n(x, *p)

    def _split(self, p):
        return self._mono_moment(p, 1, 0)

    def _var(self, p):
        m = self._mono_moment(p, 1, 0)
        return self._mono_moment(p, 2, 0) - m * m

    def _log_lower(self, x, p):
        return log_integrate_1d(logpdf_n, np.zeros_like(x), x, p, self.rtol) - self._logz(p)

    def _log_upper(self, x, p):
        lj, _ = polar_moments(p, 0, cut=(x, 1.0, 0.0), rtol=self.rtol)
        return lj[0] - self._logz(p)

    def _munp(self, n, *p):
        return self._mono_moment(p, int(n), 0)


class joint_marginal_t_gen(_PositiveSlice):
    r"""Marginal of the normalized tangential force under the Coulomb-masked joint.

    ``p_t(t) = e^{-lt t - ltt t^2} int_{t/slope}^inf e^{-(ln + lc t) x - lnn x^2} dx / Z``
    (Eq. 28 integrated over ``xn``), a one-sided Gaussian integral in closed form.
    """

    _kind = "t"

    def _log_unnorm(self, x, *p):
        return logpdf_t(x, *p)

    def _split(self, p):
        return self._mono_moment(p, 0, 1)

    def _var(self, p):
        m = self._mono_moment(p, 0, 1)
        return self._mono_moment(p, 0, 2) - m * m

    def _log_lower(self, x, p):
        return log_integrate_1d(logpdf_t, np.zeros_like(x), x, p, self.rtol) - self._logz(p)

    def _log_upper(self, x, p):
        lj, _ = polar_moments(p, 0, cut=(x, 0.0, 1.0), rtol=self.rtol)
        return lj[0] - self._logz(p)

    def _munp(self, n, *p):
        return self._mono_moment(p, 0, int(n))


class coulomb_gap_gen(_SliceGen):
    r"""The normalized Coulomb gap ``y = xt - slope xn <= 0`` (Eq. 34 in mean-normalized units).

    ``Y = Ft - mu Fn = <Ft> y``. Its density is a one-sided Gaussian integral along the lines
    ``xt = slope xn + y``; its value at ``y = 0``, ``p_Y(0) = I_0(A_e, B_e)/Z`` with the
    exponent's coefficients ``A_e = ln + lt slope``, ``B_e = lnn + lc slope + ltt slope^2``
    along the Coulomb edge, is the pile-up of contacts at the sliding threshold.
    ``P(y <= -c)`` is the wedge integral beyond the cut ``slope xn - xt >= c``.
    """

    _kind = "gap"

    def _log_unnorm(self, x, *p):
        return logpdf_gap(x, *p)

    def _split(self, p):
        return self._mono_moment(p, 0, 1) - p[5] * self._mono_moment(p, 1, 0)

    def _var(self, p):
        s = p[5]
        return (self._mono_moment(p, 0, 2) - 2 * s * self._mono_moment(p, 1, 1)
                + s * s * self._mono_moment(p, 2, 0) - self._split(p) ** 2)

    def _log_lower(self, x, p):
        lj, _ = polar_moments(p, 0, cut=(-x, p[5], -1.0), rtol=self.rtol)
        return lj[0] - self._logz(p)

    def _log_upper(self, x, p):
        return log_integrate_1d(logpdf_gap, x, np.zeros_like(x), p, self.rtol) - self._logz(p)

    def _bracket(self, logq, logqc, upper, mean, sd, p):
        hi = np.zeros_like(logq)
        lo = np.minimum(mean - 4.0 * sd, -1e-300)
        for _ in range(200):
            lc_ = self._logcdf(lo, *p)
            short = lc_ > logq
            if not short.any():
                break
            lo = np.where(short, 2.0 * lo - sd, lo)
        return lo, hi

    def _munp(self, n, *p):
        n = int(n)
        s = p[5]
        return sum(math.comb(n, k) * (-s) ** (n - k) * self._mono_moment(p, n - k, k)
                   for k in range(n + 1))


class quadexp_segment_gen(MaskAware, stats.rv_continuous):
    r"""``p(t) = e^{-a t - b t^2} / int_0^L e^{-a s - b s^2} ds`` on ``[0, L]``, any real a, b.

    The conditional of ``xt`` given ``xn`` under the joint: ``a = lt + lc xn``,
    ``b = ltt``, ``L = slope xn``. cdf and sf are closed forms (both as positive
    integrals: ``sf`` is the same segment integral started at ``t``).
    """

    def _shape_info(self):
        inf = np.inf
        return [_ShapeInfo("a", False, (-inf, inf), (False, False)),
                _ShapeInfo("b", False, (-inf, inf), (False, False)),
                _ShapeInfo("L", False, (0, inf), (False, False))]

    def _argcheck(self, a, b, L):
        return np.isfinite(a) & np.isfinite(b) & (L > 0) & np.isfinite(L)

    def _get_support(self, a, b, L):
        return np.zeros_like(L), L

    def _logpdf(self, t, a, b, L):
        return -t * (a + b * t) - log_seg0(a, b, L)

    def _pdf(self, t, a, b, L):
        return np.exp(self._logpdf(t, a, b, L))

    def _logcdf(self, t, a, b, L):
        return log_seg0(a, b, t) - log_seg0(a, b, L)

    def _logsf(self, t, a, b, L):
        return -t * (a + b * t) + log_seg0(a + 2.0 * b * t, b, L - t) - log_seg0(a, b, L)

    def _cdf(self, t, a, b, L):
        return np.exp(self._logcdf(t, a, b, L))

    def _sf(self, t, a, b, L):
        return np.exp(self._logsf(t, a, b, L))

    def _ppf(self, q, a, b, L):
        return self._inv(np.log(q), np.log1p(-q), a, b, L)

    def _isf(self, q, a, b, L):
        return self._inv(np.log1p(-q), np.log(q), a, b, L)

    def _inv(self, logq, logqc, a, b, L):
        logq, logqc, a, b, L = (np.ravel(v) for v in np.broadcast_arrays(logq, logqc, a, b, L))
        shape = np.shape(logq)
        upper = logqc < logq
        lz = log_seg0(a, b, L)

        def fun(t, i):
            ai, bi, Li, u = a[i], b[i], L[i], upper[i]
            lp = -t * (ai + bi * t) - lz[i]
            lf = np.empty(t.shape)
            r = np.empty(t.shape)
            lf[u] = self._logsf(t[u], ai[u], bi[u], Li[u])
            lf[~u] = self._logcdf(t[~u], ai[~u], bi[~u], Li[~u])
            r[u] = logqc[i][u] - lf[u]
            r[~u] = lf[~u] - logq[i][~u]
            return r, np.exp(lp - lf)
        # start: exponential-tilt guess from the density at the ends
        x0 = L * np.exp(np.where(upper, log1mexp(logqc), logq))
        t = invert(fun, np.zeros_like(L), L.copy(), x0, xtol=4e-16)
        return t.reshape(shape)

    def _munp(self, n, a, b, L):
        shape = np.shape(L)
        a, b, L = (np.ravel(v).astype(float) for v in np.broadcast_arrays(a, b, L))

        def f(t, aa, bb, LL):
            with np.errstate(divide="ignore"):
                return n * np.log(t) - t * (aa + bb * t)
        out = log_integrate_1d(f, np.zeros_like(L), L, [a, b, L], 1e-13) - log_seg0(a, b, L)
        return np.exp(out).reshape(shape)

quadexp_segment = quadexp_segment_gen(name="quadexp_segment")
