r"""The Coulomb-masked joint maximum-entropy distribution of normal and tangential forces.

Maximising the entropy under the means, the second moments and the correlation of the
mean-normalized forces ``xn = Fn/<Fn>``, ``xt = Ft/<Ft>`` on the Coulomb wedge gives the
paper's Eq. 28

.. math::

    p_2(x_n, x_t) = \frac{e^{-\lambda_n x_n - \lambda_{nn} x_n^2 - \lambda_t x_t
        - \lambda_{tt} x_t^2 - \lambda_c x_n x_t}}{Z_2},
    \qquad 0 \le x_t \le s\,x_n,\quad s = \mu \langle F_n\rangle / \langle F_t\rangle,

with ``Z_2`` of Eq. 29. In polar coordinates ``xn = rho cos(theta)``, ``xt = rho sin(theta)``
the exponent along a ray is ``-A(theta) rho - B(theta) rho^2`` and

.. math::

    Z_2 = \int_0^{\arctan s} d\theta \int_0^\infty \rho\, e^{-A\rho - B\rho^2} d\rho,

a closed-form radial integral under a smooth angular one: a fixed Gauss-Legendre rule
checked by its embedded half-order rule in the common case, adaptive Gauss-Kronrod in log
space where that check fails (:mod:`maxforce._angular`; the ``order`` knob fixes the rule).
Samples are exact (two rejection stages, :mod:`maxforce._jointrvs`). The
parameter domain is every normalizable set: ``B(theta) > 0`` on the wedge's closed range
of directions, or ``B = 0`` with ``A > 0`` there; this is wider than positive-definite
(``ltt < 0`` and indefinite forms are fine when the wedge excludes the bad directions).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source text carries no arXiv id); equation
numbers are the paper's.
"""
from __future__ import annotations

import math

import numpy as np

from . import _joint1d
from ._checks import check_order, check_random_state, check_tolerance
from ._angular import log_moments, log_z_rows_checked, suff_mean_cov
from ._jointdomain import PARAM_NAMES, check_domain
from ._slices import log_integrate_1d, log_seg0, logpdf_n
from ._jointrvs import WedgeSampler
from ._jointsolve import check_attainable, solve_multipliers
from ._multipliers import Multipliers
from .errors import ArgumentError, NotNormalizable

__all__ = ["coulomb_joint", "coulomb_joint_gen", "CoulombJoint", "solve_multipliers"]

_SHAPES = "ln, lnn, lt, ltt, lc, slope"


def _params(*p):
    """Six real scalars, or a :class:`~maxforce.errors.NotNormalizable` naming them."""
    try:
        return tuple(map(float, p))             # a sequence or an array raises TypeError
    except (TypeError, ValueError):
        raise NotNormalizable(f"coulomb_joint: the parameters (ln, lnn, lt, ltt, lc, slope) must "
                              f"be six real scalars; got {p!r} (for arrays of parameter sets "
                              f"use coulomb_joint.logZ or joint_loglike)",
                              params=dict(zip(PARAM_NAMES, p))) from None


def _gen(cls, rtol, order, **kw):
    return cls(shapes=_SHAPES, rtol=rtol, order=order, **kw)


