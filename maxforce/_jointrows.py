"""The rows ``(fn, ft)`` of a joint window (private): the one set of checks and the one
Coulomb rule of :func:`~maxforce.fit_joint` and every joint family's window
(:class:`~maxforce.families.JointFamily` and the families built on it), each raising
:class:`~maxforce.errors.FitError` with a ``reason`` and the numbers."""
from __future__ import annotations

import numpy as np

from .errors import FitError

__all__ = ["check_pairs", "coulomb_repairs", "wedge_rows"]


def check_pairs(fn, ft, who, unit=1.0):
    """Contacts ``(fn, ft)`` (1-D float arrays of one length) with finite ``fn`` and ``ft``
    and ``ft >= 0`` (in units of ``unit``: the messages quote force units): the one check of
    the rows every joint window makes
    (:class:`~maxforce.families.JointFamily`'s and :func:`~maxforce.fit_joint`'s). Raises
    :class:`~maxforce.errors.FitError`: ``reason="nonfinite"`` or ``"negative"`` with
    ``count``, the first 20 ``indices`` (``minimum`` for a negative ``ft``). (``fn <= 0`` is
    checked after the threshold, by the caller.)"""
    bad = ~(np.isfinite(fn) & np.isfinite(ft))
    if bad.any():
        idx = np.flatnonzero(bad)
        raise FitError(f"{who}: {idx.size} contact(s) with a NaN or infinite fn or ft (first at "
                       f"index {idx[0]}); drop them first (an infinite ft is not a contact on "
                       "the Coulomb edge)", reason="nonfinite", count=int(idx.size),
                       indices=idx[:20])
    if ft.size and float(ft.min()) < 0:
        idx = np.flatnonzero(ft < 0)
        low = float(ft.min()) * unit
        raise FitError(f"{who}: ft is a magnitude but {idx.size} value(s) are negative (min "
                       f"{low:.6g}, first at index {idx[0]})", reason="negative",
                       count=int(idx.size), indices=idx[:20], minimum=low)


def coulomb_repairs(fn, ft, mu, tol, on_violation, who):
    """The one rule of every joint window (:func:`~maxforce.fit_joint` and every joint
    family) for contacts beyond the Coulomb limit: those with ``ft > mu fn (1 + tol)`` raise
    :class:`~maxforce.errors.FitError` (``on_violation="raise"``; ``reason=
    "coulomb_violation"`` with ``count``, the ``worst`` relative excess and the first 20
    ``indices``), go onto the edge (``"clip"``) or are left out (``"drop"``); those within
    ``tol`` of it (rounding) go onto the edge. Returns ``(fn, ft, repairs)``, ``repairs =
    {"clipped", "dropped", "edge_rounded"}`` the counts, which every joint fit reports (the
    rule is relative: the same in any force unit)."""
    excess = ft - mu * fn
    over = excess > tol * mu * fn
    repairs = {"clipped": 0, "dropped": 0, "edge_rounded": int(((excess > 0) & ~over).sum())}
    if over.any():
        idx = np.flatnonzero(over)
        worst = float(np.max(excess[over] / (mu * fn[over])))
        if on_violation == "raise":
            raise FitError(f"{who}: {idx.size} contact(s) exceed the Coulomb limit ft <= mu fn "
                           f"by more than the tolerance {tol:g} (relative; worst {worst:.3g}, "
                           f"first at index {idx[0]}); check mu = {mu:g}, or pass "
                           "on_violation='clip' (onto the edge, counted) or 'drop' (left out, "
                           "counted)", reason="coulomb_violation", count=int(idx.size),
                           worst=worst, indices=idx[:20])
        if on_violation == "drop":
            repairs["dropped"] = int(idx.size)
            fn, ft = fn[~over], ft[~over]
        else:
            repairs["clipped"] = int(idx.size)
    return fn, np.minimum(ft, mu * fn), repairs


def wedge_rows(fn, ft, mu, tol, on_violation, who, *, minimum, unit=1.0):
    """The rows above the threshold made a window on the wedge: every ``fn > 0``
    (``reason="negative"``, with ``count``, ``indices``, the smallest ``minimum_fn`` in force
    units), the Coulomb rule (:func:`coulomb_repairs`), at least ``minimum`` contacts left
    (``"too_few"``) and some ``ft > 0`` (``"constant"``). Returns ``(fn, ft, repairs)``."""
    if fn.size and float(fn.min()) <= 0:
        idx = np.flatnonzero(fn <= 0)
        low = float(fn.min()) * unit
        raise FitError(f"{who}: {idx.size} contact(s) with fn <= 0 (min {low:.6g}); the wedge "
                       "needs fn > 0 (drop tensile/zero contacts, or set a threshold)",
                       reason="negative", count=int(idx.size), indices=idx[:20], minimum_fn=low)
    fn, ft, repairs = coulomb_repairs(fn, ft, mu, tol, on_violation, who)
    if fn.size < minimum:
        raise FitError(f"{who}: {fn.size} contacts left; need at least {minimum}",
                       reason="too_few", n=int(fn.size))
    if not (ft > 0).any():
        raise FitError(f"{who}: every tangential force is zero (frictionless data?)",
                       reason="constant", n=int(fn.size))
    return fn, ft, repairs
