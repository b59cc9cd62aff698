"""mpmath references of the maxent marginal in its far regimes (issue 22, part 3).

Independent of maxforce's formulas: everything from the paper's closed forms

* ``Z = sqrt(pi/(4b)) exp(y^2) erfc(y)``, ``y = a/(2 sqrt b)`` (``1/a`` at ``b = 0``),
* ``log p(x) = -a x - b x^2 - log Z``,
* ``sf(x) = erfc(y + sqrt(b) x) / erfc(y)``, ``cdf = 1 - sf`` (as the difference of the two
  erfc's, so that nothing is lost to ``1 - sf``),
* ``<x> = (1/Z - a)/(2b)``, ``<x^2> = (1 - a <x>)/(2b)`` (integration by parts),

evaluated at as many digits as the cancellation in each needs (up to ~2000 for ``la =
+-1e300``: ``a x`` and ``b x^2`` are 1e600 where ``log p`` is O(1)). ``log erfc`` is mpmath's
``erfc`` at a working precision set by its argument's condition number, and for arguments
beyond 1e6 (where mpmath's ``erfc`` overflows its own error estimate) the asymptotic series
``erfc(t) = e^{-t^2}/(t sqrt pi) sum_n (-1)^n (2n-1)!!/(2 t^2)^n``, whose terms fall by
``1/(2 t^2) < 1e-12`` each, truncated after 8 terms (error below 1e-90 relative).
Values are returned as mpf; the caller rounds them.
"""
from __future__ import annotations

import math

import mpmath as mp


def _digits(*vals):
    """Working digits to resolve O(1) differences of terms as large as ``vals``."""
    m = 0.0
    for v in vals:
        v = abs(mp.mpf(v))
        if v > 1:
            m = max(m, float(mp.log10(v)))
    return int(50 + 2 * m)


def log_erfc(t):
    """``log erfc(t)`` for an mpf ``t`` (any real, any size)."""
    t = mp.mpf(t)
    if t > 1e6:
        with mp.workdps(mp.mp.dps + 20):
            s, term, u = mp.mpf(1), mp.mpf(1), 1 / (2 * t * t)
            for n in range(1, 9):
                term *= -(2 * n - 1) * u
                s += term
            return -t * t - mp.log(t * mp.sqrt(mp.pi)) + mp.log(s)
    if t < 0:       # erfc(t) = 2 - erfc(-t): log 2 + log1p(-erfc(-t)/2), no absolute loss
        with mp.workdps(mp.mp.dps + 20):
            return mp.log(2) + mp.log1p(-mp.exp(log_erfc(-t)) / 2)
    with mp.workdps(max(mp.mp.dps, 40 + 4 * max(0, int(mp.log10(abs(t) + 1))))):
        return mp.log(mp.erfc(t))


class Ref:
    """The marginal at float parameters ``(la, lb)``, exactly (mpf results)."""

    def __init__(self, la, lb):
        self.a, self.b = mp.mpf(la), mp.mpf(lb)
        a, b = self.a, self.b
        if b == 0:
            self.dps = 60
            self.logz = -mp.log(a)
            self.mean = 1 / a
            self.var = 1 / (a * a)
            self.sd = 1 / a
            return
        self.y = a / (2 * mp.sqrt(b))
        # log Z cancels to 1 part in y^2, and on the near-exponential side (y >> 1) <x>
        # and <x^2> each lose as much again (1/Z - a ~ a/y^2): three times the digits
        self.dps = _digits(self.y, self.y ** 3)
        with mp.workdps(self.dps):
            y = a / (2 * mp.sqrt(b))
            self.y = y
            self.logz = mp.log(mp.sqrt(mp.pi / (4 * b))) + log_erfc(y) + y * y
            inv_z = mp.exp(-self.logz)
            m1 = (inv_z - a) / (2 * b)
            m2 = (1 - a * m1) / (2 * b)
            self.mean = m1
            self.var = m2 - m1 * m1
        # sd without cancellation (a check of the above at the same time: var > 0)
        self.sd = mp.sqrt(self.var) if self.var > 0 else mp.mpf(0)

    def _dps_x(self, x):
        return max(self.dps, _digits(self.a * x, self.b * x * x, self.logz))

    def logpdf(self, x):
        x = mp.mpf(x)
        with mp.workdps(self._dps_x(x)):
            return -self.a * x - self.b * x * x - self.logz

    def logsf(self, x):
        x = mp.mpf(x)
        if self.b == 0:
            return -self.a * x
        with mp.workdps(self._dps_x(x)):
            return log_erfc(self.y + mp.sqrt(self.b) * x) - log_erfc(self.y)

    def logcdf(self, x):
        x = mp.mpf(x)
        if self.b == 0:
            with mp.workdps(60):
                return mp.log(-mp.expm1(-self.a * x))
        # the relative gap between the two erfc's is ~ sqrt(b) x (|y| + 1): resolve it
        gap = mp.sqrt(self.b) * x * (abs(self.y) + 1)
        extra = max(0, -int(mp.log10(gap))) if 0 < gap < 1 else 0
        with mp.workdps(self._dps_x(x) + 40 + extra):
            t = self.y + mp.sqrt(self.b) * x
            if self.y < 0:   # erfc(-y - sqrt(b) x) - erfc(-y): two small numbers, exactly
                lo, hi = log_erfc(-t), log_erfc(-self.y)
            else:
                lo, hi = log_erfc(self.y), log_erfc(t)
            # log(e^lo - e^hi), lo > hi; digits enough for 1 - e^(hi - lo)
            return lo + mp.log(-mp.expm1(hi - lo)) - log_erfc(self.y)


def as_float(v):
    """``float`` of an mpf, with overflow to +-inf (``float`` raises on large mpf)."""
    v = mp.mpf(v)
    if mp.isinf(v) or mp.isnan(v):
        return float(v)
    if abs(v) > mp.mpf(1.7976931348623157e308):
        return math.copysign(math.inf, float(mp.sign(v)))
    return float(v)
