"""What ``maxforce demo`` and ``maxforce fit`` do, callable from Python.

:func:`fit_files` reads force files through the source registry (the source told from the
files by each source's ``sniff``, see :mod:`maxforce.registry`), groups the snapshots by
pressure (:mod:`maxforce.grouping`: one rule for the fit and the demo), fits the maxent
marginals (and the joint, the posteriors, the comparison of forms) per group and writes a
report. :func:`scene_demo` simulates the default scene as an ensemble and does the same per
pressure; :func:`demo` samples synthetic forces at the paper's multipliers.

``maxforce.cli`` parses the command line and calls these.
"""
from __future__ import annotations

import contextlib
import math
import shutil
import sys
import warnings
from pathlib import Path

from .errors import MaxforceError, NotStaticWarning
from .grouping import POOL_RTOL, group_snapshots

from .paper.numbers import SIMULATION_TABLE as _SIMULATION_TABLE

__all__ = ["demo", "scene_demo", "fit_files", "guess_source", "collect_files", "UsageError",
           "PAPER_NORMAL", "PAPER_TANGENTIAL", "DEMO_RUNS", "DEMO_RUNS_QUICK", "POOL_RTOL",
           "CLIP_WARN_FRACTION"]

# The paper's fitted multipliers for its simulations at the higher pressure
# (Figs. comsim1 and comsim2, upper panels).
PAPER_NORMAL = _SIMULATION_TABLE[83.5]["normal"]
PAPER_TANGENTIAL = _SIMULATION_TABLE[83.5]["tangential"]

# Packings in the demo's ensemble (maxforce/_demosize.py: the command line's --help reads
# them without importing this module's dependencies).
from ._demosize import DEMO_RUNS, DEMO_RUNS_QUICK  # noqa: E402

#: A joint fit that puts more than this fraction of the contacts onto the Coulomb edge
#: (``ft > mu fn`` beyond the tolerance) is warned about: mu or the force units are likely wrong.
CLIP_WARN_FRACTION = 0.01


class UsageError(MaxforceError, ValueError):
    """A command-line argument is invalid; ``option`` and ``value`` name it."""

    def __init__(self, message, *, option=None, value=None):
        super().__init__(message)
        self.option = option
        self.value = value


def _say(quiet, *lines):
    if not quiet:
        for ln in lines:
            print(ln)


def _bar(iterable, progress, **kw):
    """tqdm over ``iterable``: ``progress`` True shows it, False hides it, None lets tqdm decide
    (shown on a terminal)."""
    from tqdm.auto import tqdm

    return tqdm(iterable, disable=None if progress is None else not progress, **kw)


@contextlib.contextmanager
def _report_dir(out):
    """``prepare_dir(out)``; a directory this call created is removed again when the work
    fails, so that an error leaves no empty report folder behind."""
    if not out:
        yield None
        return
    from .reporting import prepare_dir

    p = Path(out)
    fresh = not p.exists()
    prepare_dir(p)
    try:
        yield p
    except BaseException:
        if fresh and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        raise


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

    with _report_dir(out):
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
            _say(quiet, f"wrote {page}")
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


def _pool_stage(parts, target):
    """``(snapshots to pool, number left out)`` of one stage's snapshots at ``target``, by
    :func:`maxforce.grouping.group_snapshots`' rule (those within :data:`POOL_RTOL` of the
    target; all of them when none is)."""
    from dataclasses import replace

    tagged = [replace(q, meta={**q.meta, "target_pressure": float(target), "stage": 0,
                               "phase": None}) for q in parts]
    g = group_snapshots(tagged).groups
    if len(g) != 1:   # one snapshot with contacts, or none: nothing to leave out
        return list(parts), 0
    return [parts[k] for k in g[0].members], len(g[0].left_out)


class _Phases:
    """The demo's phases timed in its own output: ``with phases("fits"):`` prints one line
    ``phase fits: 1.2 s`` when it ends (to stdout, unless ``quiet``); :meth:`peak` the peak
    resident memory of this process and of the largest finished child (worker) process
    (``resource.getrusage``, the kernel's high-water mark, which includes what the
    interpreter and its imports hold)."""

    def __init__(self, quiet):
        self.quiet = quiet
        self.seconds = {}

    @contextlib.contextmanager
    def __call__(self, name):
        import time
        t0 = time.perf_counter()
        try:
            yield
        finally:
            dt = time.perf_counter() - t0
            self.seconds[name] = self.seconds.get(name, 0.0) + dt
            _say(self.quiet, f"phase {name}: {dt:.1f} s")

    @staticmethod
    def peak():
        """``(MB of this process, MB of the largest child)``: peak resident set sizes."""
        import resource
        kb = 1024.0 if sys.platform != "darwin" else 1024.0 * 1024.0
        return (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / kb,
                resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / kb)

    def summary(self):
        me, child = self.peak()
        total = sum(self.seconds.values())
        _say(self.quiet, f"phases: {total:.1f} s in all; peak memory {me:.0f} MB in this "
                         f"process" + (f", {child:.0f} MB in the largest worker" if child else ""))


