"""The hertz-mindlin driver: force law, physics checks, effects, protocol, checkpoints."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import quad

import maxforce
from maxforce import Scene, scenes
from maxforce_sources.driver.hertz import HertzEngine, hertz_mindlin_forces
from maxforce_sources.driver.protocol import iter_stages

# A small scene for the default suite: static in a couple of seconds.
SMALL = scenes.default(packing={"n": 120}, protocol={"compress": [5.0], "decompress": [2.0, 0.8]})


@pytest.fixture(scope="module")
def small_run():
    return maxforce.simulate(SMALL)


def two_disks(v0, *, gamma_n=0.0, mu=0.0, kn=2e5, r=0.5):
    sc = Scene(packing={"n": 2, "diameters": [2 * r], "fractions": [1.0]},
               physics={"mu": mu, "wall_mu": 0.0, "kn": kn, "gamma_n": gamma_n, "damping": 0.0},
               measure=["forces"], accuracy={"dt": 2e-5, "skin": 0.5})
    x = np.array([[5.0, 5.0], [5.0 + 2 * r + 0.01, 5.0]])
    e = HertzEngine(sc, 0, initial=(x, np.full(2, r), (10.0 + 2 * r, 10.0)))
    e.v[:] = [[v0 / 2, 0.0], [-v0 / 2, 0.0]]
    return e


def collide(e):
    """Step a head-on collision through; return (max overlap, contact duration, v_out/v_in)."""
    v_in = e.v[0, 0] - e.v[1, 0]
    dmax, t_on, t_off = 0.0, None, None
    for _ in range(200000):
        e.step()
        delta = 2 * e.r[0] - (e.x[1, 0] - e.x[0, 0])
        if delta > 0 and t_on is None:
            t_on = e.time
        if delta > 0:
            dmax = max(dmax, delta)
        if t_on is not None and delta <= 0:
            t_off = e.time
            break
    return dmax, t_off - t_on, (e.v[1, 0] - e.v[0, 0]) / v_in


@pytest.mark.parametrize("v0", [0.2, 2.0])
def test_two_disk_head_on_collision_follows_hertz_law(v0):
    kn, r = 2e5, 0.5
    e = two_disks(v0, kn=kn, r=r)
    dmax, tc, e_rest = collide(e)
    reff, meff = r / 2, 0.5
    k = kn * math.sqrt(reff)                            # F = k delta^(3/2)
    dmax_th = (5 * meff * v0 ** 2 / (4 * k)) ** 0.4     # energy: m v^2/2 = (2/5) k delta^(5/2)
    integral = quad(lambda u: 1 / math.sqrt(1 - u ** 2.5), 0, 1)[0]
    tc_th = 2 * dmax_th / v0 * integral
    assert dmax == pytest.approx(dmax_th, rel=2e-3)
    assert tc == pytest.approx(tc_th, rel=5e-3)
    assert e_rest == pytest.approx(1.0, abs=2e-3)        # no damping: elastic
    # the read-out force is the Hertz law of the read-out overlap
    e2 = two_disks(v0, kn=kn, r=r)
    while 2 * r - (e2.x[1, 0] - e2.x[0, 0]) < 0.5 * dmax_th:
        e2.step()
    t = e2.compute_forces(readout=True)
    pp = ~t["wall"]
    assert t["fn"][pp] == pytest.approx(k * t["delta"][pp] ** 1.5 - 0.5 * 0 * 1, rel=1e-12)


def test_restitution_follows_the_damping_scaling_law():
    # m d'' = -k d^1.5 - c d^0.5 d': rescaling d ~ v^(4/5) leaves one number, c v^(1/5)/sqrt(m k),
    # so e(v, c) = e(32 v, c/2); and damping makes e < 1, more of it makes e smaller
    e1 = collide(two_disks(0.1, gamma_n=1500.0))[2]
    e2 = collide(two_disks(3.2, gamma_n=750.0))[2]
    e3 = collide(two_disks(0.1, gamma_n=3000.0))[2]
    assert 0.2 < e3 < e1 < 0.95
    assert e1 == pytest.approx(e2, abs=2e-3)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-0.02, 0.05), st.floats(0.1, 0.7), st.floats(-5, 5), st.floats(-5, 5),
                       st.floats(-0.05, 0.05)), min_size=1, max_size=30),
    st.floats(0.0, 1.0), st.floats(0.05, 1.0))
def test_force_law_never_exceeds_coulomb(rows, mu, reset):
    ov, reff, vn, vt, h = map(np.array, zip(*rows))
    fn, ft, hnew, slipped = hertz_mindlin_forces(ov, reff, vn, vt, h, mu, kn=2e5, kt=5e4, gn=200, gt=100,
                                                 dt=1e-3, slip_reset=reset)
    assert np.all(fn >= 0)
    assert np.all(np.abs(ft) <= mu * fn * (1 + 1e-12))
    assert np.all(fn[ov <= 0] == 0) and np.all(hnew[ov <= 0] == 0)
    # a cap event leaves exactly slip_reset * mu * Fn, with the spring holding it
    if slipped.any():
        assert np.allclose(np.abs(ft[slipped]), reset * mu * fn[slipped], rtol=1e-12)
        s = np.sqrt(ov[slipped] * reff[slipped])
        assert np.allclose(-5e4 * s * hnew[slipped], ft[slipped], rtol=1e-9, atol=1e-300)


def test_static_state_force_balance_and_pressures(small_run):
    run = small_run
    sc = run.scene
    assert run.stages["static"].all()
    assert np.all(run.stages["residual"] < sc.accuracy.force_tol)
    assert np.all(np.abs(run.stages["pressure_walls"] / run.stages["target"] - 1) < sc.accuracy.pressure_tol)
    # contact stress tensor (walls included) and the wall forces agree at a static state
    assert np.allclose(run.stages["pressure_stress"], run.stages["pressure_walls"], rtol=1e-3)
    for c in run.snapshots:
        # independent force balance from the table: net force on each disk from its contacts
        n = sc.packing.n
        f_on = np.zeros((n, 2))
        np.add.at(f_on, c.j[~c.wall], c.force[~c.wall])
        np.add.at(f_on, c.i, -c.force)
        fbar = c.fn[~c.wall].mean()
        assert math.sqrt(np.mean(np.sum(f_on ** 2, axis=1))) / fbar < 1.5 * sc.accuracy.force_tol
        assert c.pressure == pytest.approx(c.meta["pressure_walls"], rel=1e-3)
        assert not c.over_coulomb(1e-12).any()
        assert c.wall.any() and set(np.unique(c.j[c.wall])) <= {0, 1, 2, 3}
        # branch vectors of particle contacts have length ~ r_i + r_j - delta
        pp = ~c.wall
        assert np.all(np.linalg.norm(c.branch[pp], axis=1) <= 1.4 + 1e-9)


def test_coulomb_never_exceeded_during_compression():
    sc = SMALL.replace(protocol={"compress": [5.0], "decompress": []})
    e = HertzEngine(sc, 1)
    e.start_servo(5.0, approach=True, decompressing=False)
    worst = 0.0
    for _ in range(60):
        e.step(50)
        t = e.compute_forces(readout=True)
        if t["fn"].size:
            worst = max(worst, float(np.max(t["ft"] - t["mu_contact"] * t["fn"])))
    assert worst <= 1e-12 * 5.0


def test_energy_decreases_under_damping():
    # frictionless, walls fixed, viscous contacts + global damping: E = KE + Hertz energy never grows
    sc = SMALL.replace(physics={"mu": 0.0, "wall_mu": 0.0, "damping": 0.5}, measure=["walls"])
    e = HertzEngine(sc, 2)
    e.relax(5.0, max_steps=4000)                  # a dense, loaded state
    rng = np.random.default_rng(0)
    e.v += rng.normal(0, 0.3, e.v.shape)
    e.target = None

    def energy():
        pi, pj = e.pi, e.pj
        d = np.linalg.norm(e.x[pi] - e.x[pj], axis=1)
        ov = np.clip(e.rsum - d, 0, None)
        u = 0.4 * e.kn * np.sqrt(e.reff) * ov ** 2.5
        ow = np.clip(e.r[e.wi] - e.wsign * (e.x[e.wi, e.wax] - e.walls[e.wk]), 0, None)
        uw = 0.4 * e.kn * np.sqrt(e.r[e.wi]) * ow ** 2.5
        return e.kinetic_energy() + u.sum() + uw.sum()

    es = [energy()]
    for _ in range(40):
        e.step(25)
        es.append(energy())
    es = np.array(es)
    assert es[-1] < 0.5 * es[0]
    assert np.all(np.diff(es) <= 1e-9 * es[0])


def test_dropping_a_measurement_is_cheaper_and_leaves_the_rest_identical(small_run):
    full = small_run
    lean = maxforce.simulate(SMALL.replace(measure=["forces", "walls"]))
    assert full.cost["slip_checks"] > 0 and lean.cost["slip_checks"] == 0
    assert lean.cost["steps"] == full.cost["steps"]
    for k in ("pressure_walls", "phi", "steps", "residual"):
        assert np.array_equal(full.stages[k], lean.stages[k])
    for a, b in zip(full.snapshots, lean.snapshots):
        assert np.array_equal(a.fn, b.fn) and np.array_equal(a.ft, b.ft) and np.array_equal(a.i, b.i)
    assert np.all(lean.stages["slips"] == -1) and lean.events is None
    walls_only = maxforce.simulate(SMALL.replace(measure=["walls"]))
    assert walls_only.cost["readouts"] == 0 and walls_only.snapshots == []
    assert np.array_equal(walls_only.stages["pressure_walls"], full.stages["pressure_walls"])
    # snapshots only where asked
    one = maxforce.simulate(SMALL.replace(measure=["forces", "walls"], protocol={"snapshot_at": [0.8]}))
    assert one.cost["readouts"] == 1 and len(one.snapshots) == 1
    assert np.array_equal(one.snapshot(0.8).fn, full.snapshot(0.8).fn)


def test_frictionless_scene_carries_no_rotation():
    e = HertzEngine(SMALL.replace(physics={"mu": 0.0, "wall_mu": 0.0}, measure=["forces"]), 0)
    assert not e.rotation and not hasattr(e, "w")
    assert HertzEngine(SMALL, 0).rotation


def test_decompression_slips(small_run):
    run = small_run
    p, ns = run.slip_curve()[:2]
    assert ns[0] == 0 and np.all(np.diff(ns) >= 0) and np.all(np.diff(p) < 0)
    pm, n = run.slip_density()
    assert np.all(n >= 0) and np.all((pm < p[:-1]) & (pm > p[1:]))
    # every counted slip is logged once, with its pair
    assert run.events.shape[0] == int(run.stages["slips"].sum())
    assert np.all(run.events[:, 1] < run.events[:, 2])
    with pytest.raises(maxforce.MaxforceError, match="no snapshot at pressure"):
        run.snapshot(3.0)


def test_load_through_the_registry_streams_contacts():
    sc = SMALL.replace(protocol={"compress": [5.0], "decompress": []})
    snaps = maxforce.load("driver", sc)
    assert len(snaps) == 1 and isinstance(snaps[0], maxforce.Contacts)
    assert snaps[0].provenance.source == "driver" and snaps[0].mu == 0.1
    with pytest.raises(maxforce.MaxforceError, match="unknown option"):
        maxforce.load("driver", sc, mu=0.3)


def test_same_seed_same_run_other_seed_other_packing():
    sc = SMALL.replace(protocol={"compress": [5.0], "decompress": []}, measure=["walls"])
    a, b = maxforce.simulate(sc), maxforce.simulate(sc)
    assert np.array_equal(a.stages["pressure_walls"], b.stages["pressure_walls"])
    c = maxforce.simulate(sc.with_seed(1))
    assert not np.array_equal(a.stages["phi"], c.stages["phi"])


def test_checkpoint_resume_gives_the_uninterrupted_run(tmp_path, small_run):
    ck = tmp_path / "run.ckpt"
    it = iter_stages(SMALL, checkpoint=ck)
    next(it), next(it)           # two stages done, then "interrupted"
    it.close()
    resumed = maxforce.simulate(SMALL, checkpoint=ck)
    # bit-identical, across the boundary where the step changes (stage 2 takes P = 2's, not 5's)
    st = small_run.stages
    assert st["dt"][2] > st["dt"][1]
    assert resumed.stages.keys() == st.keys()
    for k in st:
        assert np.array_equal(resumed.stages[k], st[k], equal_nan=st[k].dtype.kind == "f"), k
    for a, b in zip(resumed.snapshots, small_run.snapshots, strict=True):
        for col in ("fn", "ft", "branch", "force", "sliding"):
            assert np.array_equal(getattr(a, col), getattr(b, col)), col
        assert (a.step, a.time) == (b.step, b.time)
        # the dimensionless state (P/kn', overlap, phi, Z) survives the checkpoint too
        assert dict(a.meta) == dict(b.meta) and "p_over_kn" in a.meta
    assert np.array_equal(resumed.events, small_run.events)
    with pytest.raises(maxforce.MaxforceError, match="another scene"):
        maxforce.simulate(SMALL.with_seed(5), checkpoint=ck)


def test_default_scene_runs_static_everywhere():
    # ~1 s with the compiled step (it was the slow test before the kernel)
    run = maxforce.simulate(scenes.default())
    assert run.stages["static"].all()
    assert np.allclose(run.stages["pressure_stress"], run.stages["pressure_walls"], rtol=1e-3)
    p, ns = run.slip_curve()[:2]
    assert ns[-1] > 0


@pytest.mark.slow
def test_paper_scene_runs_static_everywhere():
    """The paper-sized scene (N = 4000, mu = 0.1, P 83.5 -> 0.27): static at every stage,
    stress equal to the wall pressure, slips growing on decompression."""
    run = maxforce.simulate(scenes.paper())
    assert run.stages["static"].all()
    assert np.allclose(run.stages["pressure_stress"], run.stages["pressure_walls"], rtol=1e-3)
    p, ns = run.slip_curve()[:2]
    assert np.all(np.diff(ns) >= 0) and ns[-1] > ns[1] > 0


# ---------------------------------------------------------------------- compiled vs numpy
# The engine's step is compiled (sources/driver/_hertz_kernel.py). The reference
# below is the numpy formulation it replaced, written independently of the kernel: the
# force law on arrays, forces summed per disk with bincount, wall contacts, semi-implicit
# Euler and the servo. The kernel keeps numpy's operation order, so everything must agree
# to the bit, provided the boundary-stress trace is summed in order here too (a BLAS dot
# differs in the last bits, and the servo carries that into the trajectory).

def _law_numpy(overlap, reff, vn, vt, hist, mu, *, kn, kt, gn, gt, dt, slip_reset, friction):
    touching = overlap > 0
    d = np.where(touching, overlap, 0.0)
    s = np.sqrt(d * reff)
    fn = np.maximum(s * (kn * d - 0.5 * gn * vn), 0.0)
    if not friction:
        z = np.zeros_like(fn)
        return fn, z, z, np.zeros(fn.shape, bool), z
    h = np.where(touching, hist + vt * dt, 0.0)
    kts = kt * s
    ft = -kts * h - 0.5 * gt * s * vt
    cap = mu * fn
    tested = np.abs(ft)
    slipped = tested > cap
    ftr = np.copysign(slip_reset * cap, ft)
    ft = np.where(slipped, ftr, ft)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(slipped, np.where(kts > 0, -ftr / kts, 0.0), h)
    return fn, ft, h, slipped, tested


def _step_numpy(e):
    """One step of engine ``e``'s state in numpy; returns the new state (``e`` untouched)."""
    x, v, r, n = e.x.copy(), e.v.copy(), e.r, e.n
    pi, pj = e.pi, e.pj
    law = dict(kn=e.kn, kt=e.kt, gn=e.gn, gt=e.gt, dt=e.dt, slip_reset=e.reset)
    d = x[pi] - x[pj]
    dist = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    nrm = d / dist[:, None]
    tx, ty = -nrm[:, 1], nrm[:, 0]
    dv = v[pi] - v[pj]
    vn = dv[:, 0] * nrm[:, 0] + dv[:, 1] * nrm[:, 1]
    vt = dv[:, 0] * tx + dv[:, 1] * ty
    if e.rotation:
        vt -= e.w[pi] * r[pi] + e.w[pj] * r[pj]
    overlap = e.rsum - dist
    fn, ft, hist, slipped, tested = _law_numpy(overlap, e.reff, vn, vt, e.hist, e.mu, friction=e.friction, **law)
    # slip onsets: a contact that was sticking and is capped now; it slides until its tested
    # force falls below slip_reset mu Fn or it opens
    was = e.slide != 0
    onset = slipped & ~was
    slide = (overlap > 0) & (slipped | (was & (tested >= e.reset * e.mu * fn)))
    fx, fy = fn * nrm[:, 0] + ft * tx, fn * nrm[:, 1] + ft * ty
    Fx = np.bincount(pi, fx, n) - np.bincount(pj, fx, n)
    Fy = np.bincount(pi, fy, n) - np.bincount(pj, fy, n)
    tq = -(np.bincount(pi, r[pi] * ft, n) + np.bincount(pj, r[pj] * ft, n))
    wi, wk, ax, sg = e.wi, e.wk, e.wax, e.wsign
    overlap_w = r[wi] - sg * (x[wi, ax] - e.walls[wk])
    vn_w = sg * (v[wi, ax] - e.wall_v[wk])
    vt_w = np.where(ax == 1, -sg * v[wi, 0], sg * v[wi, 1])
    if e.rotation:
        vt_w = vt_w - e.w[wi] * r[wi]
    fn_w, ft_w, whist, wslipped, _ = _law_numpy(overlap_w, r[wi], vn_w, vt_w, e.whist, e.wall_mu,
                                             friction=e.friction and e.wall_mu > 0, **law)
    on_y = ax == 1
    fwx = np.where(on_y, -sg * ft_w, sg * fn_w)
    fwy = np.where(on_y, sg * fn_w, sg * ft_w)
    Fx += np.bincount(wi, fwx, n)
    Fy += np.bincount(wi, fwy, n)
    tq -= np.bincount(wi, r[wi] * ft_w, n)
    cen = 0.5 * (e.walls[[2, 0]] + e.walls[[3, 1]])
    lever = x[wi] - cen - (r[wi] - 0.5 * overlap_w)[:, None] * np.where(on_y[:, None], [0.0, 1.0], [1.0, 0.0]) * sg[:, None]
    trace = -float(np.cumsum(lever[:, 0] * fwx)[-1] + np.cumsum(lever[:, 1] * fwy)[-1])
    force = np.column_stack((Fx, Fy))
    # semi-implicit Euler, then the servo on this step's wall pressure, then the walls
    v += e.dt * (force * e.inv_m[:, None])
    v *= e.damp
    x += e.dt * v
    out = dict(x=x, v=v, force=force, hist=hist, whist=whist, fn=fn, ft=ft, slipped=slipped, onset=onset,
               slide=slide.astype(np.uint8), wall_force=np.bincount(wk, fn_w, 4), wall_shear=np.bincount(wk, ft_w, 4),
               trace=trace, slips=int(onset.sum()))
    if e.rotation:
        w = e.w + e.dt * tq / e.inertia
        w *= e.damp
        out.update(torque=tq, w=w, theta=e.theta + e.dt * w)
    area = (e.walls[1] - e.walls[0]) * (e.walls[3] - e.walls[2])
    p = 0.5 * trace / area
    vmax = e.scene.protocol.wall_speed
    approach = e._approach
    if approach and p >= 0.5 * e.target:
        approach = False
    elif not approach and p < 0.2 * e.target and not e._decompressing:
        approach = True
    u = -vmax if approach else max(-vmax, min(vmax, -(e.target - p) * e._gain))
    out["approach"] = approach
    wall_v = e.wall_v.copy()
    for name in e.servo:
        wall_v[1 if name == "top" else 3] = u
    out.update(wall_v=wall_v, walls=e.walls + e.dt * wall_v)
    return out


