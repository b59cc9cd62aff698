"""Generate the far-regime mpmath references for tests/test_far_regimes.py (issue 22, part 3).

Run from the repository root:  python tests/reference/make_far_refs.py
It writes tests/reference/marginal_far_mpmath.json (committed): for every ``(la, lb)`` of the
grid below (``la`` from -1e300 to 1e300 through subnormals, ``lb`` from 0 and subnormal to
1e308), the mean, the variance and, at points ``x`` placed on the distribution (the mean, the
mean +- a few standard deviations, 1, 1e-200 and the mean's 1e-6 fraction), ``log pdf``,
``log sf`` and ``log cdf``, all from :mod:`far_marginal` (closed forms at up to ~2000 digits;
independent of maxforce). Each value is stored as a 25-digit string ("inf"/"-inf" where the
exact value is beyond the double range).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import mpmath as mp

sys.path.insert(0, str(Path(__file__).parent))
from far_marginal import Ref, as_float  # noqa: E402

LA = [-1e300, -3e150, -1e12, -1e10, -1e4, -2.5, -5e-324, 5e-324, 1e-310, 0.7, 1e4, 3e150, 1e300]
LB = [0.0, 5e-324, 1e-300, 1e-12, 1.0, 1e12, 1e300, 1.7e308]
T = (-3.0, -1.0, 0.0, 0.5, 2.0, 6.0)


def s(v):
    f = as_float(v)
    return repr(f) if f in (float("inf"), float("-inf")) else mp.nstr(v, 25)


def case(la, lb):
    R = Ref(la, lb)
    xs = []
    with mp.workdps(R.dps):
        for t in T:
            v = R.mean + t * R.sd
            if v > 0:
                xs.append(as_float(v))
        xs.append(as_float(R.mean * mp.mpf("1e-6")))
    xs += [1.0, 1e-200]
    xs = sorted({x for x in xs if 0 < x < float("inf")})
    return {"la": la, "lb": lb, "mean": s(R.mean), "var": s(R.var), "sd": s(R.sd), "x": xs,
            "logpdf": [s(R.logpdf(x)) for x in xs], "logsf": [s(R.logsf(x)) for x in xs],
            "logcdf": [s(R.logcdf(x)) for x in xs]}


if __name__ == "__main__":
    cases = [case(a, b) for a in LA for b in LB if b > 0 or a > 0]
    path = Path(__file__).with_name("marginal_far_mpmath.json")
    path.write_text(json.dumps({"cases": cases}, indent=0))
    print(f"wrote {path} ({len(cases)} cases)")