def scene_demo(scene=None, out: str | None = "maxforce-demo", quiet: bool = False,
               progress=False, runs: int = 1, executor=None, quick: bool = False):
    """Run ``runs`` packings of a scene (default :func:`maxforce.scenes.default`), pool their
    contacts at each pressure, fit the maxent marginals of normal and tangential forces and
    the Coulomb-masked joint there, count the slips of the decompression (the paper's
    protocol, Fig. "result"), and (with ``out``) write the report directory ``out``.

    Returns ``(ensemble, table)``: the :class:`~maxforce.ensemble.Ensemble` and a list of
    dicts, one per pressure, with the pooled ``contacts``, the fits (or the error that made
    a fit impossible), ``pressure`` (the mean measured pressure) and ``snapshots`` (how many
    were pooled). The snapshots are grouped by :func:`maxforce.grouping.group_snapshots`
    (the rule ``maxforce fit`` uses): per stage at its target, a packing whose stage ended
    more than :data:`POOL_RTOL` from the target (an undershoot) left out and counted.
    """
    from .ensemble import Ensemble, simulate, simulate_ensemble

    phase = _Phases(quiet)
    with _report_dir(out):
        from . import scenes

        scene = scenes.default() if scene is None else scene
        # a stage that ends below its target (a rearrangement at a fixed wall while unloading)
        # is flagged in run.stages["undershoot"]: counted once below instead of one warning
        # each (worker processes inherit the filter)
        with warnings.catch_warnings(), phase(f"simulation ({runs} packing(s))"):
            warnings.simplefilter("ignore", NotStaticWarning)
            if runs == 1:
                ens = Ensemble((simulate(scene, progress=progress),))
            else:
                ens = simulate_ensemble(scene, runs, executor, progress=progress)
        with phase("maximum-likelihood fits"):
            table, grouping = _scene_table(scene, ens)
        if not quiet:
            _print_scene_table(scene, ens, table, grouping)
        if out:
            page = _scene_report(scene, ens, table, out, progress, quick, grouping, phase,
                                 executor=executor)
            _say(quiet, f"\nwrote {page}")
        phase.summary()
    return ens, table


def _scene_table(scene, ens):
    from .contacts import concatenate
    from .fitting import fit_marginal
    from .jointfit import fit_joint

    snaps = [s.drop_walls() for r in ens for s in r.snapshots]
    grouping = group_snapshots(snaps)
    table = []
    for g in grouping.groups:
        parts = [snaps[k] for k in g.members]
        c = concatenate(parts) if len(parts) > 1 else parts[0]
        p = g.pressure if g.pressure is not None else float("nan")
        row = {"pressure": p, "target": g.target, "n": int(c.fn.size), "contacts": c,
               "snapshots": len(parts), "left_out": len(g.left_out)}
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
    return table, grouping


def _print_scene_table(scene, ens, table, grouping=None):
    import numpy as np

    print(f"scene: {len(ens)} packing(s) of {scene.packing.n} disks, mu = {scene.physics.mu}, "
          f"{scene.physics.contact} contacts; {len(table)} static states, contacts pooled over "
          "the packings\n")
    if grouping is not None and grouping.left_out:
        n_under = sum(int(np.count_nonzero(r.stages.get("undershoot", ()))) for r in ens)
        n_st = sum(len(r.stages["target"]) for r in ens)
        print(f"note: {n_under} of {n_st} stages ended below their target pressure (the packing "
              "rearranged at a fixed wall while unloading; flagged in run.stages['undershoot']); "
              f"{grouping.left_out} snapshot(s) more than {POOL_RTOL:.0%} from their target are "
              "left out of the pooled fits\n")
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
        P, ns = ens.slip_curve()[:2]
        print("\nslips during decompression, N_s(P) (paper, Eq. (35))"
              + (", mean over the packings:" if len(ens) > 1 else ":"))
        print("  " + "  ".join(f"P={p:.3g}: {k:.3g}" for p, k in zip(P, ns)))


def _with_notes(summary, notes):
    """``summary`` with ``notes`` added to its provenance notes (the report's data section
    shows every snapshot's notes once)."""
    from dataclasses import replace

    prov = dict(summary.provenance)
    prov["notes"] = tuple(notes) + tuple(n for n in (prov.get("notes") or ()) if n not in notes)
    return replace(summary, provenance=prov)