class CoulombJoint:
    """A frozen Coulomb-masked joint distribution (see :data:`coulomb_joint`).

    Attributes
    ----------
    ln, lnn, lt, ltt, lc : float
        The Lagrange multipliers of Eq. 28.
    slope : float
        ``mu <Fn>/<Ft>``: the wedge is ``0 <= xt <= slope * xn``.
    order : int or None
        Angular quadrature nodes of ``logZ`` and the moments (the accuracy knob; see
        docs/joint.md). ``None`` (default): a 32-point Gauss-Legendre rule checked against
        its embedded 16-point rule, falling back to the adaptive integrator when the check
        fails (peaked integrands); an integer ``n``: exactly the ``n``-point rule, no check
        (error geometric in ``n`` for smooth cases). Kept by the derived 1D distributions.
    rtol : float
        Tolerance of the adaptive quadratures: the fallback, the tails beyond a cut (cdf,
        sf of the marginals and of the gap) and the 1D lower-tail integrals.
    """

    def __init__(self, ln, lnn, lt, ltt, lc, slope, *, rtol=1e-12, order=None):
        self.rtol = check_tolerance(rtol, "coulomb_joint")
        self.order = check_order(order, "coulomb_joint")
        vals = _params(ln, lnn, lt, ltt, lc, slope)
        check_domain(*vals)
        self.ln, self.lnn, self.lt, self.ltt, self.lc, self.slope = vals
        self._p = vals
        self._sampler_state = None

    # -- basics ----------------------------------------------------------------------
    @property
    def params(self):
        """``(ln, lnn, lt, ltt, lc, slope)``."""
        return (self.ln, self.lnn, self.lt, self.ltt, self.lc, self.slope)

    @property
    def multipliers(self):
        """The five multipliers of Eq. 28, a read-only mapping ``ln, lnn, lt, ltt, lc ->
        value`` (``.values()`` in the order of :attr:`suffstat_names`). Using it as an array
        (its meaning until this release) still works, with a ``DeprecationWarning``, for
        one release."""
        return Multipliers(PARAM_NAMES[:5], self.params[:5], who="CoulombJoint.multipliers")

    suffstat_names = ("xn", "xn2", "xt", "xt2", "xnxt")

    def __repr__(self):
        args = ", ".join(f"{k}={v:.6g}" for k, v in zip(PARAM_NAMES, self.params))
        extra = "" if self.order is None else f", order={self.order}"
        return f"coulomb_joint({args}{extra})"

    @property
    def logZ(self):
        """``log Z_2`` (Eq. 29)."""
        # the degree-2 integrals come in the same quadrature: moments() is then free
        lz = float(log_moments(self._p, 2, self.rtol, None, self.order)[0])
        if not math.isfinite(lz):
            # multipliers so small (|lambda| < ~1e-100) that <x^3> overflows in the degree-2
            # pass: log Z alone needs only <x>
            lz = float(log_moments(self._p, 0, self.rtol, None, self.order)[0])
        return lz

    def logpdf(self, xn, xt):
        """``log p_2(xn, xt)`` (Eq. 28); ``-inf`` outside the wedge, ``nan`` where ``xn``
        or ``xt`` is ``nan``; masked where either is masked. Broadcasts."""
        return _masked2(self._logpdf, xn, xt)

    def _logpdf(self, xn, xt):
        xn = np.asarray(xn, dtype=float)
        xt = np.asarray(xt, dtype=float)
        q = xn * (self.ln + self.lnn * xn + self.lc * xt) + xt * (self.lt + self.ltt * xt)
        # outside the wedge -inf; nan compares False both ways, so nan stays nan
        out = np.where((xt < 0) | (xt > self.slope * xn), -np.inf, -q - self.logZ)
        return out[()] if out.ndim == 0 else out

    def pdf(self, xn, xt):
        """``p_2(xn, xt)``: :meth:`logpdf` exponentiated (``nan`` and masks kept)."""
        return _masked2(lambda a, b: np.exp(self._logpdf(a, b)), xn, xt)

    def cdf(self, xn, xt):
        """``P(Xn <= xn, Xt <= xt)``: one closed-form slice under an adaptive 1D integral
        (``nan`` where ``xn`` or ``xt`` is ``nan``; masked where either is masked)."""
        return _masked2(self._cdf, xn, xt)

    def _cdf(self, xn, xt):
        a, b = np.broadcast_arrays(np.asarray(xn, dtype=float), np.asarray(xt, dtype=float))
        shape = a.shape
        a = np.clip(a.ravel(), 0.0, None)
        b = np.clip(b.ravel(), 0.0, None)
        out = np.zeros(a.shape)
        nan = np.isnan(a) | np.isnan(b)
        out[nan] = np.nan
        a = np.where(nan, 0.0, a)
        b = np.where(nan, 0.0, b)
        ainf, binf = np.isinf(a), np.isinf(b)
        both = ainf & binf
        out[both] = 1.0
        if (ainf & ~binf).any():
            out[ainf & ~binf] = self.marginal("t").cdf(b[ainf & ~binf])
        if (binf & ~ainf).any():
            out[binf & ~ainf] = self.marginal("n").cdf(a[binf & ~ainf])
        fin = ~ainf & ~binf & (a > 0) & (b > 0)
        if fin.any():
            af, bf = a[fin], b[fin]
            m = np.minimum(af, bf / self.slope)
            pr = [np.full(af.shape, v) for v in self.params]
            p1 = log_integrate_1d(logpdf_n, np.zeros_like(m), m, pr, self.rtol)
            ln, lnn, lt, ltt, lc, s = self.params

            def capped(x, bb):
                with np.errstate(all="ignore"):
                    return -x * (ln + lnn * x) + log_seg0(lt + lc * x, ltt, bb)
            p2 = log_integrate_1d(capped, m, af, [bf], self.rtol)
            out[fin] = np.exp(np.logaddexp(p1, p2) - self.logZ)
        out = np.where(nan, np.nan, np.minimum(out, 1.0)).reshape(shape)
        return out[()] if out.ndim == 0 else out

    # -- moments -------------------------------------------------------------------------
    def moments(self):
        """``{"xn", "xt", "xn2", "xt2", "xnxt", "cov"}``: raw moments and the 2x2 covariance."""
        lj = log_moments(self._p, 2, self.rtol, None, self.order).tolist()
        # monomials(2): 1, xn, xt, xn^2, xn xt, xt^2
        l0 = lj[0]
        xn, xt, xn2, xnxt, xt2 = (math.exp(v - l0) for v in lj[1:])
        cnt = xnxt - xn * xt
        cov = np.array(((xn2 - xn * xn, cnt), (cnt, xt2 - xt * xt)))
        return {"xn": xn, "xt": xt, "xn2": xn2, "xt2": xt2, "xnxt": xnxt, "cov": cov}

    def moment(self, i, j):
        """``<xn^i xt^j>`` (raw; from the same compiled ray integrals as :meth:`moments`)."""
        i, j = int(i), int(j)
        if i < 0 or j < 0:
            raise ArgumentError("moment", "(i, j)", (i, j), "whole numbers >= 0")
        d = i + j
        lj = log_moments(self._p, d, self.rtol, None, self.order)
        # monomials by total degree, each degree from xn^d down to xt^d
        return math.exp(float(lj[d * (d + 1) // 2 + j]) - float(lj[0]))

    def suffstats_mean_cov(self):
        """Mean and covariance of ``T = (xn, xn^2, xt, xt^2, xn xt)``: the gradient and
        Hessian of ``-log Z`` (the Fisher information per contact)."""
        return suff_mean_cov(self.params, self.rtol, None, self.order)

    def entropy(self):
        """Differential entropy ``log Z + lambda . <T>`` (nats)."""
        mean, _ = self.suffstats_mean_cov()
        return self.logZ + float(np.array(self.params[:5]) @ mean)

    # -- derived distributions -------------------------------------------------------
    def marginal(self, which):
        """The 1D marginal of ``"n"`` (normal) or ``"t"`` (tangential): a frozen scipy
        distribution (pdf closed-form; cdf, sf, ppf, moments, rvs ...)."""
        if which in ("n", "xn", "normal"):
            return _gen(_joint1d.joint_marginal_n_gen, self.rtol, self.order, a=0.0,
                        name="joint_marginal_n")(*self.params)
        if which in ("t", "xt", "tangential"):
            return _gen(_joint1d.joint_marginal_t_gen, self.rtol, self.order, a=0.0,
                        name="joint_marginal_t")(*self.params)
        raise ArgumentError("coulomb_joint.marginal", "which", which,
                            "'n' (normal) or 't' (tangential)")

    def coulomb_gap(self):
        """The distribution of ``y = xt - slope xn`` on ``(-inf, 0]`` (Eq. 34, in units of
        ``<Ft>``): its density at 0 measures the contacts piled up at the Coulomb limit."""
        return _gen(_joint1d.coulomb_gap_gen, self.rtol, self.order, b=0.0,
                    name="coulomb_gap")(*self.params)

    def conditional_t(self, xn):
        """The distribution of ``xt`` given ``xn`` (array-like ``xn > 0``): the density
        ``exp(-(lt + lc xn) t - ltt t^2)`` on ``[0, slope xn]``, frozen, broadcasting in ``xn``."""
        xn = np.asarray(xn, dtype=float)
        if not np.all(np.isfinite(xn) & (xn > 0)):
            raise ArgumentError("coulomb_joint.conditional_t", "xn", xn,
                                "finite and > 0 (the wedge has zero width at xn = 0)")
        return _joint1d.quadexp_segment(self.lt + self.lc * xn, self.ltt, self.slope * xn)

    # -- sampling ----------------------------------------------------------------------
    def _sampler(self):
        if self._sampler_state is None:
            self._sampler_state = WedgeSampler(self.params)
        return self._sampler_state

    def rvs(self, size=1, random_state=None):
        """Exact samples, shape ``(size, 2)`` (columns ``xn, xt``; ``size`` may be a tuple).

        Two rejection stages with rigorous envelopes (:mod:`maxforce._jointrvs`): the ray
        slope ``u = xt/xn`` from its closed-form density under a piecewise-constant
        envelope, then ``xn`` given ``u`` from the log-concave radial density under a
        three-piece exponential envelope. No inversion or interpolation error; ``xt <=
        slope xn`` holds exactly. The envelope is built once per frozen distribution.
        """
        rng = check_random_state(random_state, "coulomb_joint.rvs")
        if not isinstance(rng, np.random.Generator):
            rng = np.random.default_rng(rng.randint(0, 2**63 - 1, dtype=np.int64))
        shape = _size(size)
        n = math.prod(shape)
        return self._sampler().sample(n, rng).reshape(shape + (2,))


def _size(size):
    """``size`` (an integer or a tuple of integers >= 0) as a shape tuple."""
    sizes = (size,) if np.ndim(size) == 0 else tuple(size)
    for k in sizes:
        if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ArgumentError("coulomb_joint.rvs", "size", size,
                                "an integer >= 0 or a tuple of them")
    return tuple(int(k) for k in sizes)


def _masked2(fn, xn, xt):
    """``fn(xn, xt)``; masked where ``xn`` or ``xt`` is masked (those entries as ``nan``)."""
    if not (isinstance(xn, np.ma.MaskedArray) or isinstance(xt, np.ma.MaskedArray)):
        return fn(xn, xt)
    mask = np.ma.getmaskarray(xn) | np.ma.getmaskarray(xt)
    vals = fn(np.ma.filled(np.ma.asarray(xn, dtype=float), np.nan),
              np.ma.filled(np.ma.asarray(xt, dtype=float), np.nan))
    return np.ma.masked_array(vals, mask=np.broadcast_to(mask, np.shape(vals)))


class coulomb_joint_gen:
    r"""The Coulomb-masked joint family: ``coulomb_joint(ln, lnn, lt, ltt, lc, slope)``.

    Calling it returns a frozen :class:`CoulombJoint`. Family-level methods:
    :meth:`logZ` (vectorized over parameter sets), :meth:`loglike_suffstats` (for MCMC),
    :meth:`from_moments` (exact multipliers) and :meth:`paper_lc` (Eqs. 32 and 33).
    """

    param_names = PARAM_NAMES

    def __call__(self, ln, lnn, lt, ltt, lc, slope, *, rtol=1e-12, order=None):
        return CoulombJoint(ln, lnn, lt, ltt, lc, slope, rtol=rtol, order=order)

    def logZ(self, ln, lnn, lt, ltt, lc, slope, *, rtol=1e-12, order=None):
        """``log Z_2`` for broadcast parameter arrays; ``nan`` where not normalizable.

        One vectorized fixed-rule pass over all rows (``order``: as for
        :class:`CoulombJoint`), the adaptive integrator for rows whose check fails."""
        cols = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                     (ln, lnn, lt, ltt, lc, slope)))
        shape = cols[0].shape
        rtol = check_tolerance(rtol, "coulomb_joint.logZ")
        out = log_z_rows_checked(np.column_stack([v.ravel() for v in cols]), rtol,
                                 check_order(order, "coulomb_joint.logZ")).reshape(shape)
        return out[()] if out.ndim == 0 else out

    def loglike_suffstats(self, params, stats, *, rtol=1e-10, order=None):
        r"""Log-likelihood ``-n log Z - lambda . S`` from sufficient statistics.

        Parameters
        ----------
        params : array_like, shape (..., 6)
            ``(ln, lnn, lt, ltt, lc, slope)`` rows (e.g. emcee walkers).
        stats : dict or array_like
            ``{"n": count, "sums": (sum xn, sum xn^2, sum xt, sum xt^2, sum xn xt)}`` or an
            array ``(n, *sums)``.

        Returns ``-inf`` where the parameters are not normalizable (a log-prior boundary).
        """
        if isinstance(stats, dict):
            n, sums = float(stats["n"]), np.asarray(stats["sums"], dtype=float)
        else:
            st = np.asarray(stats, dtype=float)
            n, sums = float(st[0]), st[1:6]
        P = np.asarray(params, dtype=float)
        lz = self.logZ(*np.moveaxis(P, -1, 0), rtol=rtol, order=order)
        ll = -n * lz - P[..., :5] @ sums
        return np.where(np.isnan(ll), -np.inf, ll)

    def from_moments(self, xn2, xt2, xnxt, slope, *, xn=1.0, xt=1.0, rtol=1e-12, order=None):
        """The joint with the given moments, solving all five multipliers exactly.

        With mean-normalized forces ``<xn> = <xt> = 1`` (the defaults). Raises
        :class:`~maxforce.errors.NoMaxentSolution` when the moments are not attainable.
        ``order`` (angular nodes, as for :class:`CoulombJoint`) is used by the solver too:
        the multipliers are exact for that rule.
        """
        rtol = check_tolerance(rtol, "coulomb_joint.from_moments")
        nodes = check_order(order, "coulomb_joint.from_moments")
        m = np.array([xn, xn2, xt, xt2, xnxt], dtype=float)
        slope = float(slope)
        check_attainable(m, slope)
        lam, _ = solve_multipliers(m, slope, rtol=min(rtol, 1e-12), nodes=nodes)
        return CoulombJoint(*lam, slope, rtol=rtol, order=order)

    @staticmethod
    def paper_lc(xn2, xt2, xnxt, *, form="solved"):
        r"""The paper's second-order approximation of ``lc`` (Eqs. 32 and 33).

        Eq. 32, ``C = (1 - lc A)/(1 - lc + lc^2 A/2)`` with ``A = <xn^2><xt^2>``,
        ``C = <xn xt>``, is the quadratic ``(CA/2) lc^2 + (A - C) lc + (C - 1) = 0``, whose root
        that vanishes at ``C = 1`` is

        ``lc = (1/A - 1/C) + sqrt(1/C^2 + 1/A^2 - 2/A)``     (``form="solved"``).

        The paper prints ``sqrt(1/C^2 - 1/A^2)`` under the root (``form="printed"``), which
        is not a root of Eq. 32 and does not vanish at ``C = 1``. ``nan`` where the
        root is imaginary. Both ignore the wedge and keep the uncorrelated marginal
        multipliers; compare with :meth:`from_moments` (docs/joint.md).
        """
        A = np.asarray(xn2, dtype=float) * np.asarray(xt2, dtype=float)
        C = np.asarray(xnxt, dtype=float)
        if form == "solved":
            disc = 1.0 / C**2 + 1.0 / A**2 - 2.0 / A
        elif form == "printed":
            disc = 1.0 / C**2 - 1.0 / A**2
        else:
            raise ArgumentError("coulomb_joint.paper_lc", "form", form, "'solved' or 'printed'")
        with np.errstate(invalid="ignore"):
            out = (1.0 / A - 1.0 / C) + np.sqrt(disc)
        return out[()] if np.ndim(out) == 0 else out


coulomb_joint = coulomb_joint_gen()
