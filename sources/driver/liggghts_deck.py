"""An equivalent LIGGGHTS 3.8 input deck for a ``hertz-mindlin`` scene (cross-checks).

"The paper" below is V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy,
"Force Distributions in Frictional Granular Media"; its contact model is Eqs. (6)-(13).

What is equivalent and what cannot be (checked against LIGGGHTS 3.8's models):

* Geometry: the same loose packing (same seed, :func:`.packing.initial_packing`) as
  spheres with centres at ``z = 0`` in a slab (LIGGGHTS 3.8 cannot combine ``dimension 2``
  with mesh walls); ``fix setforce NULL NULL 0`` keeps them in the plane. Walls are STL
  meshes; the top one is a force servo (``fix mesh/surface/stress/servo``).
* Masses: unit mass per disk via per-atom density ``6/(pi d^3)`` (``packing.density`` unset).
  Rotational inertia is a sphere's ``2/5 m r^2`` (a disk has ``1/2``): dynamics differ,
  static forces do not.
* Normal force: LIGGGHTS ``hertz`` has ``kn = 4/3 Y* sqrt(R delta)``, so ``Y* = 3/4 kn'``.
* Tangential stiffness: ``kt = 8 G* sqrt(R delta)``, which ties ``kt'/kn' = 3(1-nu)/(2-nu)``,
  between 1 (nu = 1/2) and 3/2 (nu = 0): the scene's ``kt`` must lie there (the paper's
  default ``2/7 kn'`` cannot be expressed; a ``SceneError`` says so). ``nu`` is solved from it.
* Damping: with ``physics.damping_model = "restitution"`` the scene's restitution
  coefficient is LIGGGHTS' (exact). With the paper's damping (``delta^(1/2)``; LIGGGHTS'
  goes as ``sqrt(m k) ~ delta^(1/4)``) the two are matched at the overlap of a contact
  carrying ``P_max d`` (static forces do not depend on damping).
* Coulomb: LIGGGHTS resets a slipping spring to ``mu Fn`` exactly, so the scene's
  ``slip_reset`` must be 1 (else ``SceneError``); it tests the spring force alone
  (``physics.coulomb = "spring"`` is the exact match).
* Global damping: ``fix viscous`` (translation only: ``physics.rotational_damping = false``
  is the exact match). Inertia: spheres (``physics.inertia = "sphere"``).
* Control: with ``height=`` (strain control, what the cross-check uses) the top wall moves at
  constant speed to the height a driver run ended at, then holds while the packing relaxes;
  the two codes are then compared at the same packing fraction. Without it the deck uses
  LIGGGHTS' force servo (one stage only; in our runs of LIGGGHTS 3.8 its final wall force
  did not follow ``target_val`` -- 282 for a target of 208 and 140 for 416 -- so prefer
  ``height``). Near jamming a fixed-height packing can unjam in the other code: at P = 10
  (phi = 0.808, mu = 0.1) LIGGGHTS relaxed to zero contacts; compare at P >~ 50.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from maxforce.errors import SceneError

from .packing import initial_packing

__all__ = ["write_deck", "KEYWORDS", "material", "WALLS_NOT_WRITTEN"]

#: Why the deck has flat walls only (``box.walls = "particles"`` is refused). LIGGGHTS can hold
#: wall grains as a group of atoms (``fix freeze`` for a fixed wall; ``fix move linear`` for a
#: driven one), but this deck's two readings of a wall are its mesh's: the servo
#: (``fix mesh/surface/stress/servo`` acts on a mesh, not on a group of atoms) and the wall
#: contacts' dump (``wall/gran/local``); grain walls need a displacement loop on the group and
#: the pair dump split by group, with the reader (``maxforce_sources.liggghts``) told which
#: atoms are wall grains -- not written yet.
WALLS_NOT_WRITTEN = ("the LIGGGHTS deck has flat mesh walls only: walls made of particles would be a frozen or "
                     "'fix move' group of atoms, which its servo (a mesh fix) cannot drive and its wall-contact "
                     "dump does not see; not written yet (use box.walls = 'flat' for a LIGGGHTS cross-check)")

#: compute pair/gran/local and wall/gran/local keywords written by the deck (19 columns)
KEYWORDS = "pos id force force_normal force_tangential delta"


def material(scene) -> dict:
    """LIGGGHTS material constants equivalent to the scene's Hertz-Mindlin constants."""
    ph, pk = scene.physics, scene.packing
    if ph.contact != "hertz-mindlin":
        raise SceneError("physics.contact", ph.contact, "the LIGGGHTS deck is for hertz-mindlin scenes")
    q = ph.kt_ / ph.kn
    if not (1.0 <= q <= 1.5):
        raise SceneError("physics.kt", ph.kt, f"LIGGGHTS' hertz model ties kt/kn = 3(1-nu)/(2-nu) to [1, 1.5]; "
                         f"this scene has kt/kn = {q:.4g} (set physics.kt between kn and 1.5 kn)")
    if ph.slip_reset != 1.0:
        raise SceneError("physics.slip_reset", ph.slip_reset,
                         "LIGGGHTS resets a slipping contact to mu Fn exactly; use slip_reset = 1 for a cross-check")
    if pk.density is not None:
        raise SceneError("packing.density", pk.density, "the deck uses unit masses (fix viscous); leave density unset")
    nu = (3 - 2 * q) / (3 - q)
    ystar = 0.75 * ph.kn
    young = 2 * (1 - nu ** 2) * ystar
    if ph.damping_model == "restitution":
        return {"young": young, "nu": nu, "restitution": ph.restitution, "ystar": ystar}
    # damping matched at the overlap of a contact carrying P_max d (mean pair)
    dbar = float(np.dot(pk.diameters, pk.fractions))
    reff = dbar / 4
    pmax = max(scene.stage_pressures())
    delta0 = (pmax * dbar / (ph.kn * math.sqrt(reff))) ** (2 / 3)
    gamma_paper = 0.5 * ph.gamma_n * math.sqrt(delta0 * reff)
    sn = 2 * ystar * math.sqrt(reff * delta0)
    beta = min(0.999, gamma_paper / (2 * math.sqrt(5 / 6) * math.sqrt(sn * 0.5)))
    e = math.exp(-math.pi * beta / math.sqrt(1 - beta ** 2)) if beta > 0 else 1.0
    return {"young": young, "nu": nu, "restitution": max(min(e, 1.0), 1e-6), "ystar": ystar}