def _ends(table):
    """The rows at the highest and the lowest pooled pressure (in that order; one row when
    the table has one, or when no row has a pressure): the demo's comparison of forms and its
    quick posteriors. Chosen by pressure, not by place: a table in the protocol's order can
    end on a reloading stage."""
    known = [r for r in table if math.isfinite(r["pressure"])]
    if len(table) < 2 or len(known) < 2:
        return list(table[:1])
    hi = max(known, key=lambda r: r["pressure"])
    lo = min(known, key=lambda r: r["pressure"])
    return [hi] if hi is lo else [hi, lo]


#: the contacts on the Coulomb edge the edge mixture needs to be fitted (its own minimum)
_EDGE_MIN = 3


def _compare_joints(lab, c, results, compare, threshold=None, notes=None):
    """The joint families on the contacts ``c`` with ``fn > 0`` (their ``mu``): the paper's
    joint against its ``<log xn>`` extension (nested: the likelihood-ratio test, no LOO),
    and the edge mixture where at least :data:`_EDGE_MIN` contacts sit on the Coulomb edge;
    every family scores the edge contacts by their band (the one base measure). Into
    ``results`` as ``"<lab>: joint families compared"`` (``lab`` None: without the prefix;
    ``"... not compared"`` with the error); why the edge mixture is left out goes to
    ``notes``."""
    import numpy as np

    from ._edgeband import EDGE_TOL, edge_contacts

    pos = np.asarray(c.fn) > 0
    if int(pos.sum()) < 10 or c.mu is None:
        return
    c = c.select(pos)
    on_edge = int(edge_contacts(c.fn, c.ft, c.mu, EDGE_TOL).sum())
    # every family scores an edge contact by its band (the one base measure: the paper's
    # joint as "joint-banded", as "joint-log" does by default), so that a contact on the
    # edge counts alike in the nested test; with none on it the band is empty
    models = ("joint-banded", "joint-log") + (("joint-edge",) if on_edge >= _EDGE_MIN else ())
    pre = f"{lab}: " if lab else ""
    try:
        results[f"{pre}joint families compared"] = compare(c, models=models,
                                                           threshold=threshold, loo=False, gof=0)
    except MaxforceError as e:
        results[f"{pre}joint families not compared"] = {"fit": e, "component": "joint"}
        return
    if on_edge < _EDGE_MIN and notes is not None:
        notes.append(f"{pre}the edge mixture (the paper's joint plus an atom on the Coulomb "
                     f"edge) is not compared: {on_edge} of {c.fn.size} contacts sit on the edge "
                     f"(ft >= mu fn (1 - {EDGE_TOL:g})); it needs at least {_EDGE_MIN}")


def _posterior(fn, seed=None):
    """The demo's posterior of the maxent marginal of normal forces ``fn`` (a worker's task),
    its chain seeded by ``seed``."""
    return _sampler()("maxent", fn, progress=False, log_likelihood=False, seed=seed)


def _posterior_seeds(scene_seed, count):
    """One chain seed per pool, from the scene's seed (:class:`numpy.random.SeedSequence`
    spawned with the pools' order), so that a scene and its seed give the same posteriors
    whether they run in this process or on a pool of workers."""
    import numpy as np

    ss = np.random.SeedSequence([int(scene_seed), 0x70057])   # (a stream of its own)
    return [int(c.generate_state(1)[0]) for c in ss.spawn(count)]


@contextlib.contextmanager
def _report_pool(executor):
    """The executor of the report's posteriors and of the comparison's bootstrap replicates:
    ``executor`` (the simulation's; a dask ``Client`` through ``get_executor()``) or, on a
    machine with more than one core, a process pool of one worker per core, shut down at the
    end (its workers end with this process, :func:`maxforce.ensemble._end_with_parent`);
    ``None`` on one core. The results do not depend on it: the comparison's replicates are
    drawn here in order (:func:`maxforce.compare`'s ``executor``), each posterior is its own
    task."""
    import concurrent.futures as cf
    import os

    if executor is not None:
        if hasattr(executor, "get_executor") and not isinstance(executor, cf.Executor):
            executor = executor.get_executor()
        yield executor
        return
    cores = os.cpu_count() or 1
    if cores < 2:
        yield None
        return
    from .ensemble import _end_with_parent
    pool = cf.ProcessPoolExecutor(max_workers=cores, initializer=_end_with_parent)
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _scene_report(scene, ens, table, out, progress, quick=False, grouping=None, phase=None,
                  executor=None):
    """The demo's report; ``quick``: posteriors at the highest and lowest pressure only, and
    the comparison of forms by AIC/BIC and Vuong tests without the LOO sampling; ``phase``
    (a :class:`_Phases`) times the posteriors, the comparison and the report; the
    posteriors (one task per pressure) and the comparison's bootstrap replicates run on
    :func:`_report_pool` (``executor``, else one process per core)."""
    with _report_pool(executor) as pool:
        return _scene_report_on(scene, ens, table, out, progress, quick, grouping, phase, pool)


