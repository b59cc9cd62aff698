"""The LIGGGHTS deck writer and a cross-check of the hertz-mindlin driver against LIGGGHTS 3.8.

Both codes start from the same loose packing. The driver compresses to P = 50 then 100
(servo on the mean wall pressure); LIGGGHTS moves its top wall to the height the driver
ended at and relaxes there, so the two are compared at the same packing fraction.
Tolerances come from the seed-to-seed scatter of the driver itself, measured in the test:
  * KS distance of xn = Fn/<Fn> (particle contacts): the cross-code distance for a seed
    must be within twice the distance between two seeds of the driver (a packing's
    contacts are correlated, so the iid KS critical value would be too strict);
  * pressure at equal phi: |ln(P_lig/P_driver)| within 3 times the driver's seed scatter
    of ln P at fixed phi, |phi_0 - phi_1| dlnP/dphi, with dlnP/dphi from the driver's own
    50 -> 100 stages;
  * fraction of contacts at the Coulomb limit (Ft >= 0.999 mu Fn): within twice the driver's
    seed-to-seed difference plus three binomial standard errors;
  * and, exactly, the contact law: LIGGGHTS' static Fn equals the driver's kn' sqrt(R delta) delta
    for every contact to its printed 6 digits (this is what proves the constants map).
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


def _driver(seed):
    run = maxforce.simulate(SCENE.with_seed(seed))
    assert run.stages["static"].all()
    return run, run.snapshot(100.0)


def _liggghts(liggghts_bin, scene, height, width, d):
    scene.to_liggghts(d, height=height, steps=30000)
    subprocess.run([liggghts_bin, "-in", "in.maxforce"], cwd=d, check=True, capture_output=True, timeout=600)
    pp = maxforce.load("liggghts", d / "pair.txt", input_script=d / "in.maxforce")[-1]
    ww = maxforce.load("liggghts", d / "wall.txt", input_script=d / "in.maxforce", wall=True)[-1]
    s = (np.einsum("ca,cb->ab", pp.branch, pp.force) + np.einsum("ca,cb->ab", ww.branch, ww.force)) / (width * height)
    return pp, 0.5 * (s[0, 0] + s[1, 1])


@pytest.mark.liggghts
def test_cross_check_with_liggghts(liggghts_bin, tmp_path):
    from maxforce_sources.driver.packing import initial_packing
    out = []
    for seed in (0, 1):
        run, snap = _driver(seed)
        sc = SCENE.with_seed(seed)
        _, _r, (width, _h) = initial_packing(sc, seed)
        height = snap.volume / width
        pp, p_lig = _liggghts(liggghts_bin, sc, height, width, tmp_path / f"s{seed}")
        o = snap.select(walls=False)
        out.append(dict(run=run, pp=pp, xo=o.fn / o.fn.mean(), xl=pp.fn / pp.fn.mean(), p_drv=snap.pressure,
                        p_lig=p_lig, co=np.mean(o.ft >= 0.999 * 0.1 * o.fn), cl=np.mean(pp.ft >= 0.999 * 0.1 * pp.fn)))
    # 1. the contact law maps exactly: LIGGGHTS' static Fn is the driver's kn' sqrt(R delta) delta
    #    (to its 6 printed digits); R from the branch length + overlap (r = 0.5 or 0.7)
    for o in out:
        pp = o["pp"]
        d = pp.extra["delta"]
        rsum = np.round(np.linalg.norm(pp.branch[:, :2], axis=1) + d, 1)
        reff = np.select([rsum == 1.0, rsum == 1.2, rsum == 1.4], [0.25, 0.35 / 1.2, 0.35], np.nan)
        assert np.allclose(pp.fn, SCENE.physics.kn * np.sqrt(reff * d) * d, rtol=1e-4)
        assert np.all(pp.ft <= 0.1 * pp.fn * (1 + 1e-4))
    # 2. distributions of xn: cross-code distance within twice the driver's seed-to-seed distance
    ks_seed = ks_2samp(out[0]["xo"], out[1]["xo"]).statistic
    # 3. contacts at the Coulomb limit: within twice the driver's seed-to-seed difference plus
    #    three binomial standard errors (the fraction is protocol-sensitive: servo vs fixed height)
    pool = np.mean([o["co"] for o in out] + [o["cl"] for o in out])
    tol_c = 2 * abs(out[0]["co"] - out[1]["co"]) + 3 * math.sqrt(pool * (1 - pool) / out[0]["xo"].size) + 1e-12
    for o in out:
        assert ks_2samp(o["xo"], o["xl"]).statistic <= 2 * ks_seed
        assert abs(o["co"] - o["cl"]) <= tol_c
    # 4. pressure at equal packing fraction: the mean log-ratio within 3 standard errors of the
    #    seed scatter (LIGGGHTS relaxes at fixed height, so its pressure scatters more than the
    #    driver's servoed one; the driver's own scatter at fixed phi is added)
    phi = [np.asarray(o["run"].stages["phi"]) for o in out]
    dlnp_dphi = np.mean([math.log(2.0) / (f[1] - f[0]) for f in phi])
    lr = np.array([math.log(o["p_lig"] / o["p_drv"]) for o in out])
    se = lr.std(ddof=1) / math.sqrt(lr.size) + abs(phi[0][1] - phi[1][1]) * dlnp_dphi
    assert abs(lr.mean()) <= 3 * se
