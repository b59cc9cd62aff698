r"""Exact sampling of the Coulomb-masked joint (private): two rejection stages, no
numerical inversion.

Write the wedge as ``xn = x``, ``xt = x u`` with ``u = xt/xn`` in ``[0, slope]``
(``dxn dxt = x dx du``). The exponent of Eq. 28 becomes ``-A(u) x - B(u) x^2`` with
``A(u) = ln + lt u`` (linear) and ``B(u) = lnn + lc u + ltt u^2`` (quadratic), so

* ``u`` has the density ``h(u) = I_1(A(u), B(u)) / Z`` with
  ``I_k(a, b) = int_0^inf x^k e^{-a x - b x^2} dx`` (closed form, :func:`maxforce._radial.radial_moments`);
* ``x`` given ``u`` has the density ``x e^{-A x - B x^2} / I_1(A, B)``, which is
  log-concave in ``x`` (``B >= 0`` on the wedge).

Stage 1 draws ``u`` by rejection from a piecewise-constant envelope. ``I_1`` decreases in
both arguments, so on a piece ``[u1, u2]`` the constant ``I_1(min A, min B)`` dominates
``h`` *rigorously*: ``min A`` is at an end (``A`` is linear), ``min B`` at an end or at
the vertex ``-lc/(2 ltt)`` (``B`` is quadratic). Pieces are refined (bisection, starting
from equal steps in the angle ``arctan u``) until the envelope's mass exceeds ``Z`` by
less than ~10 %. Stage 2 draws ``x`` by rejection from the standard three-piece envelope
of a log-concave density: the tangents of ``log(x e^{-Ax-Bx^2})`` at ``x* -+ sigma`` and
the flat one at the mode ``x*`` (``sigma = 1/sqrt(-phi''(x*))``); each piece is an
exponential sampled by inversion in closed form. Every acceptance test compares
closed-form values, so the samples are exact up to floating-point rounding (relative
errors ~1e-15 in the acceptance probabilities), with no u-resolution or interpolation
error. ``xt = x u <= slope x`` holds exactly in floating point.

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math

import numpy as np

from ._radial import radial_moments
from .errors import ConvergenceError

__all__ = ["WedgeSampler"]

_GL8_X, _GL8_W = np.polynomial.legendre.leggauss(8)


class WedgeSampler:
    """Exact sampler of the wedge density ``exp(-q(xn, xt))`` (see module docstring).

    Parameters
    ----------
    params : (ln, lnn, lt, ltt, lc, slope), normalizable (checked by the caller).
    waste : float
        Refine stage 1's envelope until its mass exceeds the density's by at most this
        fraction (the expected number of stage-1 proposals per sample is ``1 + waste``).
    """

    def __init__(self, params, *, waste=0.1, max_pieces=1 << 14):
        self.params = tuple(float(v) for v in params)
        ln, lnn, lt, ltt, lc, s = self.params
        th = np.linspace(0.0, math.atan(s), 33)
        u = np.tan(th)
        u[0], u[-1] = 0.0, s
        lo, hi = u[:-1], u[1:]
        for _ in range(400):
            logc = self._log_bound(lo, hi)
            logm = self._log_mass_estimate(lo, hi)
            top = np.max(logm)
            with np.errstate(over="ignore", invalid="ignore"):
                env = np.exp(logc - top) * (hi - lo)
            mass = np.exp(logm - top)
            total = mass.sum()
            excess = np.where(np.isfinite(env), env - mass, np.inf)
            if excess.sum() <= waste * total or lo.size >= max_pieces:
                break
            # split the pieces carrying the larger half of the excess
            rank = np.argsort(-excess)
            cover = np.cumsum(np.minimum(excess[rank], 1e300))
            nsplit = int(np.searchsorted(cover, 0.5 * cover[-1])) + 1
            bad = np.zeros(lo.size, bool)
            bad[rank[:nsplit]] = True
            bad |= ~np.isfinite(excess)
            mid = 0.5 * (lo[bad] + hi[bad])
            lo = np.concatenate([lo[~bad], lo[bad], mid])
            hi = np.concatenate([hi[~bad], mid, hi[bad]])
            order = np.argsort(lo, kind="stable")
            lo, hi = lo[order], hi[order]
        else:
            raise ConvergenceError(f"coulomb_joint.rvs: stage-1 envelope for {self.params} did "
                                   f"not converge ({lo.size} pieces)", what="stage-1 envelope",
                                   iterations=lo.size, params=self.params)
        if not np.all(np.isfinite(logc)):
            raise ConvergenceError(f"coulomb_joint.rvs: no finite stage-1 envelope for "
                                   f"{self.params} after {lo.size} pieces (domain boundary?)",
                                   what="stage-1 envelope", iterations=lo.size,
                                   params=self.params)
        self.lo, self.w, self.logc = lo, hi - lo, logc
        self.logl = self._log_bound(lo, hi, upper=False)
        cum = np.cumsum(np.exp(logc - logc.max()) * self.w)
        self.cum = cum / cum[-1]
        self.acceptance = float(total / env.sum())   # expected stage-1 acceptance (estimate)

    # -- stage 1 ------------------------------------------------------------------------
    def _AB(self, u):
        ln, lnn, lt, ltt, lc, _ = self.params
        return ln + lt * u, lnn + u * (lc + ltt * u)

    def _log_h(self, u):
        A, B = self._AB(u)
        li, m = radial_moments(A, np.maximum(B, 0.0), 1)
        with np.errstate(divide="ignore"):
            return li + np.log(m[1])

    def _log_bound(self, lo, hi, upper=True):
        """log of ``I_1(min A, min B)`` (``upper``: dominates h on [lo, hi]) or of
        ``I_1(max A, max B)`` (a squeeze: h is at least that)."""
        ln, lnn, lt, ltt, lc, _ = self.params
        A1, B1 = self._AB(lo)
        A2, B2 = self._AB(hi)
        pick = np.minimum if upper else np.maximum
        Ae = pick(A1, A2)
        Be = pick(B1, B2)
        if (ltt > 0) == upper and ltt != 0:          # the vertex of B is a minimum (ltt > 0)
            uv = -lc / (2.0 * ltt)                   # or a maximum (ltt < 0)
            inside = (lo < uv) & (uv < hi)
            Be = np.where(inside, pick(Be, lnn + uv * (lc + ltt * uv)), Be)
        Be = np.maximum(Be, 0.0)
        with np.errstate(all="ignore"):
            li, m = radial_moments(Ae, Be, 1)
            out = li + np.log(m[1])
        return np.where((Be > 0) | (Ae > 0), out, np.inf)

    def _log_mass_estimate(self, lo, hi):
        """log of the 8-point Gauss-Legendre mass of each piece (only steers refinement)."""
        half = 0.5 * (hi - lo)
        u = (lo + half)[:, None] + half[:, None] * _GL8_X
        with np.errstate(all="ignore"):
            lh = self._log_h(u.ravel()).reshape(u.shape)
            top = np.max(lh, axis=1)
            top = np.where(np.isfinite(top), top, 0.0)
            return top + np.log(np.exp(lh - top[:, None]) @ _GL8_W * half)

    def _draw_u(self, n, rng):
        out = np.empty(n)
        todo = np.arange(n)
        for _ in range(10_000):
            k = np.searchsorted(self.cum, rng.random(todo.size) * self.cum[-1], side="right")
            k = np.minimum(k, self.cum.size - 1)
            u = self.lo[k] + self.w[k] * rng.random(todo.size)
            with np.errstate(divide="ignore"):
                t = np.log(rng.random(todo.size)) + self.logc[k]
            ok = t <= self.logl[k]                   # squeeze: accepted without h(u)
            rest = np.flatnonzero(~ok)
            if rest.size:
                ok[rest] = t[rest] <= self._log_h(u[rest])
            out[todo[ok]] = u[ok]
            todo = todo[~ok]
            if todo.size == 0:
                return out
        raise ConvergenceError(f"coulomb_joint.rvs: stage-1 rejection did not terminate "
                               f"({todo.size} of {n} draws left after 10000 rounds)",
                               what="stage-1 rejection", iterations=10_000, params=self.params)

    # -- stage 2 ------------------------------------------------------------------------
    @staticmethod
    def _draw_x(A, B, rng):
        """Exact draws from ``x e^{-A x - B x^2}`` on ``[0, inf)``, one per (A, B)."""
        n = A.size
        out = np.empty(n)
        todo = np.arange(n)
        kappa = 1.0
        for _ in range(10_000):
            a, b = A[todo], B[todo]
            with np.errstate(all="ignore"):
                root = np.sqrt(a * a + 8.0 * b)
                xs = np.where(a >= 0, 2.0 / (a + root), (root - a) / (4.0 * b))
                sig = 1.0 / np.sqrt(1.0 / (xs * xs) + 2.0 * b)

                def d(x):   # log g(x) - log g(x*), cancellation-free
                    dl = (x - xs) / xs
                    return np.log1p(dl) - dl - b * (x - xs) ** 2

                def slope(x):   # (log g)'(x)
                    return -(x - xs) * (1.0 / (x * xs) + 2.0 * b)

                xr = xs + kappa * sig
                sr = slope(xr)
                z2 = xr - d(xr) / sr
                xl = xs - kappa * sig
                has_l = xl > 0
                xl = np.where(has_l, xl, 0.5 * xs)
                sl = slope(xl)
                z1 = np.where(has_l, xl - d(xl) / sl, 0.0)
                m1 = np.where(has_l, -np.expm1(-sl * z1) / sl, 0.0)
                m2 = z2 - z1
                m3 = -1.0 / sr
                v = rng.random(todo.size) * (m1 + m2 + m3)
                e = rng.random(todo.size)
                p1 = v < m1
                p3 = v >= m1 + m2
                # piece 1: density ~ e^{sl (x - z1)} on [0, z1]; piece 3: ~ e^{sr (x - z2)}
                x1 = z1 + np.log1p(e * np.expm1(-sl * z1)) / sl
                x3 = z2 - np.log1p(-e) / (-sr)
                x2 = z1 + (v - m1)
                x = np.where(p1, x1, np.where(p3, x3, x2))
                env = np.where(p1, sl * (x - z1), np.where(p3, sr * (x - z2), 0.0))
                ok = (np.log(rng.random(todo.size)) <= d(x) - env) & (x > 0)
            out[todo[ok]] = x[ok]
            todo = todo[~ok]
            if todo.size == 0:
                return out
        raise ConvergenceError(f"coulomb_joint.rvs: stage-2 rejection did not terminate "
                               f"({todo.size} of {n} draws left after 10000 rounds)",
                               what="stage-2 rejection", iterations=10_000)

    def sample_xu(self, size, rng):
        """Exact draws of ``(x, u) = (xn, xt/xn)``, two arrays of length ``size``."""
        u = self._draw_u(size, rng)
        A, B = self._AB(u)
        return self._draw_x(A, np.maximum(B, 0.0), rng), u

    def sample(self, size, rng):
        """``(size, 2)`` exact draws ``(xn, xt)``."""
        x, u = self.sample_xu(size, rng)
        return np.column_stack([x, x * u])
