"""The ``hertz-mindlin`` contact model: the paper's force law, compiled with numba.

Why not pymunk's contact finder here: pymunk 7.4 reports contact geometry only for
contacts its impulse solver *processes* -- a sensor shape, or an arbiter rejected in
``pre_solve`` (``process_collision = False``), comes back from
``pymunk.batch.get_space_arbiters`` with zero contact points (Chipmunk drops them), so
"find contacts, but let me apply the forces" is only possible with per-contact Python
callbacks (~13x slower per step). Its integrator also moves positions *before* applying
user forces, which turns a force computed from the current state into an explicit-Euler
update. So this model finds contacts with a Verlet neighbour list (``scipy.spatial.cKDTree``,
rebuilt when a disk or wall has moved half the skin) and integrates with semi-implicit
(symplectic) Euler; pymunk powers the ``rigid`` model. The steps between two rebuilds
(forces, integration, servo) run in one compiled call, :func:`._hertz_kernel.advance`.

Force law (source paper, "Numerical Simulations"): for overlap ``delta > 0`` and
``1/R = 1/R_i + 1/R_j`` (``R = R_i`` at a wall), with ``s = sqrt(delta R)``,

    Fn = max(0, kn s delta - (gamma_n/2) s v_n)          (v_n > 0: separating)
    Ft = -kt s t - (gamma_t/2) s v_t,    dt/dt = v_t       (t reset to 0 at first touch)

``v_t = (v_i - v_j).that - (w_i R_i + w_j R_j)`` is the sliding velocity of the contact
point; in 2D the tangential history is a scalar along ``that = z x n`` and so stays in
the tangent line as the pair rolls. If ``|Ft| > mu Fn`` (a *slip*, counted), the spring
is reset so that ``Ft = slip_reset mu Fn`` along the trial direction (damping dropped
for that step), hence ``|Ft| <= mu Fn`` always. A *slip event* is an onset: the contact
goes from sticking to sliding; it slides (one event) until its tested force falls below
``min(slip_reset, 0.9) mu Fn`` or it opens (:data:`._hertz_kernel.STICK_RATIO`). Options of the scene (``Physics``): LIGGGHTS' constant-
restitution damping, undamped walls, no rotational global damping, sphere inertia, the
Coulomb test on the spring force alone.

Walls made of particles (``box.walls = "particles"``, effect ``particle_walls``): each wall is a
straight row of grains (:func:`wall_rows`), rigid, of infinite mass and not rotating, centred
one grain radius outside the wall's line (their inner tips on it) and moved with the wall by
the servo or the strain drive: a grain's position is its fixed coordinate along the row and
its wall's position, so the grains of a wall keep their relative positions exactly. A bulk
disk touching a grain is a pair contact of the force law above (``1/R = 1/r_i + 1/r_g``,
reduced mass ``m_i``) with the wall's ``wall_mu`` and damping, counted as a wall contact
(``wall = True``, ``j`` the wall; the table's ``wall_grain`` column names the grain): it is
left out of the bulk statistics, its slips are wall slips, and the wall's normal force,
shear and the boundary-stress pressure sum it. The flat walls are then absent.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from . import _hertz_kernel as _k
from . import static as _static
from .measures import love_weber_pressure
from .packing import initial_packing

__all__ = ["hertz_mindlin_forces", "HertzEngine", "wall_rows"]

#: a strain stage takes at most this many times ``accuracy.max_steps`` steps in all
STRAIN_BUDGET = 20

# walls: 0 bottom (y=0), 1 top (y=H), 2 left (x=0), 3 right (x=W)
WALL_NAMES = ("bottom", "top", "left", "right")
_WALL_AXIS = np.array([1, 1, 0, 0])
_WALL_SIGN = np.array([1.0, -1.0, 1.0, -1.0])  # inward normal along the axis


def wall_rows(scene, size) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wall grains of ``box.walls = "particles"`` for the initial box ``size = (W, H)``:
    ``(wall, along, radius)`` per grain, walls 0 bottom, 1 top, 2 left, 3 right.

    A row of grains of diameter ``d_w`` at spacing ``s`` (``Box.wall_grain``) along each wall,
    centres at ``-d_w + m s`` for ``m = 0, 1, ...`` up to twice the wall's initial length plus
    ``d_w``: past both corners (the rows cross there, and wall grains do not touch each other),
    and with room for a moving wall to open the box to twice its initial size. A wall grain
    sits ``d_w/2`` outside its wall's line (:func:`._hertz_kernel.forces`).
    """
    dw, sp = scene.box.wall_grain(scene.packing)
    w, h = size
    wall, along = [], []
    for k, length in enumerate((w, w, h, h)):
        u = -dw + sp * np.arange(int(math.ceil((2 * length + 2 * dw) / sp)) + 1)
        along.append(u)
        wall.append(np.full(u.size, k, np.intp))
    wall, along = np.concatenate(wall), np.concatenate(along)
    return wall, along, np.full(along.size, dw / 2)


