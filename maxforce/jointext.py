r"""The edge-atom extension of the Coulomb-masked joint: contacts *on* the Coulomb limit.

In sliding-capable packings a finite fraction of contacts sits exactly at ``Ft = mu Fn``
(22-31% in LIGGGHTS runs at mu = 0.1, 27-29% in the shared 2D DEM snapshots). A smooth
density on the wedge ``0 <= xt <= s xn`` gives that line zero mass, so the paper's Eq. 28
cannot carry them: every fit lands on the domain's boundary. Maximum entropy with one more
constraint — the fraction of contacts at the limit — on the base measure "wedge area plus
length along its edge" gives the mixture

.. math::

    p(x_n, x_t) = (1 - w)\, p_2(x_n, x_t) + w\, q(x_n)\, \delta(x_t - s x_n),
    \qquad q(x_n) = e^{-a x_n - b x_n^2} / Z_1(a, b),

``p_2`` the paper's Eq. 28 (:func:`maxforce.coulomb_joint`) and ``q`` the 1-D maxent law of
the normal force along the edge (Eqs. 21-22 of the maxent marginal: with its own ``<xn>``,
``<xn^2>`` along the edge it has its own multipliers ``a, b``). The edge fraction ``w`` is a
parameter. The density is with respect to that mixed base measure; the Coulomb gap
``Y = xt - s xn`` has an atom ``w`` at 0 on top of ``(1 - w)`` times Eq. 34.

The likelihood factorizes: ``n_e log w + n_i log(1 - w)`` + the joint's on the interior
contacts + the 1-D law's on the edge contacts' ``fn``, so the MLE is ``w = n_e / n`` with the
two existing fits (:func:`maxforce.fit_joint`, :func:`maxforce.fit_marginal`), each O(1) in
the data after one pass (their sufficient statistics). Edge contacts are those with
``Ft >= mu Fn (1 - tol)``, ``tol`` stated (:data:`EDGE_TOL`).

Comparing with the paper's family needs one base measure for both: :class:`BandedJointFamily`
scores an edge contact by the paper's density's probability of the band it was classified in,
``p_2(fn, mu fn) * tol * mu fn`` (the band ``[mu fn (1 - tol), mu fn]`` of ``ft``), so both
families give, for every contact, a probability density of the same observation. The
mixture's interior density is not renormalized off that band (its mass is ``O(tol)``).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, *Force
Distributions in Frictional Granular Media* (the source text carries no arXiv id).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from . import families as _fam
from .errors import ConvergenceError, FitError

__all__ = ["EDGE_TOL", "edge_contacts", "edge_mixture", "EdgeMixture", "EdgeGap",
           "EdgeMixtureFamily", "BandedJointFamily", "EdgeMixtureFit"]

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


# --------------------------------------------------------------------------- distribution
class EdgeGap:
    """The Coulomb gap ``y = xt - slope xn`` of the edge mixture: an atom ``w`` at ``y = 0``
    and ``(1 - w)`` times the paper's continuous law (Eq. 34) on ``y < 0``.

    ``pdf``/``logpdf`` are the continuous part's density (with weight ``1 - w``); ``cdf``
    includes the atom (``cdf(0) = 1``, ``cdf(0-) = 1 - w``)."""

    def __init__(self, w, continuous):
        self.atom = float(w)
        self.continuous = continuous

    def pdf(self, y):
        y = np.asarray(y, dtype=float)
        return (1.0 - self.atom) * np.where(y < 0, self.continuous.pdf(np.minimum(y, 0)), 0.0)

    def logpdf(self, y):
        with np.errstate(divide="ignore"):
            return np.log(self.pdf(y))

    def cdf(self, y):
        y = np.asarray(y, dtype=float)
        c = (1.0 - self.atom) * self.continuous.cdf(np.minimum(y, 0.0))
        return np.where(y >= 0, 1.0, c)

    def mean(self):
        return (1.0 - self.atom) * float(self.continuous.mean())

    def moment(self, k):
        return (1.0 - self.atom) * float(self.continuous.moment(k)) + (self.atom if k == 0
                                                                        else 0.0)

    def rvs(self, size, random_state=None):
        rng = np.random.default_rng(random_state)
        edge = rng.uniform(size=size) < self.atom
        out = np.zeros(size)
        m = int((~edge).sum())
        if m:
            out[~edge] = self.continuous.rvs(m, random_state=rng)
        return out


class EdgeMixture:
    """The frozen edge-atom mixture in the joint's units ``(xn, xt)`` (slope ``s``).

    Parameters
    ----------
    w : float
        Fraction of contacts on the edge, ``0 <= w <= 1``.
    ln, lnn, lt, ltt, lc, slope : float
        The interior density, :func:`maxforce.coulomb_joint` (Eq. 28).
    a, b : float
        The edge law ``exp(-a xn - b xn^2)`` (the maxent marginal's natural parameters,
        :data:`maxforce.maxent_marginal` at ``scale = 1``).
    """

    def __init__(self, w, ln, lnn, lt, ltt, lc, slope, a, b, *, rtol=1e-12):
        from .joint import coulomb_joint
        from .marginal import maxent_marginal
        if not 0 <= w <= 1:
            raise FitError(f"edge_mixture: the edge fraction w must be in [0, 1]; got {w!r}",
                           reason="bad_fraction", w=w)
        self.w = float(w)
        self.slope = float(slope)
        self.joint = coulomb_joint(ln, lnn, lt, ltt, lc, slope, rtol=rtol)
        self.edge = maxent_marginal(a, b)
        self.a, self.b = float(a), float(b)

    @property
    def params(self):
        return (self.w, *self.joint.params[:5], self.slope, self.a, self.b)

    def logpdf(self, xn, xt, *, tol=EDGE_TOL):
        """Log density on the mixed base measure: ``log((1 - w) p_2)`` inside the wedge,
        ``log(w q(xn))`` for points on the edge (within ``tol``), ``-inf`` outside."""
        xn = np.asarray(xn, dtype=float)
        xt = np.asarray(xt, dtype=float)
        on = edge_contacts(xn, xt, self.slope, tol) & (xt <= self.slope * xn * (1 + tol))
        with np.errstate(divide="ignore"):
            lw, l1w = math.log(self.w) if self.w > 0 else -math.inf, math.log1p(-self.w) \
                if self.w < 1 else -math.inf
            inner = l1w + self.joint.logpdf(xn, np.minimum(xt, self.slope * xn))
            edge = lw + self.edge.logpdf(xn)
        return np.where(on, edge, inner)

    def moments(self):
        """Raw moments ``{"xn", "xt", "xn2", "xt2", "xnxt"}``: ``(1 - w)`` the joint's plus
        ``w`` the edge law's (``xt = s xn`` there)."""
        m = self.joint.moments()
        e1, e2 = float(self.edge.moment(1)), float(self.edge.moment(2))
        s, w = self.slope, self.w
        edge = {"xn": e1, "xt": s * e1, "xn2": e2, "xt2": s * s * e2, "xnxt": s * e2}
        return {k: (1 - w) * m[k] + w * edge[k] for k in edge}

    def coulomb_gap(self):
        """:class:`EdgeGap`: the atom ``w`` at 0 and ``(1 - w)`` times Eq. 34."""
        return EdgeGap(self.w, self.joint.coulomb_gap())

    def rvs(self, size=1, random_state=None):
        """Exact draws ``(size, 2)``: a binomial split, the joint's exact sampler inside and
        the 1-D law's along the edge (``xt = slope xn`` exactly)."""
        rng = np.random.default_rng(random_state)
        size = int(size)
        ne = int(rng.binomial(size, self.w))
        out = np.empty((size, 2))
        if size - ne:
            out[: size - ne] = self.joint.rvs(size - ne, random_state=rng)
        if ne:
            xe = np.asarray(self.edge.rvs(ne, random_state=rng), dtype=float)
            out[size - ne:, 0] = xe
            out[size - ne:, 1] = self.slope * xe
        return out[rng.permutation(size)]


