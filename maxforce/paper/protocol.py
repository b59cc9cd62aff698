"""The paper's protocol run and judged: the scene and its two paths (loading, unloading), every
claim of :mod:`maxforce.paper.claims` evaluated on an ensemble of runs, and each claim beside
the paper's statement with the criterion that decides it (:func:`verdicts`).

V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source file carries no arXiv id).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats

from .. import scenes
from ..ensemble import simulate_ensemble
from ..errors import MaxforceError
from .claims import (PAPER_TABLE, ClaimError, CorrelationTable, GapTable, MultiplierTable, OriginDensity,
                     SlipDivergence, _Result, correlation_vs_pressure, coulomb_gap_vs_pressure,
                     multipliers_vs_pressure, origin_density_exponent, paper_comparison,
                     slip_count_divergence)

__all__ = [
    "PAPER_PRESSURES",
    "protocol_scene",
    "split_paths",
    "PathClaims",
    "Verdict",
    "verdicts",
    "Reproduction",
    "evaluate",
    "reproduce",
]


# --------------------------------------------------------------------------- the paper's protocol
#: The pressures of the paper's simulations (Figs. sim1, comsim1, comsim2, low, probslip, result).
PAPER_PRESSURES = (0.27, 1.0, 5.0, 20.0, 35.4, 83.5)


def protocol_scene(*, n: int = 4000, top: float = 83.5, unloading: Sequence[float] = (35.4, 20.0, 5.0, 1.0, 0.27),
                   loading: Sequence[float] = (20.0, 35.4), drive: str = "servo", **changes):
    """``maxforce.scenes.paper()`` run through the paper's pressures on both paths.

    Compression through ``loading`` (ascending) to ``top`` (the loading path), then
    decompression through ``unloading`` (descending: the paper's decompression leg).
    Snapshots at every stage; ``changes`` go to ``Scene.replace`` (e.g. ``seed=3``). The
    claims need the slip-onset counts per stage, not the event log, so none is kept
    (``protocol.slip_log = 0``; an N = 4000 leg has ~2.5 million onsets, mostly in the first
    compression).
    The loading path starts at 20: from the initial gas, compressing to P = 1 takes
    ~280,000 steps at N = 500 and to 0.27 is not static after 400,000; at N = 4000 even
    P = 5 is not static after 400,000 (measured; see docs/science.md). Low pressures are
    reached by unloading, as in the paper.

    ``drive``: ``"servo"`` (default: force-controlled walls, each stage relaxed at its target)
    or ``"strain"`` (the paper's "displacing the boundary particles": fixed displacement steps
    of ``protocol.strain_step``, relaxed to static after each, a snapshot where the measured
    Love-Weber pressure crosses each target; ``protocol.drive`` of the scene, docs/driver.md).
    """
    lo = sorted(float(x) for x in loading)
    un = sorted((float(x) for x in unloading), reverse=True)
    if not un:
        raise ClaimError("protocol_scene needs at least one unloading pressure", claim="protocol_scene",
                         unloading=un)
    sc = scenes.paper(packing={"n": int(n)}, protocol={"compress": [*lo, float(top)], "decompress": un,
                                                                 "slip_log": 0, "drive": drive})
    return sc.replace(**changes) if changes else sc


def split_paths(runs) -> dict:
    """``{"loading": [...], "unloading": [...]}``: the snapshots of each run by the phase of
    their stage (the last compression stage, where unloading starts, is in both)."""
    if hasattr(runs, "runs"):
        runs = runs.runs
    out = {"loading": [], "unloading": []}
    for r in runs:
        ph = np.asarray(r.stages["phase"])
        last_c = int(np.flatnonzero(ph == "compress")[-1])
        for snap, k in zip(r.snapshots, r.snapshot_stage):
            if ph[k] == "compress":
                out["loading"].append(snap)
            if ph[k] == "decompress" or k == last_c:
                out["unloading"].append(snap)
    return out


@dataclass(frozen=True)
class PathClaims(_Result):
    """Part 1's claims on the snapshots of one path (loading or unloading)."""

    path: str
    multipliers: MultiplierTable
    correlation: CorrelationTable
    origin: OriginDensity | None
    gap: GapTable

    def __str__(self):
        parts = [f"== {self.path} path ==", str(self.multipliers), str(self.correlation)]
        if self.origin is not None:
            parts.append(str(self.origin))
        parts.append(str(self.gap))
        return "\n\n".join(parts)


def _path_claims(path, snaps, band):
    m = multipliers_vs_pressure(snaps)
    c = correlation_vs_pressure(snaps)
    o = origin_density_exponent(snaps, fits=c.joint_fits) if len(c.rows) >= 2 else None
    g = coulomb_gap_vs_pressure(snaps, band=band, fits=c.joint_fits)
    return PathClaims(path, m, c, o, g)


@dataclass(frozen=True)
class Verdict(_Result):
    """One claim of the paper beside what was measured.

    ``holds``: ``True``/``False`` where the measurement decides at the stated criterion,
    ``None`` where it cannot (no maxent marginal, a fit on the domain boundary, too few
    stages); ``criterion`` says how it was decided."""

    claim: str
    paper: str
    measured: str
    holds: bool | None
    criterion: str


def _f(v, e=None, d=3):
    if v is None or not math.isfinite(v):
        return "n/a"
    return f"{v:.{d}f}" + (f" ± {e:.2g}" if e is not None and math.isfinite(e) else "")


def _printed(v: float) -> float:
    """Half a unit of the last digit the paper printed ``v`` with (0.69 -> 0.005, 0.1 -> 0.05)."""
    txt = repr(float(v))
    return 0.5 * 10.0 ** -(len(txt.split(".")[1]) if "." in txt else 0)


def _agrees(x, e, v) -> bool:
    """``x ± e`` agrees with the paper's printed ``v``: within 2 e plus ``v``'s rounding."""
    return abs(x - v) <= 2 * e + _printed(v)


def _larger(se: float, ens_se: float) -> float:
    """The larger of a pooled s.e. and a snapshot-to-snapshot one (NaN: none, one snapshot)."""
    return max(se, ens_se if math.isfinite(ens_se) else 0.0)


def _errors(r) -> tuple[float, float]:
    """:func:`_larger` of the s.e. of ``la`` and of ``lb``."""
    return _larger(r.la_se, r.la_ens_se), _larger(r.lb_se, r.lb_ens_se)


def _table_verdicts(paths) -> list:
    out = []
    for P, comps in PAPER_TABLE.items():
        for comp, (la, lb) in comps.items():
            cells, agree = [], []
            for name, pc in paths.items():
                r = pc.multipliers.at(P, comp)
                if r is None:
                    continue
                if r.reason:
                    cells.append(f"{name}: no maxent marginal (CV {r.cv:.3f})")
                    continue
                ea, eb = _errors(r)
                ok = _agrees(r.la, ea, la) and _agrees(r.lb, eb, lb)
                cells.append(f"{name}: ({_f(r.la, ea, 2)}, {_f(r.lb, eb, 2)})")
                if ok:
                    agree.append(name)
            if not cells:
                continue
            if not agree:
                meas = "; ".join(cells) + " — agrees with neither path"
            else:
                meas = "; ".join(cells) + f" — consistent with {' and '.join(agree)}"
            out.append(Verdict(f"fit at P = {P:g}, {comp}", f"(la, lb) = ({la}, {lb})", meas,
                               bool(agree) if any("no maxent" not in c for c in cells) else None,
                               "both multipliers within 2 s.e. (the larger of pooled and snapshot-to-snapshot) "
                               "plus half the last digit the paper printed"))
    return out


def verdicts(rep) -> list:
    """Every claim of the paper beside the measurement of a :class:`Reproduction`.

    The claims are decided on the unloading path (the paper's decompression leg), the
    paper's own table on each path; returns a list of :class:`Verdict`."""
    paths = rep.paths
    pc = paths.get("unloading") or next(iter(paths.values()))
    out = []
    rows_n = sorted((r for r in pc.multipliers.rows if r.component == "normal"), key=lambda r: r.pressure)
    rows_t = sorted((r for r in pc.multipliers.rows if r.component == "tangential"), key=lambda r: r.pressure)
    if rows_n:
        lo, hi = rows_n[0], rows_n[-1]
        hm = [f"{r.pressure:.3g}: {'yes' if r.has_maximum else 'no' if r.has_maximum is not None else 'n/a'}"
              for r in rows_n]
        ok = None if lo.has_maximum is None or hi.has_maximum is None else bool(hi.has_maximum and not lo.has_maximum)
        out.append(Verdict("the normal pdf loses its maximum at low P", "maximum at high P, none at low P",
                           "interior maximum (la < 0): " + ", ".join(hm), ok,
                           "a maximum at the highest pressure and none at the lowest"))
    if rows_t:
        r = rows_t[0]
        if r.reason:
            out.append(Verdict("the tangential multipliers go to (0.97, 0.01)", "(0.97, 0.01) at P = 0.27",
                               f"P = {r.pressure:.3g}: no maxent marginal exists (CV = {r.cv:.3f} >= 1)", None,
                               "a maxent marginal needs CV < 1"))
        else:
            ea, eb = _errors(r)
            ok = _agrees(r.la, ea, 0.97) and _agrees(r.lb, eb, 0.01)
            out.append(Verdict("the tangential multipliers go to (0.97, 0.01)", "(0.97, 0.01) at P = 0.27",
                               f"P = {r.pressure:.3g}: ({_f(r.la, ea)}, {_f(r.lb, eb)}), CV = {r.cv:.3f}",
                               bool(ok), "both within 2 s.e. (the larger of pooled and snapshot-to-snapshot) "
                               "plus half the last digit the paper printed"))
    cr = pc.correlation.rows
    if cr:
        zs = [abs(r.xnxt - 1) / r.xnxt_se for r in cr if r.xnxt_se > 0]
        out.append(Verdict("<xn xt> is never 1", "never 1",
                           f"{min(r.xnxt for r in cr):.3f} to {max(r.xnxt for r in cr):.3f}; 1 is "
                           f"{min(zs):.0f} s.e. away or more" if zs else "no s.e.",
                           bool(all(r.one_excluded for r in cr)), "1 outside every 95% interval"))
        inner = [r for r in cr if not r.on_boundary]
        lcs = ", ".join(f"{r.pressure:.3g}: {_f(r.lc, r.lc_se)}{' (boundary)' if r.on_boundary else ''}" for r in cr)
        out.append(Verdict("lc is weak in P but clearly nonzero", "nonzero at every P",
                           f"lc: {lcs}", bool(all(r.lc_nonzero for r in inner)) if inner else None,
                           "0 outside the 95% interval of lc where the joint fit is interior "
                           "(no statement at a fit on the domain boundary)"))
    o = pc.origin
    if o is not None:
        out.append(Verdict("P2(0, 0; P) grows like 1/P^2", "exponent -2",
                           f"exponent {_f(o.k, o.k_se)} (chi2 {o.chi2:.3g}, dof {o.dof}); normalized p2(0,0) "
                           f"{min(o.normalized):.3g} to {max(o.normalized):.3g}",
                           o.minus_two_inside, "-2 inside k ± 1.96 s.e. (Birge-inflated), over the "
                           "pressures whose fit has a standard error"))
    g = sorted(pc.gap.rows, key=lambda r: r.pressure)
    if len(g) >= 2:
        lo, hi = g[0], g[-1]

        def err(r):  # the larger of the binomial and the snapshot-to-snapshot s.e.
            return _larger(r.mass_se, r.mass_ens_se)
        d = lo.mass - hi.mass
        se = math.hypot(err(lo), err(hi))
        by = ", ".join(f"{r.pressure:.3g}: {_f(r.mass, err(r), 4)}" for r in reversed(g))
        out.append(Verdict("P(Y) piles up at Y = 0 as P falls", "a growing peak at 0 (Figs. singplot, probslip)",
                           f"mass within {lo.band:g} <Ft> of the limit by P: {by}; "
                           f"the fitted smooth joint: {hi.mass_pred:.4f} at {hi.pressure:.3g}, "
                           f"{lo.mass_pred:.4f} at {lo.pressure:.3g}", bool(d > 2 * se),
                           "the mass at the lowest P exceeds the highest P's by > 2 s.e. (the larger "
                           "of binomial and snapshot-to-snapshot)"))
    sl = rep.slips
    if sl is not None:
        pw, lg = sl.power, sl.log
        if math.isfinite(pw.b):
            best = pw if sl.preferred == "power law" else lg
            p_fit = float(stats.chi2.sf(best.chi2, best.dof)) if best.dof > 0 else math.nan
            meas = (f"N_s({sl.pressure[-1]:.3g}) = {sl.mean[-1]:.4g} ± {sl.se[-1]:.2g} over {sl.legs} legs; "
                    f"power law b = {_f(pw.b, pw.b_se)} (chi2 {pw.chi2:.3g}, dof {pw.dof}) vs logarithm "
                    f"(chi2 {lg.chi2:.3g}, dof {lg.dof}): p = {sl.p_log:.2g}, preferred {sl.preferred}")
            if math.isfinite(p_fit) and p_fit < 1e-3:
                meas += f"; neither law fits the increments (the preferred one's chi2 p = {p_fit:.1g})"
                ok = None
            else:
                ok = bool(sl.grows and sl.preferred == "power law" and pw.b > 2 * pw.b_se)
        else:
            meas, ok = f"N_s grows at every step: {sl.grows}; {sl.note}", None
        out.append(Verdict("N_s(P) diverges (apparently) as P -> 0", "divergence (Fig. result)", meas, ok,
                           "N_s grows at every step and a power law P^-b with b > 2 s.e. beats the "
                           "logarithm (AIC); no statement when the preferred law fails its chi2 test "
                           "(p < 0.001)"))
    out += _table_verdicts(paths)
    return out


@dataclass(frozen=True)
class Reproduction(_Result):
    """Every claim of the paper evaluated on an ensemble of runs of its protocol.

    ``paths`` maps ``"loading"``/``"unloading"`` to :class:`PathClaims`; ``slips`` is the
    :class:`SlipDivergence` of the decompression legs (``None`` with ``note`` when the
    runs did not count slips); ``table`` the multipliers beside the paper's for each path."""

    n: int
    legs: int
    scene: dict
    paths: dict
    slips: SlipDivergence | None
    wall_time: float | None = None
    note: str = ""

    def verdicts(self) -> list:
        """Every claim beside the measurement: :func:`verdicts`."""
        return verdicts(self)

    def table(self) -> str:
        """The paper's multipliers (``PAPER_TABLE``) beside the measured ones on each path."""
        return paper_comparison({k: pc.multipliers for k, pc in self.paths.items()})

    def __str__(self):
        head = (f"the paper's protocol: N = {self.n}, {self.legs} independent legs"
                + (f", {self.wall_time:.0f} s wall" if self.wall_time else ""))
        parts = [head, "the paper's claims beside the measurement (unloading path):",
                 "\n".join(f"  [{ {True: 'holds', False: 'fails', None: 'n/a'}[v.holds]:>5}] {v.claim}: {v.measured}"
                           for v in self.verdicts()),
                 "marginal multipliers beside the paper's (Figs. comsim1, comsim2, low):", self.table()]
        parts += [str(pc) for pc in self.paths.values()]
        parts.append(str(self.slips) if self.slips is not None else f"N_s(P): {self.note}")
        return "\n\n".join(parts)


def evaluate(runs, *, band: float = 0.05, p_max: float | None = 35.4, scene=None,
             wall_time: float | None = None) -> Reproduction:
    """Evaluate every claim on simulated runs (an ``Ensemble`` or a sequence of ``Run``).

    ``p_max``: where ``N_s`` starts counting (the paper's average ``P_max = 35.4``; ``None``:
    each leg's first decompression stage)."""
    rl = list(runs.runs if hasattr(runs, "runs") else runs)
    if not rl:
        raise ClaimError("evaluate needs at least one run", claim="evaluate", legs=0)
    split = split_paths(rl)
    paths = {k: _path_claims(k, v, band) for k, v in split.items() if v}
    slips, note = None, ""
    try:
        slips = slip_count_divergence(rl, p_max=p_max)
    except MaxforceError as e:  # no slips measured, or no decompression leg
        note = str(e)
    sc = scene if scene is not None else rl[0].scene
    return Reproduction(sc.packing.n, len(rl), sc.to_dict(), paths, slips, wall_time, note)


def reproduce(scene=None, legs: int = 10, *, executor=None, checkpoint_dir=None, progress: bool = False,
              band: float = 0.05, p_max: float | None = 35.4) -> Reproduction:
    """Run the paper's protocol as ``legs`` independent packings through
    :func:`~maxforce.simulate_ensemble` and evaluate every claim.

    Parameters
    ----------
    scene : Scene, optional
        Default :func:`protocol_scene` (N = 4000: one leg ~320 s on 2 shared cores, docs/science.md);
        e.g. ``protocol_scene(n=500, loading=(20.0,), unloading=(20.0, 1.0, 0.27))`` for a reduced run.
    legs : int
        Independent runs (the paper averages 10 decompression legs).
    executor, checkpoint_dir, progress
        As for :func:`~maxforce.simulate_ensemble` (local processes, a dask ``Client``;
        per-run checkpoints so an interrupted reproduction resumes).
    """
    scene = protocol_scene() if scene is None else scene
    t0 = time.perf_counter()
    ens = simulate_ensemble(scene, legs, executor, progress=progress, checkpoint_dir=checkpoint_dir)
    return evaluate(ens, band=band, p_max=p_max, scene=scene, wall_time=time.perf_counter() - t0)
