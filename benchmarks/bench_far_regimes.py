"""Speed of the maxent marginal against a previous version of it, in one process.

    python benchmarks/bench_far_regimes.py OLD_DIR

``OLD_DIR`` holds a package ``maxforce_old`` with the previous ``marginal.py`` and the
private modules it imports (``_marginal_rvs _multipliers _radial _special _checks errors``),
e.g. from ``git show 7b928f6:maxforce/<name>.py`` (the commit before issue 22's far-regime
work), and an empty ``__init__.py``. Each row is the median over interleaved rounds of
(new time / old time) for the same call on the same data: the far-regime forms should cost
nothing where they are not needed.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from maxforce import maxent_marginal as new


def _ratio(f_new, f_old, rounds=15):
    f_new(), f_old()                              # warm (numba, caches)
    r = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        f_new()
        t1 = time.perf_counter()
        f_old()
        t2 = time.perf_counter()
        r.append((t1 - t0) / (t2 - t1))
    return float(np.median(r)), float(min(r)), float(max(r))


def main(argv):
    sys.path.insert(0, argv[1])
    from maxforce_old.marginal import maxent_marginal as old
    rng = np.random.default_rng(0)
    x = rng.random(10**6) * 3
    q = rng.random(10**5)
    rows = []
    for la, lb in ((-0.65, 0.58), (0.64, 0.11), (1.0, 1e-8)):
        dn, do = new(la, lb), old(la, lb)
        rows.append((f"frozen logpdf, 1e6 points, la={la}, lb={lb}",
                     _ratio(lambda: dn.logpdf(x), lambda: do.logpdf(x))))
        rows.append((f"logsf, 1e6 points, la={la}, lb={lb}",
                     _ratio(lambda: dn.logsf(x), lambda: do.logsf(x), rounds=7)))
        rows.append((f"ppf, 1e5 quantiles, la={la}, lb={lb}",
                     _ratio(lambda: dn.ppf(q), lambda: do.ppf(q), rounds=7)))
        rows.append((f"mean + var, scalar, la={la}, lb={lb}",
                     _ratio(lambda: new.stats(la, lb), lambda: old.stats(la, lb), rounds=51)))
        rows.append((f"rvs(1e6), la={la}, lb={lb}",
                     _ratio(lambda: dn.rvs(10**6, random_state=1),
                            lambda: do.rvs(10**6, random_state=1), rounds=7)))
    print("| call | new / old, median (range) |\n|---|---|")
    for name, (med, lo, hi) in rows:
        print(f"| {name} | {med:.2f} ({lo:.2f}-{hi:.2f}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
