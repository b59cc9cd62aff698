"""The loose initial packing of a scene: disk radii and non-overlapping random positions.

Shared by both contact models and by the LIGGGHTS deck writer, so that all three start
from the same configuration for the same seed.
"""
from __future__ import annotations

import math

import numpy as np

from maxforce.errors import SceneError

__all__ = ["initial_packing", "box_size"]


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
    """Width and height of the loose box: area ``sum(pi r^2)/phi0`` at ``box.aspect``."""
    area = float(np.sum(np.pi * radii ** 2)) / scene.box.phi0
    w = math.sqrt(area / scene.box.aspect)
    return w, scene.box.aspect * w


def initial_packing(scene, seed: int):
    """``(x, radii, (W, H))``: random sequential addition of the disks (largest first) into
    the box ``[0, W] x [0, H]`` without overlap.

    Deterministic in ``seed``. Raises ``RuntimeError`` if the box is too dense to place
    the disks at random (``box.phi0`` is validated to at most 0.6; RSA of bidisperse
    disks reaches ~0.55).
    """
    rng = np.random.default_rng(seed)
    r = _radii(scene, rng)
    w, h = box_size(scene, r)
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
