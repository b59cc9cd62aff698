"""Which snapshots are fitted together: one rule for ``maxforce fit`` and ``maxforce demo``.

Forces pooled over states at different pressures mix force scales: the pooled ``F/<F>`` is
broader than any one state's, and at a wide enough spread its coefficient of variation
passes 1, where no maxent marginal exists. So snapshots are pooled only when their states
are one state:

* **by target** (a snapshot whose ``meta["target_pressure"]`` is known: the driver's stage
  record, or a deck's target): snapshots of the same stage (``meta["phase"]``,
  ``meta["stage"]``, target) form a group, and a member whose measured pressure is more than
  :data:`POOL_RTOL` from the target (an undershoot: the packing rearranged at a fixed wall)
  is left out and counted; when none is that close all are kept (one packing's undershoot is
  still that packing's state).
* **by measured pressure** (``Contacts.pressure``, from the walls or the stress tensor):
  the rule of :func:`maxforce.paper.group_by_pressure`: in decreasing pressure, a snapshot
  joins the current group when its pressure is within :data:`POOL_RTOL` (relative) of the
  group's first (highest) member, else it starts a new group.
* **by time step**, when a snapshot's pressure is unknown: snapshots sharing a step (the
  same state read from several files) are pooled, every other step is its own group.
* **all** (``maxforce fit --pool``): every snapshot in one pool, raw, only when asked.

Snapshots without contacts are set aside (counted). Groups come in the order of their first
member (file order). :attr:`Grouping.note` says on the page how the snapshots were grouped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ArgumentError, DataError
from .paper.numbers import UNDERSHOOT_RTOL

__all__ = ["POOL_RTOL", "SnapshotGroup", "Grouping", "group_snapshots", "cluster_pressures"]

#: Snapshots are pooled when their pressures agree within this (relative): a packing whose stage
#: ended further from its target, or a state further from the group's highest, is another state.
POOL_RTOL = UNDERSHOOT_RTOL

_BY = ("auto", "pressure", "step", "all")


@dataclass(frozen=True)
class SnapshotGroup:
    """Snapshots fitted together: ``members`` and ``left_out`` index the snapshot list given
    to :func:`group_snapshots`; ``pressure`` is the members' mean measured pressure (None
    when unknown), ``target`` the stage's target when known, ``step`` the time step of a
    by-step group."""

    label: str
    members: tuple
    left_out: tuple = ()
    pressure: float | None = None
    target: float | None = None
    step: int | None = None


@dataclass(frozen=True)
class Grouping:
    """The groups, how they were made (``by``: ``"target"``, ``"pressure"``, ``"step"``,
    ``"all"``; ``"single"`` for one snapshot) and the snapshots set aside as empty."""

    groups: tuple
    by: str
    rtol: float
    empty: tuple = ()
    reason: str = ""
    span: tuple | None = None   # by "all": (lowest, highest) measured pressure pooled

    @property
    def left_out(self) -> int:
        return sum(len(g.left_out) for g in self.groups)

    @property
    def note(self) -> str:
        """One sentence for the page and the terminal: how the snapshots were grouped."""
        n = sum(len(g.members) + len(g.left_out) for g in self.groups) + len(self.empty)
        tol = f"{self.rtol:.0%}"
        k = len(self.groups)
        if self.by == "single":
            s = "one snapshot, fitted on its own"
        elif self.by == "all":
            s = (f"all {n} snapshots pooled raw into one fit, as asked (--pool), whatever their "
                 "pressures")
            lo, hi = self.span or (None, None)
            if lo and hi and hi > (1 + self.rtol) * lo:
                s += (f"; their pressures span {lo:.4g} to {hi:.4g}: pooled raw, states at "
                      "different pressures mix force scales and broaden F/<F> (a coefficient of "
                      "variation above 1 here is the pooling's, not the force law's)")
        elif self.by == "target":
            s = (f"{n} snapshots pooled per stage of the protocol at its target pressure: "
                 f"{k} group(s); a snapshot whose measured pressure is more than {tol} from its "
                 f"target is left out ({self.left_out} left out)")
        elif self.by == "pressure":
            s = (f"{n} snapshots grouped by their measured pressure: a snapshot joins a group "
                 f"when its pressure is within {tol} of the group's highest; {k} group(s), "
                 "each fitted on its own (--pool pools them all)")
        else:
            s = (f"{n} snapshots grouped by time step ({self.reason or 'pressures unknown'}): "
                 f"{k} group(s), each fitted on its own (--pool pools them all)")
        if self.empty:
            s += f"; {len(self.empty)} snapshot(s) without contacts set aside, not fitted"
        return s + "."


def _size(s) -> int:
    if hasattr(s, "normal") and hasattr(s.normal, "n"):       # a SnapshotSummary
        return int(s.normal.n + s.normal.n_excluded)
    keep = s.statistics_mask()
    return int(np.count_nonzero(keep))


def _pressure(s):
    p = getattr(s, "pressure", None)
    return float(p) if p is not None and math.isfinite(p) and p > 0 else None


def _target(s):
    t = (getattr(s, "meta", None) or {}).get("target_pressure")
    return float(t) if isinstance(t, (int, float)) and math.isfinite(t) and t > 0 else None


def cluster_pressures(pressures, rtol: float = POOL_RTOL) -> list[list[int]]:
    """Indices of ``pressures`` in clusters, by :func:`maxforce.paper.group_by_pressure`'s rule:
    in decreasing pressure (stable), an index joins the current cluster when its pressure is
    within ``rtol`` (relative) of the cluster's first, else it starts a new one."""
    p = np.asarray(pressures, float)
    clusters: list[list[int]] = []
    for k in np.argsort(-p, kind="stable"):
        if clusters and abs(p[k] / p[clusters[-1][0]] - 1) <= rtol:
            clusters[-1].append(int(k))
        else:
            clusters.append([int(k)])
    return clusters


