r"""The form of Blair et al. (the paper's Eq. 4) as a distribution and a family.

``a (1 - b exp(-c x^2)) exp(-d x)`` with ``a`` the normalizer (:data:`blair`, ``b <= 1``,
``c, d > 0``); ``b = 1, c -> 0`` tends to ``c x^2 exp(-d x)``, the gamma with ``k = 3``, and
every method stays exact there. Closed forms: with ``y = d/(2 sqrt c)``, ``J = sqrt(pi)
erfcx(y)/(2 sqrt c) = int exp(-c x^2 - d x)`` and ``K = 1/d - J = g(y)/(2 sqrt c)``, ``g(y)
= 1/y - sqrt(pi) erfcx(y)`` (an asymptotic series for ``y >= 7``, where the difference
cancels), ``Z = (1-b)/d + b K`` for ``b >= 0`` (a sum of positive terms) and ``1/d - b J``
for ``b < 0``. The survival function is ``exp(-d x) [1/d - b exp(-c x^2) J(y')] / Z`` with
``y' = y + sqrt(c) x``, rearranged into positive terms the same way. Declared: the
exponential is this form at ``b = 0``, where ``c`` is not identified (non-regular, Davies
1977: a parametric bootstrap). Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel,
I. Procaccia and S. Roy, *Force Distributions in Frictional Granular Media*.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import special as sc
from scipy import stats

from ..errors import FitError, MaxforceError
from .._special import log1mexp
from ..marginal import maxent_marginal
from ._blairsum import blair_rows, blair_sum
from ._blairz import blair_logsf_rows, blair_logz_rows
from ._scaleform import _ScaleForm, _lognorm
from ._sums import BinnedSums
from ._shapes import _CheckedFreeze, _check_shapes
from .base import Nesting, refit_quasi_newton, register

__all__ = ["blair", "blair_gen", "BlairFamily"]

_SQRT_PI = math.sqrt(math.pi)
_Y_SERIES = 7.0     # from here on g(y) and the Blair moments come from their asymptotic series
_N_SERIES = 40


def _series_s(z2):
    """``S = (1 - sqrt(pi) y erfcx(y)) / z2 = sum_k>=1 (-1)^(k-1) (2k-1)!! z2^(k-1)``,
    ``z2 = 1/(2 y^2)`` (the asymptotic series, ``_N_SERIES`` terms; ``S -> 1`` as ``z2 -> 0``)."""
    z2 = np.asarray(z2, dtype=float)
    term = np.ones_like(z2)
    acc = term.copy()
    if not z2.any():              # y below the series' range (the callers pass 0 there): S = 1
        return acc
    for k in range(2, _N_SERIES + 1):
        term = -term * (2 * k - 1) * z2
        acc = acc + term
        if not (np.abs(term) > 1e-17 * np.abs(acc)).any():   # the rest is below rounding
            break
    return acc


def _series_a(z2):
    """``A = sqrt(pi) y erfcx(y) = 1 - z2 S`` (the same series; ``A -> 1``)."""
    return 1.0 - z2 * _series_s(z2)


def _log_h(x, b, c):
    """``log(1 - b exp(-c x^2))`` as a sum of terms of one sign: for ``0 <= b <= 1``,
    ``log((1 - b) + b (1 - e^{-u}))`` with ``log(1 - e^{-u}) = log u`` where ``u = c x^2``
    underflows (``b = 1``, ``c -> 0``: ``2 log x + log c``)."""
    x, b, c = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, b, c)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        # h = (1 - b) - b expm1(-u) is a sum of terms of one sign (b <= 1), so its log is
        # right wherever h is a normal number; only there h underflowed is the log form needed
        u = c * x * x
        out = np.log((1.0 - b) - b * np.expm1(-u))
        far = ~(out > -700.0)
        if far.any():
            xf, bf, cf, uf = x[far], b[far], c[far], u[far]
            lu = np.where(uf > 1e-300, np.log(-np.expm1(-uf)), np.log(cf) + 2.0 * np.log(xf))
            pos = np.logaddexp(np.log1p(-np.minimum(bf, 1.0)), np.log(np.maximum(bf, 0.0)) + lu)
            neg = np.log1p(-bf * np.exp(-uf))
            out = np.array(out, copy=True)
            out[far] = np.where(bf >= 0, pos, neg)
    return out


# --------------------------------------------------------------------------- Blair et al.
# Everything in t = d x, where the form is (1 - b exp(-gamma t^2)) exp(-t) with
# gamma = c / d^2 = 1/(4 y^2) alone: d is a pure scale. For y >= _Y_SERIES every dip term is
# gamma times an asymptotic series in z2 = 1/(2 y^2) = 2 gamma (which may underflow to 0:
# then the series is exactly its first term), and gamma itself is carried as log gamma =
# log c - 2 log d, so nothing underflows as c -> 0 (the gamma-3 limit at b = 1).
def _g(y):
    """``1/y - sqrt(pi) erfcx(y)`` for ``y > 0`` (= ``2 sqrt(c) int (1 - e^{-c x^2}) e^{-d x}``)."""
    y = np.asarray(y, dtype=float)
    out = np.empty_like(y)
    big = y >= _Y_SERIES
    sm = ~big
    out[sm] = 1.0 / y[sm] - _SQRT_PI * sc.erfcx(y[sm])
    if big.any():
        yb = y[big]
        out[big] = _series_s(0.5 / (yb * yb)) * 0.5 / (yb * yb * yb)
    return out


def _blair_logz(b, c, d):
    """``log Z`` of the form in ``x`` (the module docstring's ``Z``)."""
    b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        lk = _log_dip_mass(lg, y, big)
        zp = np.logaddexp(np.log1p(-np.minimum(b, 1.0)), np.log(np.maximum(b, 0.0)) + lk)
        # b < 0: 1 - b J_t, J_t = sqrt(pi) erfcx(y) / (2 sqrt gamma) = A(y) in the series
        jt = np.where(big, _series_a(np.where(big, 2.0 * np.exp(lg), 0.0)),
                      _SQRT_PI * sc.erfcx(np.where(big, 1.0, y)) * y)
        zn = np.log1p(-b * jt)
    return np.where(b >= 0, zp, zn) - ld


def _blair_h(x, b, c):
    """``1 - b exp(-c x^2)``, written as a sum of terms of one sign for ``0 <= b <= 1``."""
    return (1.0 - b) - b * np.expm1(-c * x * x)


def _blair_parts(b, c, d):
    """``(log d, log gamma, y, big)`` of the parameters, broadcast."""
    b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (b, c, d)))
    with np.errstate(divide="ignore", over="ignore"):
        ld = np.log(d)
        lg = np.log(c) - 2.0 * ld
        y = 0.5 * np.exp(-0.5 * lg)
    return b, c, d, ld, lg, y, y >= _Y_SERIES


