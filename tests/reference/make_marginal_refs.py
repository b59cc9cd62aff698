"""Generate the mpmath references for tests/test_marginal_accuracy.py.

Run from the repository root:  python tests/reference/make_marginal_refs.py
It writes tests/reference/marginal_mpmath.json (committed). Every value is
computed from closed forms or exact recurrences at 300-400 significant digits,
independently of maxforce's own formulas:

* Z = sqrt(pi/(4b)) exp(y^2) erfc(y), y = a/(2 sqrt b)   (Eq. Z, not the misprinted Eq. ZZ)
* sf(x) = erfc(y + sqrt(b) x) / erfc(y); cdf = 1 - sf (at 400 digits, so tiny x is resolved)
* moments from integration by parts, a m_k + 2b m_{k+1} = k m_{k-1}, m_0 = 1
* ppf/isf by mpmath.findroot on the cdf/sf
* multipliers from Eq. M solved for y, then Eq. Eq1.
"""
from __future__ import annotations

import json
from pathlib import Path

import mpmath as mp

mp.mp.dps = 400

PARAMS = [
    # the paper's fitted values (Figs. comexp1/2, comsim1/2, low)
    (-0.65, 0.58), (-1.32, 0.87), (0.64, 0.11), (-2.81, 1.54), (-0.99, 0.69),
    (-0.44, 0.48), (0.65, 0.10), (0.96, 0.01), (0.1, 0.28), (0.97, 0.01),
    # hard regimes
    (1.0, 1e-8), (1.0, 1e-12), (0.97, 1e-12), (300.0, 0.5), (-1e3, 1e2),
    (1.0, 0.0), (2.5, 0.0), (2.83, 1.0), (2.82, 1.0), (0.0, 1.0), (-30.0, 1.0),
    (5.0, 1e-3), (1e-3, 1.0), (40.0, 1.0), (-8.0, 0.5),
]
XS = [1e-300, 1e-100, 1e-10, 1e-3, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0, 100.0, 1e3, 1e6]
QS = [1e-300, 1e-100, 1e-12, 1e-3, 0.1, 0.5, 0.9, 1 - 1e-10]
SIGMA2 = [1e-8, 1e-4, 0.01, 0.1, 0.25, 0.36, 0.5, 0.7, 0.9, 0.99, 0.999999, 1 - 1e-9]


def z(a, b):
    if b == 0:
        return 1 / a
    y = a / (2 * mp.sqrt(b))
    return mp.sqrt(mp.pi / (4 * b)) * mp.exp(y * y) * mp.erfc(y)


def sf(x, a, b):
    if b == 0:
        return mp.exp(-a * x)
    y = a / (2 * mp.sqrt(b))
    return mp.erfc(y + mp.sqrt(b) * x) / mp.erfc(y)


def cdf(x, a, b):
    if b == 0:
        return -mp.expm1(-a * x)
    y = a / (2 * mp.sqrt(b))
    if y < 0:  # erfc(t) = 2 - erfc(-t): the difference of two tiny numbers, exact here
        return (mp.erfc(-y - mp.sqrt(b) * x) - mp.erfc(-y)) / mp.erfc(y)
    return (mp.erfc(y) - mp.erfc(y + mp.sqrt(b) * x)) / mp.erfc(y)


def raw_moments(a, b, kmax=4):
    if b == 0:
        return [mp.factorial(k) / a**k for k in range(kmax + 1)]
    m = [mp.mpf(1), (1 / z(a, b) - a) / (2 * b)]  # a + 2b m1 = p(0)
    for k in range(1, kmax):
        m.append((k * m[k - 1] - a * m[k]) / (2 * b))
    return m