def _scene_report_on(scene, ens, table, out, progress, quick, grouping, phase, pool):
    phase = phase if phase is not None else _Phases(True)
    from dataclasses import replace

    from .mapreduce import summarize
    from .reporting import report

    results = {}
    for k, r in enumerate(table):
        lab = f"P = {r['pressure']:.3g}"
        s = replace(summarize(r["contacts"]), pressure=r["pressure"])
        if k == 0 and grouping is not None:
            s = _with_notes(s, [grouping.note])
        results[f"{lab} contacts"] = s
        for key in ("normal", "tangential"):
            f = r["contacts"].fn if key == "normal" else r["contacts"].ft
            results[f"{lab} {key}"] = {"fit": r[key], "forces": f, "component": key,
                                       "pressure": r["pressure"]}
    # the normal forces' posteriors, one task per pressure on the pool
    rows = [r for r in table if not isinstance(r["normal"], Exception)]
    if quick and len(rows) > 2:
        rows = _ends(rows)
    seeds = _posterior_seeds(getattr(scene, "seed", 0), len(rows))
    with phase(f"posteriors ({len(rows)} pressure(s))"):
        if pool is None:
            done = (_posterior(r["contacts"].fn, sd) for r, sd in zip(rows, seeds))
        else:
            futs = [pool.submit(_posterior, r["contacts"].fn, sd) for r, sd in zip(rows, seeds)]
            done = (f.result() for f in futs)
        for r, idata in zip(rows, _bar(done, bool(progress), desc="posteriors",
                                       unit="pressure", total=len(rows))):
            results[f"P = {r['pressure']:.3g} normal"]["posterior"] = idata
            results[f"P = {r['pressure']:.3g} normal, posterior"] = idata
    compare = _comparer()
    ends = _ends(table)
    with phase(f"forms compared ({len(ends)} pressure(s){'' if quick else ', LOO and bootstrap'})"):
        for r in _bar(ends, bool(progress), desc="forms compared (LOO, bootstrap)" if not quick
                      else "forms compared", unit="pressure"):
            results[f"P = {r['pressure']:.3g}: forms compared"] = (
                # quick: 19 bootstrap replicates (p-values in steps of 0.05) instead of 99, no LOO,
                # and 19 for the winner's goodness of fit
                compare(r["contacts"].fn, loo=False, bootstrap=19, gof=19, executor=pool)
                if quick else compare(r["contacts"].fn, executor=pool))
    for r in ends:
        if not isinstance(r["joint"], Exception):
            c = r["contacts"]
            pos = c.fn > 0
            results[f"P = {r['pressure']:.3g} joint"] = {"fit": r["joint"], "fn": c.fn[pos],
                                                        "ft": c.ft[pos]}
    if not quick:
        with phase(f"joint families compared ({len(ends)} pressure(s))"):
            notes = []
            for r in ends:
                if not isinstance(r["joint"], Exception):
                    _compare_joints(f"P = {r['pressure']:.3g}", r["contacts"], results,
                                    compare, notes=notes)
            key = f"P = {table[0]['pressure']:.3g} contacts"
            if notes and key in results:
                results[key] = _with_notes(results[key], notes)
    results["simulation"] = ens
    if progress:
        print("writing the report (figures) ...", file=sys.stderr, flush=True)
    with phase("report"):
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
def guess_source(paths) -> str:
    """The registered source that reads every file in ``paths``, told by each source's
    ``sniff(path, head)`` (:func:`maxforce.registry.sniff`); :class:`UsageError` naming the
    file when it is not unambiguous."""
    from .registry import _names, sniff

    found = set()
    for p in paths:
        hits = set(sniff(p))
        if len(hits) != 1:
            why = (f"it could be any of {', '.join(sorted(hits))}" if hits else
                   "no registered source recognises it")
            raise UsageError(f"cannot tell which source reads {str(p)!r} ({why}); pass --source "
                             f"NAME (registered: {', '.join(_names())}; `maxforce sources` "
                             "describes them)", option="--source", value=str(p))
        found |= hits
    if len(found) > 1:
        raise UsageError(f"the files need different sources ({', '.join(sorted(found))}); fit "
                         "them separately or pass --source NAME", option="--source")
    return found.pop()