def edge_mixture(w, ln, lnn, lt, ltt, lc, slope, a, b, *, rtol=1e-12):
    """The frozen :class:`EdgeMixture` (scipy-style constructor)."""
    return EdgeMixture(w, ln, lnn, lt, ltt, lc, slope, a, b, rtol=rtol)


# --------------------------------------------------------------------------- families
@dataclass(frozen=True)
class EdgeMixtureFit:
    """The MLE of the edge mixture: ``w = n_e/n`` and the two component fits.

    ``theta`` in :class:`EdgeMixtureFamily`'s ``param_names``; ``w_stderr`` the binomial
    standard error; ``joint`` and ``edge`` the component fits (``edge`` None without edge
    contacts)."""

    theta: np.ndarray
    loglike: float
    aic: float
    bic: float
    n: int
    n_edge: int
    w: float
    w_stderr: float
    joint: object
    edge: object
    converged: bool
    dist: object


class _Banded:
    """Shared window logic: the full window of the joint family plus the edge mask."""

    def _edge_window(self, win, tol):
        fn, ft = win.x.T
        mu = win.cache["mu"]
        on = edge_contacts(fn, ft, mu, tol)
        win.cache["edge"] = on
        win.cache["tol"] = tol
        return on


class BandedJointFamily(_Banded, _fam.JointFamily):
    """The paper's joint (Eq. 28) scored on the edge mixture's base measure.

    Identical to :class:`~maxforce.families.JointFamily` (same fit, same posterior) except
    that an edge contact (``ft >= mu fn (1 - tol)``) is scored by the probability density of
    ``fn`` times the probability of its ``ft`` band: ``log p_2(fn, mu fn) + log(tol mu fn)``
    (the band's width), so that its likelihood is comparable with the mixture's."""

    name = "joint"

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip"):
        super().__init__(mu, on_violation=on_violation)
        self.edge_tol = float(tol)

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        on = self._edge_window(win, self.edge_tol)
        fn = win.x[:, 0]
        band = np.where(on, np.log(self.edge_tol * win.cache["mu"] * fn), 0.0)
        win.cache["band"] = band
        win.cache["band_sum"] = float(band.sum())
        return win

    def loglike(self, theta, win):
        return super().loglike(theta, win) + win.cache["band_sum"]

    def pointwise(self, theta, win):
        return super().pointwise(theta, win) + win.cache["band"]