def _loaded_random_state(seed, *, mu=0.1, wall_mu=None):
    """A compressed SMALL packing, then random velocities, spins and spring elongations
    (large enough that some contacts hit the Coulomb cap), the servo in control."""
    phys = {"mu": mu} if wall_mu is None else {"mu": mu, "wall_mu": wall_mu}
    e = HertzEngine(SMALL.replace(physics=phys, measure=SMALL.measure if mu > 0 else ["forces"]), seed)
    e.relax(5.0, max_steps=3000)
    rng = np.random.default_rng(seed)
    e.v += rng.normal(0, 0.05, e.v.shape)
    e._build()                                   # fresh list: the step below needs no rebuild
    if e.rotation:
        e.w += rng.normal(0, 0.1, e.n)
        e.hist = rng.normal(0, 3e-3, e.pi.size)
        e.whist = rng.normal(0, 3e-3, e.wi.size)
    e.start_servo(5.0, approach=False, decompressing=False)
    return e


@pytest.mark.parametrize("seed, mu, wall_mu", [(0, 0.1, None), (1, 0.3, 0.0), (2, 0.0, 0.0)])
def test_compiled_step_equals_the_numpy_formulation(seed, mu, wall_mu):
    import copy
    e = _loaded_random_state(seed, mu=mu, wall_mu=wall_mu)
    ref = _step_numpy(e)
    # a read-out commits nothing; a committed evaluation is the step's first half
    hist0 = e.hist.copy()
    table = e.compute_forces(readout=True)
    np.testing.assert_array_equal(table["net_force"], ref["force"])
    np.testing.assert_array_equal(e.hist, hist0)
    c = copy.deepcopy(e)
    c.compute_forces()
    for k in ("force", "hist", "whist", "wall_force"):
        np.testing.assert_array_equal(getattr(c, k), ref[k], err_msg=k)
    assert c._wall_trace == ref["trace"] and c.slips - e.slips == (ref["slips"] if mu > 0 else 0)
    slips0, rebuilds0 = e.slips, e.cost["rebuilds"]
    e.step(1)
    assert e.cost["rebuilds"] == rebuilds0
    for k in ("x", "v", "force", "hist", "whist", "wall_force", "wall_shear") + (("w", "theta", "torque") if e.rotation else ()):
        np.testing.assert_array_equal(getattr(e, k), ref[k], err_msg=k)
    np.testing.assert_array_equal(e._fn, ref["fn"])
    np.testing.assert_array_equal(e._ft, ref["ft"])
    assert e._wall_trace == ref["trace"]
    np.testing.assert_array_equal(e.wall_v, ref["wall_v"])
    np.testing.assert_array_equal(e.walls, ref["walls"])
    if mu > 0:
        assert ref["slips"] > 0                   # the state exercises the cap
        assert e.slips - slips0 == ref["slips"]
        ev = e.events[-1]
        assert np.array_equal(ev[:, 1:], np.column_stack((e.pi, e.pj))[ref["onset"]])
        np.testing.assert_array_equal(e.slide, ref["slide"])
        assert np.all(ev[:, 0] == e.step_count - 1)