def _log_dip_mass(lg, y, big):
    """``log K_t``, ``K_t = int_0^inf (1 - e^{-gamma t^2}) e^{-t} dt = g(y)/(2 sqrt gamma)``;
    ``2 gamma S(y)`` in log space for ``y >= _Y_SERIES``."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        z2 = 2.0 * np.exp(lg)
        small = math.log(2.0) + lg + np.log(_series_s(np.where(big, z2, 0.0)))
        direct = np.log(_g(np.where(big, 1.0, y))) - math.log(2.0) - 0.5 * lg
    return np.where(big, small, direct)


def _logz_of_rows(b, c, d):
    """:func:`_blair_logz` where scipy hands the shapes broadcast to the data's shape: one
    evaluation when they are one parameter set (a frozen law, a likelihood), else per
    element (the normalizer's series need not run n times)."""
    b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (b, c, d)))
    if b.size > 1:
        b0, c0, d0 = b.flat[0], c.flat[0], d.flat[0]
        if (b == b0).all() and (c == c0).all() and (d == d0).all():
            return np.full(b.shape, float(_blair_logz(b0, c0, d0)))
    return _blair_logz(b, c, d)


class blair_gen(_CheckedFreeze, stats.rv_continuous):
    r"""The form of Blair et al. (the paper's Eq. 4), normalized on ``[0, inf)``.

    ``p(x) = (1 - b exp(-c x^2)) exp(-d x) / Z``, ``b <= 1`` (so the density is >= 0 at
    0), ``c > 0``, ``d > 0``; ``Z`` is the module docstring's. ``b = 1`` vanishes
    quadratically at 0; ``b = 1, c -> 0`` tends to the gamma with ``k = 3`` and rate ``d``.
    """

    def _argcheck(self, b, c, d):
        return _check_shapes("blair", "b must be finite and <= 1 (b > 1 makes the density "
                             "negative near 0), c and d finite and > 0",
                             (b <= 1) & (c > 0) & (d > 0) & np.isfinite(b) & np.isfinite(c)
                             & np.isfinite(d), b=b, c=c, d=d)

    def _shape_info(self):
        I = stats._distn_infrastructure._ShapeInfo
        return [I("b", False, (-np.inf, 1), (False, True)),
                I("c", False, (0, np.inf), (False, False)),
                I("d", False, (0, np.inf), (False, False))]

    def _logpdf(self, x, b, c, d):
        return _log_h(x, b, c) - d * x - _logz_of_rows(b, c, d)

    def _pdf(self, x, b, c, d):
        return np.exp(self._logpdf(x, b, c, d))

    def _logsf(self, x, b, c, d):
        x, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, b, c, d)))
        b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t = d * x
            gt = c * x / d                           # gamma t
            u = c * x * x                            # gamma t^2
            q = 1.0 + 2.0 * gt
            # the dip's tail in t: e^t int_t^inf (1 - e^{-gamma s^2}) e^{-s} ds = gamma Q
            # (small gamma: Q = 2t/q + 2 S(y1)/q^3 + A(y1) t^2 phi(u)/q, y1 = y q,
            # phi(u) = (1 - e^{-u})/u); else the direct form of the module docstring
            z21 = np.where(big, 2.0 * np.exp(lg) / (q * q), 0.0)
            phi = np.where(u > 1e-300, -np.expm1(-u) / u, 1.0)
            qs = (2.0 * t / q + 2.0 * _series_s(z21) / q**3
                  + _series_a(z21) * (t * phi) * t / q)
            lq_small = lg + np.log(qs)
            sq = np.sqrt(np.exp(lg))
            y1 = np.where(big, 1.0, y + sq * t)
            j1 = _SQRT_PI * sc.erfcx(y1) / (2.0 * sq)
            qd = 2.0 * gt / q + _g(y1) / (2.0 * sq) - j1 * np.expm1(-u)
            lq = np.where(big, lq_small, np.log(qd))
            inner_p = np.logaddexp(np.log1p(-np.minimum(b, 1.0)), np.log(np.maximum(b, 0.0)) + lq)
            # b < 0: 1 - b e^{-u} J_t(y1), J_t(y1) = A(y1)/q (series) or the direct form
            jt1 = np.where(big, _series_a(z21) / q, j1)
            inner_n = np.log1p(-b * np.exp(-u) * jt1)
            out = -t + np.where(b >= 0, inner_p, inner_n) - (_blair_logz(b, c, d) + ld)
        return np.minimum(out, 0.0)

    def _sf(self, x, b, c, d):
        return np.exp(self._logsf(x, b, c, d))

    def _cdf(self, x, b, c, d):
        return -np.expm1(self._logsf(x, b, c, d))

    def _logcdf(self, x, b, c, d):
        with np.errstate(divide="ignore"):
            return np.log(self._cdf(x, b, c, d))

    def _munp(self, n, b, c, d):
        n = int(n)
        b, c, d, ld, lg, y, big = _blair_parts(b, c, d)
        # in t = d x: <x^n> = (num_t / Z_t) / d^n, num_t = (1-b) n! + b M_n (b >= 0) or
        # n! - b I_n (b < 0); M_n = int t^n (1 - e^{-gamma t^2}) e^{-t}, I_n = n! - M_n
        fact = math.factorial(n)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            gam = np.exp(lg)
            # small gamma: M_n = gamma sum_j>=1 (-1)^(j+1) gamma^(j-1) (n+2j)!/j!, in log space
            j = np.arange(1, _N_SERIES + 1)
            lgb = np.where(big, lg, 0.0)[..., None]
            lt = ((j - 1) * lgb + sc.gammaln(n + 2 * j + 1) - sc.gammaln(j + 1))
            series = np.sum(np.where(j % 2 == 1, 1.0, -1.0) * np.exp(lt), axis=-1)
            lm_small = lg + np.log(series)
            # otherwise M_n = n! - J_t <t^n>_maxent(1, gamma), J_t = sqrt(pi) erfcx(y)/(2 sqrt gamma)
            gd = np.where(big, 1.0, gam)
            jt = _SQRT_PI * sc.erfcx(np.where(big, 1.0, y)) / (2.0 * np.sqrt(gd))
            i_n = jt * maxent_marginal.moment(n, 1.0, gd)
            lm = np.where(big, lm_small, np.log(fact - i_n))
            in_big = fact - np.exp(lm_small)
            i_n = np.where(big, in_big, i_n)
            num_p = np.logaddexp(np.log1p(-np.minimum(b, 1.0)) + math.log(fact),
                                 np.log(np.maximum(b, 0.0)) + lm)
            num_n = np.log(fact - b * i_n)
            lnum = np.where(b >= 0, num_p, num_n)
            return np.exp(lnum - (_blair_logz(b, c, d) + ld) - n * ld)

    def _rvs(self, b, c, d, size=None, random_state=None):
        b, c, d = (float(np.ravel(v)[0]) for v in (b, c, d))
        return _blair_sample(b, c, d, int(np.prod(size)) if size is not None else 1,
                             random_state).reshape(size if size is not None else ())