def collect_files(specs, source=None):
    """The files of ``specs`` to read and a note per directory on what was left aside.

    Files are taken as named. A directory (a run folder) contributes the files a registered
    source recognises (``sniff``; with ``source`` given, that source's): logs, decks and meshes
    are left aside and named in the note. When none of its files is recognised, its
    subdirectories one level down (e.g. ``post/``) are looked at. A glob keeps the files it
    matches that a source recognises, when some do (else all, so that the error names one).
    """
    from .registry import expand_spec, get, sniff

    import glob

    src = get(source) if source else None

    def takes(q):
        if src is None:
            return bool(sniff(q))
        f = getattr(src, "sniff", None)
        return True if f is None else bool(sniff(q, names=[source]))

    out, notes = [], []
    for spec in specs:
        p = Path(spec)
        if not p.is_dir():
            found = expand_spec(str(spec))
            if glob.has_magic(str(spec)) and not p.exists() and len(found) > 1:
                # a glob over a run folder ("run/*"): its logs and decks are left aside too
                keep = [q for q in found if takes(q)]
                if keep and len(keep) < len(found):
                    aside = [q.name for q in found if q not in keep]
                    notes.append(f"{spec}: {len(keep)} force file(s) read; left aside as not "
                                 f"force data: {', '.join(aside[:6])}"
                                 + (f" and {len(aside) - 6} more" if len(aside) > 6 else ""))
                    found = keep
            out.extend(found)
            continue

        files = [q for q in expand_spec(p) if takes(q)]
        aside = [q for q in expand_spec(p) if q not in files] if any(p.iterdir()) else []
        if not files:
            for sub in sorted(q for q in p.iterdir() if q.is_dir()):
                try:
                    found = [q for q in expand_spec(sub) if takes(q)]
                except MaxforceError:
                    continue
                files.extend(found)
        if not files:
            raise UsageError(f"{str(p)!r}: no file in this folder (or one level down) is one a "
                             "registered source recognises; name the files, or pass --source NAME",
                             option="spec", value=str(p))
        out.extend(files)
        if aside:
            names = ", ".join(q.name for q in aside[:6]) + (f" and {len(aside) - 6} more"
                                                          if len(aside) > 6 else "")
            notes.append(f"{p}: {len(files)} force file(s) read; left aside as not force data "
                         f"(logs, decks, other dumps): {names}")
    return out, notes


#: a ``sniff`` dict with this key says "give me to the other files' read as this option"
#: (a LIGGGHTS ``wall/gran/local`` dump beside pair dumps: ``walls=``)
MERGE_AS = "_merge_as"


def _merge_roles(src, paths, opts, notes):
    """Files whose ``sniff`` asks to be merged (:data:`MERGE_AS`) into the other files' read,
    as that option, when there are other files and the option is not given already."""
    from .registry import sniff_options

    if len(paths) < 2:
        return paths, {}
    roles = {p: sniff_options(src, p).get(MERGE_AS) for p in paths}
    main_files = [p for p in paths if not roles[p]]
    merged: dict = {}
    for p in paths:
        if roles[p]:
            merged.setdefault(roles[p], []).append(str(p))
    if not main_files or not merged:
        return paths, {}
    for key, files in merged.items():
        if key in opts:           # the user said where these go: read them as named
            return paths, {}
        opts[key] = files
        notes.append(f"{len(files)} file(s) merged into the snapshots of the other "
                     f"{len(main_files)} as {key}= (told from the files: "
                     f"{', '.join(Path(f).name for f in files[:4])}{' ...' if len(files) > 4 else ''})")
    return main_files, merged


def _option_notes(opts, src_opts):
    return [f"{k} = {v!r} told from the files (pass --option {k}=... to override)"
            for k, v in src_opts.items() if k not in opts]


def _check_mu_for_joint(joint, mu_used, mus=(), contacts=None):
    """``--joint`` without a friction coefficient: a UsageError saying what the files gave
    (none, or several) and, where the contacts are here, the largest ``ft/fn`` among them
    (the friction coefficient where some contacts slide: a hint, never used unasked)."""
    if not joint or mu_used is not None:
        return
    import numpy as np

    given = (f"the files give several ({', '.join(f'{m:g}' for m in sorted(mus))})"
             if len(mus) > 1 else f"only some of the files give one ({next(iter(mus)):g})"
             if mus else "the files do not give one")
    hint, top = "", None
    for c in contacts or ():
        fn, ft = np.asarray(c.fn, dtype=float), np.abs(np.asarray(c.ft, dtype=float))
        ok = (fn > 0) & np.isfinite(fn) & np.isfinite(ft)
        if ok.any():
            r = float(np.max(ft[ok] / fn[ok]))
            top = r if top is None else max(top, r)
    if top is not None:
        hint = (f" (the largest ft/fn among these contacts is {top:.4g}: where some contacts "
                "slide, that is mu)")
    raise UsageError(f"--joint needs the friction coefficient: {given}; pass --mu MU{hint}",
                     option="--mu", value=top)