def test_compiled_run_equals_the_numpy_formulation_through_rebuilds():
    # the loose approach of SMALL: walls moving, contacts forming, slips, neighbour-list
    # rebuilds; 600 compiled steps (one call per rebuild) against 600 numpy steps
    import copy
    e = HertzEngine(SMALL, 4)
    e.start_servo(5.0, approach=True, decompressing=False)
    e.step(1500)                       # into contact
    ref = copy.deepcopy(e)
    slips0, rebuilds0 = e.slips, e.cost["rebuilds"]
    e.step(600)
    nslip = 0
    for _ in range(600):
        out = _step_numpy(ref)
        for k in ("x", "v", "hist", "whist", "w", "theta", "walls", "wall_v", "slide"):
            setattr(ref, k, out[k])
        ref._approach = out["approach"]
        nslip += out["slips"]
        dx = ref.x - ref.x_ref
        dmax = math.sqrt(float(np.max(np.einsum("ij,ij->i", dx, dx))))
        if 2 * dmax > ref.skin or dmax + float(np.max(np.abs(ref.walls - ref.walls_ref))) > ref.skin:
            ref._build()
    assert e.cost["rebuilds"] - rebuilds0 >= 3 and e.slips - slips0 == nslip > 0
    for k in ("x", "v", "w", "theta", "hist", "walls"):
        np.testing.assert_array_equal(getattr(e, k), getattr(ref, k), err_msg=k)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-0.02, 0.05), st.floats(0.1, 0.7), st.floats(-5, 5), st.floats(-5, 5),
                       st.floats(-0.05, 0.05), st.floats(0.0, 1.0)), min_size=1, max_size=30),
    st.floats(0.05, 1.0), st.booleans())
