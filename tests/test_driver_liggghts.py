"""The LIGGGHTS deck writer and a cross-check of the hertz-mindlin driver against LIGGGHTS 3.8
through loading *and* unloading.

Both codes start from the same loose packing (the LIGGGHTS-equivalent scene of
``benchmarks/liggghts_unloading.py``: restitution 0.5, Coulomb test on the spring force,
sphere inertia, translation-only global damping, frictionless walls). The driver's servo runs
P = 50, 100 (loading), 50, 20 (unloading); LIGGGHTS moves its top wall to the height the driver
reached at each stage (a geometric approach: moves over half the remaining distance), relaxes
and dumps; the driver also runs that same strain protocol (``drive_like_deck``). At every stage,
with tolerances from LIGGGHTS' own seed-to-seed scatter (two seeds, measured in the test):
  * the contact law maps exactly: LIGGGHTS' static Fn equals kn' sqrt(R delta) delta for every
    contact to its printed 6 digits, and no contact is beyond Coulomb;
  * KS distance of xn = Fn/<Fn> and of xt = Ft/<Fn> (particle contacts), driver (same protocol)
    against LIGGGHTS of the same seed: within twice the distance between the two LIGGGHTS
    seeds (a packing's contacts are correlated, so the iid KS critical value is too strict;
    with one pair of seeds it is floored at that value), and the servo-driven driver's xn too;
  * the fraction of contacts at the Coulomb limit (Ft >= 0.999 mu Fn), same protocol: within
    twice LIGGGHTS' seed-to-seed difference plus three binomial standard errors. (It depends on
    the protocol, not on the code: under the servo ~0.3 of the contacts sit at the limit, under
    strain control and relaxation at fixed height ~0 in both codes; docs/driver.md.)
"""
from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest
from scipy.stats import ks_2samp

import maxforce
from maxforce import scenes
from maxforce.errors import SceneError

SCENE = scenes.default(packing={"n": 300}, physics={"kt": 1.2 * 2e5, "slip_reset": 1.0},
                       protocol={"compress": [50.0, 100.0], "decompress": []},
                       measure=["forces", "stress", "walls"])
# the LIGGGHTS-equivalent scene, loaded then unloaded (benchmarks/liggghts_unloading.py); one
# time step for the run (P_max's), as the deck gives LIGGGHTS: the two codes integrate alike
STAGED = SCENE.replace(physics={"wall_mu": 0.0, "damping_model": "restitution", "restitution": 0.5,
                                "coulomb": "spring", "inertia": "sphere", "rotational_damping": False},
                       protocol={"compress": [50.0, 100.0], "decompress": [50.0, 20.0], "servo_crossings": 30.0},
                       accuracy={"dt_rule": "run"})
LIMIT = 0.999


def test_deck_maps_the_constants(tmp_path):
    p = SCENE.to_liggghts(tmp_path, height=20.0, steps=1000)
    text = p.read_text()
    assert "pair_style gran model hertz tangential history" in text
    assert {f.name for f in tmp_path.iterdir()} >= {"in.maxforce", "data.maxforce", "top.stl", "bottom.stl",
                                                    "left.stl", "right.stl"}
    # Y* = 3/4 kn', nu from kt/kn = 3(1-nu)/(2-nu) = 1.2 -> nu = 1/3, Y = 2(1-nu^2) Y*
    nu = 1 / 3
    young = 2 * (1 - nu ** 2) * 0.75 * 2e5
    assert f"youngsModulus peratomtype {young:.12g}" in text
    assert f"poissonsRatio peratomtype {nu:.12g}" in text
    kt_over_kn = 3 * (1 - nu) / (2 - nu)
    assert math.isclose(kt_over_kn, 1.2, rel_tol=1e-12)
    atoms = (tmp_path / "data.maxforce").read_text().split("Atoms\n\n")[1].split("\n")
    rows = np.array([list(map(float, a.split())) for a in atoms if a.strip()])
    assert rows.shape == (300, 7) and np.all(rows[:, 6] == 0)
    # unit masses: density * pi d^3 / 6 = 1
    assert np.allclose(rows[:, 3] * np.pi * rows[:, 2] ** 3 / 6, 1.0)


def test_deck_refuses_what_liggghts_cannot_do(tmp_path):
    with pytest.raises(SceneError, match=r"kt/kn = 3\(1-nu\)/\(2-nu\)"):
        scenes.default().to_liggghts(tmp_path, height=20.0)        # paper default kt = 2/7 kn
    with pytest.raises(SceneError, match="slip_reset = 1"):
        scenes.default(physics={"kt": 2e5}).to_liggghts(tmp_path, height=20.0)
    with pytest.raises(SceneError, match="hertz-mindlin"):
        scenes.rigid().to_liggghts(tmp_path)
    with pytest.raises(SceneError, match="give height"):
        SCENE.to_liggghts(tmp_path)


def _particles(snap):
    o = snap.select(walls=False)
    keep = o.fn > 0
    return o.fn[keep], o.ft[keep], o