def _fmt(p):
    return f"{p:.4g}"


def group_snapshots(snapshots, *, by: str = "auto", rtol: float = POOL_RTOL) -> Grouping:
    """Group snapshots for fitting (the rule of the module docstring).

    Parameters
    ----------
    snapshots : sequence of Contacts or SnapshotSummary
        Read ``pressure``, ``step`` and (Contacts) ``meta["target_pressure"]``, ``"stage"``,
        ``"phase"``.
    by : {"auto", "pressure", "step", "all"}
        ``"auto"``: by target or measured pressure when every snapshot with contacts has one,
        else by time step. ``"pressure"`` insists (:class:`DataError` naming the snapshot
        without a pressure); ``"all"`` pools everything.
    rtol : float
        The relative pressure tolerance (default :data:`POOL_RTOL`).

    Returns
    -------
    Grouping
    """
    if by not in _BY:
        raise ArgumentError("group_snapshots", "by", by, " or ".join(map(repr, _BY)))
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and 0 <= rtol < 1):
        raise ArgumentError("group_snapshots", "rtol", rtol, "a number in [0, 1)")
    snaps = list(snapshots)
    if not snaps:
        raise DataError("group_snapshots: no snapshots", reason="empty")
    empty = tuple(k for k, s in enumerate(snaps) if _size(s) == 0)
    live = [k for k in range(len(snaps)) if k not in set(empty)]
    if not live:     # nothing to fit: one group, so that the fit says why
        return Grouping((SnapshotGroup("all contacts", tuple(range(len(snaps)))),), "single", rtol)
    if len(live) == 1:
        k = live[0]
        return Grouping((SnapshotGroup("all contacts", (k,), pressure=_pressure(snaps[k]),
                                       target=_target(snaps[k]), step=snaps[k].step),),
                        "single", rtol, empty)
    if by == "all":
        ps = [_pressure(snaps[k]) for k in live]
        known = [q for q in ps if q is not None]
        p = float(np.mean(ps)) if len(known) == len(ps) else None
        return Grouping((SnapshotGroup("pooled", tuple(live), pressure=p),), "all", rtol, empty,
                        span=(min(known), max(known)) if known else None)
    no_p = [k for k in live if _pressure(snaps[k]) is None and _target(snaps[k]) is None]
    if no_p and by == "pressure":
        s = snaps[no_p[0]]
        raise DataError(f"snapshot {no_p[0] + 1} (step {s.step}) has no measured pressure: it cannot "
                        "be grouped by pressure; group by time step, or give the reader the volume",
                        reason="missing", missing=("pressure",), index=no_p[0])
    if no_p or by == "step":
        reason = ("asked" if by == "step" else
                  f"{len(no_p)} of {len(live)} snapshots have no measured pressure")
        return _by_step(snaps, live, rtol, empty, reason)
    groups = []
    targeted = [k for k in live if _target(snaps[k]) is not None]
    stages: dict = {}
    for k in targeted:
        m = snaps[k].meta
        stages.setdefault((m.get("phase"), m.get("stage"), _target(snaps[k])), []).append(k)
    for (phase, _stage, t), ks in stages.items():
        ok = [k for k in ks if _pressure(snaps[k]) is None or abs(_pressure(snaps[k]) / t - 1) <= rtol]
        out = [k for k in ks if k not in ok] if ok else []
        ok = ok or ks
        ps = [_pressure(snaps[k]) for k in ok]
        p = float(np.mean(ps)) if all(q is not None for q in ps) else None
        groups.append(SnapshotGroup(f"P = {_fmt(p if p is not None else t)}"
                                    + (f" ({phase})" if phase else ""), tuple(ok), tuple(out), p, t))
    rest = [k for k in live if k not in set(targeted)]
    if rest:
        for cl in cluster_pressures([_pressure(snaps[k]) for k in rest], rtol):
            ks = tuple(sorted(rest[i] for i in cl))
            p = float(np.mean([_pressure(snaps[k]) for k in ks]))
            groups.append(SnapshotGroup(f"P = {_fmt(p)}", ks, pressure=p))
    # the protocol's order: a stage's place is its first snapshot, kept or left out (a
    # stage whose first packing undershot would otherwise move to the end)
    groups = _unique_labels(sorted(groups, key=lambda g: min(g.members + g.left_out)))
    return Grouping(tuple(groups), "target" if not rest else "pressure", rtol, empty)


def _by_step(snaps, live, rtol, empty, reason):
    steps: dict = {}
    for k in live:
        st = snaps[k].step
        steps.setdefault(("step", st) if st is not None else ("index", k), []).append(k)
    groups = []
    for (kind, v), ks in steps.items():
        ps = [_pressure(snaps[k]) for k in ks]
        p = float(np.mean(ps)) if all(q is not None for q in ps) else None
        groups.append(SnapshotGroup(f"step {v}" if kind == "step" else f"snapshot {v + 1}",
                                    tuple(ks), pressure=p, step=v if kind == "step" else None))
    return Grouping(tuple(_unique_labels(groups)), "step", rtol, empty, reason)


def _unique_labels(groups):
    seen: dict = {}
    out = []
    for g in groups:
        n = seen.get(g.label, 0)
        seen[g.label] = n + 1
        if n:
            from dataclasses import replace
            g = replace(g, label=f"{g.label} #{n + 1}")
        out.append(g)
    return out