def test_compiled_force_law_equals_the_numpy_formulation(rows, reset, friction):
    ov, reff, vn, vt, h, mu = map(np.array, zip(*rows))
    law = dict(kn=2e5, kt=5e4, gn=200.0, gt=100.0, dt=1e-3, slip_reset=reset, friction=friction)
    for a, b in zip(hertz_mindlin_forces(ov, reff, vn, vt, h, mu, **law), _law_numpy(ov, reff, vn, vt, h, mu, **law)):
        np.testing.assert_array_equal(a, b)


def test_compiled_kernel_equals_its_python_execution():
    """NUMBA_DISABLE_JIT=1 runs the kernel as Python: 200 steps of a small frictional run
    (servo, slips, rebuilds) must give the compiled result to the bit."""
    import json
    import os
    import subprocess
    import sys

    code = ("import json; import numpy as np; from maxforce import scenes; "
            "from maxforce_sources.driver.hertz import HertzEngine; "
            "sc = scenes.default(packing={'n': 30}, protocol={'compress': [5.0], 'decompress': []}); "
            "e = HertzEngine(sc, 3); e.relax(5.0, max_steps=200); "
            "print(json.dumps([e.x.tolist(), e.hist.tolist(), e.slips, e.cost['rebuilds'], e.walls.tolist()]))")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = [json.loads(subprocess.run([sys.executable, "-c", code], env=env if jit_off else None, check=True,
                                     capture_output=True, text=True, cwd=os.path.dirname(os.path.dirname(__file__))).stdout)
           for jit_off in (True, False)]
    assert out[0][2] > 0 and out[0][3] > 1          # slips counted, list rebuilt
    for a, b in zip(*out):
        np.testing.assert_array_equal(np.array(a), np.array(b))


