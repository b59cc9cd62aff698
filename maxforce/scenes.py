"""Ready-made scenes: ``maxforce.scenes.default()`` (the demo) and ``maxforce.scenes.paper()``.

Each function returns a new :class:`~maxforce.scene.Scene`; keyword arguments are passed to
``Scene.replace`` (whole sections or mappings merged into them), e.g.
``maxforce.scenes.default(seed=3, packing={"n": 500})``.
"""
from __future__ import annotations

from .scene import Scene

__all__ = ["default", "paper", "rigid"]


def default(**changes) -> Scene:
    """The demo scene: 300 bidisperse disks, mu = 0.1, Hertz-Mindlin contacts, compressed
    to P = 10 and decompressed in 6 geometric steps to P = 0.5, counting slips.

    Small and fast: static at every stage in tens of seconds on one core.
    """
    s = Scene(
        packing={"n": 300},
        physics={"contact": "hertz-mindlin", "mu": 0.1},
        protocol={"compress": [10.0], "decompress_steps": 6, "p_min": 0.5},
        measure=["forces", "stress", "walls", "slips"],
        seed=0,
    )
    return s.replace(**changes) if changes else s


def paper(**changes) -> Scene:
    """The source paper's simulation: N = 4000 bidisperse disks (diameters 1 and 1.4, unit
    mass) in a box of aspect 102/57, mu = 0.1, Hertz-Mindlin with the 0.8 mu Fn slip
    reset, uniaxial compression to P = 83.5, decompression through P = 35.4, 20, 5, 1,
    0.27 ("Numerical Simulations"; Figs. sim1, low, probslip, result).

    Expensive: hours on one core (see ``docs/driver.md`` for measured throughput).
    """
    s = Scene(
        packing={"n": 4000, "diameters": [1.0, 1.4], "fractions": [0.5, 0.5]},
        box={"aspect": 102 / 57, "moving": ["top"]},
        physics={"contact": "hertz-mindlin", "mu": 0.1, "slip_reset": 0.8},
        protocol={"compress": [83.5], "decompress": [35.4, 20.0, 5.0, 1.0, 0.27]},
        measure=["forces", "stress", "walls", "slips"],
        seed=0,
    )
    return s.replace(**changes) if changes else s


def rigid(**changes) -> Scene:
    """The infinitely stiff limit: pymunk's impulse solver at one pressure (no slips, no
    pressure dependence: rigid frictional forces are scale-free)."""
    s = Scene(
        packing={"n": 300},
        physics={"contact": "rigid", "mu": 0.1},
        protocol={"compress": [10.0]},
        measure=["forces", "stress", "walls"],
        accuracy={"iterations": 30, "force_tol": 1e-3, "pressure_tol": 1e-3},
        seed=0,
    )
    return s.replace(**changes) if changes else s