class EdgeMixtureFamily(_Banded, _fam.Family):
    """The edge-atom mixture as a family (fits, :mod:`maxforce.bayes`, :func:`maxforce.compare`).

    Parameters ``w`` (edge fraction), ``ln_s, lnn_s, lt_s, ltt_s, lc_s`` (the interior joint
    in the window's units ``Fn/unit_n, Ft/unit_t``, as :class:`~maxforce.families.JointFamily`)
    and ``ea_s, eb_s`` (the edge law ``exp(-ea_s Fn/unit_n - eb_s (Fn/unit_n)^2)``). The
    likelihood is O(1) in the data (both components' sufficient statistics).
    ``interior="joint-log"``: the combination, the ``<log xn>`` extension
    (:class:`LogJointFamily`, one more parameter ``kappa`` after ``w``) inside, named
    ``"joint-log-edge"``.
    """

    which = "fn"

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip", interior="joint"):
        self.mu = mu
        self.edge_tol = float(tol)
        self.on_violation = on_violation
        self._joint = _fam.JointFamily(mu, on_violation=on_violation)
        if interior not in ("joint", "joint-log"):
            raise FitError(f"joint-edge: interior must be 'joint' or 'joint-log'; got "
                           f"{interior!r}", reason="bad_interior", interior=interior)
        self.interior = interior
        ip = _fam.JointFamily.param_names if interior == "joint" else LogJointFamily.param_names
        self.name = "joint-edge" if interior == "joint" else "joint-log-edge"
        self.param_names = ("w",) + ip + ("ea_s", "eb_s")
        self.bounds = (((0.0, 1.0),) + ((-math.inf, 2.0),) * (interior != "joint")
                       + ((-math.inf, math.inf),) * 6 + ((0.0, math.inf),))
        self._ki = len(ip)

    def window(self, data, threshold=None, upper=None, unit=None):
        win = self._joint.window(data, threshold, upper, unit)
        on = self._edge_window(win, self.edge_tol)
        mu = win.cache["mu"]
        ne = int(on.sum())
        if ne < 3 or win.n - ne < 10:
            raise FitError(f"joint-edge: {ne} of {win.n} contacts on the Coulomb edge (tol "
                           f"{self.edge_tol:g}); the mixture needs at least 3 on it and 10 "
                           "inside (with none on it, it is the paper's joint at w = 0)",
                           reason="too_few_edge", n_edge=ne, n=win.n)
        J = (_fam.JointFamily(mu, on_violation="clip") if self.interior == "joint"
             else LogJointFamily(mu, tol=None))
        wi = J.window(win.x[~on], threshold, None, unit=win.unit)
        from .compare import _MaxentClosed
        M = _MaxentClosed()
        we = M.window(win.x[on, 0], threshold, None, unit=win.unit[0])
        win.cache.update(J=J, M=M, wi=wi, we=we, n_edge=ne)
        return win

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        w = theta[..., 0]
        ok = np.all(np.isfinite(theta), axis=-1) & (w > 0) & (w < 1)
        if self.interior != "joint":
            ok &= theta[..., 1] < 2.0
        return ok & ((theta[..., -1] > 0) | ((theta[..., -1] == 0) & (theta[..., -2] > 0)))

    def _parts(self, theta):
        theta = np.asarray(theta, dtype=float)
        k = self._ki
        return theta[..., 0], theta[..., 1:1 + k], theta[..., 1 + k:3 + k]

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        safe = np.where(ok[..., None], theta, self._safe(win))
        w, lam, e = self._parts(safe)
        c = win.cache
        ne, ni = c["n_edge"], win.n - c["n_edge"]
        ll = (ne * np.log(w) + ni * np.log1p(-w) + c["J"].loglike(lam, c["wi"])
              + c["M"].loglike(e, c["we"]))
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def pointwise(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        safe = np.where(ok[..., None], theta, self._safe(win))
        w, lam, e = self._parts(safe)
        c = win.cache
        on = c["edge"]
        out = np.empty(theta.shape[:-1] + (win.n,))
        with np.errstate(all="ignore"):
            out[..., ~on] = np.log1p(-w)[..., None] + c["J"].pointwise(lam, c["wi"])
            out[..., on] = np.log(w)[..., None] + c["M"].pointwise(e, c["we"])
        return np.where(ok[..., None], out, -np.inf)

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """MLE: ``w = n_e/n``, :func:`~maxforce.fit_joint` on the interior contacts and
        :func:`~maxforce.fit_marginal` on the edge contacts' ``fn`` (the face ``b = 0``
        where their spread exceeds every interior member)."""
        win = data if isinstance(data, _fam.Window) else self.window(data, threshold, upper,
                                                                     unit)
        c = win.cache
        n, ne = win.n, c["n_edge"]
        w = ne / n
        fj = c["J"].fit(c["wi"])
        fe = c["M"].fit(c["we"])
        theta = np.concatenate([[w], c["J"].theta_of(fj, c["wi"]), c["M"].theta_of(fe, c["we"])])
        ll = float(self.loglike(theta, win))
        k = self.k
        return EdgeMixtureFit(theta=theta, loglike=ll, aic=2 * k - 2 * ll,
                              bic=k * math.log(n) - 2 * ll, n=n, n_edge=ne, w=w,
                              w_stderr=math.sqrt(w * (1 - w) / n), joint=fj, edge=fe,
                              converged=bool(getattr(fj, "converged", True)),
                              dist=self.dist(theta, win))

    def theta_of(self, fit, win):
        return np.asarray(fit.theta, dtype=float)

    def dist(self, theta, win):
        """The frozen :class:`EdgeMixture` in the window's units ``(Fn/unit_n, Ft/unit_t)``
        (``interior="joint"``; with the ``<log xn>`` interior: ``None``, not implemented)."""
        w, lam, e = self._parts(np.asarray(theta, dtype=float))
        if self.interior != "joint":
            return None
        return EdgeMixture(float(w), *(float(v) for v in lam), win.cache["slope"],
                           float(e[0]), float(e[1]))

    def rvs(self, theta, size, rng, win):
        x = self.dist(theta, win).rvs(size, random_state=rng)
        un, ut = win.unit
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    def _starts(self, win):
        return [np.r_[0.5, [0.0] * (self._ki - 5), 0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.5]]

    def _safe(self, win):
        return np.r_[0.5, [0.0] * (self._ki - 5), 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0]

    def default_prior(self, win):
        """``w ~ Uniform(0, 1)``; the interior multipliers as
        :meth:`~maxforce.families.JointFamily.default_prior` (``Normal(0, 10)``); the edge law
        as the maxent marginal's (``Normal(0, 5)``, ``HalfNormal(5)``)."""
        p = {"w": stats.uniform(0.0, 1.0)}
        p.update({k: stats.norm(0.0, 10.0) for k in _fam.JointFamily.param_names})
        if self.interior != "joint":
            p["kappa"] = stats.truncnorm(-np.inf, 2.0, loc=0.0, scale=1.0)
        p.update(ea_s=stats.norm(0.0, 5.0), eb_s=stats.halfnorm(scale=5.0))
        return p


# --------------------------------------------------------------------------- <log xn>
class LogJoint:
    r"""The ``<log xn>`` extension of the joint, frozen: one more maxent constraint, the mean
    of ``log xn``, gives the prefactor ``xn^(-kappa)``:

    .. math::

        p(x_n, x_t) = x_n^{-\kappa} e^{-\lambda_n x_n - \lambda_{nn} x_n^2 - \lambda_t x_t
            - \lambda_{tt} x_t^2 - \lambda_c x_n x_t} / Z_\kappa, \qquad 0 \le x_t \le s x_n,

    normalizable for ``kappa < 2`` (in ``xt = u xn`` the radial weight is ``xn^(1-kappa)``);
    ``kappa = 0`` is the paper's Eq. 28, ``kappa > 0`` lets the normal marginal stay finite
    (``kappa = 1``) or diverge integrably at ``xn = 0``. ``Z`` and the moments are ray
    integrals of fractional radial integrals (:mod:`maxforce._fracradial`).

    ``rvs`` draws ``u = xt/xn`` by inverse transform (a tabulated CDF refined by Newton steps
    on the exact density) and ``xn`` given ``u`` by exact rejection; ``coulomb_gap()`` is the
    law of ``Y`` (:class:`LogJointGap`).
    """

    def __init__(self, kappa, ln, lnn, lt, ltt, lc, slope, *, rtol=1e-11):
        from ._fracradial import log_wedge
        from .errors import NotNormalizable
        if not kappa < 2:
            raise FitError(f"log-joint: kappa must be < 2 (xn^-kappa is not integrable at 0 "
                           f"otherwise); got {kappa!r}", reason="bad_kappa", kappa=kappa)
        self.kappa = float(kappa)
        self.lam = np.array([ln, lnn, lt, ltt, lc], dtype=float)
        self.slope = float(slope)
        self.rtol = rtol
        self.logZ = log_wedge(self.lam, self.slope, 1.0 - self.kappa, 0, rtol)
        if not math.isfinite(self.logZ):
            raise NotNormalizable(f"log-joint: ({kappa}, {ln}, {lnn}, {lt}, {ltt}, {lc}) with "
                                  f"slope {slope} is not normalizable on the wedge")

    def logpdf(self, xn, xt):
        xn = np.asarray(xn, dtype=float)
        xt = np.asarray(xt, dtype=float)
        ln, lnn, lt, ltt, lc = self.lam
        with np.errstate(divide="ignore", invalid="ignore"):
            v = (-self.kappa * np.log(xn) - ln * xn - lnn * xn * xn - lt * xt - ltt * xt * xt
                 - lc * xn * xt - self.logZ)
        return np.where((xn > 0) & (xt >= 0) & (xt <= self.slope * xn), v, -np.inf)

    @functools.cached_property
    def u_table(self):
        """The tabulated CDF of ``u = xt/xn`` (:func:`_log_joint_u_table`)."""
        return _log_joint_u_table(self)

    def rvs(self, size=1, random_state=None):
        """Draws ``(size, 2)`` of ``(xn, xt)`` (:func:`_log_joint_rvs`)."""
        return _log_joint_rvs(self, size, random_state)

    def coulomb_gap(self):
        """:class:`LogJointGap`: the law of ``y = xt - slope xn`` (Eq. 34 for this family)."""
        return LogJointGap(self)

    def moment(self, i, j):
        """``<xn^i xt^j>`` (``i + j - kappa > -2``)."""
        from ._fracradial import log_wedge
        return math.exp(log_wedge(self.lam, self.slope, 1.0 - self.kappa + i + j, j, self.rtol)
                        - self.logZ)

    def moments(self):
        """``{"xn", "xt", "xn2", "xt2", "xnxt"}``."""
        return {"xn": self.moment(1, 0), "xt": self.moment(0, 1), "xn2": self.moment(2, 0),
                "xt2": self.moment(0, 2), "xnxt": self.moment(1, 1)}


def log_joint(kappa, ln, lnn, lt, ltt, lc, slope, *, rtol=1e-11):
    """The frozen :class:`LogJoint` (scipy-style constructor)."""
    return LogJoint(kappa, ln, lnn, lt, ltt, lc, slope, rtol=rtol)


class LogJointFamily(_fam.JointFamily):
    """The ``<log xn>`` extension as a family: parameters ``kappa`` and the joint's
    ``ln_s, lnn_s, lt_s, ltt_s, lc_s`` (units as :class:`~maxforce.families.JointFamily`).
    Sufficient statistics: the joint's five means and ``<log(Fn/unit_n)>``; the likelihood is
    O(1) in the data. ``kappa = 0`` is the paper's joint (:data:`maxforce.compare.NESTED`).
    ``tol``: score edge contacts by their band, as :class:`BandedJointFamily` (``None``: not)."""

    name = "joint-log"
    param_names = ("kappa",) + _fam.JointFamily.param_names
    bounds = ((-math.inf, 2.0),) + ((-math.inf, math.inf),) * 5

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip"):
        super().__init__(mu, on_violation=on_violation)
        self.edge_tol = tol

    def window(self, data, threshold=None, upper=None, unit=None):
        if threshold is not None:
            raise FitError("joint-log: a detection threshold is not supported yet",
                           reason="bad_threshold", threshold=threshold)
        win = super().window(data, None, upper, unit)
        xn = win.x[:, 0] / win.unit[0]
        win.cache["logxn"] = np.log(xn)
        win.cache["mean_logxn"] = float(np.mean(np.log(xn)))
        band = np.zeros(win.n)
        if self.edge_tol is not None:
            on = edge_contacts(win.x[:, 0], win.x[:, 1], win.cache["mu"], self.edge_tol)
            band = np.where(on, np.log(self.edge_tol * win.cache["mu"] * win.x[:, 0]), 0.0)
        win.cache["band"] = band
        win.cache["band_sum"] = float(band.sum())
        return win

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        return np.all(np.isfinite(theta), axis=-1) & (theta[..., 0] < 2.0)

    def _logz(self, theta, win):
        from ._fracradial import log_wedge
        theta = np.asarray(theta, dtype=float)
        rows = theta.reshape(-1, 6)
        s = win.cache["slope"]
        out = np.array([log_wedge(r[1:], s, 1.0 - r[0]) if r[0] < 2 and np.all(np.isfinite(r))
                        else math.nan for r in rows])
        return out.reshape(theta.shape[:-1])

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        st = win.cache["stats"]
        un, ut = win.unit
        lz = self._logz(theta, win)
        ll = (-win.n * (lz + theta[..., 1:] @ np.asarray(st.means)
                        + theta[..., 0] * win.cache["mean_logxn"])
              - win.n * (math.log(un) + math.log(ut)) + win.cache["band_sum"])
        return np.where(np.isnan(ll), -np.inf, ll)

    def pointwise(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        un, ut = win.unit
        lz = self._logz(theta, win)
        return (-(theta[..., 1:] @ win.cache["T"].T)
                - theta[..., 0, None] * win.cache["logxn"] - lz[..., None]
                - math.log(un * ut) + win.cache["band"])

    def reported(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        return {k: theta[..., i] for i, k in enumerate(self.param_names)}

    @property
    def reported_names(self):
        return self.param_names

    def dist(self, theta, win):
        th = np.asarray(theta, dtype=float)
        return LogJoint(*(float(v) for v in th), win.cache["slope"])

    def rvs(self, theta, size, rng, win):
        x = self.dist(theta, win).rvs(size, random_state=rng)
        un, ut = win.unit
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """Maximum likelihood (the generic :meth:`Family.fit`) started at the paper's joint
        fit (``kappa = 0``) and at ``kappa = +-0.5`` from it."""
        win = data if isinstance(data, _fam.Window) else self.window(data, threshold, upper,
                                                                     unit)
        return _fam.Family.fit(self, win)

    def _starts(self, win):
        J = _fam.JointFamily(win.cache["mu"], on_violation="clip")
        try:
            lam = J.theta_of(J.fit(win), win)
        except Exception:   # noqa: BLE001 - any failure of the start: use a generic one
            lam = np.array([0.5, 0.5, 0.5, 0.5, 0.0])
        return [np.r_[0.0, lam], np.r_[0.5, lam], np.r_[-0.5, lam]]

    def _safe(self, win):
        return np.array([0.0, 0.5, 0.5, 0.5, 0.5, 0.0])

    def theta_of(self, fit, win):
        return np.asarray(fit.theta, dtype=float)

    def default_prior(self, win):
        """``kappa ~ Normal(0, 1)`` truncated to ``kappa < 2`` (the normalizable range); the
        joint's multipliers as :meth:`~maxforce.families.JointFamily.default_prior`."""
        p = {"kappa": stats.truncnorm(-np.inf, 2.0, loc=0.0, scale=1.0)}
        p.update({k: stats.norm(0.0, 10.0) for k in _fam.JointFamily.param_names})
        return p


__all__ += ["LogJoint", "log_joint", "LogJointFamily"]


# --------------------------------------------------------------------------- <log xn>: draws, P(Y)
def _log_joint_u_table(d, panels=128, nodes=8):
    """The ray variable ``u = xt/xn`` of a :class:`LogJoint`: its cumulative distribution on
    a table (Gauss-Legendre panels, cumulative in log space), for inverse-transform draws."""
    from ._fracradial import log_frac_radial
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(0.0, d.slope, panels + 1)
    h = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    u = (mid[:, None] + h[:, None] * x[None, :])
    ln, lnn, lt, ltt, lc = d.lam
    lg = log_frac_radial(1.0 - d.kappa, ln + lt * u, lnn + lc * u + ltt * u * u)
    from scipy.special import logsumexp
    lp = logsumexp(lg + np.log(w)[None, :], axis=1) + np.log(h)
    cum = np.concatenate([[0.0], np.cumsum(np.exp(lp - lp.max()))])
    return edges, cum / cum[-1]


def _log_joint_u_pdf(d, u):
    from ._fracradial import log_frac_radial
    ln, lnn, lt, ltt, lc = d.lam
    return np.exp(log_frac_radial(1.0 - d.kappa, ln + lt * u, lnn + lc * u + ltt * u * u)
                  - d.logZ)


def _draw_u(d, n, rng):
    """``u`` by inverting the tabulated CDF, refined by Newton steps on the exact density
    (each panel's CDF from the table, the density from the kernel): error ~1e-12 in u."""
    edges, cum = d.u_table
    q = rng.uniform(size=n)
    k = np.clip(np.searchsorted(cum, q, side="right") - 1, 0, len(edges) - 2)
    lo, hi = edges[k], edges[k + 1]
    mass = cum[k + 1] - cum[k]
    # inside a panel: linear start, then Newton on G(u) = cum[k] + int_lo^u g (GL on [lo, u])
    u = lo + (q - cum[k]) / np.where(mass > 0, mass, 1.0) * (hi - lo)
    x, w = np.polynomial.legendre.leggauss(8)
    for _ in range(3):
        a = 0.5 * (u - lo)
        m = 0.5 * (u + lo)
        pts = m[:, None] + a[:, None] * x[None, :]
        G = cum[k] + a * (_log_joint_u_pdf(d, pts) @ w)
        g = _log_joint_u_pdf(d, u)
        u = np.clip(u - (G - q) / np.where(g > 0, g, 1.0), lo, hi)
    return u


def _draw_radial(nu, A, B, rng):
    """``x`` from ``x^nu exp(-A x - B x^2)`` on ``x > 0`` (arrays ``A, B``, ``B > 0`` or
    ``A > 0``): exact rejection from the gamma law of shape ``nu + 1`` and the target's mean;
    the bound of the ratio is exact (``exp((r - A)^2 / (4 B))`` where ``r > A``)."""
    from ._fracradial import log_frac_radial
    out = np.empty(A.shape)
    todo = np.arange(A.size)
    mean = np.exp(log_frac_radial(nu + 1.0, A, B) - log_frac_radial(nu, A, B))
    r = (nu + 1.0) / mean
    with np.errstate(divide="ignore", invalid="ignore"):
        logM = np.where(r > A, np.where(B > 0, (r - A) ** 2 / (4.0 * np.where(B > 0, B, 1.0)),
                                        0.0), 0.0)
    for _ in range(10_000):
        if todo.size == 0:
            return out
        x = rng.gamma(nu + 1.0, 1.0 / r[todo])
        la = (r[todo] - A[todo]) * x - B[todo] * x * x - logM[todo]
        ok = np.log(rng.uniform(size=todo.size)) < la
        out[todo[ok]] = x[ok]
        todo = todo[~ok]
    raise ConvergenceError("log-joint rvs: the rejection sampler left "  # pragma: no cover
                           f"{todo.size} draws after 10000 rounds", what="log-joint rvs",
                           iterations=10_000, remaining=int(todo.size))


def _log_joint_rvs(self, size=1, random_state=None):
    """Draws ``(size, 2)`` of ``(xn, xt)``: ``u = xt/xn`` by inverse transform of its
    density ``I_{1-kappa}(A(u), B(u)) / Z`` (tabulated CDF refined by Newton steps on the
    exact density), then ``xn`` given ``u`` by exact rejection (:func:`_draw_radial`) from the
    radial law ``xn^(1-kappa) exp(-A xn - B xn^2)``; ``xt = u xn``."""
    rng = np.random.default_rng(random_state)
    n = int(size)
    u = _draw_u(self, n, rng)
    ln, lnn, lt, ltt, lc = self.lam
    xn = _draw_radial(1.0 - self.kappa, ln + lt * u, lnn + lc * u + ltt * u * u, rng)
    return np.column_stack([xn, u * xn])


class LogJointGap(stats.rv_continuous):
    """The Coulomb gap ``y = xt - slope xn <= 0`` of a :class:`LogJoint`:
    ``p_Y(y) = int_{max(0, -y/s)}^inf p(xn, s xn + y) dxn`` (adaptive quadrature per point);
    ``p_Y(0) = I_{-kappa}(A_e, B_e) / Z`` along the edge (``A_e = ln + lt s``,
    ``B_e = lnn + lc s + ltt s^2``), finite only for ``kappa < 1``."""

    def __init__(self, d):
        super().__init__(a=-np.inf, b=0.0, name="log_joint_gap")
        self._d = d

    def _pdf1(self, y):
        from scipy import integrate
        d = self._d
        s = d.slope
        if y >= 0:
            return self.pdf_at_zero()
        lo = -y / s
        # in v = log xn: the power law xn^-kappa near the lower end is smooth there
        f = lambda v: math.exp(float(d.logpdf(math.exp(v), s * math.exp(v) + y)) + v)  # noqa: E731
        top = math.log(lo + 80.0)
        pts = [v for v in (math.log(lo + 0.1), math.log(lo + 1.0)) if v < top]
        val, _ = integrate.quad(f, math.log(lo), top, epsabs=0.0, epsrel=1e-12, limit=400,
                                points=pts)
        return val

    def _pdf(self, y):
        return np.vectorize(self._pdf1, otypes=[float])(y)

    def pdf_at_zero(self):
        """``p_Y(0)``: ``inf`` for ``kappa >= 1``."""
        from ._fracradial import log_frac_radial
        d = self._d
        if d.kappa >= 1:
            return math.inf
        ln, lnn, lt, ltt, lc = d.lam
        s = d.slope
        return math.exp(float(log_frac_radial(-d.kappa, ln + lt * s, lnn + lc * s + ltt * s * s))
                        - d.logZ)


__all__ += ["LogJointGap"]