def _stl(path: Path, name: str, corners):
    a, b, c, d = corners
    tri = [(a, b, c), (a, c, d)]
    with open(path, "w") as f:
        f.write(f"solid {name}\n")
        for t in tri:
            f.write("facet normal 0 0 0\nouter loop\n")
            for v in t:
                f.write(f"vertex {v[0]:.10g} {v[1]:.10g} {v[2]:.10g}\n")
            f.write("endloop\nendfacet\n")
        f.write(f"endsolid {name}\n")


def _displacements(start: float, end: float, step: float):
    """``(from, to)`` of each displacement of ``step`` from ``start`` towards ``end``, the last
    one shorter so that it lands on ``end`` (the strain protocol between two heights)."""
    n = max(1, int(math.ceil(abs(end - start) / step - 1e-9)))
    sign = 1.0 if end > start else -1.0
    pos = [start + sign * step * i for i in range(n)] + [end]
    return list(zip(pos[:-1], pos[1:]))


def write_deck(scene, directory, *, height: float | None = None, heights=None, steps: int = 50_000,
               speed: float | None = None, kp: float = 5.0, segments: int = 1,
               strain_step: float | None = None) -> Path:
    """Write ``in.maxforce``, ``data.maxforce`` and four wall meshes into ``directory``.

    Parameters
    ----------
    height : float, optional
        Strain control: move the top wall at ``speed`` (default ``min(wall_speed, 0.5)``)
        down to ``height``, then hold it and relax ``steps`` steps. Use the height a driver
        run ended at, to compare both codes at the same packing fraction. ``None``: force
        control with ``fix mesh/surface/stress/servo`` to ``P W`` (see the module notes:
        LIGGGHTS 3.8's servo did not settle at its target in our tests).
    heights : sequence of float, optional
        Strain control through several stages (loading and unloading): move the top wall
        to each height in turn at ``speed``, relax ``steps`` steps there, and dump the
        contacts of stage ``k`` to ``pair_<k>.txt`` and ``wall_<k>.txt``. Use the heights
        of a driver run's stages to compare both codes stage by stage at equal packing fraction.
    steps : int
        Relaxation steps (after the compression, with ``height``; per stage with ``heights``;
        per displacement with ``strain_step``).
    strain_step : float, optional
        With ``heights``: the strain protocol (``protocol.drive = "strain"``) -- the first
        height is reached in one move (the preparation), each later one in displacements of
        ``strain_step`` lengths (the last one shorter, landing on the height), each relaxed
        ``steps`` steps; the contacts are dumped at each height. Give the heights a driver's
        strain run reached (``run.stages["prepare_height"][0]``, then ``run.stages["height"]``)
        to replay its displacements.
    segments : int
        With ``heights``: approach each height in this many moves of equal duration, each
        covering half of the remaining distance (the last one all of it), so the wall slows
        down geometrically as the driver's servo does (1: constant speed, then an abrupt stop).

    With a preparation stage (``protocol.prepare_speed``, ``prepare_damping``) the move to the
    first height runs at that speed under that global damping (``fix viscous`` swapped before
    and after it), as a LIGGGHTS compaction does; :func:`drive_like_deck` does the same.

    Running ``liggghts -in in.maxforce`` there leaves ``pair.txt`` and ``wall.txt`` (``dump
    local`` with :data:`KEYWORDS`) and ``atoms.txt`` (``id type x y z radius``) at the
    start and at the end. Returns the input script's path.
    """
    if scene.box.walls != "flat":
        raise SceneError("box.walls", scene.box.walls, WALLS_NOT_WRITTEN)
    if height is not None and heights is not None:
        raise SceneError("heights", heights, "give height (one stage) or heights (several), not both")
    if height is None and heights is None and len(scene.stage_pressures()) != 1:
        raise SceneError("protocol", scene.stage_pressures(),
                         "under force control the LIGGGHTS deck runs one compression stage (its servo target "
                         "is fixed per fix); give height= for strain control")
    mat = material(scene)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    x, r, (w, h) = initial_packing(scene, scene.seed)
    n = r.size
    ph = scene.physics
    dt = scene.time_step()
    zt = float(r.max()) + 0.5
    lo = -2.0
    with open(d / "data.maxforce", "w") as f:
        f.write(f"maxforce scene seed {scene.seed}\n\n{n} atoms\n2 atom types\n\n")
        f.write(f"{lo - 1:.10g} {w + 3:.10g} xlo xhi\n{lo - 1:.10g} {h + 3:.10g} ylo yhi\n{-zt:.10g} {zt:.10g} zlo zhi\n\nAtoms\n\n")
        for k in range(n):
            dk = 2 * r[k]
            f.write(f"{k + 1} 1 {dk:.12g} {6 / (math.pi * dk ** 3):.12g} {x[k, 0]:.12g} {x[k, 1]:.12g} 0\n")
    ext = 1.0
    _stl(d / "bottom.stl", "bottom", [(-ext, 0, -zt), (w + ext, 0, -zt), (w + ext, 0, zt), (-ext, 0, zt)])
    _stl(d / "top.stl", "top", [(-ext, h, -zt), (w + ext, h, -zt), (w + ext, h, zt), (-ext, h, zt)])
    _stl(d / "left.stl", "left", [(0, -ext, -zt), (0, h + ext, -zt), (0, h + ext, zt), (0, -ext, zt)])
    _stl(d / "right.stl", "right", [(w, -ext, -zt), (w, h + ext, -zt), (w, h + ext, zt), (w, -ext, zt)])
    mu, muw, e = ph.mu, ph.wall_mu_, mat["restitution"]
    target = max(scene.stage_pressures()) * w
    ncol = 19
    if height is None:
        top_fix = (f"fix top all mesh/surface/stress/servo file top.stl type 2 com {w / 2:.12g} {h:.12g} 0. "
                   f"ctrlPV force axis 0. -1. 0. target_val {target:.12g} vel_max {scene.protocol.wall_speed:.12g} kp {kp:.12g}")
        runs, total = f"run {steps}", steps
    cols = " ".join(f"c_pg[{k}]" for k in range(1, ncol + 1))
    wcols = " ".join(f"c_wg[{k}]" for k in range(1, ncol + 1))
    dumps = ""
    if height is not None or heights is not None:
        hs = [height] if heights is None else [float(x) for x in heights]
        if not hs:
            raise SceneError("heights", heights, "needs at least one height")
        for x in hs:
            if not 0 < x < h:
                raise SceneError("height" if heights is None else "heights", height if heights is None else heights,
                                 f"the top wall starts at {h:.6g}; give heights between 0 and that")
        v0 = min(scene.protocol.wall_speed, 0.5) if speed is None else float(speed)
        top_fix = "fix top all mesh/surface/stress file top.stl type 2"
        parts, total, at = [], 0, h
        nseg = 1 if heights is None else int(segments)
        if nseg < 1:
            raise SceneError("segments", segments, "must be a whole number >= 1")
        prep_v, prep_d = _preparation(scene)
        for k, x in enumerate(hs):
            vk = prep_v if k == 0 and prep_v is not None else v0
            if k == 0 and prep_v is not None:      # the preparation: its own damping for the first move
                parts.append(f"unfix damp\nfix damp all viscous {prep_d:.12g}")
            if k > 0 and strain_step is not None:
                # the strain protocol: displacements of strain_step, each relaxed `steps` steps
                for a, b in _displacements(at, x, strain_step):
                    nm = max(1, int(math.ceil(abs(b - a) / vk / dt)))
                    parts.append(f"fix movetop all move/mesh mesh top linear 0. {(b - a) / (nm * dt):.15g} 0.\n"
                                 f"run {nm}\nunfix movetop\nrun {steps}")
                    total += nm + steps
                nmove = 0
            else:
                first = abs(at - x) / (2 if nseg > 1 else 1)
                nmove = max(1, int(math.ceil(first / vk / dt)))
                for m in range(nseg):
                    frac = 0.5 ** (m + 1) if m < nseg - 1 else 0.5 ** m   # of the whole distance
                    v = frac * (x - at) / (nmove * dt)                     # lands exactly on the height
                    parts.append(f"fix movetop all move/mesh mesh top linear 0. {v:.15g} 0.\nrun {nmove}\nunfix movetop")
                if k == 0 and prep_v is not None:
                    parts.append(f"unfix damp\nfix damp all viscous {ph.damping:.12g}")
                parts.append(f"run {steps}")
                nmove *= nseg
                total += steps
            if heights is not None:
                parts.append(f"dump dp{k} all local 1 pair_{k}.txt {cols}\ndump dw{k} all local 1 wall_{k}.txt {wcols}\n"
                             f"run 0\nundump dp{k}\nundump dw{k}")
            total += nmove
            at = x
        runs = "\n".join(parts)
        if heights is not None:
            dumps = "#"     # per-stage dumps above
    script = f"""# maxforce scene -> LIGGGHTS 3.8 (written by maxforce_sources.driver.liggghts_deck)
# N = {n}, mu = {mu}, wall_mu = {muw}, kn' = {ph.kn}, kt' = {ph.kt_}, target P = {max(scene.stage_pressures())}
# Y = {mat['young']:.10g}, nu = {mat['nu']:.10g} (kt/kn = {ph.kt_ / ph.kn:.6g}), e = {e:.10g}; W = {w:.10g}
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
soft_particles yes
read_data data.maxforce
neighbor {scene.accuracy.skin} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {mat['young']:.12g} {mat['young']:.12g}
fix m2 all property/global poissonsRatio peratomtype {mat['nu']:.12g} {mat['nu']:.12g}
fix m3 all property/global coefficientRestitution peratomtypepair 2 {e:.12g} {e:.12g} {e:.12g} {e:.12g}
fix m4 all property/global coefficientFriction peratomtypepair 2 {mu:.12g} {muw:.12g} {muw:.12g} {muw:.12g}
pair_style gran model hertz tangential history
pair_coeff * *
timestep {dt:.12g}
fix bottom all mesh/surface file bottom.stl type 2
fix left all mesh/surface file left.stl type 2
fix right all mesh/surface file right.stl type 2
{top_fix}
fix walls all wall/gran model hertz tangential history mesh n_meshes 4 meshes bottom left right top
fix integr all nve/sphere
fix plane all setforce NULL NULL 0.0
fix damp all viscous {ph.damping:.12g}
compute pg all pair/gran/local {KEYWORDS}
compute wg all wall/gran/local {KEYWORDS}
thermo_style custom step atoms ke f_top[2]
thermo {max(1, steps // 10)}
{dumps}dump dp all local {total} pair.txt {cols}
{dumps}dump dw all local {total} wall.txt {wcols}
dump da all custom {total} atoms.txt id type x y z radius
{runs}
"""
    p = d / "in.maxforce"
    p.write_text(script)
    return p