def case(a_f, b_f):
    a, b = mp.mpf(a_f), mp.mpf(b_f)
    lz = mp.log(z(a, b))
    # far inside (y << 0) the higher cumulants are ~exp(-y^2): resolve them
    y2 = a * a / (4 * b) if b > 0 and a < 0 else 0
    with mp.workdps(400 + int(y2 / 2.3) + 50):
        a_, b_ = mp.mpf(a_f), mp.mpf(b_f)
        m = raw_moments(a_, b_)
        mean = m[1]
        mu = [sum(mp.binomial(k, j) * m[j] * (-mean) ** (k - j) for j in range(k + 1))
              for k in range(5)]
        kurt = (mu[4] - 3 * mu[2] ** 2) / mu[2] ** 2
        skew = mu[3] / mu[2] ** mp.mpf(1.5)
    out = {
        "la": a_f, "lb": b_f, "log_z": mp.nstr(lz, 30),
        "mean": mp.nstr(mean, 30), "var": mp.nstr(mu[2], 30),
        "skew": mp.nstr(skew, 30), "kurt": mp.nstr(kurt, 30),
        "m3": mp.nstr(m[3], 30), "m4": mp.nstr(m[4], 30),
        "entropy": mp.nstr(lz + a * m[1] + b * m[2], 30),
        "x": [], "logpdf": [], "logsf": [], "logcdf": [], "q": [], "ppf": [], "isf": [],
    }
    for xf in XS:
        x = mp.mpf(xf)
        s = sf(x, a, b)
        out["x"].append(xf)
        out["logpdf"].append(mp.nstr(-a * x - b * x * x - lz, 30))
        out["logsf"].append(mp.nstr(mp.log(s), 30) if s > 0 else "-inf")
        out["logcdf"].append(mp.nstr(mp.log(cdf(x, a, b)), 30))
    for qf in QS:
        q = mp.mpf(qf)
        out["q"].append(qf)
        for name in ("ppf", "isf"):
            tgt = mp.log(q)
            f = (lambda x: mp.log(sf(x, a, b)) - tgt) if name == "isf" else \
                (lambda x: mp.log(cdf(x, a, b)) - tgt)
            lo, hi = mp.mpf(0), mp.mpf(1)
            while f(hi) * (1 if name == "isf" else -1) > 0:
                hi *= 2
            lo = mp.mpf(0) if name == "isf" else mp.mpf(10) ** -320
            root = _bisect(f, lo, hi, name)
            out[name].append(mp.nstr(root, 30))
    return out


def _bisect(f, lo, hi, name):
    # f is monotone; geometric bisection first when the root may be tiny, then Illinois
    sign_lo = f(lo) if lo > 0 else (mp.inf if name == "isf" else -mp.inf)
    for _ in range(2000):
        mid = mp.sqrt(lo * hi) if lo > 0 and hi / lo > 4 else (lo + hi) / 2
        fm = f(mid)
        if (fm > 0) == (sign_lo > 0):
            lo = mid
        else:
            hi = mid
        if hi - lo <= mp.mpf(10) ** -34 * hi:
            break
    return (lo + hi) / 2


def multipliers(s2f):
    mp.mp.dps = 80
    s2 = mp.mpf(s2f)

    def lhs(y):
        g = mp.exp(-y * y) / (mp.sqrt(mp.pi) * mp.erfc(y))
        return (y * y + mp.mpf(1) / 2 - g * y) / (g - y) ** 2 - (1 + s2)

    lo, hi = mp.mpf(-1e6), mp.mpf(1e6)
    for _ in range(3000):
        mid = (lo + hi) / 2
        if lhs(mid) > 0:  # lhs increases with y (1 at -inf, 2 at +inf)
            hi = mid
        else:
            lo = mid
        if hi - lo < mp.mpf(10) ** -60 * max(1, abs(mid)):
            break
    y = (lo + hi) / 2
    lb = (-y + mp.exp(-y * y) / (mp.sqrt(mp.pi) * mp.erfc(y))) ** 2
    la = 2 * y * mp.sqrt(lb)
    mp.mp.dps = 400
    return {"sigma2": s2f, "la": mp.nstr(la, 30), "lb": mp.nstr(lb, 30)}


if __name__ == "__main__":
    data = {"cases": [case(a, b) for a, b in PARAMS], "multipliers": [multipliers(s) for s in SIGMA2]}
    path = Path(__file__).with_name("marginal_mpmath.json")
    path.write_text(json.dumps(data, indent=1))
    print(f"wrote {path}")
