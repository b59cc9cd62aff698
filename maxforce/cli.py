"""The ``maxforce`` command.

``maxforce demo``              the built-in default scene: simulate a frictional packing
                               (compress, then decompress), fit the maxent marginals and the
                               joint, count slips, print and plot (the README's first command)
``maxforce demo --synthetic``  sample forces at the paper's multipliers and fit them
``maxforce sources``           list the registered force sources
"""
from __future__ import annotations

import argparse
import sys

__all__ = ["main", "demo", "scene_demo"]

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


def scene_demo(scene=None, out: str = "maxforce-demo.png", quiet: bool = False, progress=False):
    """Run a scene (default: :func:`maxforce.scenes.default`) through the registered
    driver, fit the maxent marginals of normal and tangential forces and the
    Coulomb-masked joint at every measured pressure, and count the slips of the
    decompression (the paper's protocol, Fig. "result").

    Returns ``(run, table)``: the :class:`~maxforce.ensemble.Run` and a list of dicts,
    one per snapshot, with the fits (or the reason a fit was impossible).
    """

    from . import scenes
    from .ensemble import simulate
    from .errors import MaxforceError
    from .fitting import fit_marginal
    from .jointfit import fit_joint

    scene = scenes.default() if scene is None else scene
    run = simulate(scene, progress=progress)
    table = []
    for c in run.snapshots:
        c = c.drop_walls()
        row = {"pressure": float(c.pressure), "n": int(c.fn.size), "contacts": c}
        for key, f in (("normal", c.fn), ("tangential", c.ft)):
            try:
                row[key] = fit_marginal(f)
            except MaxforceError as e:
                row[key] = e
        try:
            # the wedge needs fn > 0: touching contacts with zero force (a damped contact
            # opening) are left out of the joint fit and counted; boundary maxima are
            # flagged in the table (and explained below it), not warned
            pos = c.fn > 0
            row["joint_excluded"] = int((~pos).sum())
            row["joint"] = fit_joint(c.fn[pos], c.ft[pos], c.mu, on_violation="clip",
                                     boundary="allow")
        except MaxforceError as e:
            row["joint"] = e
        table.append(row)
    if not quiet:
        print(f"scene: {scene.packing.n} disks, mu = {scene.physics.mu}, "
              f"{scene.physics.contact} contacts; {len(table)} static states\n")
        print(f"{'P':>8} {'contacts':>8} | {'la_n':>16} {'lb_n':>16} | {'la_t':>16} "
              f"{'lb_t':>16} | {'lc (joint)':>16}")
        for r in table:
            cells = [f"{r['pressure']:8.3f}", f"{r['n']:8d}"]
            for key in ("normal", "tangential"):
                f = r[key]
                cells.append(f"{f.la:7.3f} ± {f.stderr[0]:6.3f} {f.lb:7.3f} ± {f.stderr[1]:6.3f}"
                             if not isinstance(f, Exception) else f"{'(' + f.reason + ')':>33}")
            j = r["joint"]
            if isinstance(j, Exception):
                cells.append(f"({getattr(j, 'reason', type(j).__name__)})")
            else:
                cells.append(f"{j.multipliers['lc']:7.3f} ± {j.stderr[4]:6.3f}"
                             + (" b" if j.on_boundary else ""))
            print(" | ".join([" ".join(cells[:2])] + cells[2:]))
        notes = _table_notes(table)
        if notes:
            print("\n" + "\n".join(notes))
        if "slips" in scene.measure and run.decompression().size:
            P, ns = run.cumulative_slips()
            print("\nslips during decompression, N_s(P) (paper, Eq. defNs):")
            print("  " + "  ".join(f"P={p:.3g}: {int(k)}" for p, k in zip(P, ns)))
    if out:
        _plot_scene(run, table, scene, out)
        if not quiet:
            print(f"\nwrote {out}")
    return run, table


def _table_notes(table):
    """One line per kind of flag that appears in the demo table."""
    notes = []
    if any(not isinstance(r["joint"], Exception) and r["joint"].on_boundary for r in table):
        notes.append("b: the joint's maximum-likelihood member lies on the boundary of its "
                     "domain (the quadratic form vanishes along a wedge direction, or on all of "
                     "it): the "
                     "data are broader than the family and its moments are not matched "
                     "(docs/joint.md, 'Moments the family cannot attain'); errors are "
                     "conditional on that face.")
    excl = sum(r.get("joint_excluded", 0) for r in table)
    if excl:
        notes.append(f"{excl} contact(s) with fn = 0 (touching, no force) left out of the joint "
                     "fits, whose support is fn > 0.")
    if any(isinstance(r[k], Exception) and getattr(r[k], "reason", "") == "cv_too_large"
           for r in table for k in ("normal", "tangential")):
        notes.append("cv_too_large: the variance of F/<F> is above 1 (broader than the "
                     "exponential): no maxent marginal exists on [0, inf).")
    return notes


def _plot_scene(run, table, scene, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .marginal import maxent_marginal

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    ends = [table[0], table[-1]] if len(table) > 1 else table[:1]
    for ax, key, sub in ((axes[0], "normal", "n"), (axes[1], "tangential", "t")):
        for r, color in zip(ends, ("C0", "C3")):
            c = r["contacts"]
            f = c.fn if key == "normal" else c.ft
            x = f / f.mean()
            ax.hist(x, bins=30, density=True, histtype="step", color=color,
                    label=f"P = {r['pressure']:.3g}")
            fit = r[key]
            if not isinstance(fit, Exception):
                g = np.linspace(0, x.max(), 300) * fit.scale / f.mean()
                ax.plot(g * f.mean() / fit.scale, maxent_marginal(fit.la, fit.lb).pdf(g) *
                        f.mean() / fit.scale, color=color, lw=1.5)
        ax.set_xlabel(f"$x_{sub} = F_{sub}/\\langle F_{sub}\\rangle$")
        ax.set_ylabel("pdf")
        ax.set_title(f"{key} forces: data (steps) and maxent fits")
        ax.legend(fontsize=8)
    ax = axes[2]
    if "slips" in scene.measure and run.decompression().size:
        P, ns = run.cumulative_slips()
        ax.plot(P, ns, "o-", color="k")
        ax.set_xscale("log")
        ax.invert_xaxis()
        ax.set_xlabel("pressure P (decompressing)")
        ax.set_ylabel("$N_s(P)$: slips since $P_{max}$")
        ax.set_title("frictional slips on decompression")
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _sources(_args):
    from . import registry

    print(registry.format_available(), end="")
    return 0


def _demo(a):
    if a.synthetic:
        demo(a.n, a.seed, a.out)
        return 0
    scene = None
    if a.scene:
        from .scene import Scene

        scene = Scene.from_toml(a.scene)
    scene_demo(scene, a.out, progress=a.progress)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="maxforce", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("demo", help="simulate the default scene, fit, count slips, plot")
    p.add_argument("--scene", help="a scene TOML file instead of the built-in default")
    p.add_argument("--synthetic", action="store_true",
                   help="no simulation: sample forces at the paper's multipliers and fit them")
    p.add_argument("-n", type=int, default=5000, help="--synthetic: samples per component")
    p.add_argument("--seed", type=int, default=2024, help="--synthetic: random seed")
    p.add_argument("--out", default="maxforce-demo.png", help="PNG to write ('' for none)")
    p.add_argument("--progress", action="store_true", help="show progress bars")
    p.set_defaults(func=_demo)
    s = sub.add_parser("sources", help="list the registered force sources")
    s.set_defaults(func=_sources)
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
