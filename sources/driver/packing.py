"""The initial packing of a scene: disk radii and non-overlapping random positions.

Two placements (``box.placement``): ``"gas"``, random sequential addition into a loose box
at packing fraction ``box.phi0``; ``"random"``, the paper's "placed randomly" in its box
(57 x 102 at ``box.number_density`` disks per unit area, the paper's 4000 / (57 x 102) by
default), uniform positions whose overlaps are then removed by minimising the harmonic
overlap energy in the box. Shared by both contact models and by the LIGGGHTS deck writer, so
that all three start from the same configuration for the same seed.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy.spatial import cKDTree

from maxforce.errors import SceneError

__all__ = ["initial_packing", "box_size", "overlaps", "OVERLAP_TOL"]

#: ``box.placement = "random"``: the largest overlap left between two disks or a disk and a
#: wall, in small diameters, after the overlap energy is minimised.
OVERLAP_TOL = 1e-6
#: ``box.placement = "random"``: uniform starts tried before the density is refused.
PLACEMENT_ATTEMPTS = 5


def _radii(scene, rng) -> np.ndarray:
    pk = scene.packing
    counts = np.floor(np.asarray(pk.fractions) * pk.n).astype(int)
    # largest remainders get the leftover disks, so counts sum to n exactly
    rem = np.asarray(pk.fractions) * pk.n - counts
    for k in np.argsort(-rem)[: pk.n - counts.sum()]:
        counts[k] += 1
    r = np.repeat(np.asarray(pk.diameters) / 2, counts)
    rng.shuffle(r)
    return r


def box_size(scene, radii: np.ndarray) -> tuple[float, float]:
    """Width and height of the initial box at ``box.aspect``: area ``sum(pi r^2)/phi0`` (the
    gas), or ``n / number_density`` (``box.placement = "random"``: the paper's 57 x 102 for
    N = 4000 at its default density)."""
    bx = scene.box
    if bx.placement == "random":
        area = radii.size / bx.number_density_
    else:
        area = float(np.sum(np.pi * radii ** 2)) / bx.phi0
    w = math.sqrt(area / bx.aspect)
    return w, bx.aspect * w


def overlaps(x, r, size) -> tuple[np.ndarray, np.ndarray]:
    """``(pair overlaps, wall overlaps)``: ``r_i + r_j - |x_i - x_j|`` of every pair closer than
    ``2 max r`` and ``r_i - (distance to each wall)`` (4 per disk); positive where they overlap."""
    w, h = size
    pr = cKDTree(x).query_pairs(2 * r.max(), output_type="ndarray")
    pair = r[pr[:, 0]] + r[pr[:, 1]] - np.linalg.norm(x[pr[:, 0]] - x[pr[:, 1]], axis=1)
    wall = np.concatenate([r - x[:, 0], r - x[:, 1], x[:, 0] + r - w, x[:, 1] + r - h])
    return pair, wall


def _random_placement(r, w, h, rng, seed):
    """Uniform positions in ``[r, W - r] x [r, H - r]``, then the overlap energy
    ``E = 1/2 sum (r_i + r_j - d_ij)_+^2`` minimised (L-BFGS-B, the walls as bounds) until no
    overlap exceeds ``OVERLAP_TOL``: below jamming (packing fraction ~0.84 in a large box) a
    zero-energy state exists and the descent reaches it; a small box jams sooner (its walls
    exclude more), so up to ``PLACEMENT_ATTEMPTS`` fresh starts are tried before refusing."""
    n, rmax = r.size, r.max()

    def energy(z):
        x = z.reshape(n, 2)
        pr = cKDTree(x).query_pairs(2 * rmax, output_type="ndarray")
        i, j = pr[:, 0], pr[:, 1]
        d = x[i] - x[j]
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        ov = r[i] + r[j] - dist
        m = ov > 0
        i, j, d, dist, ov = i[m], j[m], d[m], dist[m], ov[m]
        g = np.zeros((n, 2))
        fij = (-ov / np.maximum(dist, 1e-300))[:, None] * d
        np.add.at(g, i, fij)
        np.add.at(g, j, -fij)
        return 0.5 * float(np.sum(ov * ov)), g.ravel()

    bounds = np.c_[np.c_[r, r].ravel(), np.c_[w - r, h - r].ravel()]
    for _attempt in range(PLACEMENT_ATTEMPTS):   # a fresh uniform start if the descent jams
        x0 = rng.uniform(np.c_[r, r], np.c_[w - r, h - r])
        res = optimize.minimize(energy, x0.ravel(), jac=True, method="L-BFGS-B", bounds=bounds,
                                options={"maxiter": 50_000, "ftol": 0.0, "gtol": 1e-14})
        x = res.x.reshape(n, 2)
        pair, wall = overlaps(x, r, (w, h))
        worst = max(float(pair.max(initial=0.0)), float(wall.max()))
        if worst <= OVERLAP_TOL:
            break
    else:
        phi = float(np.sum(np.pi * r ** 2)) / (w * h)
        raise SceneError("box.number_density", n / (w * h),
                         f"random placement at packing fraction {phi:.3f} left an overlap of {worst:.3g} "
                         f"(> {OVERLAP_TOL:g}) after minimising the overlap energy from {PLACEMENT_ATTEMPTS} "
                         f"uniform starts (seed {seed}): too dense to unjam (a small box jams sooner: its "
                         "walls exclude more); lower box.number_density or raise packing.n")
    return x


def initial_packing(scene, seed: int):
    """``(x, radii, (W, H))``: the disks in the box ``[0, W] x [0, H]`` without overlap.

    ``box.placement = "gas"``: random sequential addition (largest first) at ``box.phi0``;
    ``"random"``: uniform positions in the paper's box, overlaps removed
    (:func:`_random_placement`; none above ``OVERLAP_TOL``).
    Deterministic in ``seed``. Raises ``SceneError`` if the box is too dense to place
    the disks at random (``box.phi0`` is validated to at most 0.6; RSA of bidisperse
    disks reaches ~0.55; the random placement's overlaps cannot be removed near jamming).
    """
    rng = np.random.default_rng(seed)
    r = _radii(scene, rng)
    w, h = box_size(scene, r)
    if scene.box.placement == "random":
        return _random_placement(r, w, h, rng, seed), r, (w, h)
    n = r.size
    order = np.argsort(-r, kind="stable")
    cell = 2 * r.max()
    nx, ny = max(1, int(w // cell)), max(1, int(h // cell))
    cw, ch = w / nx, h / ny
    grid: dict[tuple[int, int], list[int]] = {}
    x = np.empty((n, 2))
    placed = np.zeros(n, bool)
    for k in order:
        rk = r[k]
        for _attempt in range(20000):
            p = rng.uniform((rk, rk), (w - rk, h - rk))
            ci, cj = int(p[0] // cw), int(p[1] // ch)
            ok = True
            for a in range(ci - 1, ci + 2):
                for b in range(cj - 1, cj + 2):
                    for q in grid.get((a, b), ()):
                        d = x[q] - p
                        if d[0] * d[0] + d[1] * d[1] < (r[q] + rk) ** 2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                x[k] = p
                placed[k] = True
                grid.setdefault((ci, cj), []).append(k)
                break
        else:
            raise SceneError("box.phi0", scene.box.phi0, f"could not place disk {k} of {n} at random; lower box.phi0")
    return x, r, (w, h)