def hertz_mindlin_forces(overlap, reff, vn, vt, hist, mu, *, kn, kt, gn, gt, dt,
                         slip_reset=0.8, friction=True, damping_model="paper", meff=None, coulomb="total"):
    """The contact force law on arrays of contacts (non-contacts: overlap <= 0).

    Each contact goes through :func:`._hertz_kernel.contact_force`, the compiled function
    the engine's step calls per contact.

    Parameters
    ----------
    overlap, reff, vn, vt, hist : ndarray, shape (m,)
        Overlap ``delta``, effective radius, normal velocity (positive = separating),
        tangential velocity of the contact point, tangential spring elongation before this step.
    mu : float or ndarray
        Friction coefficient(s).
    kn, kt, gn, gt : float
        The primed constants ``kn', kt'`` and, with ``damping_model="paper"``, the paper's
        ``gamma_n', gamma_t'``; with ``"restitution"`` both ``gn`` and ``gt`` are LIGGGHTS'
        ``2 sqrt(5/6) beta`` (``Physics.damping_coefficient``) and ``meff`` the reduced masses.
    dt : float
        Time step (the spring integrates ``v_t dt``).
    coulomb : {"total", "spring"}
        The force the Coulomb test caps: spring + damping, or the spring alone.

    Returns
    -------
    fn, ft, hist, slipped : ndarray
        Normal force (>= 0, repulsive), signed tangential force along ``that``, the new
        elongation (0 where not touching), and the mask of Coulomb cap events.
    """
    overlap, reff, vn = (np.asarray(a, float) for a in (overlap, reff, vn))
    shape = np.broadcast_shapes(overlap.shape, reff.shape, vn.shape,
                                *(np.shape(a) for a in (vt, hist, mu, meff) if a is not None))
    z = np.zeros(shape)
    cols = [np.ascontiguousarray(np.broadcast_to(z if a is None else np.asarray(a, float), shape)).ravel()
            for a in (overlap, reff, vn, vt, hist, mu, meff)]
    fn, ft, h = (np.empty(z.size) for _ in range(3))
    slipped = np.empty(z.size, bool)
    model = {"paper": 0, "restitution": 1}[damping_model]
    _k.force_law(*cols[:6], float(kn), float(kt), float(gn), float(gt), float(dt), float(slip_reset), bool(friction),
                 cols[6], model, coulomb == "spring", fn, ft, h, slipped)
    return fn.reshape(shape), ft.reshape(shape), h.reshape(shape), slipped.reshape(shape)


