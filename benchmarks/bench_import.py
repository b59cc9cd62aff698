"""Import cost in fresh processes (issue 21 part 4; docs/getting-started.md).

Each line is a fresh ``python -c`` (the same interpreter), ``rounds`` times interleaved
(the machine is shared), its wall time including the interpreter's own start-up, and the
median of each against ``import scipy.stats`` in the same rounds:

* ``python -c pass``: the interpreter alone;
* ``import scipy.stats``: the reference;
* ``import maxforce``: lazy (PEP 562): the package and its errors only;
* ``maxforce --help``: ``maxforce.cli.main(["--help"])``, the parser alone;
* ``import maxforce; maxforce.fit_marginal``: the first fit's imports (the families, the
  marginal, scipy.stats, numba's cached kernels);
* ``from maxforce import bayes``: the sampler's (adds emcee, arviz).

Usage: ``python benchmarks/bench_import.py [rounds]``.
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
import time

import numpy as np

CASES = {
    "python -c pass": "pass",
    "import scipy.stats": "import scipy.stats",
    "import maxforce": "import maxforce",
    "maxforce --help": ("import contextlib, io\nfrom maxforce.cli import main\n"
                        "with contextlib.redirect_stdout(io.StringIO()):\n"
                        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass"),
    "maxforce.fit_marginal": "import maxforce; maxforce.fit_marginal",
    "from maxforce import bayes": "from maxforce import bayes",
}


def wall(code):
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - t0


if __name__ == "__main__":
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 7
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.1f}")
    for code in CASES.values():   # warm the file cache and numba's disk cache
        wall(code)
    t = {k: [] for k in CASES}
    for _ in range(rounds):
        for k, code in CASES.items():
            t[k].append(wall(code))
    ref = np.array(t["import scipy.stats"])
    print(f"\n| fresh process | median (s) | min (s) | / import scipy.stats (median of rounds) |")
    print("|---|---|---|---|")
    for k, v in t.items():
        v = np.array(v)
        print(f"| `{k}` | {np.median(v):.3f} | {v.min():.3f} | {np.median(v / ref):.2f} |")
    print(f"\n{rounds} interleaved rounds; load average at the end {os.getloadavg()[0]:.1f}")
