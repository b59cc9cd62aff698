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

``p_2`` the paper's Eq. 28 (:func:`maxforce.coulomb_joint`), or in the combination its
``<log xn>`` extension (:class:`maxforce.families.logjoint.LogJoint`, ``xn^(-kappa)`` in front), and ``q`` the 1-D maxent law of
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

With a detection threshold ``tau`` on ``xn`` both parts are renormalized on ``xn >= tau``
(the interior by :mod:`maxforce._fracradial`'s truncated ray integrals, the edge law as the
maxent marginal of ``xn - tau``). The ``<log xn>`` extension itself lives in
:mod:`maxforce.families.logjoint`; the paper's joint on this base measure in
:mod:`maxforce.families.banded`. Declared here: the base measure (``"wedge+edge"``, with an
atom on the edge), the faces with their advice, and that the edge mixture with the paper's
interior is the combination's at ``kappa = 0`` (:data:`~maxforce.families.NESTED`).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, *Force
Distributions in Frictional Granular Media* (the source text carries no arXiv id).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .._edgeband import EDGE_TOL, band_window, edge_contacts
from .._jointdomain import normalizable_margin
from ..errors import FitError
from ..joint import coulomb_joint
from ..marginal import maxent_marginal
from . import base as _fam
from .base import FitResult, Nesting, information_criteria, register
from .joint import JointFamily, repairs_note
from .logjoint import KAPPA_ADVICE, LogJoint, LogJointFamily
from .maxent import MaxentClosed, MaxentFamily

__all__ = ["EDGE_TOL", "edge_contacts", "edge_mixture", "EdgeMixture", "EdgeGap",
           "EdgeMixtureFamily", "EdgeMixtureFit"]

#: What to do when a posterior piles against each face of the edge mixture's own.
EDGE_ADVICE = {
    "w -> 0": "the data carry (almost) no contact on the Coulomb edge: the edge atom is not "
              "identified; compare the interior family alone ('joint-banded' or 'joint-log')",
    "w -> 1": "(almost) every contact is on the Coulomb edge: the interior density is not "
              "identified; check the edge tolerance (tol=) against the data's printed digits",
    "edge law b -> 0": "the normal forces on the edge are exponential (spread wider than any "
                       "Gaussian-tailed member): the maxent law's face b = 0",
}


