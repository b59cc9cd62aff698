"""Compiled kernels of the ``hertz-mindlin`` engine (private; numba, cached on disk).

What numpy did per step in ~100 calls on pair-length arrays (gathers of the pair
columns, the force law, six ``bincount``s, the wall contacts, the integration) is here
one loop over the neighbour-list pairs, one over the wall candidates and one over the
disks; :func:`advance` runs whole stretches of steps (servo included) until the
neighbour list must be rebuilt, so Python is entered once per rebuild, not per step.

The arithmetic is the numpy formulation's, operation for operation and in the same
order (forces summed per disk as ``bincount`` does: the ``i``-side sums, minus the
``j``-side sums, plus the wall sums; no fused multiply-adds), so steps and whole runs
agree with the numpy reference in ``tests/test_driver_hertz.py`` to the last bit. The
boundary-stress trace that drives the servo is summed in contact order; the numpy engine
this replaced took it as a BLAS dot, whose last bits differ, and the servo carries that
into the trajectory (same physics, another realization of the relaxation). Pairs that
do not touch contribute nothing and are skipped: a first pass over the neighbour list
computes every pair's separation and lists the touching pairs in contact order, a second
evaluates the force law on those alone (the same operations on the same values, in the
same order, as one loop that skips the others; it saves the mispredicted branch on
"touching" in the loop that does the work). Disk indices are read as unsigned integers
(no negative-index wraparound code). Setting ``NUMBA_DISABLE_JIT=1`` runs the same code as
Python (slowly).

Parameter vectors (built by :class:`~.hertz.HertzEngine`):

* ``prm`` (float): kn, kt, gamma_n, gamma_t, dt, mu, wall_mu, slip_reset, damp, skin, g_x, g_y,
  the wall contacts' gamma_n, gamma_t (0 for undamped walls), the rotational damping factor,
  the stick ratio (a sliding contact sticks again below ``stick mu Fn``)
* ``flags`` (int): friction, rotation, wall friction, count slips, gravity, damping model
  (0 the paper's ``gamma' sqrt(delta R)``, 1 constant restitution, where ``gamma_n, gamma_t``
  hold ``2 sqrt(5/6) (-ln e)/sqrt(ln^2 e + pi^2)``), Coulomb test on the spring alone
* ``sv`` (float, servo): active, final target, approach, decompressing, gain, v_max, top,
  right, ramp start pressure, ramp duration, stage clock, controlled pressure (0 mean,
  1 top wall), and the extremes of the wall speed and of ``P / target`` over the stage;
  the approach flag, the clock and the extremes are updated in place.

Slips are counted as *onsets* (a contact that goes from sticking to sliding; one event until
it sticks again, i.e. until its tested tangential force falls below ``stick mu Fn`` or it
opens; ``stick = min(slip_reset, STICK_RATIO)``, so that a contact reset to ``mu Fn`` exactly
does not "stick" on every fluctuation of a step), with a per-contact state ``slide`` carried like the tangential history.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["contact_force", "force_law", "forces", "elastic_normal", "ramp_target", "advance", "pack", "PRM_NAMES",
           "FLAG_NAMES"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
#: disk indices as unsigned integers: indexing with them needs no negative-index wraparound
_u = numba.uintp

# prm / flags / sv slots: the names are the one source of the slots (``pack`` builds by name)
PRM_NAMES = ("kn", "kt", "gamma_n", "gamma_t", "dt", "mu", "wall_mu", "slip_reset", "damp", "skin", "g_x", "g_y",
             "wall_gamma_n", "wall_gamma_t", "damp_w", "stick")
KN, KT, GN, GT, DT, MU, WMU, RESET, DAMP, SKIN, GX, GY, WGN, WGT, DAMPW, STICK = range(len(PRM_NAMES))
NPRM = len(PRM_NAMES)
FLAG_NAMES = ("friction", "rotation", "wall_friction", "count", "gravity", "model", "spring")
FRICTION, ROTATION, WALL_FRICTION, COUNT, GRAVITY, MODEL, SPRING = range(len(FLAG_NAMES))
NFLAGS = len(FLAG_NAMES)
(S_ACTIVE, S_TARGET, S_APPROACH, S_DECOMP, S_GAIN, S_VMAX, S_TOP, S_RIGHT, S_P0, S_RAMP, S_CLOCK,
 S_CONTROL, S_UMIN, S_UMAX, S_PMIN, S_PMAX) = range(16)
NSV = 16
# scratch columns: i-side force (2), j-side force (2), wall force (2), i/j/wall torque
_FA, _FB, _FW, _TA, _TB, _TW = 0, 2, 4, 6, 7, 8
SCRATCH = 9
#: a sliding contact sticks again when its tested force falls below min(slip_reset, STICK_RATIO) mu Fn
STICK_RATIO = 0.9


def pack(names, dtype, **values):
    """The kernel's parameter vector ``prm`` (``names = PRM_NAMES``) or ``flags``
    (``FLAG_NAMES``) from values given by name: every slot exactly once, nothing else."""
    import numpy as np
    missing = [k for k in names if k not in values]
    extra = sorted(set(values) - set(names))
    if missing or extra:
        from maxforce.errors import ArgumentError
        raise ArgumentError("pack", "values", sorted(values), f"every name of {list(names)} once",
                            message=f"kernel parameters: missing {missing}, unknown {extra}")
    return np.array([values[k] for k in names], dtype)


@_jit
def contact_force(overlap, reff, vn, vt, hist, mu, kn, kt, gn, gt, dt, reset, friction, meff, model, spring):
    """One contact: ``(fn, ft, new history, slipped, |tested tangential force|)``; see
    :func:`~.hertz.hertz_mindlin_forces`. ``model`` 0: the paper's damping
    ``(gamma'/2) sqrt(delta R)``; 1: LIGGGHTS' constant restitution, damping
    ``gn sqrt(S_n m*)`` and ``gt sqrt(S_t m*)`` with ``S_n = 3/2 kn' sqrt(delta R)``,
    ``S_t = kt' sqrt(delta R)``. ``spring``: the Coulomb test on the spring force alone
    (damping added only while sticking), else on spring + damping."""
    touching = overlap > 0
    d = overlap if touching else 0.0
    s = math.sqrt(d * reff)
    if model == 0:
        fn = s * (kn * d - 0.5 * gn * vn)
        eta_t = 0.5 * gt * s
    else:
        fn = kn * s * d - gn * math.sqrt(1.5 * kn * s * meff) * vn
        eta_t = gt * math.sqrt(kt * s * meff)
    if fn < 0.0:                # np.maximum(fn, 0) (a NaN stays NaN)
        fn = 0.0
    if not friction:
        return fn, 0.0, 0.0, False, 0.0
    h = hist + vt * dt if touching else 0.0
    kts = kt * s
    if spring:
        tested = -kts * h
        ft = tested
    else:
        ft = -kts * h - eta_t * vt
        tested = ft
    cap = mu * fn
    slipped = abs(tested) > cap
    if slipped:
        ft = math.copysign(reset * cap, tested)
        h = -ft / kts if kts > 0 else 0.0
    elif spring:
        ft = tested - eta_t * vt
    return fn, ft, h, slipped, abs(tested)


@_jit
def force_law(overlap, reff, vn, vt, hist, mu, kn, kt, gn, gt, dt, reset, friction, meff, model, spring,
              fn, ft, h, slipped):
    """:func:`contact_force` over 1-d arrays (``mu``, ``meff`` arrays too), into ``fn, ft, h, slipped``."""
    for c in range(overlap.shape[0]):
        fn[c], ft[c], h[c], slipped[c], _ = contact_force(overlap[c], reff[c], vn[c], vt[c], hist[c], mu[c],
                                                          kn, kt, gn, gt, dt, reset, friction, meff[c],
                                                          model, spring)


@_jit
def _slip_sums(acc, ht, h, kt, overlap, radius):
    """A sliding contact's slip distance ``|ht - h|`` (trial spring ``ht`` capped to ``h``),
    the elastic energy the cap released and the count, added to ``acc``."""
    acc[0] += abs(ht - h)
    acc[1] += 0.5 * kt * math.sqrt(overlap * radius) * (ht * ht - h * h)
    acc[2] += 1.0


@_jit
def _slide(sl, prev, tested, cap, stick):
    """The slide state after this evaluation and whether it is an onset."""
    if sl:
        return True, not prev
    if prev and tested >= stick * cap:
        return True, False
    return False, False


@_jit
def _forces(x, v, w, r, inv_m, pi, pj, reff, rsum, hist, hist_out, fn_p, ft_p, sl_p, slide, slide_out,
            wi, wk, wg, gu, gr, whist, whist_out, fn_w, ft_w, sl_w, wslide, wslide_out, walls, wall_v, prm, flags,
            F, T, S, wall_force, wall_shear, ev, nev, room, step, acc, tc, tg):
    """Contact forces at the state ``x, v, w``: per-pair ``fn_p, ft_p, sl_p`` (cap events) and
    new history ``hist_out`` (may be ``hist``), the same per wall candidate (disk ``wi``, wall
    ``wk``, and ``wg``: -1 for the flat wall, else the index of a wall grain of radius ``gr``
    at ``gu`` along its wall, centred ``gr`` outside the wall's line), net force ``F``
    and torque ``T`` per disk (``S`` is scratch), normal and shear force per wall. With
    ``flags[COUNT]`` the slide states go to ``slide_out``/``wslide_out`` (may alias), slip
    onsets of pairs are logged as ``(step, i, j)`` rows of ``ev`` from row ``nev`` while
    ``nev < room``, and ``acc`` (3 floats) accumulates the plastic slip distance, the
    energy the cap removes from the springs, and the number of capped contact-steps.
    ``tc`` (intp, at least the pairs) and ``tg`` (float, (pairs, 4)) are scratch: the
    touching pairs' indices and their separation, distance and overlap.
    Returns ``(boundary-stress trace, pair onsets, wall onsets, nev)``."""
    kn, kt, gn, gt, dt = prm[KN], prm[KT], prm[GN], prm[GT], prm[DT]
    mu, wmu, reset = prm[MU], prm[WMU], prm[RESET]
    wgn, wgt = prm[WGN], prm[WGT]
    stick = prm[STICK]
    friction = flags[FRICTION] != 0
    rotation = flags[ROTATION] != 0
    wfriction = flags[WALL_FRICTION] != 0
    count = flags[COUNT] != 0
    model = flags[MODEL]
    spring = flags[SPRING] != 0
    n = x.shape[0]
    lim = min(room, ev.shape[0])
    for a in range(n):
        for b in range(SCRATCH):
            S[a, b] = 0.0
    nslip = 0
    m = pi.shape[0]
    nt = 0
    # pass 1: the geometry of every pair; the touching ones listed in contact order
    for c in range(m):
        i, j = _u(pi[c]), _u(pj[c])
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        overlap = rsum[c] - dist
        touch = overlap > 0
        tc[nt] = c
        tg[nt, 0] = dx
        tg[nt, 1] = dy
        tg[nt, 2] = dist
        tg[nt, 3] = overlap
        fn_p[c] = 0.0
        ft_p[c] = 0.0
        sl_p[c] = False
        if not touch:
            hist_out[c] = 0.0
            if count:
                slide_out[c] = 0
        nt += 1 if touch else 0
    # pass 2: the force law and the sums over the touching pairs, in contact order
    for t in range(nt):
        c = tc[t]
        i, j = _u(pi[c]), _u(pj[c])
        dx = tg[t, 0]
        dy = tg[t, 1]
        dist = tg[t, 2]
        overlap = tg[t, 3]
        nx = dx / dist
        ny = dy / dist
        tx, ty = -ny, nx
        dvx = v[i, 0] - v[j, 0]
        dvy = v[i, 1] - v[j, 1]
        vn = dvx * nx + dvy * ny
        vt = 0.0
        if friction:
            vt = dvx * tx + dvy * ty
            if rotation:
                vt -= w[i] * r[i] + w[j] * r[j]
        meff = 1.0 / (inv_m[i] + inv_m[j]) if model != 0 else 0.0
        h0 = hist[c]
        fn, ft, h, sl, tested = contact_force(overlap, reff[c], vn, vt, h0, mu, kn, kt, gn, gt, dt, reset,
                                              friction, meff, model, spring)
        fn_p[c] = fn
        ft_p[c] = ft
        hist_out[c] = h
        sl_p[c] = sl
        fx = fn * nx + ft * tx
        fy = fn * ny + ft * ty
        S[i, _FA] += fx
        S[i, _FA + 1] += fy
        S[j, _FB] += fx
        S[j, _FB + 1] += fy
        if rotation:
            S[i, _TA] += r[i] * ft
            S[j, _TB] += r[j] * ft
        if count:
            now, onset = _slide(sl, slide[c] != 0, tested, mu * fn, stick)
            slide_out[c] = 1 if now else 0
            if sl:
                _slip_sums(acc, h0 + vt * dt, h, kt, overlap, reff[c])
            if onset:
                nslip += 1
                if nev < lim:
                    ev[nev, 0] = step
                    ev[nev, 1] = i
                    ev[nev, 2] = j
                    nev += 1
    # walls: 0 bottom (y = 0), 1 top, 2 left (x = 0), 3 right; normal = sg e_ax into the box
    for k in range(4):
        wall_force[k] = 0.0
        wall_shear[k] = 0.0
    cx = 0.5 * (walls[2] + walls[3])
    cy = 0.5 * (walls[0] + walls[1])
    sx = 0.0
    sy = 0.0
    nwslip = 0
    for c in range(wi.shape[0]):
        i, k = _u(wi[c]), wk[c]
        on_y = k < 2
        ax = 1 if on_y else 0
        sg = 1.0 if k % 2 == 0 else -1.0
        g = wg[c]
        if g >= 0:
            # a wall grain: a pair contact with a rigid disk (infinite mass, not rotating) moving
            # with the wall; 1/R = 1/r_i + 1/r_g, reduced mass m_i, the wall's mu and damping
            rg = gr[g]
            off = walls[k] - sg * rg
            if on_y:
                dx = x[i, 0] - gu[g]
                dy = x[i, 1] - off
            else:
                dx = x[i, 0] - off
                dy = x[i, 1] - gu[g]
            dist = math.sqrt(dx * dx + dy * dy)
            overlap = r[i] + rg - dist
            if not overlap > 0:
                fn_w[c] = 0.0
                ft_w[c] = 0.0
                whist_out[c] = 0.0
                sl_w[c] = False
                if count:
                    wslide_out[c] = 0
                continue
            nx = dx / dist
            ny = dy / dist
            tx, ty = -ny, nx
            dvx = v[i, 0] - (0.0 if on_y else wall_v[k])
            dvy = v[i, 1] - (wall_v[k] if on_y else 0.0)
            vn = dvx * nx + dvy * ny
            vt = 0.0
            if friction:
                vt = dvx * tx + dvy * ty
                if rotation:
                    vt -= w[i] * r[i]
            meff = 1.0 / inv_m[i] if model != 0 else 0.0
            reff_g = r[i] * rg / (r[i] + rg)
            wh0 = whist[c]
            fn, ft, h, sl, tested = contact_force(overlap, reff_g, vn, vt, wh0, wmu, kn, kt, wgn, wgt, dt, reset,
                                                  wfriction, meff, model, spring)
            fn_w[c] = fn
            ft_w[c] = ft
            whist_out[c] = h
            sl_w[c] = sl
            if count:
                now, onset = _slide(sl, wslide[c] != 0, tested, wmu * fn, stick)
                wslide_out[c] = 1 if now else 0
                if sl:
                    _slip_sums(acc, wh0 + vt * dt, h, kt, overlap, reff_g)
                if onset:
                    nwslip += 1
            fwx = fn * nx + ft * tx
            fwy = fn * ny + ft * ty
            S[i, _FW] += fwx
            S[i, _FW + 1] += fwy
            if rotation:
                S[i, _TW] += r[i] * ft
            # the wall's normal force and shear: the components along its inward normal and tangent
            if on_y:
                wall_force[k] += sg * fwy
                wall_shear[k] += -sg * fwx
            else:
                wall_force[k] += sg * fwx
                wall_shear[k] += sg * fwy
            arm = r[i] - 0.5 * overlap
            sx += (x[i, 0] - arm * nx - cx) * fwx
            sy += (x[i, 1] - arm * ny - cy) * fwy
            continue
        overlap = r[i] - sg * (x[i, ax] - walls[k])
        vn = sg * (v[i, ax] - wall_v[k])
        vt = 0.0
        if friction:
            vt = -sg * v[i, 0] if on_y else sg * v[i, 1]     # that = z x n
            if rotation:
                vt = vt - w[i] * r[i]
        meff = 1.0 / inv_m[i] if model != 0 else 0.0
        wh0 = whist[c]
        fn, ft, h, sl, tested = contact_force(overlap, r[i], vn, vt, wh0, wmu, kn, kt, wgn, wgt, dt, reset,
                                              wfriction, meff, model, spring)
        fn_w[c] = fn
        ft_w[c] = ft
        whist_out[c] = h
        sl_w[c] = sl
        if count:
            now, onset = _slide(sl, wslide[c] != 0, tested, wmu * fn, stick)
            wslide_out[c] = 1 if now and overlap > 0 else 0
            if sl:
                _slip_sums(acc, wh0 + vt * dt, h, kt, overlap, r[i])
            if onset:
                nwslip += 1
        if on_y:
            fwx = -sg * ft
            fwy = sg * fn
        else:
            fwx = sg * fn
            fwy = sg * ft
        S[i, _FW] += fwx
        S[i, _FW + 1] += fwy
        if rotation:
            S[i, _TW] += r[i] * ft
        wall_force[k] += fn
        wall_shear[k] += ft
        # lever from the box centre to the contact point (boundary stress)
        arm = r[i] - 0.5 * overlap
        ex = 0.0 if on_y else 1.0
        sx += (x[i, 0] - cx - arm * ex * sg) * fwx
        sy += (x[i, 1] - cy - arm * (1.0 - ex) * sg) * fwy
    for a in range(n):
        F[a, 0] = S[a, _FA] - S[a, _FB] + S[a, _FW]
        F[a, 1] = S[a, _FA + 1] - S[a, _FB + 1] + S[a, _FW + 1]
        if rotation:
            T[a] = -(S[a, _TA] + S[a, _TB]) - S[a, _TW]
    return -(sx + sy), nslip, nwslip, nev


@_jit
def forces(x, v, w, r, inv_m, pi, pj, reff, rsum, hist, hist_out, fn_p, ft_p, sl_p, slide, slide_out,
           wi, wk, wg, gu, gr, whist, whist_out, fn_w, ft_w, sl_w, wslide, wslide_out, walls, wall_v, prm, flags,
           F, T, S, wall_force, wall_shear, ev, nev, room, step, acc):
    """Contact forces at the state ``x, v, w``; see :func:`_forces` (its buffers ``tc, tg``
    allocated here; :func:`advance` allocates them once per call)."""
    m = pi.shape[0]
    return _forces(x, v, w, r, inv_m, pi, pj, reff, rsum, hist, hist_out, fn_p, ft_p, sl_p, slide, slide_out,
                   wi, wk, wg, gu, gr, whist, whist_out, fn_w, ft_w, sl_w, wslide, wslide_out, walls, wall_v, prm, flags,
                   F, T, S, wall_force, wall_shear, ev, nev, room, step, acc, np.empty(m, np.intp), np.empty((m, 4)))


@_jit
def elastic_normal(x, pi, pj, rsum, reff, kn, out):
    """``kn sqrt(delta R) delta`` of each touching pair (``delta = rsum - |x_i - x_j| > 0``), in
    contact order, into ``out``; returns how many. :meth:`~.hertz.HertzEngine.mean_fn`'s
    operations, elementwise as numpy did them (``|d|^2 = d_x d_x + d_y d_y``, einsum's order),
    so that numpy's mean of ``out[:k]`` is that of the numpy formulation to the bit."""
    k = 0
    for c in range(pi.shape[0]):
        i, j = _u(pi[c]), _u(pj[c])
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        ov = rsum[c] - math.sqrt(dx * dx + dy * dy)
        if ov > 0:
            out[k] = kn * math.sqrt(ov * reff[c]) * ov
            k += 1
    return k


@_jit
def ramp_target(sv):
    """The servo's target now: geometric from ``sv[S_P0]`` to ``sv[S_TARGET]`` over
    ``sv[S_RAMP]`` time units of the stage clock (the final target without a ramp)."""
    tgt = sv[S_TARGET]
    p0, ramp, clock = sv[S_P0], sv[S_RAMP], sv[S_CLOCK]
    if ramp > 0.0 and p0 > 0.0 and clock < ramp:
        return p0 * (tgt / p0) ** (clock / ramp)
    return tgt


@_jit
def advance(nsteps, step0, time, x, v, w, theta, r, inv_m, inertia, pi, pj, reff, rsum, hist, fn_p, ft_p, sl_p,
            slide, wi, wk, wg, gu, gr, whist, fn_w, ft_w, sl_w, wslide, walls, wall_v, x_ref, walls_ref, prm, flags, sv,
            F, T, S, wall_force, wall_shear, ev, room, acc):
    """Up to ``nsteps`` semi-implicit Euler steps (forces, kick, drift, servo, walls),
    stopping after a step that moved a disk or wall far enough for a neighbour-list
    rebuild, or before one whose slip onsets might overflow ``ev`` while the log has room.

    The servo: walls at ``v_max`` inward while the pressure is below half the target (the
    loose approach), then ``v = -(P_target(t) - P) gain`` capped at ``v_max``, with the
    ramped target of :func:`ramp_target`; in a decompression stage the walls only move
    outward (``v >= 0``: no re-compression).

    Returns ``(steps done, time, trace, pair onsets, wall onsets, logged events, rebuild)``.
    """
    dt, damp, skin = prm[DT], prm[DAMP], prm[SKIN]
    dampw = prm[DAMPW]
    gx, gy = prm[GX], prm[GY]
    gravity = flags[GRAVITY] != 0
    rotation = flags[ROTATION] != 0
    count = flags[COUNT] != 0
    n = x.shape[0]
    m = pi.shape[0]
    trace = 0.0
    nslip = 0
    nwslip = 0
    nev = 0
    done = 0
    rebuild = False
    tc = np.empty(m, np.intp)
    tg = np.empty((m, 4))
    while done < nsteps:
        if count and room > ev.shape[0] and nev + m > ev.shape[0]:
            break
        trace, a, b, nev = _forces(x, v, w, r, inv_m, pi, pj, reff, rsum, hist, hist, fn_p, ft_p, sl_p, slide, slide,
                                   wi, wk, wg, gu, gr, whist, whist, fn_w, ft_w, sl_w, wslide, wslide, walls, wall_v, prm,
                                   flags, F, T, S, wall_force, wall_shear, ev, nev, room, step0 + done, acc, tc, tg)
        nslip += a
        nwslip += b
        dmax2 = 0.0
        for i in range(n):
            ax = F[i, 0] * inv_m[i]
            ay = F[i, 1] * inv_m[i]
            if gravity:
                ax += gx
                ay += gy
            v[i, 0] += dt * ax
            v[i, 1] += dt * ay
            v[i, 0] *= damp
            v[i, 1] *= damp
            x[i, 0] += dt * v[i, 0]
            x[i, 1] += dt * v[i, 1]
            if rotation:
                w[i] += dt * T[i] / inertia[i]
                w[i] *= dampw
                theta[i] += dt * w[i]
            ddx = x[i, 0] - x_ref[i, 0]
            ddy = x[i, 1] - x_ref[i, 1]
            d2 = ddx * ddx + ddy * ddy
            if d2 > dmax2:
                dmax2 = d2
        if sv[S_ACTIVE] != 0:
            # servo on the controlled pressure of this step's forces (HertzEngine._servo_gain)
            target = sv[S_TARGET]
            if sv[S_CONTROL] != 0:
                p = wall_force[1] / (walls[3] - walls[2])
            else:
                area = (walls[1] - walls[0]) * (walls[3] - walls[2])
                p = 0.5 * trace / area
            vmax = sv[S_VMAX]
            approach = sv[S_APPROACH] != 0
            if approach and p >= 0.5 * target:
                approach = False
            elif not approach and p < 0.2 * target and sv[S_DECOMP] == 0:
                approach = True     # an impact spike ended the approach too early
            if approach:
                u = -vmax
            else:
                u = max(-vmax, min(vmax, -(ramp_target(sv) - p) * sv[S_GAIN]))
                if sv[S_DECOMP] != 0 and u < 0.0:
                    u = 0.0         # decompression: the walls never move inward
            sv[S_APPROACH] = 1.0 if approach else 0.0
            sv[S_CLOCK] += dt
            if u < sv[S_UMIN]:
                sv[S_UMIN] = u
            if u > sv[S_UMAX]:
                sv[S_UMAX] = u
            q = p / target
            if q < sv[S_PMIN]:
                sv[S_PMIN] = q
            if q > sv[S_PMAX]:
                sv[S_PMAX] = q
            if sv[S_TOP] != 0:
                wall_v[1] = u
            if sv[S_RIGHT] != 0:
                wall_v[3] = u
        dwall = 0.0
        for k in range(4):
            walls[k] += dt * wall_v[k]
            dw = abs(walls[k] - walls_ref[k])
            if dw > dwall:
                dwall = dw
        time += dt
        done += 1
        dmax = math.sqrt(dmax2)
        if 2 * dmax > skin or dmax + dwall > skin:
            rebuild = True
            break
    return done, time, trace, nslip, nwslip, nev, rebuild