def _connect(address, timeout):
    """A ``distributed.Client`` for ``address`` (:func:`maxforce.mapreduce.connect`); ``timeout``
    seconds to reach the scheduler, then a UsageError naming ``--scheduler``."""
    from .errors import ArgumentError
    from .mapreduce import connect

    try:
        return connect(address, timeout=timeout)
    except ArgumentError as e:
        raise UsageError(f"--scheduler {address}: {e} (--scheduler-timeout SECONDS waits longer)",
                         option="--scheduler", value=address) from e


def fit_files(specs, *, source=None, options=None, mu=None, threshold=None, threshold_frac=None,
              joint=False, bayes=False, compare=False, per_snapshot=False, group="auto",
              out="maxforce-fit", title=None, scheduler=None, scheduler_timeout=10.0,
              progress=None, quiet=False):
    """What ``maxforce fit`` does, from Python: returns ``(results, page)``, the mapping of
    what was reported and the path of ``index.html``.

    ``group``: how snapshots are pooled (:func:`maxforce.grouping.group_snapshots`: ``"auto"``
    by pressure, else by time step; ``"all"`` pools everything raw, ``maxforce fit --pool``).
    Each group's marginals (and joint, posteriors, comparison) are fitted on their own; a
    component without a maxent marginal is reported and skipped by ``bayes``/``compare``.
    """
    with _report_dir(out):
        return _fit_files(specs, source, options, mu, threshold, threshold_frac, joint, bayes,
                          compare, per_snapshot, group, out, title, scheduler, scheduler_timeout,
                          progress, quiet)


