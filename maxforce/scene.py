"""``Scene``: an engine-independent description of a frictional-compression experiment.

A scene declares the packing, the box, the contact physics, the protocol (compress to
pressures, then decompress), what to measure and how accurately, and a seed. It is
immutable, validated field by field on construction (a :class:`~maxforce.errors.SceneError`
names the field and the reason), reads and writes TOML, and derives the set of
*effects* a simulation of it must compute (:attr:`Scene.effects`): a driver computes
those and nothing else.

The model is the one of the source paper's "Numerical Simulations" section: 2D
bidisperse disks (diameters 1 and 1.4, unit mass), uniaxial compression between walls,
Hertzian normal force and Mindlin tangential spring with history, each force with a
viscoelastic damping term scaled by ``sqrt(delta R)``, a Coulomb cap ``Ft <= mu Fn``,
and on a cap event the tangential spring reset so that ``Ft = 0.8 mu Fn``:

    Fn = kn' sqrt(delta R) delta - (gamma_n'/2) sqrt(delta R) v_n
    Ft = -kt' sqrt(delta R) t - (gamma_t'/2) sqrt(delta R) v_t

with ``1/R = 1/R_i + 1/R_j`` (``R = R_i`` against a wall). Units: lengths in small
diameters, masses in particle masses (``packing.density = None`` means unit mass each,
as in the paper), so forces and pressures (force per length in 2D) are in the units
those and ``kn'`` imply.

TOML layout (every key optional; defaults are the fields' defaults)::

    seed = 0
    measure = ["forces", "stress", "walls", "slips"]
    [packing]   # n, diameters, fractions, density
    [box]       # aspect, phi0, moving, placement, number_density, walls, wall_diameter, wall_spacing
    [physics]   # contact, mu, wall_mu, kn, kt, gamma_n, gamma_t, slip_reset, damping, gravity,
                # damping_model, restitution, wall_damping, rotational_damping, inertia, coulomb
    [protocol]  # compress, decompress, decompress_steps, p_min, snapshot_at, wall_speed,
                # control, servo_crossings, ramp_crossings, slip_log, drive, strain_step,
                # prepare_speed, prepare_damping, prepare_until
    [accuracy]  # dt, dt_factor, dt_rule, iterations, ke_tol, force_tol, pressure_tol, check_every, max_steps, skin
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ._plain import plain
from .errors import ArgumentError, SceneError

__all__ = ["Scene", "Packing", "Box", "Physics", "Protocol", "Accuracy",
           "MEASUREMENTS", "CONTACT_MODELS", "DAMPING_MODELS", "CONTROLS", "DRIVES", "DT_RULES", "EFFECTS",
           "PLACEMENTS", "PAPER_NUMBER_DENSITY", "WALLS"]

#: What a scene can ask to measure.
MEASUREMENTS = ("forces", "stress", "walls", "slips")
#: The contact models.
CONTACT_MODELS = ("hertz-mindlin", "rigid")
#: Contact damping forms (``Physics.damping_model``).
DAMPING_MODELS = ("paper", "restitution")
#: What the servo controls (``Protocol.control``).
CONTROLS = ("mean", "top")
#: How the walls are driven (``Protocol.drive``): a force servo, or fixed displacement steps.
DRIVES = ("servo", "strain")
#: Initial placements (``Box.placement``): the loose gas at ``phi0``, or the paper's random
#: placement in its box at its number density.
PLACEMENTS = ("gas", "random")
#: What the walls are made of (``Box.walls``): flat frictional planes, or rows of grains (the
#: paper's "side wall made of particles", a rough wall).
WALLS = ("flat", "particles")
#: The paper's number density: 4000 disks in its 57 x 102 box ("Numerical Simulations").
PAPER_NUMBER_DENSITY = 4000 / (57 * 102)
#: How the time step follows the stages when ``accuracy.dt`` is unset (``Accuracy.dt_rule``).
DT_RULES = ("stage", "run")
#: Default servo time constant and target ramp, in elastic crossing times of the box
#: (``Protocol.servo_crossings``, ``Protocol.ramp_crossings``; measured effect in docs/driver.md).
SERVO_CROSSINGS = 15.0
RAMP_CROSSINGS = 0.0
#: Every effect a scene can call for (see ``Scene.effects``).
EFFECTS = (
    "translation",          # always: the disks move
    "rotation",             # rotational degrees of freedom (only with friction)
    "tangential_history",   # Mindlin spring per contact (hertz-mindlin with friction)
    "coulomb_cap",          # the Coulomb cap and the slip rule (any friction)
    "slip_accounting",      # counting and logging each cap event (``slips`` measured)
    "contact_readout",      # reading out the contacts at measurement points
    "stress_tensor",        # the Love-Weber stress tensor of the contacts
    "wall_readout",         # wall forces and pressures stored on each snapshot
    "servo:top",            # a force-controlled (servo) top wall
    "servo:right",          # a force-controlled (servo) right wall
    "strain:top",           # a strain-controlled top wall (fixed displacement steps)
    "strain:right",         # a strain-controlled right wall
    "preparation",          # a preparation stage with its own wall speed and damping
    "decompression",        # the decompression leg
    "gravity",              # a body force
    "particle_walls",       # walls made of grains (contacts with the wall grains instead of flat walls)
)


def _err(fld, value, reason):
    return SceneError(fld, value, reason)


def _num(fld, v, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(fld, v, f"must be a {'whole ' if integer else ''}number")
    if integer and int(v) != v:
        raise _err(fld, v, "must be a whole number")
    if not math.isfinite(v):
        raise _err(fld, v, "must be finite")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise _err(fld, v, f"must be {'>' if lo_open else '>='} {lo}")
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise _err(fld, v, f"must be {'<' if hi_open else '<='} {hi}")
    return int(v) if integer else float(v)


def _choice(fld, v, choices):
    if v not in choices:
        close = difflib.get_close_matches(str(v), choices, 1)
        raise _err(fld, v, f"must be one of {choices}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return v


def _tuple(fld, v, *, item=float):
    if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
        raise _err(fld, v, "must be a list")
    return tuple(v)


@dataclass(frozen=True)
class Packing:
    """The grains: ``n`` disks with ``diameters`` drawn in number ``fractions``.

    ``density`` is the areal mass density; ``None`` gives every disk unit mass (paper).
    """

    n: int = 300
    diameters: tuple[float, ...] = (1.0, 1.4)
    fractions: tuple[float, ...] = (0.5, 0.5)
    density: float | None = None

    def __post_init__(self):
        s = object.__setattr__
        s(self, "n", _num("packing.n", self.n, lo=2, integer=True))
        d = _tuple("packing.diameters", self.diameters)
        d = tuple(_num("packing.diameters", x, lo=0, lo_open=True) for x in d)
        if not d:
            raise _err("packing.diameters", self.diameters, "needs at least one diameter")
        f = tuple(_num("packing.fractions", x, lo=0) for x in _tuple("packing.fractions", self.fractions))
        if len(f) != len(d):
            raise _err("packing.fractions", self.fractions,
                       f"needs one fraction per diameter ({len(d)} diameters, {len(f)} fractions)")
        if abs(sum(f) - 1) > 1e-9:
            raise _err("packing.fractions", self.fractions, f"must sum to 1 (they sum to {sum(f):g})")
        s(self, "diameters", d)
        s(self, "fractions", f)
        if self.density is not None:
            s(self, "density", _num("packing.density", self.density, lo=0, lo_open=True))


@dataclass(frozen=True)
class Box:
    """The container: a rectangle of height/width ``aspect`` holding the loose packing at
    packing fraction ``phi0``; walls in ``moving`` are driven to the target pressure, by the
    servo or in displacement steps (``protocol.drive``; ``("top",)``: uniaxial, the transverse
    walls fixed).

    ``placement``: ``"gas"`` (default: random sequential addition of non-overlapping disks
    into the loose box at ``phi0``) or ``"random"`` (the paper's "placed randomly" in its
    57 x 102 box: the box holds ``number_density`` disks per unit area, ``None`` the paper's
    4000 / (57 x 102) = 0.688, i.e. 57 x 102 at N = 4000 and the same density at any N; the
    positions are uniform, then their overlaps removed by minimising the overlap energy, none
    left above 1e-6 small diameters; at the paper's bidisperse mix this is packing fraction
    0.80; ``phi0`` then does not apply).

    ``walls``: ``"flat"`` (default: four frictional planes) or ``"particles"`` (the paper's
    "side wall made of particles": each wall a straight row of grains of diameter
    ``wall_diameter`` (``None``: the packing's smallest diameter) at centre-to-centre
    ``wall_spacing`` (``None``: ``wall_diameter``, touching; from a quarter of
    ``wall_diameter`` to ``wall_diameter`` plus half the smallest bulk diameter, so that no
    grain passes between two), whose inner tips touch the wall's line: the grains sit just
    outside the box and move rigidly with their wall (servo or strain drive); their contacts
    with the bulk are Hertz-Mindlin contacts with ``wall_mu`` and count as wall contacts;
    docs/science.md, "Walls made of particles").

    Quasi-2D: the paper's box is 1.4 (the large diameter) thick, one layer of its spheres; the
    driver places disks in the plane (without the small spheres' 0.4 of play in z, which
    would let their projections overlap).
    """

    aspect: float = 102 / 57
    phi0: float = 0.45
    moving: tuple[str, ...] = ("top",)
    placement: str = "gas"
    number_density: float | None = None
    walls: str = "flat"
    wall_diameter: float | None = None
    wall_spacing: float | None = None

    def __post_init__(self):
        s = object.__setattr__
        s(self, "aspect", _num("box.aspect", self.aspect, lo=0, lo_open=True))
        s(self, "phi0", _num("box.phi0", self.phi0, lo=0, lo_open=True, hi=0.6))
        m = _tuple("box.moving", self.moving)
        bad = [w for w in m if w not in ("top", "right")]
        if bad or not m or len(set(m)) != len(m):
            raise _err("box.moving", self.moving,
                       "must list distinct walls among 'top' and 'right' (bottom and left stay fixed)")
        s(self, "moving", tuple(w for w in ("top", "right") if w in m))
        _choice("box.placement", self.placement, PLACEMENTS)
        if self.number_density is not None:
            if self.placement != "random":
                raise _err("box.number_density", self.number_density,
                           "applies to placement = 'random' only (the gas is set by box.phi0)")
            s(self, "number_density", _num("box.number_density", self.number_density, lo=0, lo_open=True))
        _choice("box.walls", self.walls, WALLS)
        for k in ("wall_diameter", "wall_spacing"):
            v = getattr(self, k)
            if v is None:
                continue
            if self.walls != "particles":
                raise _err(f"box.{k}", v, "applies to walls = 'particles' only (flat walls have no grains)")
            s(self, k, _num(f"box.{k}", v, lo=0, lo_open=True))

    def wall_grain(self, packing: "Packing") -> tuple[float, float]:
        """``(diameter, spacing)`` of the wall grains of ``walls = "particles"`` with the
        defaults resolved (the smallest diameter of ``packing``; touching)."""
        d = min(packing.diameters) if self.wall_diameter is None else self.wall_diameter
        return d, d if self.wall_spacing is None else self.wall_spacing

    @property
    def number_density_(self) -> float:
        """Disks per unit area of the initial box with ``placement = "random"`` (default the
        paper's ``PAPER_NUMBER_DENSITY``)."""
        return PAPER_NUMBER_DENSITY if self.number_density is None else self.number_density


@dataclass(frozen=True)
class Physics:
    """Contact model and constants (``kn, kt, gamma_n, gamma_t`` are the paper's primed
    constants; ``kt=None`` means ``2/7 kn``, ``gamma_t=None`` means ``gamma_n/2``,
    ``wall_mu=None`` means ``mu``). ``damping`` is the global viscous damping rate
    (force ``-damping m v``; torque ``-damping I omega`` unless ``rotational_damping`` is
    false, LIGGGHTS' ``fix viscous``).

    The choices that matter for a cross-check with LIGGGHTS (``docs/driver.md``):

    * ``damping_model``: ``"paper"`` (default; contact damping ``(gamma'/2) sqrt(delta R) v``,
      whose restitution depends on the impact speed) or ``"restitution"`` (LIGGGHTS'
      ``hertz``: damping ``2 sqrt(5/6) beta sqrt(S m*)`` with ``S_n = 3/2 kn' sqrt(delta R)``,
      ``S_t = kt' sqrt(delta R)``, ``beta = -ln e / sqrt(ln^2 e + pi^2)``: the constant
      restitution coefficient ``restitution = e``, required with this model and only there).
    * ``wall_damping``: damp wall contacts too (default) or leave them undamped.
    * ``inertia``: ``"disk"`` (``I = m r^2/2``, default) or ``"sphere"`` (``2/5 m r^2``, LIGGGHTS).
    * ``coulomb``: the Coulomb test ``|Ft| > mu Fn`` on ``"total"`` (spring + damping,
      default, the paper's reading) or on the ``"spring"`` force alone (LIGGGHTS: the damping
      term is added only to a sticking contact).
    """

    contact: str = "hertz-mindlin"
    mu: float = 0.1
    wall_mu: float | None = None
    kn: float = 2.0e5
    kt: float | None = None
    gamma_n: float = 200.0
    gamma_t: float | None = None
    slip_reset: float = 0.8
    damping: float = 1.0
    gravity: tuple[float, float] = (0.0, 0.0)
    damping_model: str = "paper"
    restitution: float | None = None
    wall_damping: bool = True
    rotational_damping: bool = True
    inertia: str = "disk"
    coulomb: str = "total"

    def __post_init__(self):
        s = object.__setattr__
        if self.contact not in CONTACT_MODELS:
            close = ([c for c in CONTACT_MODELS if str(self.contact) and c.startswith(str(self.contact).lower())]
                     or difflib.get_close_matches(str(self.contact), CONTACT_MODELS, 1))
            raise _err("physics.contact", self.contact,
                       f"must be one of {CONTACT_MODELS}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        s(self, "mu", _num("physics.mu", self.mu, lo=0))
        if self.wall_mu is not None:
            s(self, "wall_mu", _num("physics.wall_mu", self.wall_mu, lo=0))
        s(self, "kn", _num("physics.kn", self.kn, lo=0, lo_open=True))
        if self.kt is not None:
            s(self, "kt", _num("physics.kt", self.kt, lo=0, lo_open=True))
        s(self, "gamma_n", _num("physics.gamma_n", self.gamma_n, lo=0))
        if self.gamma_t is not None:
            s(self, "gamma_t", _num("physics.gamma_t", self.gamma_t, lo=0))
        s(self, "slip_reset", _num("physics.slip_reset", self.slip_reset, lo=0, hi=1))
        s(self, "damping", _num("physics.damping", self.damping, lo=0))
        g = _tuple("physics.gravity", self.gravity)
        if len(g) != 2:
            raise _err("physics.gravity", self.gravity, "must be a 2-vector [gx, gy]")
        s(self, "gravity", tuple(_num("physics.gravity", x) for x in g))
        _choice("physics.damping_model", self.damping_model, DAMPING_MODELS)
        _choice("physics.inertia", self.inertia, ("disk", "sphere"))
        _choice("physics.coulomb", self.coulomb, ("total", "spring"))
        for k in ("wall_damping", "rotational_damping"):
            if not isinstance(getattr(self, k), bool):
                raise _err(f"physics.{k}", getattr(self, k), "must be true or false")
        if self.damping_model == "restitution":
            if self.restitution is None:
                raise _err("physics.restitution", None, "damping_model = 'restitution' needs the restitution "
                           "coefficient e (0 < e <= 1), e.g. restitution = 0.5")
            s(self, "restitution", _num("physics.restitution", self.restitution, lo=0, lo_open=True, hi=1))
        elif self.restitution is not None:
            raise _err("physics.restitution", self.restitution,
                       "applies to damping_model = 'restitution' only (the paper's damping is set by gamma_n)")

    @property
    def damping_coefficient(self) -> float:
        """With ``damping_model = "restitution"``: ``2 sqrt(5/6) beta``, ``beta = -ln e /
        sqrt(ln^2 e + pi^2)`` (LIGGGHTS' hertz), the factor of ``sqrt(S m*)``; else NaN."""
        if self.damping_model != "restitution":
            return math.nan
        le = -math.log(self.restitution)
        return 2.0 * math.sqrt(5.0 / 6.0) * le / math.sqrt(le * le + math.pi ** 2)

    @property
    def kt_(self) -> float:
        return self.kn * 2.0 / 7.0 if self.kt is None else self.kt

    @property
    def gamma_t_(self) -> float:
        return self.gamma_n / 2.0 if self.gamma_t is None else self.gamma_t

    @property
    def wall_mu_(self) -> float:
        return self.mu if self.wall_mu is None else self.wall_mu


@dataclass(frozen=True)
class Protocol:
    """Compress through the ascending pressures ``compress``; then decompress through the
    descending pressures ``decompress`` or, if that is empty, in ``decompress_steps``
    geometric steps from the last compression pressure down to ``p_min``. Each stage is
    relaxed to static. ``snapshot_at``: the target pressures whose contacts are read out
    (``None``: every stage). ``wall_speed`` caps the servo walls' speed (lengths per time).

    The servo (``docs/driver.md``, "The servo"): ``control`` is the pressure it holds,
    ``"mean"`` (default: the mean stress ``(s_xx + s_yy)/2`` of the boundary stress) or
    ``"top"`` (the top wall's normal stress ``s_yy = F_top / W``, what LIGGGHTS and most
    experiments control; needs ``box.moving = ["top"]``). The wall speed is
    ``(P - P_target(t)) / (K tau)`` with ``K`` the packing's elastic stiffness seen by the wall
    and ``tau = servo_crossings`` elastic crossing times of the box; the target moves
    geometrically from the previous stage's pressure to the new one over ``ramp_crossings``
    crossing times (0: a step). In a decompression stage the walls only move outward: no
    re-compression. ``slip_log``: at most this many slip onsets are logged as
    ``(step, i, j)`` (0: none; the counts per stage are always kept).

    ``drive = "strain"`` is the paper's protocol instead of the servo (``docs/driver.md``,
    "The strain protocol"): the walls in ``box.moving`` move in fixed displacement steps of
    ``strain_step`` lengths (at most ``wall_speed``), the packing relaxes to static at fixed
    walls after each step, and a stage ends at the first static state whose Love-Weber
    pressure has crossed its target (reached or passed it: from below while compressing,
    from above while decompressing); walls only move inward while compressing and outward
    while decompressing.

    The preparation stage (before the first stage, from the loose gas): with
    ``prepare_speed`` set, the moving walls approach at that speed under the global damping
    ``prepare_damping`` (``None``: ``physics.damping``) until the wall pressure reaches
    ``prepare_until`` times the first target, as a LIGGGHTS deck compacts before it
    approaches slowly; then the first stage starts under the scene's own damping. Without
    ``prepare_speed`` the servo approaches at ``wall_speed`` (its loose approach) and the
    strain drive prepares at ``wall_speed`` under ``physics.damping``.
    """

    compress: tuple[float, ...] = (10.0,)
    decompress: tuple[float, ...] = ()
    decompress_steps: int = 0
    p_min: float | None = None
    snapshot_at: tuple[float, ...] | None = None
    wall_speed: float = 2.0
    control: str = "mean"
    servo_crossings: float = SERVO_CROSSINGS
    ramp_crossings: float = RAMP_CROSSINGS
    slip_log: int = 1_000_000
    drive: str = "servo"
    strain_step: float = 1e-3
    prepare_speed: float | None = None
    prepare_damping: float | None = None
    prepare_until: float = 0.5

    def __post_init__(self):
        s = object.__setattr__
        c = tuple(_num("protocol.compress", p, lo=0, lo_open=True) for p in _tuple("protocol.compress", self.compress))
        if not c:
            raise _err("protocol.compress", self.compress, "needs at least one pressure")
        if any(b <= a for a, b in zip(c, c[1:])):
            raise _err("protocol.compress", self.compress, "pressures must increase")
        d = tuple(_num("protocol.decompress", p, lo=0, lo_open=True) for p in _tuple("protocol.decompress", self.decompress))
        if d and (d[0] >= c[-1] or any(b >= a for a, b in zip(d, d[1:]))):
            raise _err("protocol.decompress", self.decompress,
                       f"pressures must decrease, starting below the last compression pressure {c[-1]:g}")
        s(self, "compress", c)
        s(self, "decompress", d)
        s(self, "decompress_steps", _num("protocol.decompress_steps", self.decompress_steps, lo=0, integer=True))
        if d and self.decompress_steps:
            raise _err("protocol.decompress_steps", self.decompress_steps,
                       "give either the decompress pressures or decompress_steps with p_min, not both")
        if self.decompress_steps:
            if self.p_min is None:
                raise _err("protocol.p_min", None, "decompress_steps needs p_min, the last pressure")
            s(self, "p_min", _num("protocol.p_min", self.p_min, lo=0, lo_open=True, hi=c[-1], hi_open=True))
        elif self.p_min is not None:
            s(self, "p_min", _num("protocol.p_min", self.p_min, lo=0, lo_open=True))
        if self.snapshot_at is not None:
            sa = tuple(_num("protocol.snapshot_at", p, lo=0, lo_open=True)
                       for p in _tuple("protocol.snapshot_at", self.snapshot_at))
            s(self, "snapshot_at", sa)
        s(self, "wall_speed", _num("protocol.wall_speed", self.wall_speed, lo=0, lo_open=True))
        _choice("protocol.control", self.control, CONTROLS)
        s(self, "servo_crossings", _num("protocol.servo_crossings", self.servo_crossings, lo=0, lo_open=True))
        s(self, "ramp_crossings", _num("protocol.ramp_crossings", self.ramp_crossings, lo=0))
        s(self, "slip_log", _num("protocol.slip_log", self.slip_log, lo=0, integer=True))
        _choice("protocol.drive", self.drive, DRIVES)
        s(self, "strain_step", _num("protocol.strain_step", self.strain_step, lo=0, lo_open=True))
        if self.prepare_speed is not None:
            s(self, "prepare_speed", _num("protocol.prepare_speed", self.prepare_speed, lo=0, lo_open=True))
        if self.prepare_damping is not None:
            s(self, "prepare_damping", _num("protocol.prepare_damping", self.prepare_damping, lo=0))
        s(self, "prepare_until", _num("protocol.prepare_until", self.prepare_until, lo=0, lo_open=True, hi=1))

    @property
    def decompression_pressures(self) -> tuple[float, ...]:
        if self.decompress:
            return self.decompress
        if not self.decompress_steps:
            return ()
        p0, p1, k = self.compress[-1], self.p_min, self.decompress_steps
        return tuple(p0 * (p1 / p0) ** (i / k) for i in range(1, k + 1))


@dataclass(frozen=True)
class Accuracy:
    """Accuracy knobs (each costs time: see ``docs/driver.md``).

    ``dt``: time step, fixed for the whole run (``None``: ``dt_factor`` times the Hertz
    contact period of the stiffest expected contact, per ``dt_rule``: ``"stage"``, the
    default, each stage's own from the higher of its start and target pressures;
    ``"run"``, one step for the run from the highest stage pressure; see
    :meth:`Scene.time_step`). ``iterations``: impulse-solver iterations (``rigid``).
    A stage is static when, checked every ``check_every`` steps, the kinetic energy per
    disk is below ``ke_tol * <Fn> d``, the RMS net force on the disks below
    ``force_tol * <Fn>``, and the wall pressure within ``pressure_tol`` of its target;
    a stage that is not static after ``max_steps`` is kept and flagged (with a
    ``NotStaticWarning``). ``skin``: neighbour-list skin (lengths).
    """

    dt: float | None = None
    dt_factor: float = 0.03
    dt_rule: str = "stage"
    iterations: int = 30
    ke_tol: float = 1e-8
    force_tol: float = 1e-3
    pressure_tol: float = 1e-3
    check_every: int = 100
    max_steps: int = 400_000
    skin: float = 0.3

    def __post_init__(self):
        s = object.__setattr__
        if self.dt is not None:
            s(self, "dt", _num("accuracy.dt", self.dt, lo=0, lo_open=True))
        s(self, "dt_factor", _num("accuracy.dt_factor", self.dt_factor, lo=0, lo_open=True, hi=0.2))
        _choice("accuracy.dt_rule", self.dt_rule, DT_RULES)
        s(self, "iterations", _num("accuracy.iterations", self.iterations, lo=1, integer=True))
        for k in ("ke_tol", "force_tol", "pressure_tol"):
            s(self, k, _num(f"accuracy.{k}", getattr(self, k), lo=0, lo_open=True))
        s(self, "check_every", _num("accuracy.check_every", self.check_every, lo=1, integer=True))
        s(self, "max_steps", _num("accuracy.max_steps", self.max_steps, lo=1, integer=True))
        s(self, "skin", _num("accuracy.skin", self.skin, lo=0, lo_open=True))


_SECTIONS = {"packing": Packing, "box": Box, "physics": Physics, "protocol": Protocol, "accuracy": Accuracy}


def _section(name, cls, value):
    if isinstance(value, cls):
        return value
    if not isinstance(value, Mapping):
        raise _err(name, value, f"must be a table of {cls.__name__} fields or a {cls.__name__}")
    names = [f.name for f in dataclasses.fields(cls)]
    for k in value:
        if k not in names:
            close = difflib.get_close_matches(str(k), names, 1)
            raise _err(f"{name}.{k}", value[k], f"unknown field of [{name}]"
                       + (f"; did you mean {close[0]!r}?" if close else f"; known: {', '.join(names)}"))
    return cls(**value)


@dataclass(frozen=True)
class Scene:
    """A frictional-compression experiment, independent of the engine that runs it.

    Parameters
    ----------
    packing, box, physics, protocol, accuracy : section objects or mappings
        See :class:`Packing`, :class:`Box`, :class:`Physics`, :class:`Protocol`,
        :class:`Accuracy`; a mapping is validated into the section.
    measure : sequence of str
        Any of ``"forces"`` (contact forces per snapshot), ``"stress"`` (stress tensor),
        ``"walls"`` (wall forces and pressure), ``"slips"`` (count every Coulomb cap event).
    seed : int
        Seed of the initial configuration; ensembles derive theirs from it.

    Raises
    ------
    SceneError
        Naming the field and the reason, for a bad value or an impossible request
        (``slips`` or a pressure dependence with ``rigid`` contacts, ``slips`` without
        friction, ...).

    Examples
    --------
    >>> import maxforce
    >>> s = maxforce.Scene(packing={"n": 200}, protocol={"compress": [5.0]})
    >>> "rotation" in s.effects
    True
    """

    packing: Packing = field(default_factory=Packing)
    box: Box = field(default_factory=Box)
    physics: Physics = field(default_factory=Physics)
    protocol: Protocol = field(default_factory=Protocol)
    measure: tuple[str, ...] = ("forces", "stress", "walls")
    accuracy: Accuracy = field(default_factory=Accuracy)
    seed: int = 0

    def __post_init__(self):
        s = object.__setattr__
        for name, cls in _SECTIONS.items():
            s(self, name, _section(name, cls, getattr(self, name)))
        m = _tuple("measure", self.measure)
        bad = [x for x in m if x not in MEASUREMENTS]
        if bad:
            raise _err("measure", self.measure, f"unknown measurement {bad[0]!r}; choose from {MEASUREMENTS}")
        s(self, "measure", tuple(x for x in MEASUREMENTS if x in m))
        s(self, "seed", _num("seed", self.seed, lo=0, integer=True))
        self._check_consistency()

    # ---------------------------------------------------------------- consistency
    def _check_consistency(self):
        ph, pr = self.physics, self.protocol
        if ph.contact == "rigid":
            why = "rigid contacts are scale-free (pressure only sets the time scale); use hertz-mindlin"
            if "slips" in self.measure:
                raise _err("measure", self.measure,
                           "slips with contact='rigid': rigid 'slips' on unloading are solver "
                           "re-equilibration, not physics; " + why)
            if len(pr.compress) > 1:
                raise _err("protocol.compress", pr.compress, "a pressure dependence with contact='rigid': " + why)
            if pr.decompression_pressures:
                raise _err("protocol.decompress", pr.decompress or pr.decompress_steps,
                           "decompression with contact='rigid': " + why)
            if ph.gravity != (0.0, 0.0):
                raise _err("physics.gravity", ph.gravity, "gravity with contact='rigid' is not supported; use hertz-mindlin")
            if len(self.box.moving) > 1:
                raise _err("box.moving", self.box.moving, "contact='rigid' supports a servo top wall only")
            if ph.mu == 0 and ph.wall_mu_ > 0:
                raise _err("physics.wall_mu", ph.wall_mu, "contact='rigid' combines friction as a product "
                           "(pymunk), so frictional walls need physics.mu > 0")
        if pr.drive == "strain" and ph.contact != "hertz-mindlin":
            raise _err("protocol.drive", pr.drive, "the strain drive steps the walls and relaxes a soft packing; "
                       "it needs contact = 'hertz-mindlin'")
        if pr.drive == "strain" and pr.control != "mean":
            raise _err("protocol.control", pr.control, "the strain drive measures the Love-Weber pressure of the "
                       "contacts; control = 'top' applies to the servo only")
        if ph.contact == "rigid" and (pr.prepare_speed is not None or pr.prepare_damping is not None):
            raise _err("protocol.prepare_speed", pr.prepare_speed, "a preparation stage applies to "
                       "contact = 'hertz-mindlin' only")
        if pr.prepare_damping is not None and pr.prepare_speed is None:
            raise _err("protocol.prepare_damping", pr.prepare_damping, "a preparation damping needs the "
                       "preparation's wall speed, protocol.prepare_speed")
        if self.box.walls == "particles":
            if ph.contact != "hertz-mindlin":
                raise _err("box.walls", self.box.walls, "walls made of particles need contact = 'hertz-mindlin' "
                           "(their grains are Hertz-Mindlin contacts; the rigid engine has flat walls only)")
            dw, sp = self.box.wall_grain(self.packing)
            dmin = min(self.packing.diameters)
            if sp > dw + 0.5 * dmin:
                raise _err("box.wall_spacing", self.box.wall_spacing,
                           f"wall grains of diameter {dw:g} at spacing {sp:g} leave gaps of {sp - dw:g}: at most half "
                           f"the smallest bulk diameter ({0.5 * dmin:g}) so that no grain passes; lower it")
            if sp < 0.25 * dw:
                raise _err("box.wall_spacing", self.box.wall_spacing,
                           f"wall grains of diameter {dw:g} at spacing {sp:g}: at least a quarter of the wall "
                           f"diameter ({0.25 * dw:g}; closer rows are a flat wall with many more contacts)")
        if pr.control == "top" and self.box.moving != ("top",):
            raise _err("protocol.control", pr.control, f"'top' controls the top wall's normal stress; it needs "
                       f"box.moving = ['top'] (got {list(self.box.moving)}); use control = 'mean'")
        if ph.contact == "rigid":
            for k, default in (("damping_model", "paper"), ("inertia", "disk"), ("coulomb", "total"),
                               ("wall_damping", True), ("rotational_damping", True)):
                if getattr(ph, k) != default:
                    raise _err(f"physics.{k}", getattr(ph, k), "applies to contact = 'hertz-mindlin' only "
                               "(pymunk's impulse solver has its own contact law)")
            if pr.control != "mean":
                raise _err("protocol.control", pr.control, "contact='rigid' holds the mean wall pressure only")
        if "slips" in self.measure:
            if ph.mu == 0:
                raise _err("measure", self.measure, "slips with physics.mu = 0: frictionless contacts cannot slip")
            if not pr.decompression_pressures and len(pr.compress) < 2:
                pass  # slips during compression are still counted
        if pr.snapshot_at is not None:
            stages = set(self.stage_pressures())
            for p in pr.snapshot_at:
                if not any(math.isclose(p, q, rel_tol=1e-9) for q in stages):
                    raise _err("protocol.snapshot_at", pr.snapshot_at,
                               f"{p:g} is not a stage pressure of the protocol ({', '.join(f'{q:g}' for q in sorted(stages))})")

    # ---------------------------------------------------------------- derived
    def stage_pressures(self) -> list[float]:
        """Target pressures of the stages, in protocol order (compression, then decompression)."""
        return list(self.protocol.compress) + list(self.protocol.decompression_pressures)

    def stages(self) -> list[tuple[str, float]]:
        """``(phase, target pressure)`` per stage, ``phase`` in ``{"compress", "decompress"}``."""
        return ([("compress", p) for p in self.protocol.compress]
                + [("decompress", p) for p in self.protocol.decompression_pressures])

    def snapshot_stage(self, pressure: float) -> bool:
        """Whether the contacts are read out at the stage of target ``pressure``."""
        if not ({"forces", "stress"} & set(self.measure)):
            return False
        sa = self.protocol.snapshot_at
        return sa is None or any(math.isclose(pressure, p, rel_tol=1e-9) for p in sa)

    @property
    def effects(self) -> frozenset[str]:
        """What a simulation of this scene must compute, and nothing else (a pure function of the scene).

        ``rotation`` only with friction (disk or wall); ``tangential_history`` only for
        ``hertz-mindlin`` with friction; ``slip_accounting`` only when ``slips`` is
        measured; ``contact_readout`` only when ``forces`` or ``stress`` is; ``servo:<wall>``
        (``strain:<wall>`` under ``protocol.drive = "strain"``) only for the walls that move;
        ``preparation`` only with ``protocol.prepare_speed``; ``decompression`` only with a decompression leg;
        ``particle_walls`` only with ``box.walls = "particles"``.
        """
        ph = self.physics
        friction = ph.mu > 0 or ph.wall_mu_ > 0
        e = {"translation"}
        if friction:
            e |= {"rotation", "coulomb_cap"}
            if ph.contact == "hertz-mindlin":
                e.add("tangential_history")
        if "slips" in self.measure:
            e.add("slip_accounting")
        if {"forces", "stress"} & set(self.measure):
            e.add("contact_readout")
        if "stress" in self.measure:
            e.add("stress_tensor")
        if "walls" in self.measure:
            e.add("wall_readout")
        e |= {f"{self.protocol.drive}:{w}" for w in self.box.moving}
        if self.protocol.prepare_speed is not None:
            e.add("preparation")
        if self.protocol.decompression_pressures:
            e.add("decompression")
        if ph.gravity != (0.0, 0.0):
            e.add("gravity")
        if self.box.walls == "particles":
            e.add("particle_walls")
        return frozenset(e)

    def time_step(self, pressure: float | None = None) -> float:
        """The integration time step: ``accuracy.dt`` if set, else ``dt_factor`` times the
        period of the stiffest expected Hertz contact.

        That contact joins two small disks (``R = d_min/4``, reduced mass ``m/2``) and carries
        ``F = 5 P d_max``; its stiffness is ``k = dF/ddelta = 3/2 kn' sqrt(R delta)`` at the
        Hertz overlap ``delta = (F / (kn' sqrt(R)))^(2/3)``, and the period ``2 pi sqrt(m / (2 k))``,
        so ``dt`` goes as ``P^(-1/6)``.

        Parameters
        ----------
        pressure : float, optional
            The pressure of the stage being integrated: the higher of its start (the previous
            stage's target; 0 before the first) and its target. Used with
            ``accuracy.dt_rule = "stage"``; ignored with ``"run"`` or an explicit
            ``accuracy.dt``. ``None``: the run's highest stage pressure ``P_max`` (the ``"run"``
            rule, which the LIGGGHTS deck uses).
        """
        acc = self.accuracy
        if acc.dt is not None:
            return acc.dt
        pk, ph = self.packing, self.physics
        dmin, dmax = min(pk.diameters), max(pk.diameters)
        m = 1.0 if pk.density is None else pk.density * math.pi * dmin ** 2 / 4
        p = max(self.stage_pressures()) if pressure is None or acc.dt_rule == "run" else float(pressure)
        if not p > 0:
            raise ArgumentError("Scene.time_step", "pressure", pressure, "a positive pressure (or None for P_max)")
        if ph.contact == "rigid":
            return 1.0 / 60.0 * dmin * math.sqrt(m / (p * dmax))  # rigid: a step per 1/60 of the crossing time
        reff = dmin / 4
        fmax = max(5 * p * dmax, 1e-12)
        delta = (fmax / (ph.kn * math.sqrt(reff))) ** (2 / 3)
        k = 1.5 * ph.kn * math.sqrt(reff * delta)
        period = 2 * math.pi * math.sqrt((m / 2) / k)
        return acc.dt_factor * period

    # ---------------------------------------------------------------- construction
    def replace(self, **changes) -> "Scene":
        """A new scene with ``changes``: whole sections, or mappings merged into a section
        (giving ``protocol.decompress`` clears ``decompress_steps``/``p_min``, and vice versa).

        >>> s = Scene().replace(physics={"mu": 0.3}, seed=4)
        """
        d = self.to_dict()
        for k, v in changes.items():
            if k in _SECTIONS and isinstance(v, Mapping):
                base = dict(d[k])
                if k == "protocol":  # the two ways to give the decompression leg exclude each other
                    if "decompress" in v and "decompress_steps" not in v:
                        base.update(decompress_steps=0, p_min=None)
                    if "decompress_steps" in v and "decompress" not in v:
                        base.update(decompress=[])
                d[k] = {**base, **v}
            elif k in _SECTIONS or k in ("measure", "seed"):
                d[k] = _plain(v) if dataclasses.is_dataclass(v) else v
            else:
                raise _err(k, v, f"unknown scene field; known: {', '.join(list(_SECTIONS) + ['measure', 'seed'])}")
        return Scene.from_dict(d)

    def with_seed(self, seed: int) -> "Scene":
        return self.replace(seed=seed)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Scene":
        """A scene from a mapping shaped like the TOML document."""
        if not isinstance(d, Mapping):
            raise _err("scene", d, "must be a mapping of sections")
        known = list(_SECTIONS) + ["measure", "seed"]
        for k in d:
            if k not in known:
                close = difflib.get_close_matches(str(k), known, 1)
                raise _err(str(k), d[k], "unknown scene field" + (f"; did you mean {close[0]!r}?" if close
                                                                 else f"; known: {', '.join(known)}"))
        return cls(**dict(d))

    @classmethod
    def from_toml(cls, source: str | Path) -> "Scene":
        """A scene from a TOML file path or a TOML document string."""
        p = Path(source) if not (isinstance(source, str) and "\n" in source) else None
        if p is not None and p.exists():
            try:
                text = p.read_text(encoding="utf-8")
            except UnicodeDecodeError as e:
                raise _err("scene", str(source), f"not UTF-8 text ({e.reason} at byte {e.start})") from e
        elif isinstance(source, str) and (p is None or "=" in source or "[" in source):
            text = source
        else:
            raise _err("scene", str(source), "no such TOML file")
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise _err("scene", str(source)[:60], f"not valid TOML: {e}") from e
        return cls.from_dict(d)

    def to_dict(self) -> dict:
        """The scene as plain data (lists, numbers, strings; ``None`` for unset optionals)."""
        d = {k: _plain(getattr(self, k)) for k in _SECTIONS}
        d["measure"] = list(self.measure)
        d["seed"] = self.seed
        return d

    def to_toml(self) -> str:
        """The scene as a TOML document (``Scene.from_toml`` reads it back to an equal scene)."""
        d = self.to_dict()
        out = [f"seed = {d['seed']}", f"measure = {_toml_value(d['measure'])}"]
        for sec in _SECTIONS:
            out.append(f"\n[{sec}]")
            for k, v in d[sec].items():
                if v is not None:
                    out.append(f"{k} = {_toml_value(v)}")
        return "\n".join(out) + "\n"

    # ---------------------------------------------------------------- engines
    def to_liggghts(self, directory, *, driver: str = "driver", **options):
        """Write an equivalent LIGGGHTS 3.8 input deck into ``directory``; returns the script path.

        The deck writer is the ``write_deck`` of the registered driver ``driver`` (reached
        through the registry; the core never imports a source). ``options``: ``height`` (strain control to a final
        top-wall height, for cross-checks at equal packing fraction), ``steps``, ``speed``.
        What maps exactly and what cannot (``kt/kn`` in [1, 1.5], ``slip_reset = 1``, damping
        form): see ``docs/driver.md``.
        """
        from .registry import get_driver
        return get_driver(driver).write_deck(self, directory, **options)


def _plain(sec) -> dict:
    """A section as a dict of plain values (the one plain conversion, tuples as lists,
    non-finite floats kept: TOML and the scene's hash write them)."""
    return plain(sec, nonfinite="keep")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ArgumentError("Scene.to_toml", "value", v, "a bool, int, float, str or a list of them",
                        message=f"cannot write {v!r} to TOML")
