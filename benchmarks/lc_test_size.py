"""The size of maxforce.paper's likelihood-ratio test of lc = 0 (criteria.lc_lr_test) on data
simulated with lc = 0: an interior member of the joint and one on the face lnn = 0 (where the
simulated packings' fits lie), each as ``--datasets`` samples of ``--n`` contacts tested with
``--replicates`` bootstrap draws. Prints the rejection rate at the test's level
1/(B + 1) beside the Wilks chi-square(1) rate (not valid on the face), with binomial s.e.

    python benchmarks/lc_test_size.py                      # 100 data sets, 19 replicates, n = 2000
    python benchmarks/lc_test_size.py --datasets 40 --replicates 9
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import numpy as np

import maxforce as mf
from maxforce.paper import criteria

MEMBERS = {"interior": (0.2, 0.4, 0.3, 0.05, 0.0, 3.0), "face lnn = 0": (0.5, 0.0, 0.8, 0.05, 0.0, 3.0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--datasets", type=int, default=100)
    ap.add_argument("--replicates", type=int, default=19)
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=12)
    a = ap.parse_args(argv)
    level = 1.0 / (a.replicates + 1)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; {a.datasets} data sets of n = {a.n}, B = {a.replicates} "
          f"(Monte Carlo level {level:.3g}); {time.strftime('%Y-%m-%d')}")
    for name, member in MEMBERS.items():
        J = mf.coulomb_joint(*member)
        rng = np.random.default_rng(a.seed)
        t0 = time.perf_counter()
        p, pw = [], []
        for k in range(a.datasets):
            x = J.rvs(a.n, random_state=rng)
            r = criteria.lc_lr_test(x[:, 0], x[:, 1], J.slope, replicates=a.replicates, seed=(a.seed, k))
            p.append(r.p)
            pw.append(r.p_wilks)
        p, pw = np.array(p), np.array(pw)
        rate, rw = float(np.mean(p <= level + 1e-12)), float(np.mean(pw <= level))
        se = math.sqrt(level * (1 - level) / a.datasets)
        print(f"{name:>13}: bootstrap rejects {rate:.3f}, Wilks chi2(1) rejects {rw:.3f} "
              f"(nominal {level:.3f} ± {se:.3f} binomial s.e.); {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