def _fit_files(specs, source, options, mu, threshold, threshold_frac, joint, bayes, compare,
               per_snapshot, group, out, title, scheduler, scheduler_timeout, progress, quiet):
    import numpy as np

    from .fitting import fit_marginal
    from .mapreduce import (SAMPLE_SIZE, fit_marginal_sums, map_reduce, merge_all,
                            merge_inference, stats_windows, summarize)
    from .registry import get, iter_load, sniff_options
    from .reporting import report

    specs = [specs] if isinstance(specs, (str, Path)) else list(specs)
    paths, notes = collect_files(specs, source)
    src = source or guess_source(paths)
    get(src)  # an unknown source is reported before any reading
    opts = dict(options or {})
    if mu is not None and src != "npz":
        opts.setdefault("mu", mu)
    paths, merged = _merge_roles(src, paths, opts, notes)
    told = sniff_options(src, paths[0])
    told.pop(MERGE_AS, None)
    notes += _option_notes(opts, told)
    opts = {**told, **opts}
    files = [str(p) for p in paths]
    results: dict = {}
    compared = _scheduler_models(notes) if (scheduler is not None and compare) else ()
    if scheduler is not None:
        client = scheduler if hasattr(scheduler, "map") else _connect(scheduler, scheduler_timeout)
        # --bayes/--compare: the families' statistics and a subsample of the contacts reduced
        # on the cluster too (mapreduce.merge_inference); sampling and comparison run here
        inf = dict(families=compared, sample=SAMPLE_SIZE if (bayes or compare) else 0,
                   seed=SAMPLE_SEED)
        summ = map_reduce(src, files, options=opts, mu=mu, joint=joint, client=client,
                          progress=progress, **(inf if not threshold_frac else {}))
        if threshold_frac:
            pn, _ = merge_all(summ)
            threshold = threshold_frac * pn.mean
            summ = map_reduce(src, files, options=opts, mu=mu, threshold=threshold, joint=joint,
                              client=client, progress=progress, **inf)
        contacts = None
        if bayes or compare:
            notes.append(f"--scheduler with --{'bayes' if bayes else 'compare'}"
                         + (" and --compare" if bayes and compare else "")
                         + ": the likelihoods are the families' statistics reduced on the "
                         "cluster (exact for maxent, exponential and the q-model; binned "
                         "moments for Blair and Weibull, docs/compare.md); what needs the "
                         f"contacts (the posterior predictive, LOO, the Vuong variance, the GOF "
                         f"test) uses a uniform random subsample of at most {SAMPLE_SIZE} "
                         f"contacts per component (seed {SAMPLE_SEED})")
    else:
        contacts = list(_bar(iter_load(src, files, **opts), progress, desc="reading",
                             unit="snapshot"))
        if not contacts:
            raise UsageError(f"no snapshots in {', '.join(files)}", option="files", value=list(files))
        if threshold_frac:
            kept = np.concatenate([_kept(c)[0] for c in contacts])
            threshold = threshold_frac * float(kept.mean()) if kept.size else 0.0
        summ = [summarize(c, threshold=threshold, mu=mu) for c in contacts]
    mus = {s.mu for s in summ}
    mu_used = mu if mu is not None else (next(iter(mus)) if len(mus) == 1 else None)
    _check_mu_for_joint(joint, mu_used, mus - {None}, contacts)
    grouping = group_snapshots(contacts if contacts is not None else summ, by=group)
    notes.insert(0, grouping.note)
    labels = []
    for k, s in enumerate(summ):
        lab = (f"{_short(s.file)} step {s.step}" if s.step is not None else
               f"{_short(s.file)} #{k + 1}")
        labels.append(lab)
        results[lab] = s

    def fits(label, arrays, sums, pressure):
        out_ = {}
        for key, f, sm, t in (("normal", arrays and arrays[0], sums[0], threshold),
                              ("tangential", arrays and arrays[1], sums[1], None)):
            try:
                fit = fit_marginal(f, threshold=t) if arrays else fit_marginal_sums(sm)
            except MaxforceError as e:
                fit = e
            results[f"{label} {key}"] = {"fit": fit, "hist": sm.hist, "component": key,
                                         "pressure": pressure}
            out_[key] = fit
        return out_

    if per_snapshot and len(summ) > 1 and any(len(g.members) > 1 for g in grouping.groups):
        for k, s in enumerate(summ):
            arr = _kept(contacts[k]) if contacts is not None else None
            fits(f"snapshot {k + 1}", arr, (s.normal, s.tangential), None)
    pools = []   # (group, arrays or None, marginal fits)
    groups = grouping.groups if not (per_snapshot and len(summ) == 1) else grouping.groups[:1]
    for g in _bar(groups, progress if len(groups) > 2 else False, desc="fitting", unit="group"):
        members = [summ[k] for k in g.members]
        arr = None
        if contacts is not None:
            parts = [_kept(contacts[k]) for k in g.members]
            arr = (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))
        pools.append((g, arr, fits(g.label, arr, merge_all(members), g.pressure)))
    said = []   # notes already printed (warnings, skips)
    if joint:
        said += _joint_fits(pools, summ, results, notes, mu_used, threshold, quiet)
    skipped = []
    if bayes:
        todo = [(g, arr, key) for g, arr, fs in pools for key in ("normal", "tangential")
                if _usable(fs[key], f"{g.label} {key}", "--bayes", skipped)]
        sample = _sampler()
        for g, arr, key in _bar(todo, progress, desc="posteriors", unit="fit"):
            lab = f"{g.label} {key}"
            if arr is None:      # --scheduler: the merged statistics and subsample
                f = _stats_window(summ, g, key)
            else:
                f = arr[0] if key == "normal" else arr[1]
            try:
                idata = sample("maxent", f, threshold=threshold if key == "normal" else None,
                               progress=False, log_likelihood=False)
            except MaxforceError as e:
                skipped.append(f"--bayes: {lab} not sampled ({getattr(e, 'reason', '')}: {e})")
                continue
            results[lab]["posterior"] = idata
            results[f"{lab}: posterior"] = idata
    if compare:
        todo = [(g, arr) for g, arr, fs in pools
                if _usable(fs["normal"], f"{g.label} normal", "--compare", skipped)]
        comparer = _comparer()
        for g, arr in _bar(todo, progress, desc="forms compared", unit="group"):
            try:
                if arr is None:      # --scheduler: windows of the merged statistics
                    st, sa = merge_inference([summ[k] for k in g.members])
                    res = comparer(stats_windows(st, sa.get("normal")), list(compared))
                else:
                    res = comparer(arr[0], threshold=threshold)
                results[f"{g.label}: forms compared" if len(pools) > 1 else "comparison"] = res
            except MaxforceError as e:
                skipped.append(f"--compare: {g.label} not compared ({getattr(e, 'reason', '')}: {e})")
        if joint and mu_used is not None:
            from .contacts import Contacts
            for g, arr, fs in _bar(pools, progress, desc="joint families compared",
                                   unit="group"):
                if arr is not None and not isinstance(fs["normal"], Exception):
                    _compare_joints(g.label if len(pools) > 1 else None,
                                    Contacts(fn=arr[0], ft=arr[1], mu=mu_used), results,
                                    comparer, threshold=threshold, notes=skipped)
    notes += skipped
    said += skipped
    for n in skipped:
        _say(quiet, f"note: {n}")
    if labels:
        results[labels[0]] = _with_notes(results[labels[0]], notes)
    if progress or (progress is None and sys.stderr.isatty()):
        print("writing the report (figures) ...", file=sys.stderr, flush=True)
    page = report(results, out, title=title or f"maxforce fit: {', '.join(_short(f) for f in files[:3])}"
                  + (f" and {len(files) - 3} more" if len(files) > 3 else ""))
    if not quiet:
        for n in notes:
            if n not in said:          # the warnings and skips were printed as they came
                print(f"note: {n}")
        print()
        _print_fit_table(results)
        print(f"\nreport: {page}")
    return results, page