def _blair_sample(b, c, d, n, rng):
    """Exact draws: a mixture of ``Exp(d)`` and the dip component, the latter by rejection."""
    sq = math.sqrt(c)
    y = d / (2.0 * sq)
    logz = float(_blair_logz(b, c, d))
    if b < 0:  # (e^{-dx} + |b| e^{-cx^2 - dx}) / Z: exponential and maxent(d, c) parts
        w_exp = math.exp(-math.log(d) - logz)
        k = rng.binomial(n, min(w_exp, 1.0))
        parts = [rng.exponential(1.0 / d, k), maxent_marginal(d, c).rvs(n - k, random_state=rng)]
        out = np.concatenate(parts)
        rng.shuffle(out)
        return out
    w_exp = math.exp(math.log1p(-b) - math.log(d) - logz) if b < 1 else 0.0
    k = rng.binomial(n, min(w_exp, 1.0))
    out = [rng.exponential(1.0 / d, k)]
    need = n - k
    gamma_prop = 2.0 * y * y >= 1.0
    while need > 0:
        m = max(16, int(need * 1.5) + 16)
        if gamma_prop:   # (1 - e^{-cx^2}) <= c x^2: propose Gamma(3, 1/d)
            x = rng.gamma(3.0, 1.0 / d, m)
            with np.errstate(invalid="ignore", divide="ignore", under="ignore"):
                u = c * x * x             # underflows for c -> 0: accept (the gamma-3 limit)
                acc = np.where(u > 1e-300, -np.expm1(-u) / u, 1.0)
        else:            # (1 - e^{-cx^2}) <= 1: propose Exp(d)
            x = rng.exponential(1.0 / d, m)
            acc = -np.expm1(-c * x * x)
        keep = x[rng.uniform(size=m) < acc][:need]
        out.append(keep)
        need -= keep.size
    res = np.concatenate(out)
    rng.shuffle(res)
    return res


