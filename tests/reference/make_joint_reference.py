"""Regenerate tests/reference/joint_reference.json: mpmath references for the joint.

Independent of maxforce's method: plain Cartesian iterated quadrature (mpmath tanh-sinh
at 40 digits) of Eq. (P2,a) over the wedge, ``int_0^inf dxn int_0^{s xn} dxt``: the inner
integral in closed form (erfc/erfi and the integration-by-parts recursion at 60 digits:
Cartesian, not the polar method under test), the outer by tanh-sinh, split on a grid
around the normal marginal's bulk.

    python tests/reference/make_joint_reference.py      # ~10 min on one core
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import mpmath as mp

mp.mp.dps = 40

# name: (ln, lnn, lt, ltt, lc, slope)
CASES = {
    "basic": (1.0, 0.5, 1.0, 0.5, 0.3, 2.0),
    "indefinite": (1.0, 0.5, 1.0, 0.1, -0.8, 0.5),
    "negative_ltt": (1.0, 0.5, 1.0, -0.3, 0.2, 1.5),
    "closed_wedge": (1.0, 0.5, 1.0, 0.5, 0.3, 1e-3),
    "full_quadrant": (1.0, 0.5, 1.0, 0.5, 0.3, 1e3),
    "apex": (30.0, 1.0, 30.0, 1.0, 0.5, 1.5),
    "near_exponential": (1.0, 1e-8, 1.0, 1e-8, 1e-8, 2.0),
    "gauss_inside": (-40.0, 1.0, -20.0, 1.0, 0.2, 2.0),
    "gauss_outside": (-10.0, 1.0, -80.0, 1.0, 0.0, 1.0),
    "paper_low_pressure": (0.1, 0.28, 0.97, 0.01, 0.2, 1.2),
}


def seg(a, b, h, kmax):
    """[int_0^h t^k exp(-a t - b t^2) dt for k = 0..kmax] in closed form (mpmath).

    I_0 from erfc (b > 0) or erfi (b < 0); then the exact integration-by-parts
    recursion a I_k + 2 b I_{k+1} = k I_{k-1} - h^k e^{-a h - b h^2}, run at 60 digits.
    """
    with mp.workdps(60):
        E = mp.exp(-a * h - b * h * h)
        if b > 0:
            r = mp.sqrt(b)
            z1 = a / (2 * r)
            z2 = z1 + r * h
            if z1 >= 0:
                i0 = mp.sqrt(mp.pi) / (2 * r) * mp.exp(z1 * z1) * (mp.erfc(z1) - mp.erfc(z2))
            elif z2 <= 0:
                i0 = mp.sqrt(mp.pi) / (2 * r) * mp.exp(z1 * z1) * (mp.erfc(-z2) - mp.erfc(-z1))
            else:
                i0 = mp.sqrt(mp.pi) / (2 * r) * mp.exp(z1 * z1) * (mp.erf(z2) - mp.erf(z1))
        elif b < 0:
            r = mp.sqrt(-b)
            z1 = -a / (2 * r)
            z2 = z1 + r * h
            i0 = mp.sqrt(mp.pi) / (2 * r) * mp.exp(-z1 * z1) * (mp.erfi(z2) - mp.erfi(z1))
        else:
            i0 = -mp.expm1(-a * h) / a if a != 0 else h
        out = [i0]
        if kmax >= 1:
            out.append((1 - E - a * i0) / (2 * b) if b != 0 else None)
        for k in range(1, kmax):
            out.append((k * out[k - 1] - h ** k * E - a * out[k]) / (2 * b))
        return [+v for v in out]


def make(p):
    ln, lnn, lt, ltt, lc, s = (mp.mpf(v) for v in p)

    def q(x, y):
        return ln * x + lnn * x * x + lt * y + ltt * y * y + lc * x * y

    def inner(x, k=0, top=None):
        """e^{-ln x - lnn x^2} int_0^{min(s x, top)} y^k e^{-(lt + lc x) y - ltt y^2} dy."""
        hi = s * x if top is None else min(s * x, top)
        if hi <= 0:
            return mp.mpf(0)
        return mp.exp(-ln * x - lnn * x * x) * seg(lt + lc * x, ltt, hi, k)[k]

    # locate the bulk of the outer integrand on a log grid (only used as breakpoints)
    grid = [mp.mpf(10) ** (k / mp.mpf(8)) for k in range(-48, 41)]
    vals = [mp.log(inner(x)) if inner(x) > 0 else -mp.inf for x in grid]
    vmax = max(vals)
    keep = [x for x, v in zip(grid, vals) if v > vmax - 200]
    xmin, xmax = keep[0], keep[-1]
    pts = [mp.mpf(0)] + [x for x in grid if xmin / 10 <= x <= xmax * 2][::2] + [mp.inf]

    def outer(f, lo=0, hi=mp.inf, kink=None):
        extra = [] if kink is None else [kink]
        br = sorted(set([lo] + [x for x in pts + extra if lo < x < hi] + [hi]))
        return mp.quad(f, br)

    Z = outer(lambda x: inner(x))
    mom = {}
    for name, i, k in [("xn", 1, 0), ("xt", 0, 1), ("xn2", 2, 0), ("xt2", 0, 2), ("xnxt", 1, 1)]:
        mom[name] = outer(lambda x: x ** i * inner(x, k)) / Z
    out = {"params": list(p), "logZ": float(mp.log(Z)), "moments": {k: float(v) for k, v in mom.items()}}
    sdn = mp.sqrt(mom["xn2"] - mom["xn"] ** 2)
    sdt = mp.sqrt(mom["xt2"] - mom["xt"] ** 2)
    gm = mom["xt"] - s * mom["xn"]
    xs = [mom["xn"] - sdn, mom["xn"], mom["xn"] + 2 * sdn]
    xs = [x if x > 0 else mom["xn"] / 4 for x in xs]
    ts = [mom["xt"] - sdt, mom["xt"], mom["xt"] + 2 * sdt]
    ts = [t if t > 0 else mom["xt"] / 4 for t in ts]
    ys = [gm - 2 * sdt, gm, gm / 4]
    ys = [y if y < 0 else gm / 4 for y in ys]
    mn = {"x": [], "pdf": [], "cdf": []}
    for x in xs:
        mn["x"].append(float(x))
        mn["pdf"].append(float(inner(x) / Z))
        mn["cdf"].append(float(outer(lambda u: inner(u), 0, x) / Z))
    mt = {"x": [], "pdf": [], "cdf": []}
    for t in ts:
        mt["x"].append(float(t))
        mt["pdf"].append(float(outer(lambda u: mp.exp(-q(u, t)), t / s) / Z))
        mt["cdf"].append(float(outer(lambda u: inner(u, top=t), kink=t / s) / Z))
    gp = {"x": [], "pdf": [], "cdf": []}
    for y in ys:
        gp["x"].append(float(y))
        gp["pdf"].append(float(outer(lambda u: mp.exp(-q(u, s * u + y)), -y / s) / Z))
        gp["cdf"].append(float(outer(lambda u: inner(u, top=s * u + y), -y / s) / Z))
    gp["pdf0"] = float(outer(lambda u: mp.exp(-q(u, s * u))) / Z)
    jc = {"xn": [], "xt": [], "cdf": []}
    for a, b in [(xs[1], ts[1]), (xs[2], ts[0])]:
        jc["xn"].append(float(a))
        jc["xt"].append(float(b))
        jc["cdf"].append(float(outer(lambda u: inner(u, top=b), 0, a, kink=b / s) / Z))
    out.update(marginal_n=mn, marginal_t=mt, gap=gp, joint_cdf=jc)
    return out


def main():
    path = Path(__file__).with_name("joint_reference.json")
    only = sys.argv[1:]
    res = json.loads(path.read_text()) if path.exists() else {}
    for name, p in CASES.items():
        if only and name not in only:
            continue
        print(name, flush=True)
        res[name] = make(p)
        path.write_text(json.dumps(res, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
