"""The ``maxforce`` command.

``maxforce fit SPEC...``       load force files through the source registry, fit the maxent
                               marginals (and the joint), write a report directory
``maxforce demo``              simulate the default scene as an ensemble, fit at every
                               pressure, count slips, write the report ./maxforce-demo/
``maxforce demo --synthetic``  sample forces at the paper's multipliers and fit them
``maxforce sources``           list the registered force sources

Bad input gets one line naming the problem and exit status 2; ``--debug`` shows the
traceback instead.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings

__all__ = ["main", "demo", "scene_demo", "fit_files", "guess_source", "UsageError"]

from .errors import MaxforceError, NotStaticWarning

# The paper's fitted multipliers for its simulations at the higher pressure
# (Figs. comsim1 and comsim2, upper panels).
PAPER_NORMAL = (-0.99, 0.69)
PAPER_TANGENTIAL = (0.65, 0.10)

# Packings in the demo's ensemble. Measured (benchmarks/bench_fit.py demo-size, docs/report.md):
# the pooled fit's standard error of la_n at the highest pressure is 0.22 for one packing,
# 0.095 for 4 and 0.045 for 16 (1/sqrt(packings)), and one packing's la_n (-0.88) is 14 of
# 16-packing errors from the ensemble's (-0.23): noise-dominated. 64 packings give 0.024
# (measured; the full demo's time and --quick's are in docs/report.md).
DEMO_RUNS = 64
DEMO_RUNS_QUICK = 4


class UsageError(MaxforceError, ValueError):
    """A command-line argument is invalid; ``option`` and ``value`` name it."""

    def __init__(self, message, *, option=None, value=None):
        super().__init__(message)
        self.option = option
        self.value = value


# ------------------------------------------------------------------------------ synthetic demo
def demo(n: int = 5000, seed: int = 2024, out: str | None = "maxforce-demo", quiet: bool = False):
    """Sample normal and tangential forces from the maxent marginals at the paper's
    fitted multipliers, fit them by maximum likelihood, print the fits and (with ``out``)
    write the report directory ``out``.

    Returns the two :class:`~maxforce.MarginalFit` results.
    """
    import numpy as np

    from .fitting import fit_marginal
    from .marginal import maxent_marginal

    if out:
        from .reporting import prepare_dir
        prepare_dir(out)
    rng = np.random.default_rng(seed)
    fits, entries = {}, {}
    for name, (la, lb), mean_force in (("normal", PAPER_NORMAL, 1.0),
                                       ("tangential", PAPER_TANGENTIAL, 0.3)):
        true = maxent_marginal(la, lb)
        scale = mean_force / float(true.mean())
        f = maxent_marginal(la, lb, scale=scale).rvs(n, random_state=rng)
        fit = fit_marginal(f)
        fits[name] = fit
        entries[name] = {"fit": fit, "forces": f, "component": name}
        if not quiet:
            print(f"{name} forces: {n} samples from la = {la}, lb = {lb} (paper, Figs. comsim1/2)")
            print(fit)
            la1, lb1 = _unit_mean_multipliers(la, lb)
            z = max(abs(fit.la - la1) / fit.stderr[0], abs(fit.lb - lb1) / fit.stderr[1])
            print(f"  (unit-mean truth: la = {la1:.4f}, lb = {lb1:.4f}; within {z:.2f} "
                  "standard errors)\n")
    if out:
        from .reporting import report
        page = report(entries, out, title=f"maxforce demo: {n} synthetic forces per component")
        if not quiet:
            print(f"wrote {page}")
    return fits


def _unit_mean_multipliers(la, lb):
    """The multipliers of the same shape normalized to unit mean."""
    from .marginal import maxent_marginal

    d = maxent_marginal(la, lb)
    s = float(d.mean())
    return la * s, lb * s * s


# ------------------------------------------------------------------------------ scene demo
def _sampler():
    """``maxforce.bayes.sample``, imported when first needed (emcee and arviz load only then)."""
    import importlib

    return importlib.import_module("maxforce.bayes").sample


def _comparer():
    """``maxforce.compare`` (the function), looked up when needed."""
    import maxforce

    return maxforce.compare


#: The demo pools a stage's snapshots over the packings when their pressure is within this
#: (relative) of the stage's target; the others (undershoots) are left out and counted.
POOL_RTOL = 0.05


def _pool_stage(parts, target):
    """``(snapshots to pool, number left out)``: those within :data:`POOL_RTOL` of ``target``;
    all of them when none is (one packing's undershoot is still that packing's state)."""
    ok = [q for q in parts if abs(q.pressure / target - 1) <= POOL_RTOL]
    return (ok, len(parts) - len(ok)) if ok else (list(parts), 0)


def scene_demo(scene=None, out: str | None = "maxforce-demo", quiet: bool = False,
               progress=False, runs: int = 1, executor=None, quick: bool = False):
    """Run ``runs`` packings of a scene (default :func:`maxforce.scenes.default`), pool their
    contacts at each pressure, fit the maxent marginals of normal and tangential forces and
    the Coulomb-masked joint there, count the slips of the decompression (the paper's
    protocol, Fig. "result"), and (with ``out``) write the report directory ``out``.

    Returns ``(ensemble, table)``: the :class:`~maxforce.ensemble.Ensemble` and a list of
    dicts, one per pressure, with the pooled ``contacts``, the fits (or the error that made
    a fit impossible), ``pressure`` (the mean measured pressure) and ``snapshots`` (how many
    were pooled: a packing whose stage ended more than :data:`POOL_RTOL` from the target, an
    undershoot, is left out of that pressure's pool and counted in the printed note).
    """
    import numpy as np

    from . import scenes
    from .contacts import concatenate
    from .ensemble import Ensemble, simulate, simulate_ensemble
    from .fitting import fit_marginal
    from .jointfit import fit_joint

    if out:
        from .reporting import prepare_dir
        prepare_dir(out)
    scene = scenes.default() if scene is None else scene
    # a stage that ends below its target (a rearrangement at a fixed wall while unloading) is
    # flagged in run.stages["undershoot"]: counted once below instead of one warning each
    # (worker processes inherit the filter)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        if runs == 1:
            ens = Ensemble((simulate(scene, progress=progress),))
        else:
            ens = simulate_ensemble(scene, runs, executor, progress=progress)
    first = ens[0]
    # a snapshot more than POOL_RTOL from its stage's target (an undershoot) is another state:
    # pooled raw with the others it would mix force scales, so it is left out and counted
    left, kept_any = 0, []
    for k, stage in enumerate(first.snapshot_stage):
        ok, n_out = _pool_stage([r.snapshots[k].drop_walls() for r in ens],
                                float(first.stages["target"][stage]))
        left += n_out
        kept_any.append(ok)
    n_under = sum(int(np.count_nonzero(r.stages.get("undershoot", ()))) for r in ens)
    if n_under and not quiet:
        n_st = sum(len(r.stages["target"]) for r in ens)
        print(f"note: {n_under} of {n_st} stages ended below their target pressure (the packing "
              "rearranged at a fixed wall while unloading; flagged in run.stages['undershoot']); "
              f"{left} snapshot(s) more than {POOL_RTOL:.0%} from their target are left out of "
              "the pooled fits")
    table = []
    for k, stage in enumerate(first.snapshot_stage):
        parts = kept_any[k]
        c = concatenate(parts) if len(parts) > 1 else parts[0]
        p = float(np.mean([q.pressure for q in parts]))
        row = {"pressure": p, "target": float(first.stages["target"][stage]),
               "n": int(c.fn.size), "contacts": c, "snapshots": len(parts)}
        for key, f in (("normal", c.fn), ("tangential", c.ft)):
            try:
                row[key] = fit_marginal(f)
            except MaxforceError as e:
                row[key] = e
        try:
            # the wedge needs fn > 0: touching contacts with zero force are left out of the
            # joint fit and counted; boundary maxima are flagged in the table, not warned
            pos = c.fn > 0
            row["joint_excluded"] = int((~pos).sum())
            row["joint"] = fit_joint(c.fn[pos], c.ft[pos], scene.physics.mu, on_violation="clip",
                                     boundary="allow")
        except MaxforceError as e:
            row["joint"] = e
        table.append(row)
    if not quiet:
        _print_scene_table(scene, ens, table)
    if out:
        page = _scene_report(scene, ens, table, out, progress, quick)
        if not quiet:
            print(f"\nwrote {page}")
    return ens, table


def _print_scene_table(scene, ens, table):
    print(f"scene: {len(ens)} packing(s) of {scene.packing.n} disks, mu = {scene.physics.mu}, "
          f"{scene.physics.contact} contacts; {len(table)} static states, contacts pooled over "
          "the packings\n")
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
    if "slips" in scene.measure:
        P, ns, se = (ens.cumulative_slips() if len(ens) > 1
                     else (*ens[0].cumulative_slips(), None))
        print("\nslips during decompression, N_s(P) (paper, Eq. (35))"
              + (", mean over the packings:" if len(ens) > 1 else ":"))
        print("  " + "  ".join(f"P={p:.3g}: {k:.3g}" for p, k in zip(P, ns)))


def _scene_report(scene, ens, table, out, progress, quick=False):
    """The demo's report; ``quick``: posteriors at the highest and lowest pressure only, and
    the comparison of forms by AIC/BIC and Vuong tests without the LOO sampling."""
    from dataclasses import replace

    from .mapreduce import summarize
    from .reporting import report

    results = {}
    for r in table:
        lab = f"P = {r['pressure']:.3g}"
        s = replace(summarize(r["contacts"]), pressure=r["pressure"])
        results[f"{lab} contacts"] = s
        for key in ("normal", "tangential"):
            f = r["contacts"].fn if key == "normal" else r["contacts"].ft
            results[f"{lab} {key}"] = {"fit": r[key], "forces": f, "component": key,
                                       "pressure": r["pressure"]}
    sample = _sampler()
    # the normal forces' posteriors
    rows = [r for r in table if not isinstance(r["normal"], Exception)]
    if quick and len(rows) > 2:
        rows = [rows[0], rows[-1]]
    if progress:   # one bar over the pressures, not one per posterior
        from tqdm.auto import tqdm
        rows = tqdm(rows, desc="posteriors", unit="pressure")
    for r in rows:
        idata = sample("maxent", r["contacts"].fn, progress=False, log_likelihood=False)
        results[f"P = {r['pressure']:.3g} normal"]["posterior"] = idata
        results[f"P = {r['pressure']:.3g} normal, posterior"] = idata
    compare = _comparer()
    for r in (table[0], table[-1]) if len(table) > 1 else table[:1]:
        results[f"P = {r['pressure']:.3g}: forms compared"] = (
            # quick: 19 bootstrap replicates (p-values in steps of 0.05) instead of 99, no LOO
            compare(r["contacts"].fn, loo=False, bootstrap=19) if quick else compare(r["contacts"].fn))
    for r in (table[0], table[-1]) if len(table) > 1 else table[:1]:
        if not isinstance(r["joint"], Exception):
            c = r["contacts"]
            pos = c.fn > 0
            results[f"P = {r['pressure']:.3g} joint"] = {"fit": r["joint"], "fn": c.fn[pos],
                                                        "ft": c.ft[pos]}
    results["simulation"] = ens
    return report(results, out, title=f"maxforce demo: {len(ens)} packing(s) of "
                  f"{scene.packing.n} frictional disks")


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


# ------------------------------------------------------------------------------ maxforce fit
_SIGNATURES = (
    (lambda name, head: head.lstrip().startswith(b"ITEM: TIMESTEP"), "liggghts"),
    (lambda name, head: name.endswith(".npz"), "npz"),
    (lambda name, head: name.endswith(".fstat") or name.endswith(".fstat.gz"), "mercurydpm"),
    (lambda name, head: ("adjacency" in name.lower() or name.endswith("_bonds.txt")), "pegs"),
)


def guess_source(paths) -> str:
    """The registered source that reads every file in ``paths``, told from the names and
    the first bytes; :class:`UsageError` naming the file when it is not unambiguous."""
    from .registry import _names, open_binary

    found = set()
    for p in paths:
        with open_binary(p) as f:
            head = f.read(512)
        name = p.name[:-3] if p.name.endswith(".gz") else p.name
        hits = {src for test, src in _SIGNATURES if test(p.name, head) or test(name, head)}
        if len(hits) != 1:
            raise UsageError(f"cannot tell which source reads {str(p)!r}; pass --source NAME "
                             f"(registered: {', '.join(_names())}; `maxforce sources` describes "
                             "them)", option="--source", value=str(p))
        found |= hits
    if len(found) > 1:
        raise UsageError(f"the files need different sources ({', '.join(sorted(found))}); fit "
                         "them separately or pass --source NAME", option="--source")
    return found.pop()


def _option(text):
    if "=" not in text:
        raise UsageError(f"--option {text!r}: expected KEY=VALUE (e.g. fn=5)", option="--option",
                         value=text)
    k, v = text.split("=", 1)
    try:
        val = json.loads(v)
    except ValueError:
        val = v
    return k.strip(), val


def _check_fit_args(a):
    def finite(opt, v, lo=0.0, hi=math.inf, closed_hi=False):
        if v is None:
            return
        if not (math.isfinite(v) and v >= lo and (v <= hi if closed_hi else v < hi)):
            rng = f"[{lo:g}, {hi:g}{']' if closed_hi else ')'}"
            raise UsageError(f"{opt} {v!r}: must be a finite number in {rng}", option=opt, value=v)
    finite("--mu", a.mu)
    finite("--threshold", a.threshold)
    finite("--threshold-frac", a.threshold_frac, 0.0, 1.0)
    if a.scheduler and (a.bayes or a.compare):
        raise UsageError("--scheduler brings back only sufficient statistics: --bayes and "
                         "--compare need the contacts and are not available with --scheduler "
                         "in this version", option="--scheduler")


def fit_files(specs, *, source=None, options=None, mu=None, threshold=None, threshold_frac=None,
              joint=False, bayes=False, compare=False, per_snapshot=False, out="maxforce-fit",
              title=None, scheduler=None, progress=None, quiet=False):
    """What ``maxforce fit`` does, from Python: returns ``(results, page)``, the mapping of
    what was reported and the path of ``index.html``."""
    import numpy as np

    from .fitting import fit_marginal
    from .mapreduce import fit_marginal_sums, map_reduce, merge_all, summarize
    from .registry import expand_spec, iter_load
    from .reporting import prepare_dir, report

    prepare_dir(out)
    paths = expand_spec(list(specs))
    src = source or guess_source(paths)
    from .registry import get

    get(src)  # an unknown source is reported before any reading
    opts = dict(options or {})
    if mu is not None and src != "npz":
        opts.setdefault("mu", mu)
    files = [str(p) for p in paths]
    results: dict = {}
    if scheduler is not None:
        from distributed import Client

        client = scheduler if hasattr(scheduler, "map") else Client(scheduler)
        summ = map_reduce(src, files, options=opts, mu=mu, joint=joint, client=client,
                          progress=progress)
        if threshold_frac:
            pn, _ = merge_all(summ)
            threshold = threshold_frac * pn.mean
            summ = map_reduce(src, files, options=opts, mu=mu, threshold=threshold, joint=joint,
                              client=client, progress=progress)
        contacts = None
    else:
        from tqdm.auto import tqdm

        it = iter_load(src, files, **opts)
        contacts = list(tqdm(it, desc="reading", unit="snapshot", disable=None if progress is None else not progress))
        if not contacts:
            raise UsageError(f"no snapshots in {', '.join(files)}", option="files", value=list(files))
        if threshold_frac:
            kept = np.concatenate([_kept(c)[0] for c in contacts])
            threshold = threshold_frac * float(kept.mean()) if kept.size else 0.0
        summ = [summarize(c, threshold=threshold, mu=mu) for c in contacts]
    for k, s in enumerate(summ):
        results[f"{_short(s.file)} step {s.step}" if s.step is not None else
                f"{_short(s.file)} #{k + 1}"] = s
    mus = {s.mu for s in summ}
    mu_used = mu if mu is not None else (mus.pop() if len(mus) == 1 else None)

    def fits(label, arrays, sums):
        for key, f, sm, t in (("normal", arrays and arrays[0], sums[0], threshold),
                              ("tangential", arrays and arrays[1], sums[1], None)):
            try:
                fit = fit_marginal(f, threshold=t) if arrays else fit_marginal_sums(sm)
            except MaxforceError as e:
                fit = e
            results[f"{label} {key}"] = {"fit": fit, "hist": sm.hist, "component": key}

    if per_snapshot:
        for k, s in enumerate(summ):
            arr = _kept(contacts[k]) if contacts is not None else None
            fits(f"snapshot {k + 1}", arr, (s.normal, s.tangential))
    merged = merge_all(summ)
    arr = None
    if contacts is not None:
        parts = [_kept(c) for c in contacts]
        arr = (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))
    if not per_snapshot or len(summ) > 1:
        fits("pooled" if len(summ) > 1 else "all contacts", arr, merged)
    if joint:
        from .jointfit import fit_joint

        if mu_used is None:
            raise UsageError("--joint needs the friction coefficient: the files do not give "
                             "one; pass --mu MU", option="--mu")
        try:
            if arr is None:  # merged statistics from the cluster: numbers, no scatter
                from .mapreduce import fit_joint_sums

                results["joint"] = {"fit": fit_joint_sums(merge_all(summ, joint=True)[2])}
            else:
                fn, ft = arr
                pos = fn > 0
                jf = fit_joint(fn[pos], ft[pos], mu_used, threshold=threshold,
                               on_violation="clip", boundary="allow")
                results["joint"] = {"fit": jf, "fn": fn[pos], "ft": ft[pos]}
        except MaxforceError as e:
            results["joint (failed)"] = {"fit": e, "component": "joint"}
    if bayes:
        sample = _sampler()
        for key, f in (("normal", arr[0]), ("tangential", arr[1])):
            label = f"{'pooled' if len(summ) > 1 else 'all contacts'} {key}"
            idata = sample("maxent", f, threshold=threshold if key == "normal" else None,
                           progress=progress is not False, log_likelihood=False)
            results[label]["posterior"] = idata
            results[f"{key}: posterior"] = idata
    if compare:
        results["comparison"] = _comparer()(arr[0])
    page = report(results, out, title=title or f"maxforce fit: {', '.join(_short(f) for f in files[:3])}"
                  + (f" and {len(files) - 3} more" if len(files) > 3 else ""))
    if not quiet:
        _print_fit_table(results)
        print(f"\nreport: {page}")
    return results, page


def _short(path):
    from pathlib import Path

    return Path(path).name if path else "(memory)"


def _kept(c):
    """Normal and tangential forces of the particle-particle contacts with fn >= 0."""
    keep = c.statistics_mask()
    return c.fn[keep], c.ft[keep]


def _print_fit_table(results):
    print(f"{'fit':<34} {'n':>8}  {'la':>18}  {'lb':>18}  {'<F>':>11}")
    for lab, e in results.items():
        if not isinstance(e, dict) or "component" not in e:
            continue
        f = e["fit"]
        if isinstance(f, Exception):
            print(f"{lab:<34} ({getattr(f, 'reason', type(f).__name__)}: {f})"[:160])
            continue
        print(f"{lab:<34} {f.n:8d}  {f.la:8.4f} ± {f.stderr[0]:7.2g}  {f.lb:8.4f} ± "
              f"{f.stderr[1]:7.2g}  {f.scale:11.5g}")
    j = results.get("joint")
    if j is not None:
        print(j["fit"])


# ------------------------------------------------------------------------------ commands
def _sources(_args):
    from . import registry

    print(registry.format_available(), end="")
    return 0


def _demo(a):
    if a.n is not None and (a.n < 3 or not a.synthetic):
        if not a.synthetic:
            raise UsageError("-n is the sample size of --synthetic; use it with --synthetic",
                             option="-n", value=a.n)
        raise UsageError(f"-n {a.n}: need at least 3 samples per component", option="-n",
                         value=a.n)
    if a.seed < 0:
        raise UsageError(f"--seed {a.seed}: seeds are integers >= 0", option="--seed",
                         value=a.seed)
    if a.synthetic:
        demo(a.n or 5000, a.seed, a.out or None)
        return 0
    from . import scenes

    scene = scenes.default()
    if a.scene:
        from .scene import Scene

        scene = Scene.from_toml(a.scene)
    scene_demo(scene, a.out or None, progress=not a.no_progress,
               runs=a.runs or (DEMO_RUNS_QUICK if a.quick else DEMO_RUNS), quick=a.quick)
    return 0


def _fit(a):
    _check_fit_args(a)
    opts = dict(_option(o) for o in a.option or ())
    if a.input_script:
        opts["input_script"] = a.input_script
    fit_files(a.spec, source=a.source, options=opts, mu=a.mu, threshold=a.threshold,
              threshold_frac=a.threshold_frac, joint=a.joint, bayes=a.bayes, compare=a.compare,
              per_snapshot=a.per_snapshot, out=a.out, title=a.title, scheduler=a.scheduler,
              progress=False if a.no_progress else None)
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser():
    parser = _Parser(prog="maxforce", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    p = sub.add_parser("demo", help="simulate the default scene, fit, count slips, write a report")
    p.add_argument("--out", default="maxforce-demo", metavar="DIR",
                   help="report directory to write (default ./maxforce-demo; '' for none)")
    p.add_argument("--quick", action="store_true",
                   help=f"{DEMO_RUNS_QUICK} packings instead of {DEMO_RUNS}, posteriors at the highest "
                        "and lowest pressure only, forms compared without LOO: a first look")
    p.add_argument("--runs", type=int, help=argparse.SUPPRESS)
    p.add_argument("--scene", metavar="FILE", help="a scene TOML file instead of the built-in default")
    p.add_argument("--synthetic", action="store_true",
                   help="no simulation: sample forces at the paper's multipliers and fit them")
    p.add_argument("-n", type=int, default=None, help="--synthetic: samples per component (5000)")
    p.add_argument("--seed", type=int, default=2024, help="--synthetic: random seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    p.set_defaults(func=_demo)
    f = sub.add_parser("fit", help="fit force files and write a report")
    f.add_argument("spec", nargs="+", metavar="SPEC", help="files, globs or directories")
    f.add_argument("--source", metavar="NAME", help="the registered source (default: told from the files)")
    f.add_argument("--input-script", metavar="FILE", help="LIGGGHTS input script (columns, mu, units)")
    f.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="a source option (repeatable; VALUE as JSON when it parses, e.g. fn=5)")
    f.add_argument("--mu", type=float, metavar="MU", help="friction coefficient (when the files lack it)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--threshold", type=float, metavar="T", help="detection threshold on fn (force units)")
    g.add_argument("--threshold-frac", type=float, metavar="F",
                   help="detection threshold as a fraction of the mean normal force")
    f.add_argument("--joint", action="store_true", help="fit the Coulomb-masked joint too")
    f.add_argument("--bayes", action="store_true", help="sample the posteriors (maxforce.bayes)")
    f.add_argument("--compare", action="store_true", help="compare forms (maxforce.compare)")
    h = f.add_mutually_exclusive_group()
    h.add_argument("--per-snapshot", action="store_true", help="fit every snapshot too")
    h.add_argument("--pool", action="store_true", help="pool all snapshots (the default)")
    f.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask.distributed scheduler: read and reduce the files on its workers")
    f.add_argument("--out", default="maxforce-fit", metavar="DIR", help="report directory (default ./maxforce-fit)")
    f.add_argument("--title", help="the report's title")
    f.add_argument("--no-progress", action="store_true", help="no progress bars")
    f.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    f.set_defaults(func=_fit)
    s = sub.add_parser("sources", help="list the registered force sources")
    s.set_defaults(func=_sources)
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    debug = bool(getattr(args, "debug", False))   # top level or subcommand: one flag
    try:
        return int(args.func(args) or 0)
    except (MaxforceError, OSError) as e:
        if debug:
            raise
        print(f"maxforce {args.cmd}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"maxforce {args.cmd}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