#: the seed of the subsample's keys under ``--scheduler`` (mapreduce.ForceSample)
SAMPLE_SEED = 0


def _scheduler_models(notes):
    """The forms ``--compare`` compares under ``--scheduler``: the default ones with additive
    statistics (the others need the contacts: said in ``notes``)."""
    from . import families as _fams
    from .comparison import DEFAULT_MODELS

    keep = tuple(m for m in DEFAULT_MODELS if _fams.get(m).stats_type is not None)
    left = [m for m in DEFAULT_MODELS if m not in keep]
    if left:
        notes.append(f"--compare with --scheduler: {', '.join(left)} left out (no additive "
                     "statistics: the likelihood needs every contact)")
    return keep


def _stats_window(summ, g, key):
    """The maxent family's window of a group's merged statistics of component ``key``, its
    observations the merged subsample (``--scheduler --bayes``)."""
    from . import families as _fams
    from .mapreduce import merge_all, merge_inference

    members = [summ[k] for k in g.members]
    sums = merge_all(members)[0 if key == "normal" else 1]
    _, sa = merge_inference(members)
    sample = sa.get(key)
    return _fams.get("maxent").window_from_stats(
        sums, sample=None if sample is None else sample.values)


def _usable(fit, label, flag, skipped):
    """A marginal fit ``--bayes``/``--compare`` can work on; a failed one is noted and skipped."""
    if isinstance(fit, Exception):
        skipped.append(f"{flag}: {label} skipped: no maxent marginal "
                       f"({getattr(fit, 'reason', type(fit).__name__)})")
        return False
    return True


def _joint_fits(pools, summ, results, notes, mu, threshold, quiet):
    """The joint per group, into ``results``; a large Coulomb repair is warned about and noted.
    Returns the warnings printed."""
    from .jointfit import fit_joint
    from .mapreduce import fit_joint_sums, merge_all

    warned = []
    for g, arr, _ in pools:
        lab = "joint" if len(pools) == 1 else f"{g.label} joint"
        try:
            if arr is None:  # merged statistics from the cluster: numbers, no scatter
                jf = fit_joint_sums(merge_all([summ[k] for k in g.members], joint=True)[2])
                results[lab] = {"fit": jf}
            else:
                fn, ft = arr
                pos = fn > 0
                jf = fit_joint(fn[pos], ft[pos], mu, threshold=threshold, on_violation="clip",
                               boundary="allow")
                results[lab] = {"fit": jf, "fn": fn[pos], "ft": ft[pos]}
        except MaxforceError as e:
            results[f"{lab} (failed)"] = {"fit": e, "component": "joint"}
            continue
        clipped = int(jf.repairs.get("clipped", 0))
        if jf.n and clipped > CLIP_WARN_FRACTION * jf.n:
            msg = (f"{lab}: {clipped} of {jf.n} contacts ({clipped / jf.n:.1%}) had ft > mu fn "
                   f"beyond the tolerance and were put on the Coulomb edge (mu = {mu:g}); likely "
                   "causes: a wrong mu (--mu, or the deck's), normal and tangential forces in "
                   "different units or columns, or a packing not at rest (damping forces in the "
                   "total force)")
            notes.append(msg)
            warned.append(msg)
            if not quiet:
                print(f"warning: {msg}", file=sys.stderr)
    return warned


def _short(path):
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
    joints = [(lab, e["fit"]) for lab, e in results.items() if isinstance(e, dict)
              and lab.endswith("joint") and not isinstance(e.get("fit"), Exception)]
    if len(joints) == 1:
        print(joints[0][1])
    elif joints:
        print(f"\n{'joint':<34} {'n':>8}  {'lc':>18}  {'slope':>18}  {'clipped':>8}")
        for lab, j in joints:
            se = dict(zip(j.names, j.stderr))
            print(f"{lab:<34} {j.n:8d}  {j.multipliers['lc']:8.4f} ± {se.get('lc', float('nan')):7.2g}  "
                  f"{j.slope:8.4f} ± {se.get('slope', float('nan')):7.2g}  {j.repairs.get('clipped', 0):8d}"
                  + ("  (on the boundary)" if j.on_boundary else ""))


def check_number(opt, v, lo=0.0, hi=math.inf, closed_hi=False):
    """``UsageError`` unless ``v`` (when given) is a finite number in ``[lo, hi)``."""
    if v is None:
        return
    if not (math.isfinite(v) and v >= lo and (v <= hi if closed_hi else v < hi)):
        rng = f"[{lo:g}, {hi:g}{']' if closed_hi else ')'}"
        raise UsageError(f"{opt} {v!r}: must be a finite number in {rng}", option=opt, value=v)

