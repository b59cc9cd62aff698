"""Dimensionless state of a driver snapshot: ``P/kn'``, mean overlap ``delta/d``, packing
fraction and coordination, measured from the contact table (issue 20, part 2).

The paper gives no ``kn'`` for its simulations, so its pressures have no fixed place on our
scale; only dimensionless numbers compare. In 2D a pressure is a force per length and the
Hertz constant ``kn'`` of ``Fn = kn' sqrt(R delta) delta`` a force per length^(3/2), so

    p* = P / (kn' sqrt(d))                                             (1)

is dimensionless, ``d`` the small diameter (the length unit of a scene with the default
diameters, so ``p*`` is numerically ``P/kn'`` there). ``P = tr(sigma)/2`` is the Love-Weber
pressure of the contacts, ``sigma_ab = (1/A) sum_c b_c,a f_c,b`` over every contact (wall
contacts with the branch from the disk's centre to the contact point), ``A`` the box area.
A contact carrying ``F ~ P d`` has ``delta/d ~ (p* d/(2 sqrt(R)))^(2/3)``: ``p*`` is the
overlap scale to the power 3/2.

    delta/d = mean over particle contacts of delta_c / (r_i + r_j)     (2)
    Z       = 2 N_c / N                                                 (3)

with ``delta_c = r_i + r_j - |x_i - x_j| > 0`` and ``N_c`` the particle-particle contacts
(walls excluded, rattlers included: every disk counts in ``N``), and the packing fraction
``phi = sum(pi r^2) / A``.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["love_weber_pressure", "state_measures", "MEASURES"]

#: the keys :func:`state_measures` writes into ``Contacts.meta``
MEASURES = ("pressure_love_weber", "p_over_kn", "overlap", "phi", "coordination")


def love_weber_pressure(branch, force, area: float) -> float:
    """``tr(sigma)/2`` of ``sigma = (1/A) sum_c branch_c (x) force_c`` (Eq. (1)'s ``P``)."""
    branch, force = np.asarray(branch, float), np.asarray(force, float)
    if branch.size == 0:
        return 0.0
    # the tensor first, then its trace: the order of the sums the driver always used
    s = np.einsum("ca,cb->ab", branch, force) / area
    return float(np.trace(s) / 2)


def state_measures(table: dict, *, n: int, area: float, phi: float, kn: float | None, d: float) -> dict:
    """The dimensionless state of a read-out (Eqs. (1)-(3)).

    Parameters
    ----------
    table : dict
        The engine's contact table (``i, j, wall, branch, force`` and, for hertz-mindlin,
        ``delta``, the overlaps).
    n : int
        Number of disks.
    area : float
        Box area.
    phi : float
        The packing fraction the engine measured (``sum(pi r^2)/A``).
    kn : float or None
        ``kn'``; ``None`` for rigid contacts (then ``p_over_kn`` and ``overlap`` are None).
    d : float
        The small diameter, the length of Eq. (1).

    Returns
    -------
    dict
        ``pressure_love_weber``, ``p_over_kn``, ``overlap``, ``phi``, ``coordination``.
    """
    wall = np.asarray(table["wall"], bool)
    pp = ~wall
    p = love_weber_pressure(table["branch"], table["force"], area)
    out = {"pressure_love_weber": p, "phi": float(phi), "coordination": 2.0 * int(pp.sum()) / n}
    if kn is None or "delta" not in table:
        out["p_over_kn"] = out["overlap"] = None
        return out
    out["p_over_kn"] = p / (kn * math.sqrt(d))
    if pp.any():
        # |b| = r_i + r_j - delta for a particle pair, so r_i + r_j = |b| + delta
        delta = np.asarray(table["delta"], float)[pp]
        dist = np.linalg.norm(np.asarray(table["branch"], float)[pp], axis=1)
        out["overlap"] = float(np.mean(delta / (dist + delta)))
    else:
        out["overlap"] = 0.0
    return out
