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
for that step), hence ``|Ft| <= mu Fn`` always.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from . import _hertz_kernel as _k
from .packing import initial_packing

__all__ = ["hertz_mindlin_forces", "HertzEngine"]

# walls: 0 bottom (y=0), 1 top (y=H), 2 left (x=0), 3 right (x=W)
WALL_NAMES = ("bottom", "top", "left", "right")
_WALL_AXIS = np.array([1, 1, 0, 0])
_WALL_SIGN = np.array([1.0, -1.0, 1.0, -1.0])  # inward normal along the axis


def hertz_mindlin_forces(overlap, reff, vn, vt, hist, mu, *, kn, kt, gn, gt, dt,
                         slip_reset=0.8, friction=True):
    """The paper's Hertz-Mindlin force law on arrays of contacts (non-contacts: overlap <= 0).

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
        The primed constants ``kn', kt', gamma_n', gamma_t'``.
    dt : float
        Time step (the spring integrates ``v_t dt``).

    Returns
    -------
    fn, ft, hist, slipped : ndarray
        Normal force (>= 0, repulsive), signed tangential force along ``that``, the new
        elongation (0 where not touching), and the mask of Coulomb cap events.
    """
    overlap, reff, vn = (np.asarray(a, float) for a in (overlap, reff, vn))
    shape = np.broadcast_shapes(overlap.shape, reff.shape, vn.shape,
                                *(np.shape(a) for a in (vt, hist, mu) if a is not None))
    z = np.zeros(shape)
    cols = [np.ascontiguousarray(np.broadcast_to(z if a is None else np.asarray(a, float), shape)).ravel()
            for a in (overlap, reff, vn, vt, hist, mu)]
    fn, ft, h = (np.empty(z.size) for _ in range(3))
    slipped = np.empty(z.size, bool)
    _k.force_law(*cols, float(kn), float(kt), float(gn), float(gt), float(dt), float(slip_reset), bool(friction),
                 fn, ft, h, slipped)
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
        x, r, (w, h) = initial_packing(scene, seed) if initial is None else initial
        x, r = np.array(x, float), np.array(r, float)
        self.x, self.r = x, r
        self.n = n = r.size
        self.v = np.zeros((n, 2))
        self.m = np.ones(n) if scene.packing.density is None else scene.packing.density * np.pi * r ** 2
        self.inv_m = 1.0 / self.m
        if self.rotation:
            self.inertia = 0.5 * self.m * r ** 2
            self.w = np.zeros(n)
            self.theta = np.zeros(n)
        self.walls = np.array([0.0, h, 0.0, w])     # positions of the 4 walls along their axes
        self.wall_v = np.zeros(4)
        self.dt = scene.time_step()
        self.kn, self.kt = ph.kn, ph.kt_
        self.gn, self.gt = ph.gamma_n, ph.gamma_t_
        self.mu, self.wall_mu = ph.mu, ph.wall_mu_
        self.reset = ph.slip_reset
        self.damp = 1.0 / (1.0 + ph.damping * self.dt)
        self.g = np.asarray(ph.gravity, float) if "gravity" in eff else None
        self.skin = acc.skin
        self.servo_crossings = 4.0
        self.step_count = 0
        self.time = 0.0
        self.slips = 0          # particle-particle cap events (only with slip_accounting)
        self.wall_slips = 0
        self.events: list[np.ndarray] = []   # (step, i, j) rows of slip events
        self.cost = {"steps": 0, "pair_evaluations": 0, "slip_checks": 0, "readouts": 0, "rebuilds": 0}
        self.target = None
        self._events = np.zeros((0, 3), np.int64)
        self._scratch = np.zeros((n, _k.SCRATCH))
        self._build()
        self.force = np.zeros((n, 2))
        self.torque = np.zeros(n)
        self.wall_force = np.zeros(4)
        self.wall_shear = np.zeros(4)
        self._wall_trace = 0.0
        g = (0.0, 0.0) if self.g is None else self.g
        self._prm = np.array([self.kn, self.kt, self.gn, self.gt, self.dt, self.mu, self.wall_mu, self.reset,
                              self.damp, self.skin, g[0], g[1]], float)
        self._flags = np.array([self.friction, self.rotation, self.friction and self.wall_mu > 0,
                                self.count_slips and self.friction, self.g is not None], np.int64)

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
        # walls: disks within r + skin of a wall
        wi, wk = [], []
        for k in range(4):
            dist = _WALL_SIGN[k] * (x[:, _WALL_AXIS[k]] - self.walls[k])
            idx = np.flatnonzero(dist < r + self.skin)
            wi.append(idx)
            wk.append(np.full(idx.size, k))
        wi, wk = np.concatenate(wi).astype(np.intp), np.concatenate(wk).astype(np.intp)
        old = getattr(self, "pi", None)
        hist = np.zeros(pi.size)
        whist = np.zeros(wi.size)
        if old is not None and self.friction:
            hist = _carry(self._pair_keys(self.pi, self.pj), self.hist, self._pair_keys(pi, pj))
            whist = _carry(self.wi * 4 + self.wk, self.whist, wi * 4 + wk)
        self.pi, self.pj, self.hist = pi, pj, hist
        self.wi, self.wk, self.whist = wi, wk, whist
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

    # ------------------------------------------------------------------ forces
    def _kernel_forces(self, hist, whist, force, torque, wall_force, wall_shear, log):
        """One compiled force evaluation into the given output arrays; returns
        ``(trace, pair slips, wall slips)`` and logs cap events if ``log``."""
        flags = self._flags.copy()
        flags[_k.COUNT] = log
        ev = self._event_buffer() if log else self._events[:0]
        trace, ns, nws, nev = _k.forces(
            self.x, self.v, self._w(), self.r, self.pi, self.pj, self.reff, self.rsum, self.hist, hist,
            self._fn, self._ft, self._slipped, self.wi, self.wk, self.whist, whist,
            self._fn_w, self._ft_w, self._wslipped, self.walls, self.wall_v, self._prm, flags,
            force, torque, self._scratch, wall_force, wall_shear, ev, 0, self.step_count)
        if nev:
            self.events.append(ev[:nev].copy())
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
            self._kernel_forces(np.empty_like(self.hist), np.empty_like(self.whist), force,
                                np.zeros(self.n), wall_force, np.zeros(4), False)
            return self._table(force, wall_force)
        trace, ns, nws = self._kernel_forces(self.hist, self.whist, self.force, self.torque,
                                             self.wall_force, self.wall_shear, bool(self._flags[_k.COUNT]))
        self._wall_trace = trace
        self._count(1, ns, nws)
        return None

    def _w(self):
        return self.w if self.rotation else self._scratch[:0, 0]

    def _event_buffer(self):
        if self._events.shape[0] < self.pi.size + 1:
            self._events = np.zeros((max(1 << 16, 2 * self.pi.size), 3), np.int64)
        return self._events

    def _count(self, steps, ns, nws):
        if self._flags[_k.COUNT]:
            self.cost["slip_checks"] += steps * self.pi.size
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
        return table

    # ------------------------------------------------------------------ stepping
    def _servo_vector(self):
        """The servo state for the kernel: walls at ``wall_speed`` while the pressure is
        below half its target (the loose approach; re-entered if an impact spike ended it
        early while compressing), then proportional control ``v = -(P_target - P)/(K tau)``
        with the gain of :meth:`_servo_gain`, capped at ``wall_speed``."""
        if self.target is None:
            return np.zeros(8)
        return np.array([1.0, self.target, self._approach, self._decompressing, self._gain,
                         self.scene.protocol.wall_speed, "top" in self.servo, "right" in self.servo], float)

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
                self.pi, self.pj, self.reff, self.rsum, self.hist, self._fn, self._ft, self._slipped,
                self.wi, self.wk, self.whist, self._fn_w, self._ft_w, self._wslipped,
                self.walls, self.wall_v, self.x_ref, self.walls_ref, self._prm, self._flags, sv,
                self.force, self.torque, self._scratch, self.wall_force, self.wall_shear, ev)
            done += k
            self.step_count += k
            self.cost["pair_evaluations"] += k * self.pi.size
            if k:
                self._wall_trace = trace
            self._count(k, ns, nws)
            if nev:
                self.events.append(ev[:nev].copy())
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

    def _servo_gain(self, target):
        dmax = float(2 * self.r.max())
        reff = float(self.r.mean() / 2)
        f = target * dmax
        delta = (f / (self.kn * math.sqrt(reff))) ** (2 / 3)
        kc = 1.5 * self.kn * math.sqrt(reff * delta)
        height = max(self.walls[1] - self.walls[0], self.walls[3] - self.walls[2])
        stiff = kc / (4 * height)
        cross = height / dmax * math.sqrt(float(self.m.mean()) / kc)
        tau = self.servo_crossings * cross
        return 1.0 / (stiff * tau)

    # ------------------------------------------------------------------ diagnostics
    def kinetic_energy(self) -> float:
        ke = 0.5 * float(np.sum(self.m * np.einsum("ij,ij->i", self.v, self.v)))
        if self.rotation:
            ke += 0.5 * float(np.sum(self.inertia * self.w ** 2))
        return ke

    def mean_fn(self) -> float:
        pi, pj = self.pi, self.pj
        d = self.x[pi] - self.x[pj]
        ov = self.rsum - np.sqrt(np.einsum("ij,ij->i", d, d))
        c = ov > 0
        if not c.any():
            return 0.0
        return float(np.mean(self.kn * np.sqrt(ov[c] * self.reff[c]) * ov[c]))

    def residual(self, fbar: float) -> float:
        """RMS net force on the disks over the mean normal force (force-balance residual)."""
        if fbar <= 0:
            return math.inf
        f = self.force if self.g is None else self.force + self.m[:, None] * self.g
        return math.sqrt(float(np.mean(np.einsum("ij,ij->i", f, f)))) / fbar

    def packing_fraction(self) -> float:
        return float(np.sum(np.pi * self.r ** 2)) / self.area()

    # ------------------------------------------------------------------ relaxation
    def relax(self, target: float, *, max_steps=None, callback=None) -> dict:
        """Drive the servo walls to ``target`` pressure and relax to static.

        Returns the stage record: steps taken, static flag, residual, kinetic energy,
        pressures and slips counted during the stage.
        """
        acc = self.scene.accuracy
        self.target = float(target)
        self._decompressing = self.wall_pressure() > self.target
        self._approach = self.wall_pressure() < 0.5 * self.target
        self._gain = self._servo_gain(self.target)
        max_steps = acc.max_steps if max_steps is None else max_steps
        slips0, wslips0 = self.slips, self.wall_slips
        steps0 = self.step_count
        dmin = float(self.r.min() * 2)
        static = False
        res = ke = math.inf
        while self.step_count - steps0 < max_steps:
            self.step(acc.check_every)
            fbar = self.mean_fn()
            res = self.residual(fbar)
            ke = self.kinetic_energy() / self.n / max(fbar * dmin, 1e-300)
            perr = abs(self.wall_pressure() - self.target) / self.target
            if callback is not None:
                callback(self)
            if res < acc.force_tol and ke < acc.ke_tol and perr < acc.pressure_tol:
                static = True
                break
        self.wall_v[:] = 0.0
        return {
            "steps": self.step_count - steps0,
            "static": static,
            "residual": res,
            "ke": ke,
            "pressure_walls": self.wall_pressure(),
            "phi": self.packing_fraction(),
            "slips": self.slips - slips0,
            "wall_slips": self.wall_slips - wslips0,
        }

    # ------------------------------------------------------------------ checkpoint
    def state(self) -> dict:
        keys = ["x", "v", "walls", "wall_v", "step_count", "time", "slips", "wall_slips",
                "pi", "pj", "hist", "wi", "wk", "whist"]
        if self.rotation:
            keys += ["w", "theta"]
        st = {k: getattr(self, k) for k in keys}
        st["events"] = list(self.events)
        st["cost"] = dict(self.cost)
        return st

    def set_state(self, st: dict):
        for k, v in st.items():
            if k not in ("pi", "pj", "hist", "wi", "wk", "whist"):
                setattr(self, k, v)
        self._build()
        if self.friction:
            self.hist = _carry(self._pair_keys(st["pi"], st["pj"]), st["hist"], self._pair_keys(self.pi, self.pj))
            self.whist = _carry(st["wi"] * 4 + st["wk"], st["whist"], self.wi * 4 + self.wk)
        self.cost = dict(st["cost"])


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
