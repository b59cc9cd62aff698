"""Compiled per-row work of the reader: branch vectors, the total-force decomposition, particle ids.

One pass over the parsed rows instead of a dozen numpy passes over strided column views.
The arithmetic is the numpy formulation's, term for term: ``x2 - x1`` (walls: contact point
minus centre), ``b -= L * rint(b / L)`` along periodic directions, ``|b| = sqrt(b . b)``,
``fn = -(F . b) / |b|``, ``ft = |F x b| / |b|``, ``force = -F``. Sums run left to right
(numpy's ``einsum`` may pair the terms otherwise: results can differ in the last bit).
Setting ``NUMBA_DISABLE_JIT=1`` runs the same code as Python (``np.sqrt`` on numpy scalars:
zero branches give nan there too).
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["branch_vectors", "total_force", "particle_ids"]

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def branch_vectors(a, p0, wall, periodic, L, out):
    """``out[r]`` = ``x2 - x1`` from the six ``pos`` columns of ``a`` at ``p0`` (walls:
    contact point - particle centre), minimum-imaged along ``periodic`` directions of
    lengths ``L``."""
    for r in range(a.shape[0]):
        for d in range(3):
            if wall:
                b = a[r, p0 + d] - a[r, p0 + 3 + d]
            else:
                b = a[r, p0 + 3 + d] - a[r, p0 + d]
            if periodic[d]:
                b -= L[d] * np.rint(b / L[d])
            out[r, d] = b


@_jit
def total_force(a, f0, branch, fn, ft, force):
    """From the ``force`` columns of ``a`` at ``f0`` (force on i) and the branch vectors:
    ``fn = -(F . n)``, ``ft = |F x n|`` with ``n = b/|b|``, and ``force = -F``."""
    for r in range(a.shape[0]):
        f_0 = a[r, f0]
        f_1 = a[r, f0 + 1]
        f_2 = a[r, f0 + 2]
        b0 = branch[r, 0]
        b1 = branch[r, 1]
        b2 = branch[r, 2]
        nrm = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
        fn[r] = -((f_0 * b0 + f_1 * b1 + f_2 * b2) / nrm)
        c0 = f_1 * b2 - f_2 * b1
        c1 = f_2 * b0 - f_0 * b2
        c2 = f_0 * b1 - f_1 * b0
        ft[r] = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / nrm
        force[r, 0] = -f_0
        force[r, 1] = -f_1
        force[r, 2] = -f_2


@_jit
def particle_ids(a, i0, wall, i, j, tri, periodic):
    """The three ``id`` columns of ``a`` at ``i0`` as integers. Pairs: ``i, j`` = id1, id2 and
    ``periodic`` = flag != 0; walls: ``i`` = particle, ``j`` = mesh, ``tri`` = triangle (the
    unused output may be empty). Returns ``(first row holding an id that is not a
    non-negative integer up to 2**53 -- the periodic flag of a pair row is not an id --, or -1;
    the largest particle id)``."""
    mx = -np.inf
    for r in range(a.shape[0]):
        x0 = a[r, i0]
        x1 = a[r, i0 + 1]
        x2 = a[r, i0 + 2]
        if not (abs(x0) <= 2.0**53 and abs(x1) <= 2.0**53 and abs(x2) <= 2.0**53):
            return r, mx
        if x0 < 0.0 or x1 < 0.0 or x0 != math.floor(x0) or x1 != math.floor(x1) or (
                wall and (x2 < 0.0 or x2 != math.floor(x2))):
            return r, mx
        if wall:
            i[r] = np.int64(x2)
            j[r] = np.int64(x0)
            tri[r] = np.int64(x1)
            mx = max(mx, x2)
        else:
            i[r] = np.int64(x0)
            j[r] = np.int64(x1)
            periodic[r] = x2 != 0.0
            mx = max(mx, max(x0, x1))
    return -1, mx
