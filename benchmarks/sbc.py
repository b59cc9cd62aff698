"""Simulation-based calibration of maxforce.bayes.sample: the full run behind docs/bayes.md.

For the maxent marginal (threshold 0.3, n = 300), the q-model (threshold 0.3, n = 300) and the
Coulomb-masked joint (mu = 1, n = 200): 200 data sets drawn from ``bayes.SBC_PRIORS``, each
posterior sampled to 50 autocorrelation times (``steps="auto"``), ranks of the truth among
99 draws. Prints the table of docs/bayes.md and writes docs/figures/sbc_<family>.png (the
ECDF difference of the fractional ranks with 99% simultaneous bands). Usage::

    python benchmarks/sbc.py [simulations] [family ...]

A run of other than the full 200 simulations writes its results and figures under names
ending in ``_<simulations>`` (``sbc_results_maxent_40.json``), beside the full run's.
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from maxforce import bayes  # noqa: E402
from maxforce import families as F  # noqa: E402

HERE = Path(__file__).resolve().parent
FIG = HERE.parent / "docs" / "figures"
# (n, threshold, steps); the joint without a threshold (its truncated likelihood is adaptive
# quadrature, ~3x slower); steps=1000 (~16 tau) for the joint halves its time
SETUPS = {"maxent": (300, 0.3, "auto"), "q-model": (300, 0.3, "auto"), "joint": (200, None, "auto")}


def run(name, sims):
    n, t, steps = SETUPS[name]
    model = F.JointFamily(mu=1.0) if name == "joint" else name
    return bayes.calibrate(model, bayes.SBC_PRIORS[name], simulations=sims, n=n, threshold=t,
                           draws=99, steps=steps, seed=5)


def main():
    sims = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    names = sys.argv[2:] or list(SETUPS)
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}"
    print(f"machine: {machine}; load average at start {os.getloadavg()[0]:.1f}")
    print("\n| family | n | threshold | simulations | parameter | chi2 p (10 bins) | ECDF in 99% band "
          "| 90% interval coverage | steps | median tau (steps) | wall time (s) |\n|---|---|---|---|---|---|---|---|---|---|---|")
    out = {}
    tag = "" if sims == 200 else f"_{sims}"
    for name in names:
        t0 = time.perf_counter()
        r = run(name, sims)
        wall = time.perf_counter() - t0
        n, t, steps = SETUPS[name]
        for i, p in enumerate(r.names):
            print(f"| {name} | {n} | {t} | {sims} | {p} | {r.chi2_p[i]:.3f} | "
                  f"{'yes' if r.band_ok[i] else 'NO'} | {r.coverage[i]:.3f} | {steps} | "
                  f"{float(__import__('numpy').median(r.tau_max)):.0f} | {wall:.0f} |")
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            axes = bayes.plot_sbc(r)
        axes[0].figure.suptitle(f"SBC, {name}: {sims} simulations, n = {n}, 99 draws ({machine})",
                                fontsize=8)
        axes[0].figure.tight_layout()
        axes[0].figure.savefig(FIG / f"sbc_{name.replace('-', '')}{tag}.png", dpi=110)
        plt.close("all")
        out[name] = dict(names=list(r.names), chi2_p=r.chi2_p.tolist(), band_ok=r.band_ok.tolist(),
                         coverage=r.coverage.tolist(), wall_time=wall, simulations=sims,
                         flagged=r.flagged(), machine=machine, ranks=r.ranks.tolist(),
                         tau_max=r.tau_max.tolist())
        sys.stdout.flush()
        (HERE / f"sbc_results_{name.replace('-', '')}{tag}.json").write_text(json.dumps(out[name], indent=1))


if __name__ == "__main__":
    main()
