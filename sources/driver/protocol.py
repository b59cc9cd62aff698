"""The compression / decompression protocol: stage by stage, relax to static, read out.

Engine-agnostic: an engine has ``relax(target) -> record``, ``compute_forces(readout=True)
-> table``, ``area()``, ``wall_pressure()``, ``state()``/``set_state()`` and ``cost``.
Checkpoints (``checkpoint=path``, :mod:`.checkpoint`: data only, no pickles) are written
after every stage (atomically) and a run given an existing checkpoint of the same scene
and seed resumes after its last completed stage.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from maxforce.contacts import Contacts, Provenance
from maxforce.ensemble import Run
from maxforce.errors import NotStaticWarning

from . import checkpoint as _ckpt
from .measures import love_weber_pressure, state_measures

__all__ = ["make_engine", "simulate", "iter_stages", "to_contacts", "SlipLogFullWarning"]


class SlipLogFullWarning(UserWarning):
    """The slip-onset log reached ``protocol.slip_log`` rows; the per-stage counts are
    complete, the ``(step, i, j)`` log is not (raise ``protocol.slip_log``)."""


def make_engine(scene, seed=None):
    seed = scene.seed if seed is None else seed
    if scene.physics.contact == "hertz-mindlin":
        from .hertz import HertzEngine
        return HertzEngine(scene, seed)
    from .rigid import RigidEngine
    return RigidEngine(scene, seed)


def to_contacts(table: dict, engine, scene, stage: int, phase: str, target: float, record: dict) -> Contacts:
    """The one place a driver snapshot becomes a ``maxforce.Contacts``."""
    meas = set(scene.measure)
    stress = "stress" in meas
    opts = {
        "stage": stage, "phase": phase, "target_pressure": target,
        "static": bool(record["static"]), "residual": float(record["residual"]), "ke": float(record["ke"]),
        "phi": float(record["phi"]), "contact": scene.physics.contact, "seed": scene.seed,
    }
    if "walls" in meas:
        opts["pressure_walls"] = float(record["pressure_walls"])
    if stress:
        opts["pressure_stress"] = float(record["pressure_stress"])
    # the dimensionless state, measured from this table (docs/driver.md, "Snapshots")
    rigid = scene.physics.contact == "rigid"
    opts.update(state_measures(table, n=scene.packing.n, area=engine.area(), phi=record["phi"],
                               kn=None if rigid else scene.physics.kn, d=min(scene.packing.diameters)))
    keep_vectors = stress or "forces" in meas
    return Contacts(
        fn=table["fn"], ft=table["ft"], i=table["i"], j=table["j"], wall=table["wall"],
        branch=table["branch"] if keep_vectors else None,
        point=table["point"] if keep_vectors else None,
        force=table["force"] if keep_vectors else None,
        mu_contact=table["mu_contact"], sliding=table["sliding"],
        # the overlaps; with walls made of particles, the wall grain of each wall contact (-1: a pair)
        extra={k: table[k] for k in ("delta", "wall_grain") if k in table},
        step=engine.step_count, time=engine.time,
        pressure=None if stress else (float(record["pressure_walls"]) if "walls" in meas else None),
        volume=engine.area() if stress else None,
        mu=scene.physics.mu, units={},
        meta={k: v for k, v in opts.items() if k not in ("contact", "seed")}, provenance=Provenance("driver", options={k: opts[k] for k in ("contact", "seed")},
                              notes=(f"{scene.physics.contact} contacts; walls are j = 0 bottom, 1 top, 2 left, 3 right",)),
    )


def _stress_pressure(table, area):
    return love_weber_pressure(table["branch"], table["force"], area)


def iter_stages(scene, *, engine=None, progress=False, checkpoint=None):
    """Yield ``(stage index, record, Contacts or None)`` as the protocol runs."""
    engine = make_engine(scene) if engine is None else engine
    stages = scene.stages()
    done = 0
    ck = Path(checkpoint) if checkpoint is not None else None
    out = []
    if ck is not None and ck.exists():
        done, state, out = _ckpt.read(ck, scene, template=engine.state())
        if state:                   # also when every stage is done: the slip log, the costs
            engine.set_state(state)
        for k, rec, snap in out:
            yield k, rec, snap
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(stages), initial=done, desc=f"{scene.physics.contact} N={scene.packing.n}", unit="stage")
    try:
        for k in range(done, len(stages)):
            phase, target = stages[k]
            rec = engine.relax(target)
            rec.update(phase=phase, target=target)
            if rec.get("undershoot"):
                warnings.warn(NotStaticWarning(
                    f"stage {k} ({phase} to P = {target:g}): the pressure fell to {rec['pressure_walls']:.4g} "
                    f"below the target (tol {scene.accuracy.pressure_tol:g}) and the walls do not re-compress "
                    f"while decompressing; raise protocol.servo_crossings or protocol.ramp_crossings"), stacklevel=3)
            elif not rec["static"]:
                warnings.warn(NotStaticWarning(
                    f"stage {k} ({phase} to P = {target:g}) not static after {rec['steps']} steps: "
                    f"residual {rec['residual']:.3g} (tol {scene.accuracy.force_tol:g}), kinetic energy "
                    f"{rec['ke']:.3g} (tol {scene.accuracy.ke_tol:g}); raise accuracy.max_steps"), stacklevel=3)
            snap = None
            table = None
            if scene.snapshot_stage(target) or "stress" in scene.measure:
                table = engine.compute_forces(readout=True)
            rec["pressure_stress"] = _stress_pressure(table, engine.area()) if "stress" in scene.measure else math.nan
            if scene.snapshot_stage(target):
                snap = to_contacts(table, engine, scene, k, phase, target, rec)
            if "slips" not in scene.measure:
                rec["slips"] = rec["wall_slips"] = -1
                rec["slip_distance"] = rec["slip_work"] = math.nan
                rec["capped"] = -1
            if ck is not None:
                out.append((k, rec, snap))
                _ckpt.write(ck, scene, k + 1, engine.state(), out)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(P=f"{rec['pressure_walls']:.3g}", phi=f"{rec['phi']:.3f}")
            yield k, rec, snap
    finally:
        if bar is not None:
            bar.close()


_FIELDS = ("phase", "target", "pressure_walls", "pressure_stress", "phi", "slips", "wall_slips",
           "steps", "dt", "static", "residual", "ke",
           # servo and slip diagnostics (hertz-mindlin; NaN / False for the rigid model)
           "pressure_top", "undershoot", "servo_v_min", "servo_v_max", "p_min", "p_max",
           "slip_distance", "slip_work", "capped",
           # the preparation stage and the strain drive (0 / NaN where they do not apply)
           "prepare_steps", "strain_steps", "pressure_before",
           # the top wall's height above the bottom at the end of the stage / of the preparation
           "height", "prepare_height")
_DEFAULTS = {"undershoot": False, "prepare_steps": 0, "strain_steps": 0}


def simulate(scene, *, progress=False, checkpoint=None) -> Run:
    """Run ``scene`` through its protocol; see ``maxforce.simulate``."""
    recs, snaps, where = [], [], []
    engine = make_engine(scene)
    for k, rec, snap in iter_stages(scene, engine=engine, progress=progress, checkpoint=checkpoint):
        recs.append(rec)
        if snap is not None:
            snaps.append(snap)
            where.append(k)
    stages = {f: np.array([r.get(f, _DEFAULTS.get(f, math.nan)) for r in recs]) for f in _FIELDS}
    events = None
    if "slips" in scene.measure and hasattr(engine, "events"):
        events = np.concatenate(engine.events) if engine.events else np.zeros((0, 3), np.int64)
        total = int(stages["slips"].sum())
        if events.shape[0] < total and scene.protocol.slip_log > 0:
            warnings.warn(SlipLogFullWarning(
                f"slip log full: {events.shape[0]} of {total} slip onsets logged (protocol.slip_log = "
                f"{scene.protocol.slip_log}); the counts per stage are complete; raise protocol.slip_log "
                "for the full log"), stacklevel=2)
    cost = dict(engine.cost)
    if events is not None:
        cost["slip_log_dropped"] = int(stages["slips"].sum()) - events.shape[0]
    return Run(scene=scene, stages=stages, snapshots=snaps, snapshot_stage=tuple(where),
               events=events, cost=cost)
