"""The paper's random initial placement (box.placement = "random"): uniform positions in its
57 x 102 box at its number density, overlaps removed to a stated tolerance; TOML round trip."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import maxforce
from maxforce.errors import NotStaticWarning, SceneError
from maxforce.scene import PAPER_NUMBER_DENSITY, Scene
from maxforce_sources.driver.packing import OVERLAP_TOL, initial_packing, overlaps


def test_paper_density_is_its_box():
    assert math.isclose(PAPER_NUMBER_DENSITY, 4000 / 5814)
    sc = maxforce.scenes.paper(box={"placement": "random"})
    x, r, (w, h) = initial_packing(sc, 0)
    # N = 4000 at the paper's density: its 57 x 102 box exactly
    assert math.isclose(w, 57.0, rel_tol=1e-12) and math.isclose(h, 102.0, rel_tol=1e-12)
    pair, wall = overlaps(x, r, (w, h))
    assert pair.max() <= OVERLAP_TOL and wall.max() <= OVERLAP_TOL
    # the bidisperse 50/50 mix there is packing fraction (pi/4)(1 + 1.96)/2 * 4000/5814 = 0.7997
    assert math.isclose(np.sum(np.pi * r ** 2) / (w * h), math.pi / 4 * 2.96 / 2 * 4000 / 5814, rel_tol=1e-12)


@pytest.mark.parametrize("n,density", [(300, None), (301, 0.5)])
def test_random_placement_inside_without_overlap_at_the_density(n, density):
    sc = Scene(packing={"n": n}, box={"placement": "random", "number_density": density})
    x, r, (w, h) = initial_packing(sc, 7)
    assert x.shape == (n, 2) and r.size == n
    assert math.isclose(n / (w * h), PAPER_NUMBER_DENSITY if density is None else density, rel_tol=1e-12)
    assert math.isclose(h / w, 102 / 57, rel_tol=1e-12)
    # inside the box, each disk whole, no overlap beyond the tolerance (independent O(n^2) check)
    assert np.all(x - r[:, None] >= -OVERLAP_TOL) and np.all(x + r[:, None] <= np.array([w, h]) + OVERLAP_TOL)
    d = np.linalg.norm(x[:, None] - x[None], axis=2) - (r[:, None] + r[None])
    d[np.diag_indices(n)] = np.inf
    assert d.min() >= -OVERLAP_TOL
    # deterministic in the seed, different across seeds, and spread over the box (not piled up)
    x2, _, _ = initial_packing(sc, 7)
    assert np.array_equal(x, x2) and not np.allclose(x, initial_packing(sc, 8)[0])
    counts = np.histogram2d(x[:, 0], x[:, 1], bins=3, range=[[0, w], [0, h]])[0]
    assert counts.min() > 0.6 * n / 9


def test_too_dense_to_unjam_is_refused():
    sc = Scene(packing={"n": 200}, box={"placement": "random", "number_density": 1.0})  # phi 1.16
    with pytest.raises(SceneError, match="too dense"):
        initial_packing(sc, 0)


def test_placement_fields_validated_and_round_trip():
    sc = Scene(box={"placement": "random", "number_density": 0.6})
    assert Scene.from_toml(sc.to_toml()) == sc
    assert 'placement = "random"' in sc.to_toml() and "number_density = 0.6" in sc.to_toml()
    assert Scene.from_toml(Scene(box={"placement": "random"}).to_toml()).box.number_density is None
    with pytest.raises(SceneError, match="gaz|placement"):
        Scene(box={"placement": "gaz"})
    with pytest.raises(SceneError, match="placement = 'random' only"):
        Scene(box={"number_density": 0.5})
    with pytest.raises(SceneError):
        Scene(box={"placement": "random", "number_density": -1.0})
    assert Scene().box.placement == "gas"


def test_a_random_placement_runs_and_compresses():
    # a small box jams sooner than the paper's density: N = 60 at 0.6 disks per unit area (phi 0.70)
    sc = maxforce.scenes.default(packing={"n": 60}, box={"placement": "random", "number_density": 0.6},
                                 protocol={"compress": [5.0], "decompress": []}, measure=["forces", "walls"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotStaticWarning)
        run = maxforce.simulate(sc)
    snap = run.snapshots[0]
    # started at phi 0.70 (not the gas's 0.45) and compressed from there to the target
    assert snap.meta["phi"] > 0.70 and math.isclose(snap.pressure, 5.0, rel_tol=0.02)
