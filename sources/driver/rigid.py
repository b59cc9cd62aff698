"""The ``rigid`` contact model: pymunk's own impulse solver, the infinitely stiff limit.

Forces are the solver's accumulated impulses over the step, read for all contacts at once
with ``pymunk.batch.get_space_arbiters`` (no per-contact Python in the step loop). Facts
used (pymunk 7.4): friction combines as a product, so disks carry ``sqrt(mu)`` and walls
``wall_mu/sqrt(mu)``; ``collision_slop`` is set to 1e-3 (default 0.1 is a tenth of a
diameter); the batch read-out also returns cached arbiters of pairs no longer touching,
so contacts are kept only where the two shapes overlap now; the time step is never
changed during a run (that corrupts the next impulse read-out).

The top wall is a piston (dynamic body, no rotation, horizontal velocity held at zero)
pushed by ``F = P_cmd W``; ``P_cmd`` is adjusted at every static check so the *mean*
wall pressure meets the target (rigid forces are scale-free: this only sets the scale).
"""
from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb

from . import static as _static
from .packing import initial_packing

__all__ = ["RigidEngine"]


class RigidEngine:
    def __init__(self, scene, seed: int, *, initial=None):
        self.scene = scene
        eff = scene.effects
        ph, acc = scene.physics, scene.accuracy
        x, r, (w, h) = initial_packing(scene, seed) if initial is None else initial
        self.r = np.asarray(r, float)
        self.n = n = self.r.size
        self.rotation = "rotation" in eff
        self.mu, self.wall_mu = ph.mu, ph.wall_mu_
        self.m = np.ones(n) if scene.packing.density is None else scene.packing.density * np.pi * self.r ** 2
        self.dt = scene.time_step()
        sp = pymunk.Space()
        sp.iterations = acc.iterations
        sp.collision_slop = 1e-3 * float(2 * self.r.min())
        sp.damping = math.exp(-ph.damping)
        self.space = sp
        fd = math.sqrt(self.mu)
        self.bodies = []
        for k in range(n):
            mom = pymunk.moment_for_circle(self.m[k], 0, self.r[k]) if self.rotation else math.inf
            b = pymunk.Body(float(self.m[k]), mom)
            b.position = tuple(map(float, x[k]))
            s = pymunk.Circle(b, float(self.r[k]))
            s.friction, s.elasticity = fd, 0.0
            sp.add(b, s)
            self.bodies.append(b)
        fw = self.wall_mu / fd if fd > 0 else 0.0
        thick = float(self.r.max())
        big = 4 * max(w, h)
        self.W, self.H0 = w, h
        segs = {0: ((-big, -thick), (big, -thick)), 2: ((-thick, -big), (-thick, big)),
                3: ((w + thick, -big), (w + thick, big))}
        self.wall_bodies = {}
        for k, (a, b_) in segs.items():
            body = pymunk.Body(body_type=pymunk.Body.STATIC)
            seg = pymunk.Segment(body, a, b_, thick)
            seg.friction, seg.elasticity = fw, 0.0
            seg.filter = pymunk.ShapeFilter(group=1)   # walls never collide with each other
            sp.add(body, seg)
            self.wall_bodies[k] = body
        self.piston_mass = float(self.m.sum()) / 10
        piston = pymunk.Body(self.piston_mass, math.inf)
        piston.position = (0.0, h + thick)
        seg = pymunk.Segment(piston, (-big, 0.0), (big, 0.0), thick)
        seg.friction, seg.elasticity = fw, 0.0
        seg.filter = pymunk.ShapeFilter(group=1)
        sp.add(piston, seg)
        self.piston, self.thick = piston, thick
        self.wall_bodies[1] = piston
        # body id -> index (disks >= 0, walls -1 - k)
        self._ids = {}
        for k, b in enumerate(self.bodies):
            self._ids[b.id] = k
        for k, b in self.wall_bodies.items():
            self._ids[b.id] = -1 - k
        self._layout = None
        self.step_count, self.time = 0, 0.0
        self.cost = {"steps": 0, "readouts": 0, "arbiter_reads": 0}
        self.p_cmd = None
        self._trace = 0.0
        self.events = []

    # -------------------------------------------------------------- geometry
    @property
    def top(self) -> float:
        return float(self.piston.position.y) - self.thick

    def area(self) -> float:
        return self.W * self.top

    def positions(self):
        return np.array([b.position for b in self.bodies])

    # -------------------------------------------------------------- contacts
    def _contacts(self):
        """All current contacts: (a, b, force on b, normal a->b, point) as arrays."""
        buf = pb.Buffer()
        f = pb.ArbiterFields
        pb.get_space_arbiters(self.space, f.BODY_A_ID | f.BODY_B_ID | f.TOTAL_IMPULSE | f.NORMAL
                              | f.POINT_A_1 | f.POINT_B_1 | f.CONTACT_COUNT, buf)
        fb = ib = buf
        self.cost["arbiter_reads"] += 1
        fl = np.frombuffer(fb.float_buf(), dtype=np.float64).reshape(-1, 8)
        il = np.frombuffer(ib.int_buf(), dtype=np.int64).reshape(-1, 3)
        ids = np.array([self._ids.get(int(v), -99) for v in il[:, :2].ravel()], dtype=np.int64).reshape(-1, 2)
        a, b = ids[:, 0], ids[:, 1]
        imp, nrm, pa, pbb = fl[:, 0:2], fl[:, 2:4], fl[:, 4:6], fl[:, 6:8]
        # stale cached arbiters: keep only pairs whose shapes overlap now (within the slop)
        gap = np.einsum("ij,ij->i", pbb - pa, nrm)
        live = (il[:, 2] > 0) & (gap <= 2 * self.space.collision_slop + 1e-12) & (a != -99) & (b != -99)
        a, b, imp, nrm, pa, pbb = a[live], b[live], imp[live], nrm[live], pa[live], pbb[live]
        # TOTAL_IMPULSE is the impulse the solver applied to body A; the force on B is minus it
        return a, b, -imp / self.dt, nrm, 0.5 * (pa + pbb)

    def compute_forces(self, *, readout=False):
        a, b, fb, nrm, pt = self._contacts()
        x = self.positions()
        n = self.n
        net = np.zeros((n, 2))
        da, db = a >= 0, b >= 0
        np.add.at(net, b[db], fb[db])
        np.add.at(net, a[da], -fb[da])
        self.net_force = net
        # boundary stress from the wall contacts: force on the disk at the contact point
        wall_a, wall_b = (a < 0) & db, (b < 0) & da
        cen = np.array([self.W / 2, self.top / 2])
        f_disk = np.concatenate((fb[wall_a], -fb[wall_b]))
        pts = np.concatenate((pt[wall_a], pt[wall_b]))
        self._trace = -float(np.sum((pts - cen) * f_disk))
        self._wall_y = float(-np.sum(f_disk[:, 1][np.concatenate((a[wall_a], b[wall_b])) == -2]))
        if not readout:
            return None
        self.cost["readouts"] += 1
        # orient every contact as disk i -> j (j a disk or a wall index 0..3)
        swap = (a < 0) | ((b >= 0) & (b < a))
        i = np.where(swap, b, a)
        j = np.where(swap, a, b)
        f_on_j = np.where(swap[:, None], -fb, fb)     # force exerted by i on j
        nij = np.where(swap[:, None], -nrm, nrm)
        wall = j < 0
        j = np.where(wall, -1 - j, j)
        fn = np.einsum("ij,ij->i", f_on_j, nij)
        ft = np.linalg.norm(f_on_j - fn[:, None] * nij, axis=1)
        branch = np.where(wall[:, None], pt - x[i], x[np.where(wall, 0, j)] - x[i])
        mu_c = np.where(wall, self.wall_mu, self.mu)
        return {"i": i, "j": j, "wall": wall, "fn": fn, "ft": ft, "branch": branch, "point": pt,
                "force": f_on_j, "mu_contact": mu_c, "sliding": ft >= mu_c * fn * (1 - 1e-6),
                "net_force": net}

    def wall_pressure(self) -> float:
        return 0.5 * self._trace / self.area()

    # -------------------------------------------------------------- stepping
    def step(self, nsteps=1):
        vmax = self.scene.protocol.wall_speed
        for _ in range(nsteps):
            self.piston.force = (0.0, -self.p_cmd * self.W)
            self.space.step(self.dt)
            vy = max(-vmax, min(vmax, self.piston.velocity.y))
            self.piston.velocity = (0.0, vy)
            self.step_count += 1
            self.time += self.dt
        self.cost["steps"] += nsteps

    def kinetic_energy(self) -> float:
        return float(sum(b.kinetic_energy for b in self.bodies))

    def packing_fraction(self) -> float:
        return float(np.sum(np.pi * self.r ** 2)) / self.area()

    def relax(self, target, *, max_steps=None, callback=None):
        acc = self.scene.accuracy
        max_steps = acc.max_steps if max_steps is None else max_steps
        self.p_cmd = float(target) if self.p_cmd is None else self.p_cmd
        steps0 = self.step_count
        dmin = float(2 * self.r.min())
        static, res, ke = False, math.inf, math.inf
        while self.step_count - steps0 < max_steps:
            self.step(acc.check_every)
            self.compute_forces()
            p = self.wall_pressure()
            t = self.compute_forces(readout=True)
            pp = ~t["wall"]
            fbar = float(t["fn"][pp].mean()) if pp.any() else 0.0
            res = _static.residual(self.net_force, fbar)
            ke = _static.ke_ratio(self.kinetic_energy(), self.n, fbar, dmin)
            if p > 0:
                # mean pressure -> target (scale-free: only the scale changes); the command
                # stays within [1/4, 4] x target so the loose approach cannot crush the packing
                self.p_cmd *= min(2.0, max(0.5, (target / p) ** 0.5))
                self.p_cmd = min(4.0 * target, max(0.25 * target, self.p_cmd))
            if callback is not None:
                callback(self)
            if _static.is_static(res, ke, acc) and _static.at_target(p, target, acc):
                static = True
                break
        return {"steps": self.step_count - steps0, "dt": self.dt, "static": static, "residual": res, "ke": ke,
                "pressure_walls": self.wall_pressure(), "phi": self.packing_fraction(),
                "slips": -1, "wall_slips": -1}

    # -------------------------------------------------------------- checkpoint
    def state(self) -> dict:
        """Rigid scenes have one stage: a checkpoint holds its result, no engine state."""
        return {}