def test_staged_deck_writes_one_dump_per_height(tmp_path):
    p = STAGED.to_liggghts(tmp_path, heights=[20.0, 19.9, 20.1], steps=100, segments=4)
    text = p.read_text()
    assert all(f"pair_{k}.txt" in text for k in range(3)) and text.count("move/mesh") == 12
    assert "coefficientRestitution peratomtypepair 2 0.5 0.5 0.5 0.5" in text     # exact with the restitution model
    with pytest.raises(SceneError, match="not both"):
        STAGED.to_liggghts(tmp_path, height=20.0, heights=[20.0])


def test_reads_units_lj(tmp_path, shared_data):
    # a real LIGGGHTS dump read with an input script in LJ (reduced) units
    from conftest import shared_dataset
    from maxforce_sources.liggghts.script import UNIT_STYLES
    fcf = shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d")
    script = tmp_path / "in.lj"
    script.write_text("units lj\ncompute 3 all pair/gran/local id pos delta force\ntimestep 0.001\n")
    snap = maxforce.load("liggghts", fcf / "pair500.txt", input_script=script, mu=0.5)[-1]
    assert snap.units == UNIT_STYLES["lj"] == {"force": "epsilon/sigma", "length": "sigma", "time": "tau"}
    ref = maxforce.load("liggghts", fcf / "pair500.txt", keywords="id pos delta force", mu=0.5)[-1]
    assert np.array_equal(snap.fn, ref.fn) and snap.time == pytest.approx(500 * 0.001)


@pytest.mark.liggghts
def test_cross_check_with_liggghts_through_unloading(liggghts_bin, tmp_path):
    from maxforce_sources.driver.liggghts_deck import drive_like_deck
    from maxforce_sources.driver.packing import initial_packing
    steps, segments, speed, seeds = 20000, 4, 1.0, (0, 1)
    out = []
    for seed in seeds:
        sc = STAGED.with_seed(seed)
        run = maxforce.simulate(sc)
        assert run.stages["static"].all() and np.all(run.stages["servo_v_min"][2:] >= 0)
        _, r, (width, _h) = initial_packing(sc, seed)
        heights = [snap.volume / width for snap in run.snapshots]
        d = tmp_path / f"s{seed}"
        p = sc.to_liggghts(d, heights=heights, steps=steps, segments=segments, speed=speed)
        subprocess.run([liggghts_bin, "-in", p.name], cwd=d, check=True, capture_output=True, timeout=900)
        lig = [maxforce.load("liggghts", d / f"pair_{k}.txt", input_script=p)[-1] for k in range(len(heights))]
        strain = drive_like_deck(sc, heights, steps=steps, segments=segments, speed=speed)
        out.append(dict(servo=[_particles(s) for s in run.snapshots], strain=[_particles(s) for s in strain],
                        lig=[_particles(s) for s in lig]))
    mu = STAGED.physics.mu
    for k in range(len(STAGED.stages())):
        # 1. the contact law, exactly (R from the branch length + overlap: r = 0.5 or 0.7)
        for o in out:
            fn, ft, pp = o["lig"][k]
            d = pp.extra["delta"][pp.fn > 0]
            rsum = np.round(np.linalg.norm(pp.branch[pp.fn > 0, :2], axis=1) + d, 1)
            reff = np.select([rsum == 1.0, rsum == 1.2, rsum == 1.4], [0.25, 0.35 / 1.2, 0.35], np.nan)
            assert np.allclose(fn, STAGED.physics.kn * np.sqrt(reff * d) * d, rtol=1e-4)
            assert np.all(ft <= mu * fn * (1 + 1e-4))
        x = {c: [(fn / fn.mean(), ft / fn.mean(), np.mean(ft >= LIMIT * mu * fn)) for fn, ft, _ in
                 (o[c][k] for o in out)] for c in ("servo", "strain", "lig")}
        # 2. KS of xn and xt within twice LIGGGHTS' seed-to-seed distance; one pair of seeds is
        #    one draw of that distance, so it is floored at the iid KS critical value (5 %)
        for q in (0, 1):
            scatter = ks_2samp(x["lig"][0][q], x["lig"][1][q]).statistic
            for s in range(len(seeds)):
                n1, n2 = x["strain"][s][q].size, x["lig"][s][q].size
                tol = max(2 * scatter, 1.358 * math.sqrt((n1 + n2) / (n1 * n2)))
                assert ks_2samp(x["strain"][s][q], x["lig"][s][q]).statistic <= tol, (k, q, s)
                if q == 0:
                    assert ks_2samp(x["servo"][s][q], x["lig"][s][q]).statistic <= tol, (k, s)
        # 3. the Coulomb-limit fraction under one protocol
        f_lig = [v[2] for v in x["lig"]]
        pool = np.mean(f_lig + [v[2] for v in x["strain"]])
        nmin = min(v[0].size for v in x["lig"])
        tol = 2 * abs(f_lig[0] - f_lig[1]) + 3 * math.sqrt(max(pool * (1 - pool), 1 / nmin) / nmin)
        for s in range(len(seeds)):
            assert abs(x["strain"][s][2] - f_lig[s]) <= tol, (k, s)