def test_kernel_parameters_are_packed_by_name():
    from maxforce_sources.driver import _hertz_kernel as _k
    e = HertzEngine(SMALL, 0)
    ph = SMALL.physics
    by_name = dict(zip(_k.PRM_NAMES, e._prm))
    assert by_name["kn"] == ph.kn and by_name["kt"] == ph.kt_ and by_name["slip_reset"] == ph.slip_reset
    assert by_name["dt"] == e.dt and by_name["damp"] == e.damp and by_name["stick"] == min(ph.slip_reset, _k.STICK_RATIO)
    assert e._prm[_k.WGN] == by_name["wall_gamma_n"] and e._prm[_k.DAMPW] == by_name["damp_w"]
    assert not np.isnan(e._prm).any() and e._prm.size == _k.NPRM == len(set(_k.PRM_NAMES))
    assert dict(zip(_k.FLAG_NAMES, e._flags))["count"] == int("slip_accounting" in SMALL.effects)
    values = dict(by_name)
    del values["skin"]
    with pytest.raises(ValueError, match="missing \\['skin'\\]"):
        _k.pack(_k.PRM_NAMES, float, **values)
    with pytest.raises(ValueError, match="unknown \\['skn'\\]"):
        _k.pack(_k.PRM_NAMES, float, skn=0.3, **values, skin=0.3)


def test_one_static_rule_for_both_engines():
    from types import SimpleNamespace
    from maxforce_sources.driver import static
    acc = SimpleNamespace(force_tol=1e-3, ke_tol=1e-8, pressure_tol=1e-3)
    assert static.is_static(9.99e-4, 9.9e-9, acc) and not static.is_static(1e-3, 0.0, acc)
    assert not static.is_static(0.0, 1e-8, acc)
    assert static.at_target(10.0099, 10.0, acc) and not static.at_target(10.011, 10.0, acc)
    f = np.array([[3.0, 4.0], [0.0, 0.0]])
    assert static.residual(f, 2.0) == pytest.approx(np.sqrt(12.5) / 2) and static.residual(f, 0.0) == np.inf
    assert static.ke_ratio(6.0, 3, 2.0, 0.5) == 2.0
