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

from ..marginal import maxent_marginal
from ._scaleform import _ScaleForm, _lognorm
from .base import Nesting, register

__all__ = ["blair", "blair_gen", "BlairFamily"]

_SQRT_PI = math.sqrt(math.pi)
_Y_SERIES = 7.0     # from here on g(y) and the Blair moments come from their asymptotic series
_N_SERIES = 40


# --------------------------------------------------------------------------- Blair et al.
def _g(y):
    """``1/y - sqrt(pi) erfcx(y)`` for ``y > 0`` (= ``2 sqrt(c) int (1 - e^{-c x^2}) e^{-d x}``)."""
    y = np.asarray(y, dtype=float)
    out = np.empty_like(y)
    big = y >= _Y_SERIES
    sm = ~big
    out[sm] = 1.0 / y[sm] - _SQRT_PI * sc.erfcx(y[sm])
    if big.any():
        yb = y[big]
        z = 1.0 / (2.0 * yb * yb)
        term = 1.0 / yb * z            # k = 1: 1/(2 y^3)
        acc = term.copy()
        for k in range(2, _N_SERIES + 1):
            term = -term * (2 * k - 1) * z
            acc += term
        out[big] = acc
    return out


def _blair_logz(b, c, d):
    b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (b, c, d)))
    sq = np.sqrt(c)
    y = d / (2.0 * sq)
    pos = b >= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        zp = (1.0 - b) / d + b * _g(y) / (2.0 * sq)
        zn = 1.0 / d - b * _SQRT_PI * sc.erfcx(y) / (2.0 * sq)
    return np.log(np.where(pos, zp, zn))


def _blair_h(x, b, c):
    """``1 - b exp(-c x^2)``, written as a sum of terms of one sign for ``0 <= b <= 1``."""
    return (1.0 - b) - b * np.expm1(-c * x * x)


class blair_gen(stats.rv_continuous):
    r"""The form of Blair et al. (the paper's Eq. 4), normalized on ``[0, inf)``.

    ``p(x) = (1 - b exp(-c x^2)) exp(-d x) / Z``, ``b <= 1`` (so the density is >= 0 at
    0), ``c > 0``, ``d > 0``; ``Z`` is the module docstring's. ``b = 1`` vanishes
    quadratically at 0; ``b = 1, c -> 0`` tends to the gamma with ``k = 3`` and rate ``d``.
    """

    def _argcheck(self, b, c, d):
        return (b <= 1) & (c > 0) & (d > 0) & np.isfinite(b) & np.isfinite(c) & np.isfinite(d)

    def _shape_info(self):
        I = stats._distn_infrastructure._ShapeInfo
        return [I("b", False, (-np.inf, 1), (False, True)),
                I("c", False, (0, np.inf), (False, False)),
                I("d", False, (0, np.inf), (False, False))]

    def _logpdf(self, x, b, c, d):
        with np.errstate(divide="ignore"):
            return np.log(_blair_h(x, b, c)) - d * x - _blair_logz(b, c, d)

    def _pdf(self, x, b, c, d):
        return np.exp(self._logpdf(x, b, c, d))

    def _logsf(self, x, b, c, d):
        x, b, c, d = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, b, c, d)))
        sq = np.sqrt(c)
        y1 = d / (2.0 * sq) + sq * x
        J1 = _SQRT_PI * sc.erfcx(y1) / (2.0 * sq)
        pos = b >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            inner_p = ((1.0 - b) / d
                       + b * (2.0 * c * x / (d * (d + 2.0 * c * x)) + _g(y1) / (2.0 * sq)
                              - J1 * np.expm1(-c * x * x)))
            inner_n = 1.0 / d - b * np.exp(-c * x * x) * J1
            out = -d * x + np.log(np.where(pos, inner_p, inner_n)) - _blair_logz(b, c, d)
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
        b, c, d = (np.asarray(v, dtype=float) for v in (b, c, d))
        y = d / (2.0 * np.sqrt(c))
        logz = _blair_logz(b, c, d)
        expo = math.factorial(n) / d ** (n + 1)
        # I_n = int x^n e^{-c x^2 - d x} = J <x^n>_maxent(d, c)
        J = _SQRT_PI * sc.erfcx(y) / (2.0 * np.sqrt(c))
        In = J * maxent_marginal.moment(n, d, c)
        # M_n = int x^n (1 - e^{-c x^2}) e^{-d x}: the series where n!/d^(n+1) - I_n cancels
        j = np.arange(1, _N_SERIES + 1)
        cc, dd = np.broadcast_arrays(c, d)
        lt = (j * np.log(cc[..., None]) + sc.gammaln(n + 2 * j + 1) - sc.gammaln(j + 1)
              - (n + 2 * j + 1) * np.log(dd[..., None]))
        series = np.sum(np.where(j % 2 == 1, 1.0, -1.0) * np.exp(lt), axis=-1)
        Mn = np.where(y >= _Y_SERIES, series, expo - In)
        num = np.where(b >= 0, (1.0 - b) * expo + b * Mn, expo - b * In)
        return num * np.exp(-logz)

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
            with np.errstate(invalid="ignore", divide="ignore"):
                acc = np.where(x > 0, -np.expm1(-c * x * x) / (c * x * x), 1.0)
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
    data (O(n) per parameter set)."""

    name = "blair"
    gen = blair
    shape_names = ("b", "c", "d")
    scaled = False
    bounds = ((-math.inf, 1.0), (0.0, math.inf), (0.0, math.inf))
    description = "Blair et al.: (1 - b exp(-c x^2)) exp(-d x) (Eq. 4)"
    contains = {"exponential": Nesting(2, "non-regular", "b = 0 (c not identified)")}

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        b, c, d = theta[..., 0], theta[..., 1], theta[..., 2]
        return np.isfinite(b) & (b <= 1) & (c > 0) & (d > 0) & np.isfinite(c) & np.isfinite(d)

    def _starts(self, win):
        return [np.array([0.5, 1.0, 1.0]), np.array([0.9, 3.0, 1.5]), np.array([-0.3, 1.0, 1.0])]

    def default_prior(self, win):
        """``b ~ Uniform(-1, 1)`` (the dip at 0 from none, ``b = 0``, to a zero, ``b = 1``,
        and a bump of the same size), ``c ~ LogNormal(1, 1.5)``, ``d ~ LogNormal(1, 1)`` in
        units of the mean force, where the published fits have ``c, d`` of order 1."""
        return {"b": stats.uniform(-1.0, 2.0), "c": _lognorm(1.0, 1.5), "d": _lognorm(1.0, 1.0)}
