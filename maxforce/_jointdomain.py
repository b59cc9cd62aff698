r"""The parameter domain of the Coulomb-masked joint (private): which multipliers give a
normalizable density on the wedge ``0 <= xt <= slope xn``.

Along the ray ``xt = u xn`` (``u`` in ``[0, slope]``) the exponent of Eq. 28 is
``-A(u) x - B(u) x^2`` with ``A(u) = ln + lt u`` and ``B(u) = lnn + lc u + ltt u^2``; the
density is normalizable iff on every ray ``B > 0``, or ``B = 0`` with ``A > 0``. ``B`` is
smallest at an end of ``[0, slope]`` or at the vertex ``-lc/(2 ltt)`` (``ltt > 0``), so
the test looks at those three directions only: one compiled function,
:func:`worst_direction`, used for one parameter set and over rows.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id);
Eq. 28 is its joint density.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ._fracradial import ray_coefficients
from .errors import NotNormalizable

__all__ = ["PARAM_NAMES", "worst_direction", "domain_rows", "in_domain", "check_domain",
           "domain_margin", "normalizable_margin"]

PARAM_NAMES = ("ln", "lnn", "lt", "ltt", "lc", "slope")

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def worst_direction(ln, lnn, lt, ltt, lc, s):
    """``(u, B(u), A(u), bad)`` at the direction ``u`` in ``[0, s]`` where normalizability
    is weakest: the failing candidate with the smallest ``B`` when one fails (``bad``),
    else the candidate with the smallest ``B``."""
    us = 0.0
    if ltt > 0.0:
        v = -lc / (2.0 * ltt)
        if 0.0 < v < s:
            us = v
    best_u, best_B, best_A = 0.0, math.inf, 0.0
    bad_u, bad_B, bad_A = 0.0, math.inf, 0.0
    bad = False
    for k in range(3):
        u = 0.0 if k == 0 else (s if k == 1 else us)
        B = lnn + lc * u + ltt * u * u
        A = ln + lt * u
        if B < 0.0 or (B == 0.0 and not A > 0.0):
            if not bad or B < bad_B:
                bad_u, bad_B, bad_A = u, B, A
            bad = True
        if B < best_B or k == 0:
            best_u, best_B, best_A = u, B, A
    if bad:
        return bad_u, bad_B, bad_A, True
    return best_u, best_B, best_A, False


@_jit
def _normalizable(ln, lnn, lt, ltt, lc, s):
    if not (math.isfinite(ln) and math.isfinite(lnn) and math.isfinite(lt)
            and math.isfinite(ltt) and math.isfinite(lc) and math.isfinite(s) and s > 0.0):
        return False
    return not worst_direction(ln, lnn, lt, ltt, lc, s)[3]


@_jit
def domain_rows(P):
    """Normalizability of each row ``(ln, lnn, lt, ltt, lc, slope)`` of ``P`` (n, 6):
    finite, ``0 < slope < inf``, and not failing at :func:`worst_direction`."""
    R = P.shape[0]
    ok = np.empty(R, dtype=np.bool_)
    for r in range(R):
        ok[r] = _normalizable(P[r, 0], P[r, 1], P[r, 2], P[r, 3], P[r, 4], P[r, 5])
    return ok


def in_domain(ln, lnn, lt, ltt, lc, s):
    """Boolean (mask): finite parameters, ``0 < slope < inf``, normalizable on the wedge."""
    vals = (ln, lnn, lt, ltt, lc, s)
    if all(isinstance(v, (float, int)) for v in vals):
        return bool(_normalizable(*(float(v) for v in vals)))
    vals = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in vals))
    shape = vals[0].shape
    return domain_rows(np.column_stack([v.ravel() for v in vals])).reshape(shape)


def check_domain(ln, lnn, lt, ltt, lc, s, *, who="coulomb_joint"):
    """Raise :class:`~maxforce.errors.NotNormalizable` naming the failing direction."""
    p = (float(ln), float(lnn), float(lt), float(ltt), float(lc), float(s))
    if _normalizable(*p):
        return
    vals = dict(zip(PARAM_NAMES, p))
    if not all(math.isfinite(v) for v in vals.values()):
        raise NotNormalizable(f"{who}: all parameters must be finite; got {vals}", params=vals)
    if not vals["slope"] > 0:
        raise NotNormalizable(
            f"{who}: slope = mu <Fn>/<Ft> must be > 0; got slope={vals['slope']!r}", params=vals)
    u, B, A, _ = worst_direction(*p)
    u, B, A = float(u), float(B), float(A)
    deg = math.degrees(math.atan(u))
    what = (f"the quadratic form is negative there: B = lnn + lc*u + ltt*u**2 = {B:.6g} < 0"
            if B < 0 else
            f"the quadratic form vanishes there (B = 0) and the linear part "
            f"A = ln + lt*u = {A:.6g} is not > 0")
    raise NotNormalizable(
        f"{who}: not normalizable along the direction xt/xn = u = {u:.6g} "
        f"({deg:.4g} deg from the xn axis) inside the wedge 0 <= xt/xn <= {vals['slope']:.6g}: "
        f"{what}. Increase lnn/ltt or lc (or ln/lt), or narrow the wedge.",
        params=vals, u=u, B=B, A=A)


def domain_margin(lam, s):
    """``(b, u*)``: the smallest value ``b`` of ``B(u)`` over the wedge's directions and
    where it is attained (a negative ``b``: outside the domain)."""
    u, b, _, _ = worst_direction(*(float(v) for v in lam), float(s))
    return b, u


def normalizable_margin(lam, s):
    """How far rows ``lam (..., 5)`` of the joint's multipliers are from the normalizability
    face, dimensionless: ``B / (B + A^2)`` on the ray ``u*`` where ``B(u)`` is smallest over
    ``[0, s]`` (an end or the vertex ``-lc/(2 ltt)``, as
    :func:`maxforce._jointdomain.worst_direction`). 0 on the face (``B(u*) = 0``: an
    exponential law along that ray), negative outside, 1 for a Gaussian ray (``A = 0``)."""
    lam = np.asarray(lam, dtype=float)
    ltt, lc = lam[..., 3], lam[..., 4]
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(ltt > 0, -lc / (2.0 * ltt), 0.0)
    u = np.stack([np.zeros_like(ltt), np.full_like(ltt, s), np.clip(v, 0.0, s)], axis=-1)
    A, B = ray_coefficients(np.moveaxis(lam[..., None], -2, 0), u)
    k = np.argmin(B, axis=-1)[..., None]
    A, B = np.take_along_axis(A, k, -1)[..., 0], np.take_along_axis(B, k, -1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(B + A * A > 0, B / (B + A * A), np.sign(B))
