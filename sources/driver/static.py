"""The one "static" stopping rule of the driver's engines (hertz-mindlin and rigid).

A packing is static (``Accuracy``) when, at a check, the RMS net force on the disks is below
``force_tol <Fn>`` and the kinetic energy per disk below ``ke_tol <Fn> d_min``; a stage is
done when, in addition, its pressure is within ``pressure_tol`` of the target (the servo and
the rigid piston) -- the strain drive asks only the first two at a fixed wall.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["residual", "ke_ratio", "is_static", "at_target"]


def residual(net_force, fbar: float) -> float:
    """RMS net force on the disks over the mean normal force ``fbar`` (inf if ``fbar <= 0``)."""
    if not fbar > 0:
        return math.inf
    f = np.asarray(net_force, float)
    return math.sqrt(float(np.mean(np.einsum("ij,ij->i", f, f)))) / fbar


def ke_ratio(ke: float, n: int, fbar: float, dmin: float) -> float:
    """Kinetic energy per disk over ``<Fn> d_min``."""
    return ke / n / max(fbar * dmin, 1e-300)


def is_static(res: float, ke: float, accuracy) -> bool:
    """Force balance and rest: ``res < force_tol`` and ``ke < ke_tol``."""
    return res < accuracy.force_tol and ke < accuracy.ke_tol


def at_target(pressure: float, target: float, accuracy) -> bool:
    """``|P/target - 1| < pressure_tol``."""
    return abs(pressure / target - 1) < accuracy.pressure_tol
