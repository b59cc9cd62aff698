"""Contacts on the Coulomb edge and their band score (private; shared by the joint families of
:mod:`maxforce.families.edge` and :mod:`maxforce.families.logjoint`).

An edge contact is one with ``Ft >= mu Fn (1 - tol)``. A density on the wedge scores it by the
probability of the band it was classified in, ``p(fn, mu fn) * tol * mu fn`` (the band
``[mu fn (1 - tol), mu fn]`` of ``ft``), so that a smooth joint and the edge-atom mixture
give, for every contact, a probability density of the same observation.
"""
from __future__ import annotations

import numpy as np

from .errors import FitError

__all__ = ["EDGE_TOL", "edge_contacts", "band_window"]

#: Default relative tolerance of "on the Coulomb edge": ``Ft >= mu Fn (1 - tol)``. On the
#: shared DEM snapshots the edge fraction is the same for every tol from 1e-12 to 1e-6
#: (exact sliding contacts); data printed to 6 digits (LIGGGHTS dumps) need ~1e-4.
EDGE_TOL = 1e-6


def edge_contacts(fn, ft, mu, tol=EDGE_TOL):
    """Boolean mask of the contacts on the Coulomb edge, ``ft >= mu fn (1 - tol)``."""
    fn = np.asarray(fn, dtype=float)
    ft = np.asarray(ft, dtype=float)
    if not 0 <= tol < 1:
        raise FitError(f"edge_contacts: tol must be in [0, 1); got {tol!r}", reason="bad_tol",
                       tol=tol)
    return ft >= mu * fn * (1.0 - tol)


def band_window(win, tol):
    """Fill ``win.cache`` of a joint window (rows ``(fn, ft)``, ``cache["mu"]``) with the edge
    mask ``"edge"``, the per-contact band score ``"band"`` (``log(tol mu fn)`` on the edge, 0
    inside; all 0 for ``tol=None``) and its sum ``"band_sum"``; returns the mask."""
    fn, ft = win.x.T
    mu = win.cache["mu"]
    if tol is None:
        on = np.zeros(win.n, dtype=bool)
        band = np.zeros(win.n)
    else:
        on = edge_contacts(fn, ft, mu, tol)
        band = np.where(on, np.log(tol * mu * fn), 0.0)
    win.cache.update(edge=on, tol=tol, band=band, band_sum=float(band.sum()))
    return on