class HertzEngine:
    """Disks between four walls under the Hertz-Mindlin law; see the module docstring.

    The engine computes only what ``scene.effects`` names: without friction it carries no
    angular velocities and no tangential history; it counts and logs slips only with
    ``slip_accounting``; it moves only the servo walls. ``initial = (x, radii, (W, H))``
    replaces the random loose packing (tests, restarts). ``cost`` counts the work done per
    effect (contact evaluations), for the tests that show dropping a measurement is cheaper.

    Stepping and force evaluation are compiled (:mod:`._hertz_kernel`); the first engine
    of a process loads them from numba's disk cache (compiles them once per install).
    """

    def __init__(self, scene, seed: int, *, initial=None):
        self.scene = scene
        eff = scene.effects
        ph, acc = scene.physics, scene.accuracy
        self.friction = "coulomb_cap" in eff
        self.rotation = "rotation" in eff
        self.count_slips = "slip_accounting" in eff
        self.servo = [w for w in ("top", "right") if f"servo:{w}" in eff]
        self.strain_walls = [w for w in ("top", "right") if f"strain:{w}" in eff]
        x, r, (w, h) = initial_packing(scene, seed) if initial is None else initial
        x, r = np.array(x, float), np.array(r, float)
        self.x, self.r = x, r
        self.grains = "particle_walls" in eff
        # wall grains (box.walls = "particles"): wall, coordinate along it, radius; none for flat walls
        self.gk, self.gu, self.gr = (wall_rows(scene, (w, h)) if self.grains
                                     else (np.zeros(0, np.intp), np.zeros(0), np.zeros(0)))
        self.n = n = r.size
        self.v = np.zeros((n, 2))
        self.m = np.ones(n) if scene.packing.density is None else scene.packing.density * np.pi * r ** 2
        self.inv_m = 1.0 / self.m
        if self.rotation:
            self.inertia = (0.5 if ph.inertia == "disk" else 0.4) * self.m * r ** 2
            self.w = np.zeros(n)
            self.theta = np.zeros(n)
        self.walls = np.array([0.0, h, 0.0, w])     # positions of the 4 walls along their axes
        self.wall_v = np.zeros(4)
        self.kn, self.kt = ph.kn, ph.kt_
        self.model = 0 if ph.damping_model == "paper" else 1
        # the damping constants the kernel takes: gamma', or LIGGGHTS' 2 sqrt(5/6) beta
        self.gn, self.gt = (ph.gamma_n, ph.gamma_t_) if self.model == 0 else (ph.damping_coefficient,) * 2
        self.mu, self.wall_mu = ph.mu, ph.wall_mu_
        self.reset = ph.slip_reset
        self.g = np.asarray(ph.gravity, float) if "gravity" in eff else None
        self.skin = acc.skin
        self.servo_crossings = scene.protocol.servo_crossings
        # the global damping rate and the servo's speed cap now (the preparation's while preparing)
        self.damping_rate, self.wall_speed = ph.damping, scene.protocol.wall_speed
        self._preparing = False
        self.step_count = 0
        self.time = 0.0
        self.slips = 0          # particle-particle slip onsets (only with slip_accounting)
        self.wall_slips = 0     # wall slip onsets
        self.slip_acc = np.zeros(3)          # plastic slip distance, spring energy removed, capped contact-steps
        self.events: list[np.ndarray] = []   # (step, i, j) rows of slip onsets, at most protocol.slip_log
        self.events_logged = 0
        self._sv = np.zeros(_k.NSV)
        self.cost = {"steps": 0, "pair_evaluations": 0, "slip_checks": 0, "readouts": 0, "rebuilds": 0}
        self.target = None
        self._events = np.zeros((0, 3), np.int64)
        self._scratch = np.zeros((n, _k.SCRATCH))
        self._fn_buf = np.empty(0)
        self._build()
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.wall_force = np.zeros(4)
        self.wall_shear = np.zeros(4)
        self._wall_trace = 0.0
        g = (0.0, 0.0) if self.g is None else self.g
        wd = ph.wall_damping
        # the run's step (P_max) until a stage sets its own (relax); also the LIGGGHTS deck's
        dt = scene.time_step()
        damp, damp_w = self._damping_factors(ph.damping, dt)
        self._prm = _k.pack(_k.PRM_NAMES, float, kn=self.kn, kt=self.kt, gamma_n=self.gn, gamma_t=self.gt, dt=dt,
                            mu=self.mu, wall_mu=self.wall_mu, slip_reset=self.reset, damp=damp, skin=self.skin,
                            g_x=g[0], g_y=g[1], wall_gamma_n=self.gn if wd else 0.0,
                            wall_gamma_t=self.gt if wd else 0.0, damp_w=damp_w,
                            stick=min(self.reset, _k.STICK_RATIO))
        self.set_time_step(dt)
        self._flags = _k.pack(_k.FLAG_NAMES, np.int64, friction=self.friction, rotation=self.rotation,
                              wall_friction=self.friction and self.wall_mu > 0,
                              count=self.count_slips and self.friction, gravity=self.g is not None,
                              model=self.model, spring=ph.coulomb == "spring")

    def set_time_step(self, dt: float):
        """Integrate with the step ``dt`` from now on: the step itself, the global damping
        factors ``1/(1 + damping dt)`` of translation and rotation, and the kernel's copies.
        Nothing else depends on it: the tangential history is an elongation (it integrates
        ``v_t dt``), the servo's law is a speed and its clock a time."""
        self.dt = float(dt)
        self._set_damping(self.damping_rate)

    def _damping_factors(self, damping: float, dt: float) -> tuple[float, float]:
        """``1/(1 + damping dt)`` for translation, and for rotation unless it is undamped."""
        damp = 1.0 / (1.0 + damping * dt)
        return damp, damp if self.scene.physics.rotational_damping else 1.0

    def _set_damping(self, damping: float):
        """The global damping rate from now on (the scene's; the preparation's while preparing)."""
        self.damp, self.damp_w = self._damping_factors(damping, self.dt)
        self._prm[_k.DT], self._prm[_k.DAMP], self._prm[_k.DAMPW] = self.dt, self.damp, self.damp_w

    # ------------------------------------------------------------------ neighbour lists
    def _pair_keys(self, i, j):
        return i.astype(np.int64) * self.n + j

    def _build(self):
        x, r = self.x, self.r
        cut = 2 * r.max() + self.skin
        pairs = cKDTree(x).query_pairs(cut, output_type="ndarray")
        if pairs.size:
            pi, pj = pairs[:, 0], pairs[:, 1]
            d = x[pi] - x[pj]
            keep = np.einsum("ij,ij->i", d, d) < (r[pi] + r[pj] + self.skin) ** 2
            pi, pj = pi[keep], pj[keep]
            o = np.lexsort((pj, pi))
            pi, pj = pi[o].astype(np.intp), pj[o].astype(np.intp)
        else:
            pi = pj = np.zeros(0, np.intp)
        if self.grains:
            wi, wk, wg = self._grain_candidates()
        else:
            # walls: disks within r + skin of a wall
            wi, wk = [], []
            for k in range(4):
                dist = _WALL_SIGN[k] * (x[:, _WALL_AXIS[k]] - self.walls[k])
                idx = np.flatnonzero(dist < r + self.skin)
                wi.append(idx)
                wk.append(np.full(idx.size, k))
            wi, wk = np.concatenate(wi).astype(np.intp), np.concatenate(wk).astype(np.intp)
            wg = np.full(wi.size, -1, np.intp)
        old = getattr(self, "pi", None)
        hist = np.zeros(pi.size)
        whist = np.zeros(wi.size)
        slide = np.zeros(pi.size, np.uint8)
        wslide = np.zeros(wi.size, np.uint8)
        if old is not None and self.friction:
            keys, wkeys = self._pair_keys(pi, pj), self._wall_keys(wi, wk, wg)
            okeys, owkeys = self._pair_keys(self.pi, self.pj), self._wall_keys(self.wi, self.wk, self.wg)
            hist = _carry(okeys, self.hist, keys)
            whist = _carry(owkeys, self.whist, wkeys)
            if self.count_slips:
                slide = _carry(okeys, self.slide, keys).astype(np.uint8)
                wslide = _carry(owkeys, self.wslide, wkeys).astype(np.uint8)
        self.pi, self.pj, self.hist, self.slide = pi, pj, hist, slide
        self.wi, self.wk, self.wg, self.whist, self.wslide = wi, wk, wg, whist, wslide
        self.reff = self.r[pi] * self.r[pj] / (self.r[pi] + self.r[pj])
        self.rsum = self.r[pi] + self.r[pj]
        self.wax = _WALL_AXIS[wk]
        self.wsign = _WALL_SIGN[wk]
        # per-contact outputs of the kernel (forces and cap events at the last evaluation)
        self._fn, self._ft, self._slipped = np.zeros(pi.size), np.zeros(pi.size), np.zeros(pi.size, bool)
        self._fn_w, self._ft_w, self._wslipped = np.zeros(wi.size), np.zeros(wi.size), np.zeros(wi.size, bool)
        self.x_ref = x.copy()
        self.walls_ref = self.walls.copy()
        self.cost["rebuilds"] += 1

    def _wall_keys(self, wi, wk, wg):
        """One integer per wall contact (disk, wall or wall grain), for carrying its history."""
        if not self.grains:
            return wi * 4 + wk
        return wi * (4 + self.gu.size) + np.where(wg < 0, wk, 4 + wg)

    def wall_grains(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(centres (m, 2), radii, wall)`` of the wall grains now (empty for flat walls): the
        coordinate along the row and the wall's position less the grain radius times its inward sign."""
        k = self.gk
        off = self.walls[k] - _WALL_SIGN[k] * self.gr
        on_y = k < 2
        pos = np.column_stack((np.where(on_y, self.gu, off), np.where(on_y, off, self.gu)))
        return pos, self.gr, k

    def _grain_candidates(self):
        """``(disk, wall, grain)`` of every disk within ``r_i + r_g + skin`` of a wall grain,
        sorted by disk, then grain."""
        pos, gr, gk = self.wall_grains()
        cut = float(self.r.max() + gr.max() + self.skin)
        m = cKDTree(self.x).sparse_distance_matrix(cKDTree(pos), cut, output_type="ndarray")
        i, g = m["i"].astype(np.intp), m["j"].astype(np.intp)
        keep = m["v"] < self.r[i] + gr[g] + self.skin
        i, g = i[keep], g[keep]
        o = np.lexsort((g, i))
        i, g = i[o], g[o]
        return i, gk[g].astype(np.intp), g

    # ------------------------------------------------------------------ forces
    def _kernel_forces(self, hist, whist, slide, wslide, force, torque, wall_force, wall_shear, log, acc):
        """One compiled force evaluation into the given output arrays; returns
        ``(trace, pair onsets, wall onsets)`` and logs onsets if ``log``."""
        flags = self._flags.copy()
        flags[_k.COUNT] = log
        ev = self._event_buffer() if log else self._events[:0]
        trace, ns, nws, nev = _k.forces(
            self.x, self.v, self._w(), self.r, self.inv_m, self.pi, self.pj, self.reff, self.rsum, self.hist, hist,
            self._fn, self._ft, self._slipped, self.slide, slide, self.wi, self.wk, self.wg, self.gu, self.gr, self.whist, whist,
            self._fn_w, self._ft_w, self._wslipped, self.wslide, wslide, self.walls, self.wall_v, self._prm, flags,
            force, torque, self._scratch, wall_force, wall_shear, ev, 0, self._room(), self.step_count, acc)
        self._keep_events(ev, nev)
        return trace, ns, nws

    def compute_forces(self, *, readout=False):
        """Contact forces at the current state; with ``readout`` also return the contact table.

        Without ``readout`` the evaluation is committed (history, forces, wall forces,
        counted slips), as a step does before it moves the disks."""
        self.cost["pair_evaluations"] += self.pi.size
        if readout:
            # a read-out observes the state: it commits nothing (history, slips, forces)
            self.cost["readouts"] += 1
            force = np.zeros((self.n, 2))
            wall_force = np.zeros(4)
            self._kernel_forces(np.empty_like(self.hist), np.empty_like(self.whist), np.empty_like(self.slide),
                                np.empty_like(self.wslide), force, np.zeros(self.n), wall_force, np.zeros(4),
                                False, np.zeros(3))
            return self._table(force, wall_force)
        trace, ns, nws = self._kernel_forces(self.hist, self.whist, self.slide, self.wslide, self.force, self.torque,
                                             self.wall_force, self.wall_shear, bool(self._flags[_k.COUNT]),
                                             self.slip_acc)
        self._wall_trace = trace
        self._count(1, ns, nws)
        return None

    def _w(self):
        return self.w if self.rotation else self._scratch[:0, 0]

    def _event_buffer(self):
        if self._events.shape[0] < self.pi.size + 1:
            self._events = np.zeros((max(1 << 14, 2 * self.pi.size), 3), np.int64)
        return self._events

    def _room(self) -> int:
        """How many more slip onsets the log takes (``protocol.slip_log`` in all)."""
        return max(0, self.scene.protocol.slip_log - self.events_logged)

    def _keep_events(self, ev, nev):
        if nev:
            self.events.append(ev[:nev].copy())
            self.events_logged += nev

    def _count(self, steps, ns, nws):
        if self._flags[_k.COUNT]:
            self.cost["slip_checks"] += steps * (self.pi.size + self.wi.size)
            self.slips += ns
            self.wall_slips += nws

    def _table(self, force, wall_force):
        x, r = self.x, self.r
        pi, pj, wi, wk = self.pi, self.pj, self.wi, self.wk
        fn, ft, slipped = self._fn, self._ft, self._slipped
        fn_w, ft_w, wslipped = self._fn_w, self._ft_w, self._wslipped
        d = x[pi] - x[pj]                               # j -> i
        dist = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
        overlap = self.rsum - dist
        ax, sg = self.wax, self.wsign
        overlap_w = r[wi] - sg * (x[wi, ax] - self.walls[wk])
        c = overlap > 0
        cw = overlap_w > 0
        ip, jp = pi[c], pj[c]
        nn = d[c] / dist[c, None]
        tt = np.column_stack((-nn[:, 1], nn[:, 0]))
        f_on_i = fn[c, None] * nn + ft[c, None] * tt
        nw = np.zeros((wi.size, 2))
        nw[np.arange(wi.size), ax] = sg
        if self.grains:
            # wall grains: the normal from the grain's centre to the disk's, the pair overlap
            pos, gr, _ = self.wall_grains()
            dg = x[wi] - pos[self.wg]
            dist_g = np.sqrt(dg[:, 0] ** 2 + dg[:, 1] ** 2)
            overlap_w = r[wi] + gr[self.wg] - dist_g
            cw = overlap_w > 0
            nw = dg / np.where(dist_g > 0, dist_g, 1.0)[:, None]
        tw = np.column_stack((-nw[:, 1], nw[:, 0]))
        iw = wi[cw]
        point_w = x[iw] - (r[iw] - 0.5 * overlap_w[cw])[:, None] * nw[cw]
        table = {
            "i": np.concatenate((ip, iw)),
            "j": np.concatenate((jp, wk[cw])),
            "wall": np.concatenate((np.zeros(ip.size, bool), np.ones(iw.size, bool))),
            "fn": np.concatenate((fn[c], fn_w[cw])),
            "ft": np.abs(np.concatenate((ft[c], ft_w[cw]))),
            "branch": np.concatenate((-d[c], point_w - x[iw])),
            "point": np.concatenate((x[ip] - (r[ip] - 0.5 * overlap[c])[:, None] * nn, point_w)),
            # force exerted by i on j (or on the wall)
            "force": np.concatenate((-f_on_i, -(fn_w[cw, None] * nw[cw] + ft_w[cw, None] * tw[cw]))),
            "mu_contact": np.concatenate((np.full(ip.size, self.mu), np.full(iw.size, self.wall_mu))),
            "sliding": np.concatenate((slipped[c], wslipped[cw])),
            "delta": np.concatenate((overlap[c], overlap_w[cw])),
            "net_force": force,
            "wall_force": wall_force,
        }
        if self.grains:
            table["wall_grain"] = np.concatenate((np.full(ip.size, -1, np.intp), self.wg[cw]))
        return table

    # ------------------------------------------------------------------ stepping
    def start_servo(self, target, *, approach=None, decompressing=None, p0=0.0, ramp=0.0):
        """Hand the servo walls a new target (see :func:`._hertz_kernel.advance`): walls at
        ``wall_speed`` while the pressure is below half its target (the loose approach;
        re-entered if an impact spike ended it early while compressing), then proportional
        control ``v = -(P_target(t) - P)/(K tau)`` with the gain of :meth:`_servo_gain`, capped
        at ``wall_speed``, the target ramped from ``p0`` over ``ramp`` time units; while
        ``decompressing`` the walls move only outward."""
        p = self.control_pressure()
        self.target = float(target)
        self._decompressing = p > self.target if decompressing is None else bool(decompressing)
        self._approach = p < 0.5 * self.target if approach is None else bool(approach)
        self._gain = self._servo_gain(self.target)
        pr = self.scene.protocol
        self._sv = np.array([1.0, self.target, self._approach, self._decompressing, self._gain, self.wall_speed,
                             "top" in self.servo, "right" in self.servo, p0, ramp, 0.0, pr.control == "top",
                             math.inf, -math.inf, math.inf, -math.inf], float)

    def _servo_vector(self):
        if self.target is None:
            return np.zeros(_k.NSV)
        return self._sv

    def step(self, nsteps: int = 1):
        """``nsteps`` semi-implicit Euler steps, compiled; the neighbour list is rebuilt
        (numpy/scipy) after every step that moved a disk or wall far enough."""
        sv = self._servo_vector()
        log = bool(self._flags[_k.COUNT])
        empty = self._scratch[:0, 0]
        done = 0
        while done < nsteps:
            ev = self._event_buffer() if log else self._events[:0]
            k, self.time, trace, ns, nws, nev, rebuild = _k.advance(
                nsteps - done, self.step_count, self.time, self.x, self.v, self._w(),
                self.theta if self.rotation else empty, self.r, self.inv_m,
                self.inertia if self.rotation else empty,
                self.pi, self.pj, self.reff, self.rsum, self.hist, self._fn, self._ft, self._slipped, self.slide,
                self.wi, self.wk, self.wg, self.gu, self.gr, self.whist, self._fn_w, self._ft_w, self._wslipped, self.wslide,
                self.walls, self.wall_v, self.x_ref, self.walls_ref, self._prm, self._flags, sv,
                self.force, self.torque, self._scratch, self.wall_force, self.wall_shear, ev, self._room(),
                self.slip_acc)
            done += k
            self.step_count += k
            self.cost["pair_evaluations"] += k * self.pi.size
            if k:
                self._wall_trace = trace
            self._count(k, ns, nws)
            self._keep_events(ev, nev)
            if rebuild:
                self._build()
        if self.target is not None:
            self._approach = bool(sv[_k.S_APPROACH])
        self.cost["steps"] += nsteps

    def area(self) -> float:
        return float((self.walls[1] - self.walls[0]) * (self.walls[3] - self.walls[2]))

    def wall_pressure(self) -> float:
        """Pressure the walls exert: ``tr(sigma)/2`` of the boundary stress
        ``sigma_ab = -(1/A) sum_wall contacts (x_c - centre)_a f_b`` (``f`` the wall's force
        on the disk, normal and frictional). At force balance this equals the contact
        stress tensor exactly; with frictionless walls it is the mean of the normal stresses
        ``(F_top/W + F_right/H)/2``."""
        return 0.5 * self._wall_trace / self.area()

    def top_pressure(self) -> float:
        """The top wall's normal stress ``s_yy = F_top / W``."""
        return float(self.wall_force[1] / (self.walls[3] - self.walls[2]))

    def control_pressure(self) -> float:
        """The pressure the servo holds (``protocol.control``): :meth:`wall_pressure` or :meth:`top_pressure`."""
        return self.top_pressure() if self.scene.protocol.control == "top" else self.wall_pressure()

    def _servo_scales(self, target):
        """``(K, t_c)``: the stiffness the packing opposes to a wall, ``kc / (4 height)``
        with ``kc`` the Hertz stiffness of a contact carrying ``target d_max``, and the
        elastic crossing time of the box, ``(height / d_max) sqrt(m / kc)``."""
        dmax = float(2 * self.r.max())
        reff = float(self.r.mean() / 2)
        f = target * dmax
        delta = (f / (self.kn * math.sqrt(reff))) ** (2 / 3)
        kc = 1.5 * self.kn * math.sqrt(reff * delta)
        height = max(self.walls[1] - self.walls[0], self.walls[3] - self.walls[2])
        return kc / (4 * height), height / dmax * math.sqrt(float(self.m.mean()) / kc)

    def _servo_gain(self, target):
        stiff, cross = self._servo_scales(target)
        tau = self.servo_crossings * cross
        return 1.0 / (stiff * tau)

    # ------------------------------------------------------------------ diagnostics
    def kinetic_energy(self) -> float:
        """Kinetic energy, translation and rotation. Without rotational global damping
        (``physics.rotational_damping = false``, LIGGGHTS' ``fix viscous``) only translation
        counts: nothing damps the spin of a rattler, of a disk against frictionless walls, or
        of a chain of disks rolling on each other like gears (measured: spins of 0.3 with
        tangential forces ~1e-8 at an otherwise static state), and spinning in place moves nothing."""
        ke = 0.5 * float(np.sum(self.m * np.einsum("ij,ij->i", self.v, self.v)))
        if self.rotation and self.damp_w != 1.0:
            ke += 0.5 * float(np.sum(self.inertia * self.w ** 2))
        return ke

    def mean_fn(self) -> float:
        """Mean elastic normal force ``kn sqrt(delta R) delta`` over the touching pairs now (0
        without contacts): compiled elementwise (:func:`._hertz_kernel.elastic_normal`), numpy's mean."""
        if self._fn_buf.size < self.pi.size:
            self._fn_buf = np.empty(self.pi.size)
        k = _k.elastic_normal(self.x, self.pi, self.pj, self.rsum, self.reff, float(self.kn), self._fn_buf)
        if k == 0:
            return 0.0
        return float(np.mean(self._fn_buf[:k]))

    def residual(self, fbar: float) -> float:
        """RMS net force on the disks over the mean normal force (force-balance residual,
        :func:`.static.residual`; gravity included)."""
        return _static.residual(self.force if self.g is None else self.force + self.m[:, None] * self.g, fbar)

    def packing_fraction(self) -> float:
        return float(np.sum(np.pi * self.r ** 2)) / self.area()

    # ------------------------------------------------------------------ relaxation
    def relax(self, target: float, *, max_steps=None, callback=None) -> dict:
        """Drive the servo walls to ``target`` pressure and relax to static.

        The target is ramped from the previous stage's pressure over ``protocol.ramp_crossings``
        crossing times; in a decompression the walls move only outward, and a stage whose
        pressure fell below ``target (1 - pressure_tol)`` at a static state ends there,
        flagged ``undershoot`` (the walls cannot re-compress it; raise ``servo_crossings``).
        The stage integrates with ``scene.time_step(max(target, previous target))`` (the
        previous target is 0 before the first stage), :meth:`set_time_step`.

        Returns the stage record: steps taken, the time step, static flag, residual, kinetic
        energy, pressures, slip onsets counted during the stage, the plastic slip distance and the
        energy the Coulomb cap removed from the springs, and the extremes of the servo
        walls' speed and of ``P / target`` over the stage's steps.
        """
        if self.strain_walls and not self.servo:
            return self._strain_relax(float(target), max_steps=max_steps, callback=callback)
        acc = self.scene.accuracy
        steps_in = self.step_count
        prep = (self.prepare(float(target)) if self.target is None and self.scene.protocol.prepare_speed
                and not self._preparing else 0)
        p_prev = self.control_pressure() if self.target is not None else 0.0
        # the stage's step (Scene.time_step): its contacts start at the previous target's forces
        self.set_time_step(self.scene.time_step(max(float(target), self.target or 0.0)))
        ramp = self.scene.protocol.ramp_crossings * self._servo_scales(float(target))[1]
        self.start_servo(target, p0=max(p_prev, 0.0), ramp=ramp)
        max_steps = acc.max_steps if max_steps is None else max_steps
        slips0, wslips0 = self.slips, self.wall_slips
        sacc0 = self.slip_acc.copy()
        steps0 = self.step_count
        dmin = float(self.r.min() * 2)
        static = undershoot = False
        res = ke = math.inf
        while self.step_count - steps0 < max_steps:
            self.step(acc.check_every)
            fbar = self.mean_fn()
            res = self.residual(fbar)
            ke = _static.ke_ratio(self.kinetic_energy(), self.n, fbar, dmin)
            p = self.control_pressure()
            if callback is not None:
                callback(self)
            if _static.is_static(res, ke, acc) and self._sv[_k.S_CLOCK] >= ramp:
                if _static.at_target(p, self.target, acc):
                    static = True
                    break
                if self._decompressing and p < self.target:
                    undershoot = True
                    break
        self.wall_v[:] = 0.0
        sv = self._sv
        dacc = self.slip_acc - sacc0
        return {
            "steps": self.step_count - steps_in,
            "prepare_steps": prep,
            "height": float(self.walls[1] - self.walls[0]),
            "dt": self.dt,
            "static": static,
            "undershoot": undershoot,
            "residual": res,
            "ke": ke,
            "pressure_walls": self.wall_pressure(),
            "pressure_top": self.top_pressure(),
            "phi": self.packing_fraction(),
            "slips": self.slips - slips0,
            "wall_slips": self.wall_slips - wslips0,
            "slip_distance": float(dacc[0]),
            "slip_work": float(dacc[1]),
            "capped": int(dacc[2]),
            "servo_v_min": float(sv[_k.S_UMIN]),
            "servo_v_max": float(sv[_k.S_UMAX]),
            "p_min": float(sv[_k.S_PMIN]),
            "p_max": float(sv[_k.S_PMAX]),
        }

    # ------------------------------------------------------------------ preparation, strain drive
    def _moving(self) -> list[int]:
        """Wall indices the protocol moves (the servo's or the strain drive's)."""
        return [{"top": 1, "right": 3}[w] for w in (self.servo or self.strain_walls)]

    def prepare(self, target: float) -> int:
        """The preparation stage (``protocol.prepare_*``) before the first stage of target
        ``target``, under the global damping ``prepare_damping`` (default ``physics.damping``)
        and the wall speed ``prepare_speed`` (default ``wall_speed``); the scene's damping and
        speed are restored afterwards. Returns the steps taken.

        Servo drive: the loose approach -- the moving walls close in at that speed until the
        wall pressure reaches ``prepare_until * target``; the servo takes over from there.
        Strain drive: a servo stage to ``prepare_until * target``, relaxed to static (a
        packing built by displacement steps from the gas would take thousands of them); the
        strain steps take it on from that static packing."""
        pr, acc = self.scene.protocol, self.scene.accuracy
        speed = pr.wall_speed if pr.prepare_speed is None else pr.prepare_speed
        steps0 = self.step_count
        self.damping_rate = self.scene.physics.damping if pr.prepare_damping is None else pr.prepare_damping
        self.wall_speed = speed
        p_until = pr.prepare_until * target
        self._preparing = True
        try:
            if self.strain_walls:
                self.servo = list(self.strain_walls)
                self.relax(p_until)
            else:
                self.set_time_step(self.scene.time_step(target))
                idx = self._moving()
                self.wall_v[idx] = -speed
                while self.step_count - steps0 < acc.max_steps:
                    self.step(acc.check_every)
                    if self.wall_pressure() >= p_until:
                        break
        finally:
            self._preparing = False
            self.wall_v[:] = 0.0
            if self.strain_walls:
                self.servo = []
            self.damping_rate, self.wall_speed = self.scene.physics.damping, pr.wall_speed
            self._set_damping(self.damping_rate)
        return self.step_count - steps0

    def love_weber_pressure(self) -> float:
        """``tr(sigma)/2`` of the contacts' Love-Weber stress now (a read-out: commits nothing)."""
        t = self.compute_forces(readout=True)
        return love_weber_pressure(t["branch"], t["force"], self.area())

    def _settle(self, max_steps: int, callback=None):
        """Step at fixed walls until static (:func:`.static.is_static`) or ``max_steps``;
        ``(static, residual, ke)``. A packing without contacts (unjammed) stops at once."""
        acc = self.scene.accuracy
        dmin = float(self.r.min() * 2)
        steps0 = self.step_count
        res = ke = math.inf
        while self.step_count - steps0 < max_steps:
            self.step(acc.check_every)
            fbar = self.mean_fn()
            if callback is not None:
                callback(self)
            if fbar == 0.0:
                return False, math.inf, math.inf
            res = self.residual(fbar)
            ke = _static.ke_ratio(self.kinetic_energy(), self.n, fbar, dmin)
            if _static.is_static(res, ke, acc):
                return True, res, ke
        return False, res, ke

    def _move_walls(self, dist: float):
        """Move the driven walls by ``dist`` (> 0 outward) at most at ``wall_speed``, landing exactly."""
        idx = self._moving()
        nmove = max(1, math.ceil(abs(dist) / (self.scene.protocol.wall_speed * self.dt)))
        start = self.walls[idx].copy()
        v = dist / (nmove * self.dt)
        self.wall_v[idx] = v
        self.step(nmove)
        self.wall_v[:] = 0.0
        self.walls[idx] = start + dist
        return v

    def _strain_relax(self, target: float, *, max_steps=None, callback=None) -> dict:
        """One stage of the strain drive (``protocol.drive = "strain"``; docs/driver.md): settle
        at fixed walls, then move the walls by ``strain_step`` (inward if the Love-Weber
        pressure is below ``target``, outward if above) and settle again, until the pressure
        of a static state has crossed the target. The first stage begins with :meth:`prepare`.
        Each settling is bounded by ``max_steps``, the stage by ``STRAIN_BUDGET`` times it.
        The record is :meth:`relax`'s, with ``strain_steps`` (displacement steps),
        ``pressure_before`` (the static pressure one step before the crossing), the wall speed
        as ``servo_v_min/max`` and the extremes of ``P/target`` over the static states."""
        acc, pr = self.scene.accuracy, self.scene.protocol
        max_steps = acc.max_steps if max_steps is None else max_steps
        steps0, slips0, wslips0 = self.step_count, self.slips, self.wall_slips
        sacc0 = self.slip_acc.copy()
        prep = self.prepare(target) if self.target is None else 0
        h_prep = float(self.walls[1] - self.walls[0]) if prep else math.nan
        self.set_time_step(self.scene.time_step(max(target, self.target or 0.0)))
        self.target = target
        self._sv = np.zeros(_k.NSV)
        static, res, ke = self._settle(max_steps, callback)
        p = self.love_weber_pressure()
        outward = p > target
        ps, v, n = [p], math.nan, 0
        while (p > target if outward else p < target) and self.step_count - steps0 < STRAIN_BUDGET * max_steps:
            v = self._move_walls(pr.strain_step if outward else -pr.strain_step)
            static, res, ke = self._settle(max_steps, callback)
            p = self.love_weber_pressure()
            ps.append(p)
            n += 1
        crossed = p <= target if outward else p >= target
        q = np.asarray(ps) / target
        dacc = self.slip_acc - sacc0
        return {
            "steps": self.step_count - steps0, "prepare_steps": prep, "dt": self.dt,
            "static": bool(static and crossed), "undershoot": False, "residual": res, "ke": ke,
            "pressure_walls": self.wall_pressure(), "pressure_top": self.top_pressure(),
            "phi": self.packing_fraction(), "slips": self.slips - slips0, "wall_slips": self.wall_slips - wslips0,
            "slip_distance": float(dacc[0]), "slip_work": float(dacc[1]), "capped": int(dacc[2]),
            "servo_v_min": v, "servo_v_max": v, "p_min": float(q.min()), "p_max": float(q.max()),
            "strain_steps": n, "pressure_before": float(ps[-2]) if n else math.nan,
            "height": float(self.walls[1] - self.walls[0]), "prepare_height": h_prep,
        }

    # ------------------------------------------------------------------ checkpoint
    def state(self) -> dict:
        """The engine's state as arrays and numbers only (a checkpoint stores it as data)."""
        keys = ["x", "v", "walls", "wall_v", "step_count", "time", "slips", "wall_slips", "events_logged",
                "pi", "pj", "hist", "wi", "wk", "whist", "slide", "wslide", "slip_acc"]
        if self.grains:
            keys.append("wg")
        if self.rotation:
            keys += ["w", "theta"]
        st = {k: getattr(self, k) for k in keys}
        st["target"] = math.nan if self.target is None else self.target
        # the step, and the last forces' wall readings the next stage's servo starts from
        st["dt"], st["wall_trace"], st["wall_force"] = self.dt, self._wall_trace, self.wall_force
        st["events"] = np.concatenate(self.events) if self.events else np.zeros((0, 3), np.int64)
        st["cost"] = dict(self.cost)
        return st

    def set_state(self, st: dict):
        carried = ("pi", "pj", "hist", "wi", "wk", "wg", "whist", "slide", "wslide")
        for k, v in st.items():
            if k in carried:
                continue
            if k == "events":
                self.events = [np.array(v, np.int64).reshape(-1, 3)] if len(v) else []
            elif k == "target":
                self.target = None if math.isnan(v) else float(v)
            elif k in ("step_count", "slips", "wall_slips", "events_logged"):
                setattr(self, k, int(v))
            elif k == "time":
                self.time = float(v)
            elif k == "dt":
                self.set_time_step(float(v))
            elif k == "wall_trace":
                self._wall_trace = float(v)
            elif k == "cost":
                self.cost = {c: int(n) for c, n in v.items()}
            else:
                getattr(self, k)[...] = v
        self._build()
        if self.friction:
            keys, wkeys = self._pair_keys(self.pi, self.pj), self._wall_keys(self.wi, self.wk, self.wg)
            okeys = self._pair_keys(st["pi"], st["pj"])
            owkeys = self._wall_keys(st["wi"], st["wk"], st.get("wg", np.full(len(st["wi"]), -1, np.intp)))
            self.hist = _carry(okeys, st["hist"], keys)
            self.whist = _carry(owkeys, st["whist"], wkeys)
            if self.count_slips:
                self.slide = _carry(okeys, st["slide"], keys).astype(np.uint8)
                self.wslide = _carry(owkeys, st["wslide"], wkeys).astype(np.uint8)
        self.cost = {c: int(n) for c, n in st["cost"].items()}


def _carry(old_keys, old_vals, new_keys):
    """Values of ``old_vals`` (sorted by ``old_keys``) at ``new_keys``; 0 where absent."""
    out = np.zeros(new_keys.size)
    if old_keys.size == 0 or new_keys.size == 0:
        return out
    o = np.argsort(old_keys, kind="stable")
    ok, ov = old_keys[o], old_vals[o]
    pos = np.searchsorted(ok, new_keys)
    pos = np.minimum(pos, ok.size - 1)
    hit = ok[pos] == new_keys
    out[hit] = ov[pos[hit]]
    return out
