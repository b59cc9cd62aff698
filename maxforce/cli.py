"""The ``maxforce`` command.

``maxforce demo``     sample, fit, print and plot (the README's first command)
``maxforce sources``  list the registered force sources
"""
from __future__ import annotations

import argparse
import sys

__all__ = ["main", "demo"]

# The paper's fitted multipliers for its simulations at the higher pressure
# (Figs. comsim1 and comsim2, upper panels).
PAPER_NORMAL = (-0.99, 0.69)
PAPER_TANGENTIAL = (0.65, 0.10)


def demo(n: int = 5000, seed: int = 2024, out: str = "maxforce-demo.png", quiet: bool = False):
    """Sample normal and tangential forces from the maxent marginals at the paper's
    fitted multipliers, fit them by maximum likelihood, print the fits with their
    uncertainties and write a PNG of histograms and fitted densities.

    Returns the two :class:`~maxforce.MarginalFit` results.
    """
    import numpy as np

    from .fitting import fit_marginal
    from .marginal import maxent_marginal

    rng = np.random.default_rng(seed)
    fits = {}
    samples = {}
    for name, (la, lb), mean_force in (("normal", PAPER_NORMAL, 1.0),
                                       ("tangential", PAPER_TANGENTIAL, 0.3)):
        true = maxent_marginal(la, lb)
        # forces in units where the model's mean is `mean_force`
        scale = mean_force / float(true.mean())
        f = maxent_marginal(la, lb, scale=scale).rvs(n, random_state=rng)
        samples[name] = f
        fit = fit_marginal(f)
        fits[name] = fit
        if not quiet:
            print(f"{name} forces: {n} samples from la = {la}, lb = {lb} (paper, Figs. comsim1/2)")
            print(fit)
            la1, lb1 = _unit_mean_multipliers(la, lb)
            z = max(abs(fit.la - la1) / fit.stderr[0], abs(fit.lb - lb1) / fit.stderr[1])
            print(f"  (unit-mean truth: la = {la1:.4f}, lb = {lb1:.4f}; within {z:.2f} "
                  "standard errors)\n")
    if out:
        _plot(samples, fits, out)
        if not quiet:
            print(f"wrote {out}")
    return fits


def _unit_mean_multipliers(la, lb):
    """The multipliers of the same shape normalized to unit mean."""
    from .marginal import maxent_marginal

    d = maxent_marginal(la, lb)
    s = float(d.mean())
    return la * s, lb * s * s


def _plot(samples, fits, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, name in zip(axes, ("normal", "tangential")):
        f = samples[name]
        fit = fits[name]
        x = f / fit.scale
        ax.hist(x, bins=60, density=True, color="0.8", label=f"{f.size} samples")
        grid = np.linspace(0, x.max(), 400)
        from .marginal import maxent_marginal

        ax.plot(grid, maxent_marginal(fit.la, fit.lb).pdf(grid), "C3",
                label=f"fit: la={fit.la:.3f}±{fit.stderr[0]:.3f}\n     lb={fit.lb:.3f}±{fit.stderr[1]:.3f}")
        ax.set_xlabel(f"$x_{name[0]} = F_{name[0]}/\\langle F_{name[0]}\\rangle$")
        ax.set_ylabel("pdf")
        ax.set_title(f"{name} forces")
        ax.legend(fontsize=8)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _sources(_args):
    from . import registry

    print(registry.format_available(), end="")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="maxforce", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("demo", help="sample, fit and plot forces at the paper's multipliers")
    p.add_argument("-n", type=int, default=5000, help="samples per force component (default 5000)")
    p.add_argument("--seed", type=int, default=2024)
    p.add_argument("--out", default="maxforce-demo.png", help="PNG to write ('' for none)")
    p.set_defaults(func=lambda a: (demo(a.n, a.seed, a.out), 0)[1])
    s = sub.add_parser("sources", help="list the registered force sources")
    s.set_defaults(func=_sources)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