blair = blair_gen(a=0.0, name="blair", shapes="b, c, d")



@register("blair")
class BlairFamily(_ScaleForm):
    """Blair et al. (the paper's Eq. 4) in ``x = F/unit`` (``unit`` fixed, by default the
    window's mean force: the paper's mean-normalized forces), parameters ``b, c, d``;
    ``a`` is the normalizer. No sufficient statistics: the likelihood is a sum over the
    data (O(n) per parameter set); the bootstrap's and the GOF's refits of a large window
    run on its binned moments (:meth:`~maxforce.families.Family.binned_view`, O(bins))."""

    name = "blair"
    gen = blair
    shape_names = ("b", "c", "d")
    scaled = False
    bounds = ((-math.inf, 1.0), (0.0, math.inf), (0.0, math.inf))
    description = "Blair et al.: (1 - b exp(-c x^2)) exp(-d x) (Eq. 4)"
    contains = {"exponential": Nesting(2, "non-regular", "b = 0 (c not identified)")}
    #: no sufficient statistics: binned moments, the refits' likelihood in O(bins)
    stats_type = BinnedSums
    stats_exact = False

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        b, c, d = theta[..., 0], theta[..., 1], theta[..., 2]
        return np.isfinite(b) & (b <= 1) & (c > 0) & (d > 0) & np.isfinite(c) & np.isfinite(d)

    def _starts(self, win):
        return [np.array([0.5, 1.0, 1.0]), np.array([0.9, 3.0, 1.5]), np.array([-0.3, 1.0, 1.0])]

    #: the starts of :meth:`_searched_starts` and :meth:`mle`, three regions the three
    #: starts' Nelder-Mead searches do not reach: a bump 30 times the tail (``b = -30``,
    #: ``c = 1/pi``, the half-normal of unit mean; ``b -> -inf`` is the maxent marginal), a
    #: narrow dip at 0 (``c = 30``: a width of 0.2 mean forces) and a broad deep one (``b =
    #: 0.99``, ``c = 0.05``: ``((1 - b) + b c x^2) e^{-d x}`` where ``c x^2`` is small, a
    #: peak like the high-pressure forces')
    SEARCH_STARTS = ((-30.0, 1.0 / math.pi, 0.3), (0.5, 30.0, 1.0), (0.99, 0.05, 2.5))

    def _searched_starts(self, win):
        """Maxima in three regions of the domain that :meth:`_starts` do not reach, found by the
        quasi-Newton refit of the bootstrap (:func:`~.base.refit_quasi_newton`, compiled
        score, on the binned moments where ``n`` is large: ~0.1 s at 3e4 forces) from each
        of :data:`SEARCH_STARTS`; :meth:`fit` polishes one on the exact likelihood where it
        beats the starts. (1) ``b -> -inf``: ``(1 - b e^{-c x^2}) e^{-d x} / |b|`` tends to
        ``e^{-c x^2 - d x}``, the maxent marginal (Eq. 8 with ``la = d > 0``, ``lb = c``)
        with an exponential admixture of weight ~``1/|b|``: on the demo's normal forces at
        P = 0.5 the starts stopped at ``b = 0.83``, 26 below in log L the maximum at
        ``b ~ -1e5``, the maxent marginal's fit. (2) a narrow dip at 0 (``c`` of tens; seen
        at ``c = 70`` on 300 forces of a bootstrap replicate). (3) a broad deep dip, ``b``
        near 1 and ``c`` small (Blair's own draws at ``b = 0.997, c = 0.03``: the starts
        stopped 2.4 below in log L)."""
        w = (self.binned_view(win) if win.complete else None) or win
        out = []
        for s in self.SEARCH_STARTS:
            try:
                out.append(refit_quasi_newton(self, w, [np.array(s)]))
            except FitError:
                pass
        return out

    def mle(self, win, starts=()):
        """:meth:`_ScaleForm.mle <maxforce.families.Family.mle>` (the bootstrap's and the
        GOF's refit) with :data:`SEARCH_STARTS` among the starts, so that a replicate's
        maximum in those regions is found as :meth:`fit` finds it."""
        return super().mle(win, list(starts) + [np.array(s) for s in self.SEARCH_STARTS])

    def loglike_score(self, theta, win):
        """``(log L, gradient)`` for the bootstrap's refits: the data sum ``sum log h(x_i)``
        and its ``b, c`` derivatives in one compiled pass (:func:`._blairsum.blair_sum`,
        the numerics of the reported likelihood), ``d sum x`` from the window's cached sum,
        and the O(1) rest (``-n log Z - n log unit - n log`` of the window's mass; ``log Z``
        compiled, :func:`._blairz.blair_logz_rows`) with its gradient by central
        differences (steps ``1e-6`` relative; backward in ``b`` at the face ``b = 1``). On
        a window of binned moments (:meth:`binned_view`) the same sums over the bins' nodes
        weighted by ``W``: O(bins)."""
        theta = np.asarray(theta, dtype=float)
        if not bool(self.in_domain(theta)):
            return -math.inf, None
        c = self._data(win)
        b, cc, d = (float(v) for v in theta)
        s, gb, gc = blair_sum(c["blair_x"], b, cc, c["blair_w"])
        n = win.n
        h = 1e-6 * np.abs(theta)            # c, d > 0: relative steps (log Z ~ log c at b = 1)
        h[0] = 1e-6 * max(abs(b), 1e-2)
        rows = np.vstack([theta, theta + np.diag(h), theta - np.diag(h)])
        rest = -n * (blair_logz_rows(rows[:, 0], rows[:, 1], rows[:, 2]) + math.log(win.unit)
                     + self.log_mass(rows, win.threshold, win.upper, win.unit))
        ll = s - d * c["blair_sx"] + float(rest[0])
        grad = (rest[1:4] - rest[4:7]) / (2.0 * h) + np.array([gb, gc, -c["blair_sx"]])
        if b + h[0] >= 1.0:        # b + h outside the domain: the backward difference
            grad[0] = (rest[0] - rest[4]) / h[0] + gb
        return float(ll), grad

    def _data(self, win):
        """``win.cache`` with the data sum's inputs: ``blair_x`` (the forces in the unit, or
        on a window of binned moments the bins' nodes and a node at 0 for the zeros),
        ``blair_w`` (``None``, or the nodes' weights ``W``) and ``blair_sx`` (``sum x``,
        exact: it is linear)."""
        c = win.cache
        if "blair_x" not in c and win.complete:
            c["blair_x"] = np.ascontiguousarray(win.x / win.unit, dtype=np.float64)
            c["blair_sx"] = float(c["blair_x"].sum())
            c["blair_w"] = None
        elif "blair_x" not in c:
            # binned moments (a window of statistics): the same sums over the bins' nodes
            # weighted by W (O(bins)), the zeros as a node at 0; sum x exactly (linear)
            st = self.sums(win)
            nodes, W = st.occupied()
            z = [0.0] if st.hist.zeros else []
            c["blair_x"] = np.ascontiguousarray(np.r_[nodes.ravel() / win.unit, z])
            c["blair_w"] = np.ascontiguousarray(np.r_[W.ravel(), [float(st.hist.zeros)] * len(z)])
            c["blair_sx"] = float(st.total) / win.unit
        return c

    def vectorized_loglike(self, win):
        """:meth:`loglike` of all walkers at once (the sampler's log-density): the data sum
        ``sum_i log h(x_i)`` from its table around the MLE where the walker is inside the
        table's box (:meth:`_sum_table`, :class:`._blairsum.SumTable`: a tensor Chebyshev
        series checked to ``SUM_TABLE_TOL`` per observation, O(1) per walker), else in one
        compiled call (:func:`._blairsum.blair_rows`, the numerics of :func:`_log_h`, no
        walkers x n temporaries); ``d sum x`` from the window's sum and the O(1) rest per row
        (``log Z`` and the window's mass compiled, :func:`._blairz.blair_logz_rows`,
        :func:`._blairz.blair_logsf_rows`; ``-n log Z - n log unit - n log`` of the mass),
        ``-inf`` outside the domain. The same numbers as :meth:`loglike`
        to rounding (tests/test_bayes_speed.py), on a complete window and on one of binned
        moments alike (there over the bins' nodes, as :meth:`binned_loglike`).

        A complete window large enough for its binned moments (:meth:`binned_view`: ``n``
        at least ``BINNED_MIN_RATIO`` times the nodes, the rule of the bootstrap's refits) is
        summed over them, O(bins) per walker instead of O(n): within ``2
        interpolation_bound()`` (:func:`~._sums.interpolation_bound`, ~1e-9) per observation
        of the exact sum (``log h -> log c + 2 log x`` as ``x -> 0`` at ``b -> 1``; measured
        ~6e-11 at the fits of the maxent data at 1e4 and 1e5, tests/test_blair_compiled.py),
        far below what moves a posterior."""
        src = (self.binned_view(win) if win.complete else None) or win
        c = self._data(src)
        x, w, sx, n = c["blair_x"], c["blair_w"], c["blair_sx"], win.n
        t, u, unit = win.threshold, win.upper, win.unit
        safe = self._safe(win)
        table = self._sum_table(src, x, w)

        def ll(theta):
            theta = np.atleast_2d(np.asarray(theta, dtype=float))
            ok = self.in_domain(theta)
            th = np.where(ok[:, None], theta, safe)
            b, cc = th[:, 0], th[:, 1]
            with np.errstate(all="ignore"):
                near = table.inside(b, cc) if table is not None else np.zeros(b.size, dtype=bool)
                if near.all():
                    s = table(b, cc)
                else:
                    s = np.empty(b.size)
                    if near.any():
                        s[near] = table(b[near], cc[near])
                    s[~near] = blair_rows(x, b[~near], cc[~near], w)
                v = (s - th[:, 2] * sx
                     - n * (blair_logz_rows(b, cc, th[:, 2]) + math.log(unit)
                            + self._log_mass_rows(th, t, u, unit)))
            return np.where(ok & ~np.isnan(v), v, -np.inf)
        return ll

    def _log_mass_rows(self, th, t, u, unit):
        """:meth:`log_mass <maxforce.families.Family.log_mass>` of the rows ``th`` (inside the
        domain) by the compiled survival function (:func:`._blairz.blair_logsf_rows`)."""
        b, c, d = th[:, 0], th[:, 1], th[:, 2]
        ls_t = blair_logsf_rows(t / unit, b, c, d) if t > 0 else np.zeros(b.size)
        if not math.isfinite(u):
            return ls_t
        return ls_t + log1mexp(blair_logsf_rows(u / unit, b, c, d) - ls_t)

    #: :meth:`_sum_table`'s box: the MLE's ``eps = 1 - b`` and ``log c`` plus or minus this
    #: many of their standard errors (walkers beyond it are summed exactly)
    TABLE_SDS = 8.0

    def _sum_table(self, win, x, w):
        """The sampler's table of the data sum (:class:`._blairsum.SumTable`) on a box around
        the window's MLE: ``eps = 1 - b`` and ``log c`` within :data:`TABLE_SDS` standard
        errors (the observed information of :meth:`loglike_score`'s ``log L``; ``eps`` from 0
        where the box reaches the face ``b = 1``), or where that information is not
        negative definite ``eps`` in ``[0, 2 max(1, eps)]`` and ``c`` within a factor of 10.
        ``None`` where the MLE fails or the table's check does (every walker then summed
        exactly)."""
        from ._blairsum import SumTable
        from ._optimize import _observed_cov

        try:
            th = np.asarray(self.mle(win), dtype=float)
            if not bool(self.in_domain(th)):
                return None
            cov, ok = _observed_cov(lambda v: self.loglike_score(v, win)[0], th,
                                    lambda v: bool(self.in_domain(v)), self.bounds)
        except (MaxforceError, FloatingPointError, ValueError, np.linalg.LinAlgError):
            return None
        eps, c = 1.0 - float(th[0]), float(th[1])
        sd = np.sqrt(np.diag(cov)) if ok else np.full(3, np.nan)
        k = self.TABLE_SDS
        if ok and np.all(np.isfinite(sd[:2])) and sd[0] > 0 and sd[1] > 0:
            e_lo, e_hi = max(0.0, eps - k * sd[0]), eps + k * sd[0]
            r = min(k * sd[1] / c, math.log(50.0))
            c_lo, c_hi = c * math.exp(-r), c * math.exp(r)
        else:
            e_lo, e_hi, c_lo, c_hi = 0.0, 2.0 * max(1.0, eps), c / 10.0, c * 10.0
        table = SumTable(x, w, e_lo, e_hi, c_lo, c_hi)
        return table if table.coef is not None else None

    def default_prior(self, win):
        """``b ~ Uniform(-1, 1)`` (the dip at 0 from none, ``b = 0``, to a zero, ``b = 1``,
        and a bump of the same size), ``c ~ LogNormal(1, 1.5)``, ``d ~ LogNormal(1, 1)`` in
        units of the mean force, where the published fits have ``c, d`` of order 1."""
        return {"b": stats.uniform(-1.0, 2.0), "c": _lognorm(1.0, 1.5), "d": _lognorm(1.0, 1.0)}