# --------------------------------------------------------------------------- distribution
class EdgeGap:
    """The Coulomb gap ``y = xt - slope xn`` of the edge mixture: an atom ``w`` at ``y = 0``
    and ``(1 - w)`` times the interior's continuous law on ``y < 0`` (Eq. 34 for the paper's
    joint, :class:`~maxforce.families.logjoint.LogJointGap` for the combination).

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
    kappa : float
        The combination: the interior is the ``<log xn>`` extension
        (:class:`~maxforce.families.logjoint.LogJoint`, ``xn^(-kappa)`` in front; 0: the paper's).
    tau : float
        Detection threshold on ``xn``: both parts renormalized on ``xn >= tau``.
    """

    def __init__(self, w, ln, lnn, lt, ltt, lc, slope, a, b, *, kappa=0.0, tau=0.0, rtol=1e-12):
        if not 0 <= w <= 1:
            raise FitError(f"edge_mixture: the edge fraction w must be in [0, 1]; got {w!r}",
                           reason="bad_fraction", w=w)
        self.w = float(w)
        self.slope = float(slope)
        self.kappa, self.tau = float(kappa), float(tau)
        if kappa == 0 and tau == 0:
            self.joint = coulomb_joint(ln, lnn, lt, ltt, lc, slope, rtol=rtol)
        else:
            self.joint = LogJoint(kappa, ln, lnn, lt, ltt, lc, slope, tau=tau,
                                  rtol=max(rtol, 1e-11))
        # above tau the law of xn - tau is maxent(a + 2 b tau, b)
        self.edge = maxent_marginal(a + 2.0 * b * tau, b, loc=tau)
        self.a, self.b = float(a), float(b)

    @property
    def params(self):
        m = self.joint.multipliers
        lam = tuple(m[k] for k in ("ln", "lnn", "lt", "ltt", "lc"))
        return (self.w, *lam, self.slope, self.a, self.b)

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

    def moment(self, i, j):
        """``<xn^i xt^j>``: ``(1 - w)`` the interior's plus ``w`` the edge law's
        ``s^j <xn^(i + j)>`` (``xt = s xn`` there)."""
        e = float(self.edge.moment(int(i) + int(j))) * self.slope ** int(j)
        return (1 - self.w) * self.joint.moment(i, j) + self.w * e

    def moments(self):
        """Raw moments ``{"xn", "xt", "xn2", "xt2", "xnxt"}``: ``(1 - w)`` the interior's
        plus ``w`` the edge law's (``xt = s xn`` there); the constraints that define the
        mixture besides: ``"w"`` (the mass on the edge), ``"edge_xn"``, ``"edge_xn2"`` (the
        edge law's moments) and, with the ``<log xn>`` interior, ``"logxn"``."""
        m = self.joint.moments()
        e1, e2 = float(self.edge.moment(1)), float(self.edge.moment(2))
        s, w = self.slope, self.w
        edge = {"xn": e1, "xt": s * e1, "xn2": e2, "xt2": s * s * e2, "xnxt": s * e2}
        out = {k: (1 - w) * m[k] + w * edge[k] for k in edge}
        out.update(w=w, edge_xn=e1, edge_xn2=e2)
        if "logxn" in m:
            e_log = float(self.edge.expect(np.log, epsrel=1e-12))
            out["logxn"] = (1 - w) * m["logxn"] + w * e_log
        return out

    def coulomb_gap(self):
        """:class:`EdgeGap`: the atom ``w`` at 0 and ``(1 - w)`` times the interior's gap law."""
        return EdgeGap(self.w, self.joint.coulomb_gap())

    def rvs(self, size=1, random_state=None):
        """Exact draws ``(size, 2)``: a binomial split, the interior's exact sampler inside and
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


def edge_mixture(w, ln, lnn, lt, ltt, lc, slope, a, b, *, kappa=0.0, tau=0.0, rtol=1e-12):
    """The frozen :class:`EdgeMixture` (scipy-style constructor; ``kappa``: the combination)."""
    return EdgeMixture(w, ln, lnn, lt, ltt, lc, slope, a, b, kappa=kappa, tau=tau, rtol=rtol)


# --------------------------------------------------------------------------- families
@dataclass(frozen=True)
class EdgeMixtureFit(FitResult):
    """The MLE of the edge mixture: ``w = n_e/n`` and the two component fits (a
    :class:`~maxforce.families.FitResult`).

    ``theta`` in :class:`EdgeMixtureFamily`'s ``param_names`` (``names``); ``w_stderr`` the
    binomial standard error (the one entry of ``cov``/``stderr`` that is not ``nan``: the
    components' errors are on their fits); ``joint`` and ``edge`` the component fits
    (``edge`` None without edge contacts); ``repairs`` the contacts beyond the Coulomb limit
    put on the edge (``"clipped"``: they are among the ``n_edge``) or left out
    (``"dropped"``), counted as by every joint family
    (:func:`~maxforce.families.joint.coulomb_repairs`)."""

    theta: np.ndarray = None
    names: tuple = ()
    n_edge: int = 0
    w: float = math.nan
    w_stderr: float = math.nan
    joint: object = None
    edge: object = None
    repairs: dict | None = None

    @property
    def values(self):
        return tuple(float(v) for v in self.theta)


@register("joint-log-edge", aliases=("joint_log_edge",), interior="joint-log")
@register("joint-edge", aliases=("joint_edge",))
class EdgeMixtureFamily(_fam.Family):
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
    base_measure = "wedge+edge"
    edge_atom = True

    @property
    def description(self):
        inner = "the joint" if self.interior == "joint" else "the <log xn> joint"
        return f"{inner} inside the wedge, an atom of mass w on its Coulomb edge"
    face_advice = {**EDGE_ADVICE, "kappa -> 2": KAPPA_ADVICE, **JointFamily.face_advice}

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip", interior="joint"):
        self.mu = mu
        self.edge_tol = float(tol)
        self.on_violation = on_violation
        self._joint = JointFamily(mu, on_violation=on_violation)
        if interior not in ("joint", "joint-log"):
            raise FitError(f"joint-edge: interior must be 'joint' or 'joint-log'; got "
                           f"{interior!r}", reason="bad_interior", interior=interior)
        self.interior = interior
        ip = JointFamily.param_names if interior == "joint" else LogJointFamily.param_names
        self.name = "joint-edge" if interior == "joint" else "joint-log-edge"
        self.param_names = ("w",) + ip + ("ea_s", "eb_s")
        self.bounds = (((0.0, 1.0),) + ((-math.inf, 2.0),) * (interior != "joint")
                       + ((-math.inf, math.inf),) * 6 + ((0.0, math.inf),))
        self._ki = len(ip)
        # the edge mixture with the paper's interior is the combination's at kappa = 0
        self.contains = ({"joint-edge": Nesting(1, "regular", "kappa = 0")}
                         if interior == "joint-log" else {})

    def window(self, data, threshold=None, upper=None, unit=None):
        win = self._joint.window(data, threshold, upper, unit)
        on = band_window(win, self.edge_tol)
        mu = win.cache["mu"]
        ne = int(on.sum())
        if ne < 3 or win.n - ne < 10:
            raise FitError(f"joint-edge: {ne} of {win.n} contacts on the Coulomb edge (tol "
                           f"{self.edge_tol:g}); the mixture needs at least 3 on it and 10 "
                           "inside (with none on it, it is the paper's joint at w = 0)",
                           reason="too_few_edge", n_edge=ne, n=win.n)
        J = (JointFamily(mu, on_violation="clip") if self.interior == "joint"
             else LogJointFamily(mu, tol=None))
        wi = J.window(win.x[~on], threshold, None, unit=win.unit)
        M = MaxentClosed()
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

    def _safe_parts(self, theta, win):
        """``(theta, in-domain mask, w, lam, e)``: rows outside the domain replaced by a safe point."""
        theta = np.asarray(theta, dtype=float)
        ok = self.in_domain(theta)
        return (theta, ok) + self._parts(np.where(ok[..., None], theta, self._safe(win)))

    def loglike(self, theta, win):
        theta, ok, w, lam, e = self._safe_parts(theta, win)
        c = win.cache
        ne, ni = c["n_edge"], win.n - c["n_edge"]
        ll = (ne * np.log(w) + ni * np.log1p(-w) + c["J"].loglike(lam, c["wi"])
              + c["M"].loglike(e, c["we"]))
        return np.where(ok & ~np.isnan(ll), ll, -np.inf)

    def pointwise(self, theta, win):
        theta, ok, w, lam, e = self._safe_parts(theta, win)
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
        se = math.sqrt(w * (1 - w) / n)
        cov = np.full((k, k), np.nan)
        cov[0, 0] = se * se
        return EdgeMixtureFit(dist=self.dist(theta, win), cov=cov,
                              stderr=np.r_[se, np.full(k - 1, np.nan)], loglike=ll,
                              **information_criteria(ll, k, n), n=n,
                              n_excluded=win.n_excluded, threshold=win.threshold or None,
                              converged=bool(getattr(fj, "converged", True)),
                              message=f"w = n_edge/n = {ne}/{n}; the interior and the edge law "
                                      "fitted apart (their errors on .joint and .edge)"
                                      + repairs_note(c["repairs"]),
                              stats=win, theta=theta, names=self.param_names, n_edge=ne, w=w,
                              w_stderr=se, joint=fj, edge=fe, repairs=dict(c["repairs"]))

    def theta_of(self, fit, win):
        return np.asarray(fit.theta, dtype=float)

    def dist(self, theta, win):
        """The frozen :class:`EdgeMixture` in the window's units ``(Fn/unit_n, Ft/unit_t)``
        (with the ``<log xn>`` interior: the combination, ``kappa`` from ``theta``), truncated
        at the window's threshold."""
        w, lam, e = self._parts(np.asarray(theta, dtype=float))
        kappa, lam = (0.0, lam) if self.interior == "joint" else (float(lam[0]), lam[1:])
        return EdgeMixture(float(w), *(float(v) for v in lam), win.cache["slope"],
                           float(e[0]), float(e[1]), kappa=kappa,
                           tau=win.threshold / win.unit[0])

    def rvs(self, theta, size, rng, win):
        x = self.dist(theta, win).rvs(size, random_state=rng)
        un, ut = win.unit
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    @property
    def face_names(self):
        return (("w -> 0", "w -> 1") + ("kappa -> 2",) * (self.interior != "joint")
                + ("normalizability", "edge law b -> 0"))

    def faces(self, theta, win):
        """Dimensionless distances of rows ``theta`` to the faces of the domain (0 on the
        face): ``w`` and ``1 - w``; ``2 - kappa`` (the combination); the interior's
        :func:`~maxforce.families.logjoint.normalizable_margin`; the edge law's ``b / (b + a^2)`` (0:
        its exponential face ``b = 0``)."""
        theta = np.asarray(theta, dtype=float)
        w, lam, e = self._parts(theta)
        out = {"w -> 0": w, "w -> 1": 1.0 - w}
        if self.interior != "joint":
            out["kappa -> 2"] = 2.0 - lam[..., 0]
            lam = lam[..., 1:]
        out["normalizability"] = normalizable_margin(lam, win.cache["slope"])
        a, b = e[..., 0], e[..., 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            out["edge law b -> 0"] = np.where(b > 0, b / (b + a * a), 0.0)
        return out

    def _starts(self, win):
        return [np.r_[0.5, [0.0] * (self._ki - 5), 0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.5]]

    def _safe(self, win):
        return np.r_[0.5, [0.0] * (self._ki - 5), 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0]

    def default_prior(self, win):
        """``w ~ Uniform(0, 1)``; the interior as its family's
        (:meth:`~maxforce.families.JointFamily.default_prior`,
        :meth:`~maxforce.families.logjoint.LogJointFamily.default_prior`); the edge law as the maxent
        marginal's (:meth:`~maxforce.families.MaxentFamily.default_prior`, ``la_s, lb_s`` as
        ``ea_s, eb_s``)."""
        inner = (self._joint if self.interior == "joint"
                 else LogJointFamily(self.mu)).default_prior(win)
        edge = MaxentFamily().default_prior(win)
        return {"w": stats.uniform(0.0, 1.0), **inner, "ea_s": edge["la_s"],
                "eb_s": edge["lb_s"]}