def _preparation(scene):
    """``(speed, damping)`` of the scene's preparation stage (``protocol.prepare_speed``,
    ``prepare_damping``; the damping defaults to ``physics.damping``), or ``(None, None)``."""
    pr = scene.protocol
    if pr.prepare_speed is None:
        return None, None
    return pr.prepare_speed, scene.physics.damping if pr.prepare_damping is None else pr.prepare_damping


def drive_like_deck(scene, heights, *, steps: int = 50_000, speed: float | None = None, segments: int = 1,
                    strain_step: float | None = None):
    """Run the driver through exactly the strain protocol :func:`write_deck` gives LIGGGHTS
    with ``heights``: the same start, the top wall moved through the same segments at the
    same speeds, held ``steps`` steps at each height; returns one ``Contacts`` per height.
    With a preparation stage (``protocol.prepare_speed``) the move to the first height runs
    at that speed under ``prepare_damping``, as the deck's (``fix viscous`` swapped around it).

    With both codes under one protocol the comparison tests the contact law, damping and
    integration alone; under the servo (``maxforce.simulate``) it also tests the protocol
    (the fraction of contacts at the Coulomb limit depends on it: docs/driver.md)."""
    from .hertz import HertzEngine
    from .protocol import _stress_pressure, to_contacts
    e = HertzEngine(scene, scene.seed)
    dt = e.dt
    v0 = min(scene.protocol.wall_speed, 0.5) if speed is None else float(speed)
    prep_v, prep_d = _preparation(scene)
    out, at = [], float(e.walls[1])
    for k, x in enumerate(float(h) for h in heights):
        vk = prep_v if k == 0 and prep_v is not None else v0
        if k > 0 and strain_step is not None:
            for a, b in _displacements(at, x, strain_step):
                nm = max(1, int(math.ceil(abs(b - a) / vk / dt)))
                e.wall_v[1] = (b - a) / (nm * dt)
                e.step(nm)
                e.wall_v[1] = 0.0
                e.walls[1] = b
                e.step(steps)
        else:
            if k == 0 and prep_v is not None:
                e._set_damping(prep_d)               # the preparation: the first move at its speed and damping
            first = abs(at - x) / (2 if segments > 1 else 1)
            nmove = max(1, int(math.ceil(first / vk / dt)))
            for m in range(segments):
                frac = 0.5 ** (m + 1) if m < segments - 1 else 0.5 ** m
                e.wall_v[1] = frac * (x - at) / (nmove * dt)
                e.step(nmove)
            e.wall_v[1] = 0.0
            e._set_damping(scene.physics.damping)
            e.walls[1] = x          # the deck's mesh lands on the height; remove the last rounding
            e.step(steps)
        table = e.compute_forces(readout=True)
        fbar = e.mean_fn()
        rec = {"static": False, "residual": e.residual(fbar), "ke": e.kinetic_energy(),
               "phi": e.packing_fraction(), "pressure_walls": e.wall_pressure(),
               "pressure_stress": _stress_pressure(table, e.area())}
        out.append(to_contacts(table, e, scene, k, "strain", math.nan, rec))
        at = x
    return out
