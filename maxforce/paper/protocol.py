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
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import scenes
from ..ensemble import simulate_ensemble
from ..errors import MaxforceError
from .claims import (ClaimError, CorrelationTable, GapTable, MultiplierTable, OriginDensity,
                     SlipDivergence, _Result, correlation_vs_pressure, coulomb_gap_vs_pressure,
                     multipliers_vs_pressure, origin_density_exponent, paper_comparison,
                     slip_count_divergence)
from .numbers import (LOADING, P_MAX, PAPER_PRESSURES, SLIP_LEG_P_MIN, SLIP_LEG_STEPS, TOP_PRESSURE,
                      UNDERSHOOT_RTOL, UNLOADING)
from .registry import Verdict, verdicts

__all__ = [
    "PAPER_PRESSURES",
    "protocol_scene",
    "slip_leg_scene",
    "undershoots",
    "split_paths",
    "PathClaims",
    "Verdict",
    "verdicts",
    "Reproduction",
    "evaluate",
    "reproduce",
]
# PAPER_PRESSURES (maxforce.paper.numbers) is re-exported here, where it was defined before


# --------------------------------------------------------------------------- the paper's protocol
def protocol_scene(*, n: int = 4000, top: float = TOP_PRESSURE, unloading: Sequence[float] = UNLOADING,
                   loading: Sequence[float] = LOADING, drive: str = "servo", walls: str = "flat", **changes):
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
    ``walls``: ``"flat"`` (default) or ``"particles"``, the paper's "side wall made of particles"
    (``box.walls``: rows of grains of the small diameter, touching, moved with the wall;
    ``box.wall_diameter``/``wall_spacing`` through ``changes``).
    """
    lo = sorted(float(x) for x in loading)
    un = sorted((float(x) for x in unloading), reverse=True)
    if not un:
        raise ClaimError("protocol_scene needs at least one unloading pressure", claim="protocol_scene",
                         unloading=un)
    sc = scenes.paper(packing={"n": int(n)}, protocol={"compress": [*lo, float(top)], "decompress": un,
                                                                 "slip_log": 0, "drive": drive},
                      box={"walls": walls})
    return sc.replace(**changes) if changes else sc


def slip_leg_scene(*, n: int = 4000, p_max: float = P_MAX, steps: int = SLIP_LEG_STEPS,
                   p_min: float = SLIP_LEG_P_MIN, loading: Sequence[float] = (), drive: str = "servo",
                   **changes):
    """The paper's slip-count leg (Fig. "result"): loaded to the maximum ``p_max`` (the paper's
    ``P_max = 35.4``), then decompressed in ``steps`` geometric steps down to ``p_min``.

    ``N_s`` is counted from the *loaded* maximum, as the paper does: the leg's top is the
    state the compression reached, not a state unloaded from a higher pressure (as in
    :func:`protocol_scene`, whose 35.4 is passed on the way down from 83.5). ``loading``:
    compression stages below ``p_max`` (ascending; default none, straight from the gas).
    The N_s criterion (:mod:`maxforce.paper.registry`) needs at least
    ``MIN_STEPS_BELOW_PMAX = 8`` stages below ``P_max``; ``steps`` below that is refused.
    Only the loaded maximum is read out as a snapshot (the claim needs the slip-onset counts per
    stage, kept for every stage; no onset log). ``drive`` and ``changes`` as for
    :func:`protocol_scene`.
    """
    from .registry import MIN_STEPS_BELOW_PMAX
    if int(steps) != steps or steps < MIN_STEPS_BELOW_PMAX:
        raise ClaimError(f"slip_leg_scene needs at least {MIN_STEPS_BELOW_PMAX} decompression stages below "
                         f"P_max (the N_s criterion); got steps = {steps!r}", claim="slip_leg_scene", steps=steps)
    if not 0 < p_min < p_max:
        raise ClaimError(f"slip_leg_scene needs 0 < p_min < p_max; got p_min = {p_min!r}, p_max = {p_max!r}",
                         claim="slip_leg_scene", p_min=p_min, p_max=p_max)
    lo = sorted(float(x) for x in loading)
    if lo and lo[-1] >= p_max:
        raise ClaimError(f"slip_leg_scene: the loading stages {lo} must lie below p_max = {p_max:g}",
                         claim="slip_leg_scene", loading=lo, p_max=p_max)
    sc = scenes.paper(packing={"n": int(n)},
                      protocol={"compress": [*lo, float(p_max)], "decompress_steps": int(steps),
                                "p_min": float(p_min), "snapshot_at": [float(p_max)], "slip_log": 0,
                                "drive": drive})
    return sc.replace(**changes) if changes else sc


def undershoots(runs, rtol: float = UNDERSHOOT_RTOL) -> tuple[list, int]:
    """Which snapshots count, by the demo's pooling rule (``maxforce.cli``'s): a snapshot that
    ended more than ``rtol`` (relative) from its stage's target (an undershoot: the packing
    rearranged at a fixed wall) is another state and is left out of that stage's pool,
    unless no run reached the target there (one packing's undershoot is still that packing's
    state). Returns ``(keep, n_left_out)``, ``keep[i]`` a set of snapshot indices of run ``i``."""
    if hasattr(runs, "runs"):
        runs = runs.runs
    runs = list(runs)
    keep = [set(range(len(r.snapshots))) for r in runs]
    left = 0
    n_snap = max((len(r.snapshots) for r in runs), default=0)
    for k in range(n_snap):
        near = []
        for i, r in enumerate(runs):
            if k >= len(r.snapshots):
                continue
            target = float(np.asarray(r.stages["target"])[r.snapshot_stage[k]])
            p = r.snapshots[k].pressure
            near.append((i, p is not None and abs(p / target - 1) <= rtol))
        if any(ok for _, ok in near):
            for i, ok in near:
                if not ok:
                    keep[i].discard(k)
                    left += 1
    return keep, left


def split_paths(runs, *, keep=None) -> dict:
    """``{"loading": [...], "unloading": [...]}``: the snapshots of each run by the phase of
    their stage (the last compression stage, where unloading starts, is in both). ``keep``
    (from :func:`undershoots`): per run, the snapshot indices to use (default all)."""
    if hasattr(runs, "runs"):
        runs = runs.runs
    out = {"loading": [], "unloading": []}
    for i, r in enumerate(runs):
        ph = np.asarray(r.stages["phase"])
        last_c = int(np.flatnonzero(ph == "compress")[-1])
        for j, (snap, k) in enumerate(zip(r.snapshots, r.snapshot_stage)):
            if keep is not None and j not in keep[i]:
                continue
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


def _path_claims(path, snaps, band, lc_test=0):
    m = multipliers_vs_pressure(snaps)
    c = correlation_vs_pressure(snaps, lc_test=lc_test)
    o = (origin_density_exponent(snaps, fits=c.joint_fits, part_fits=c.part_fits)
         if len(c.rows) >= 2 else None)
    g = coulomb_gap_vs_pressure(snaps, band=band, fits=c.joint_fits)
    return PathClaims(path, m, c, o, g)


@dataclass(frozen=True)
class Reproduction(_Result):
    """Every claim of the paper evaluated on an ensemble of runs of its protocol.

    ``paths`` maps ``"loading"``/``"unloading"`` to :class:`PathClaims`; ``slips`` is the
    :class:`SlipDivergence` of the decompression legs (``None`` with ``note`` when the
    runs did not count slips), from the legs named in ``slip_protocol`` (the loaded-maximum legs
    of :func:`slip_leg_scene`, or the main protocol's unloading path); ``table`` the multipliers beside the paper's for each path;
    ``undershoots`` the snapshots left out by :func:`undershoots`; ``lc_test`` the bootstrap
    replicates of the ``lc = 0`` test (0: not run)."""

    n: int
    legs: int
    scene: dict
    paths: dict
    slips: SlipDivergence | None
    wall_time: float | None = None
    note: str = ""
    undershoots: int = 0
    lc_test: int = 0
    slip_protocol: str = ""

    def verdicts(self) -> list:
        """Every claim beside the measurement: :func:`verdicts`."""
        return verdicts(self)

    def table(self) -> str:
        """The paper's multipliers (``PAPER_TABLE``) beside the measured ones on each path."""
        return paper_comparison({k: pc.multipliers for k, pc in self.paths.items()})

    def __str__(self):
        head = (f"the paper's protocol: N = {self.n}, {self.legs} independent legs"
                + (f", {self.wall_time:.0f} s wall" if self.wall_time else "")
                + (f"; {self.undershoots} undershoot snapshot(s) (more than {UNDERSHOOT_RTOL:.0%} from "
                   "their target) left out" if self.undershoots else ""))
        parts = [head, "the paper's claims beside the measurement (unloading path):",
                 "\n".join(f"  [{ {True: 'holds', False: 'fails', None: 'n/a'}[v.holds]:>5}] {v.claim}: {v.measured}"
                           for v in self.verdicts()),
                 "marginal multipliers beside the paper's (Figs. comsim1, comsim2, low):", self.table()]
        parts += [str(pc) for pc in self.paths.values()]
        if self.slips is not None:
            parts.append((f"N_s(P) on {self.slip_protocol}:\n" if self.slip_protocol else "") + str(self.slips))
        else:
            parts.append(f"N_s(P): {self.note}")
        return "\n\n".join(parts)


def evaluate(runs, *, band: float = 0.05, p_max: float | None = P_MAX, scene=None,
             wall_time: float | None = None, lc_test: int = 19,
             undershoot_rtol: float | None = UNDERSHOOT_RTOL, slip_legs=None) -> Reproduction:
    """Evaluate every claim on simulated runs (an ``Ensemble`` or a sequence of ``Run``).

    ``p_max``: where ``N_s`` starts counting (the paper's average ``P_max = 35.4``; ``None``:
    each leg's first decompression stage). ``lc_test``: bootstrap replicates of the test of
    ``lc = 0`` on the unloading path (:func:`~maxforce.paper.criteria.lc_lr_test`; 0: none).
    ``undershoot_rtol``: snapshots more than this from their stage's target are left out
    (:func:`undershoots`, the demo's rule) and counted; ``None`` keeps every snapshot.
    ``slip_legs``: separate decompression legs from a *loaded* maximum (runs of
    :func:`slip_leg_scene`, an ``Ensemble`` or a sequence of ``Run``) for the ``N_s`` claim, counted
    from each leg's own maximum (``p_max`` then applies only without them); ``None``: ``N_s`` on
    the unloading path of ``runs``, counted from ``p_max``."""
    rl = list(runs.runs if hasattr(runs, "runs") else runs)
    if not rl:
        raise ClaimError("evaluate needs at least one run", claim="evaluate", legs=0)
    keep, left = (None, 0) if undershoot_rtol is None else undershoots(rl, undershoot_rtol)
    split = split_paths(rl, keep=keep)
    paths = {k: _path_claims(k, v, band, lc_test if k == "unloading" else 0) for k, v in split.items() if v}
    slips, note = None, ""
    if slip_legs is not None:
        sl = list(slip_legs.runs if hasattr(slip_legs, "runs") else slip_legs)
        top = max(sl[0].scene.protocol.compress) if sl and hasattr(sl[0], "scene") else math.nan
        where = (f"{len(sl)} separate legs from the loaded maximum P = {top:g} "
                 f"(N = {sl[0].scene.packing.n})" if sl and hasattr(sl[0], "scene") else f"{len(sl)} separate legs")
        legs_p = (sl, None)
    else:
        where = (f"the unloading path, counted from P_max = {p_max:g}" if p_max is not None
                 else "the unloading path, from its first stage")
        legs_p = (rl, p_max)
    try:
        slips = slip_count_divergence(legs_p[0], p_max=legs_p[1])
    except MaxforceError as e:  # no slips measured, or no decompression leg
        note = str(e)
    sc = scene if scene is not None else rl[0].scene
    return Reproduction(sc.packing.n, len(rl), sc.to_dict(), paths, slips, wall_time, note, left,
                        int(lc_test) if "unloading" in paths else 0, where)


def reproduce(scene=None, legs: int = 10, *, executor=None, checkpoint_dir=None, progress: bool = False,
              band: float = 0.05, p_max: float | None = P_MAX, lc_test: int = 19, slip_scene=None,
              slip_legs: int | None = None) -> Reproduction:
    """Run the paper's protocol as ``legs`` independent packings through
    :func:`~maxforce.simulate_ensemble` and evaluate every claim.

    Parameters
    ----------
    scene : Scene, optional
        Default :func:`protocol_scene` (N = 4000: one leg ~320 s on 2 shared cores, docs/science.md);
        e.g. ``protocol_scene(n=500, loading=(20.0,), unloading=(20.0, 1.0, 0.27))`` for a reduced run.
    legs : int
        Independent runs (the paper averages 10 decompression legs).
    lc_test
        Bootstrap replicates of the test of ``lc = 0`` (:func:`evaluate`).
    executor, checkpoint_dir, progress
        As for :func:`~maxforce.simulate_ensemble` (local processes, a dask ``Client``;
        per-run checkpoints so an interrupted reproduction resumes).
    slip_scene : Scene or True, optional
        The ``N_s`` claim on separate legs from a *loaded* maximum, as the paper counts it:
        a :func:`slip_leg_scene` (``True``: ``slip_leg_scene`` at the scene's N and drive),
        run as ``slip_legs`` (default ``legs``) further packings; ``None``: ``N_s`` on the
        unloading path of ``scene`` from ``p_max``.
    """
    scene = protocol_scene() if scene is None else scene
    if slip_scene is True:
        slip_scene = slip_leg_scene(n=scene.packing.n, drive=scene.protocol.drive, seed=scene.seed + 1)
    t0 = time.perf_counter()
    ens = simulate_ensemble(scene, legs, executor, progress=progress, checkpoint_dir=checkpoint_dir)
    sl = None
    if slip_scene is not None:
        ck = None if checkpoint_dir is None else Path(checkpoint_dir) / "slip_legs"
        sl = simulate_ensemble(slip_scene, legs if slip_legs is None else int(slip_legs), executor,
                               progress=progress, checkpoint_dir=ck)
    return evaluate(ens, band=band, p_max=p_max, scene=scene, wall_time=time.perf_counter() - t0,
                    lc_test=lc_test, slip_legs=sl)
