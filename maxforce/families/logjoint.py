r"""The ``<log xn>`` extension of the Coulomb-masked joint: one more maximum-entropy constraint.

The paper's joint (Eq. 28) is the maximum-entropy law on the wedge ``0 <= xt <= s xn`` under
the five constraints ``<xn>, <xn^2>, <xt>, <xt^2>, <xn xt>``; every member's normal marginal
vanishes linearly at ``xn = 0``. Adding the constraint ``<log xn>`` gives the prefactor
``xn^(-kappa)``:

.. math::

    p(x_n, x_t) = x_n^{-\kappa} e^{-\lambda_n x_n - \lambda_{nn} x_n^2 - \lambda_t x_t
        - \lambda_{tt} x_t^2 - \lambda_c x_n x_t} / Z_\kappa(\tau),
    \qquad 0 \le x_t \le s x_n,\ x_n \ge \tau,

normalizable for ``kappa < 2`` (in ``xt = u xn`` the radial weight is ``xn^(1-kappa)``);
``kappa = 0`` is Eq. 28, ``kappa = 1`` keeps the normal marginal finite at 0. ``tau >= 0`` is a
detection threshold on ``xn`` (the density renormalized on ``xn >= tau``; it cuts every ray
``xt = u xn`` at the same radius). ``Z`` and the moments are ray integrals of fractional
radial integrals (:mod:`maxforce._fracradial`).

Paper: V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, *Force
Distributions in Frictional Granular Media* (the source text carries no arXiv id).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import numpy as np
from scipy import stats
from scipy.special import logsumexp

from .._edgeband import EDGE_TOL, band_window
from .._fracradial import log_frac_radial, log_wedge, ray_coefficients
from .._jointdomain import PARAM_NAMES, normalizable_margin
from .._multipliers import Multipliers
from .. import _checks
from ..errors import ArgumentError, ConvergenceError, FitError, NotNormalizable
from . import base as _fam
from .base import Nesting, register
from .joint import JointFamily, repairs_note

__all__ = ["LogJoint", "log_joint", "LogJointFamily", "LogJointGap", "normalizable_margin",
           "KAPPA_ADVICE"]

#: What to do when a posterior piles against the face ``kappa -> 2``.
KAPPA_ADVICE = ("the normal marginal diverges as fast as normalizability allows: look for a "
                "pile of tiny normal forces (noise, rattlers, a missing detection threshold: "
                "pass threshold=)")


class LogJoint:
    r"""The ``<log xn>`` extension of the joint, frozen (the module's density).

    Parameters
    ----------
    kappa : float
        The exponent of ``xn^(-kappa)``, ``kappa < 2``.
    ln, lnn, lt, ltt, lc, slope : float
        The joint's multipliers and wedge slope (Eq. 28).
    tau : float
        Detection threshold on ``xn`` (default 0: none).

    ``rvs`` draws ``u = xt/xn`` by inverse transform (a tabulated CDF refined by Newton steps
    on the exact density) and ``xn`` given ``u`` by exact rejection; ``coulomb_gap()`` is the
    law of ``Y = xt - slope xn`` (:class:`LogJointGap`).
    """

    def __init__(self, kappa, ln, lnn, lt, ltt, lc, slope, *, tau=0.0, rtol=1e-11):
        # every argument checked before any quadrature (kappa = -inf reached scipy's
        # integrators and came back as "memory allocation failed")
        kappa = _checks.check_real(kappa, "log_joint", "kappa", lo_open=True, hi_open=True)
        vals = dict(ln=ln, lnn=lnn, lt=lt, ltt=ltt, lc=lc, slope=slope)
        for k, v in vals.items():
            vals[k] = _checks.check_real(v, "log_joint", k, lo_open=True, hi_open=True)
        ln, lnn, lt, ltt, lc, slope = vals.values()
        if not slope > 0:
            raise ArgumentError("log_joint", "slope", slope,
                                "a finite real number > 0 (the wedge 0 <= xt <= slope xn)")
        tau = _checks.check_real(tau, "log_joint", "tau", lo_open=True, hi_open=True)
        rtol = _checks.check_tolerance(rtol, "log_joint", "rtol", lo=1e-15)
        if not kappa < 2:
            raise FitError(f"log-joint: kappa must be < 2 (xn^-kappa is not integrable at 0 "
                           f"otherwise); got {kappa!r}", reason="bad_kappa", kappa=kappa)
        if not (math.isfinite(tau) and tau >= 0):
            raise FitError(f"log-joint: the threshold tau must be finite and >= 0; got {tau!r}",
                           reason="bad_threshold", threshold=tau)
        self.kappa = float(kappa)
        self._lam = np.array([ln, lnn, lt, ltt, lc], dtype=float)
        self.slope = float(slope)
        self.tau = float(tau)
        self.rtol = rtol
        self.logZ = log_wedge(self._lam, self.slope, 1.0 - self.kappa, 0, rtol, self.tau)
        if not math.isfinite(self.logZ):
            raise NotNormalizable(f"log-joint: ({kappa}, {ln}, {lnn}, {lt}, {ltt}, {lc}) with "
                                  f"slope {slope} is not normalizable on the wedge")

    @property
    def multipliers(self):
        """``kappa, ln, lnn, lt, ltt, lc``: the multipliers of the six constraints
        (``<log xn>`` first, then the joint's, as :attr:`CoulombJoint.multipliers
        <maxforce.joint.CoulombJoint.multipliers>`), a read-only mapping name -> value."""
        return Multipliers(("kappa",) + PARAM_NAMES[:5], (self.kappa, *self._lam),
                           who="LogJoint.multipliers")

    @property
    def lam(self):
        """Deprecated: ``ln, lnn, lt, ltt, lc`` as an array; use :attr:`multipliers` (one
        word for the multipliers' values; ``lam`` goes in the next release)."""
        warnings.warn("LogJoint.lam is deprecated and goes in the next release: use "
                      "LogJoint.multipliers (a name -> value mapping; kappa first), e.g. "
                      "[d.multipliers[k] for k in ('ln', 'lnn', 'lt', 'ltt', 'lc')]",
                      DeprecationWarning, stacklevel=2)
        return self._lam.copy()

    def logpdf(self, xn, xt):
        xn = np.asarray(xn, dtype=float)
        xt = np.asarray(xt, dtype=float)
        ln, lnn, lt, ltt, lc = self._lam
        with np.errstate(divide="ignore", invalid="ignore"):
            v = (-self.kappa * np.log(xn) - ln * xn - lnn * xn * xn - lt * xt - ltt * xt * xt
                 - lc * xn * xt - self.logZ)
        return np.where((xn > 0) & (xn >= self.tau) & (xt >= 0) & (xt <= self.slope * xn), v,
                        -np.inf)

    def _log_ray(self, nu, u):
        """``log I_nu(A(u), B(u); tau)`` on rays ``u``."""
        return log_frac_radial(nu, *ray_coefficients(self._lam, u), self.tau)

    @functools.cached_property
    def u_table(self):
        """The tabulated CDF of ``u = xt/xn`` (:func:`_u_table`)."""
        return _u_table(self)

    def rvs(self, size=1, random_state=None):
        """Draws ``(size, 2)`` of ``(xn, xt)``: ``u = xt/xn`` by inverse transform of its
        density ``I_{1-kappa}(A(u), B(u); tau) / Z``, then ``xn`` given ``u`` by exact
        rejection (:func:`_draw_radial`) from ``xn^(1-kappa) exp(-A xn - B xn^2)`` on
        ``xn >= tau``; ``xt = u xn``."""
        size = _checks.check_positive_int(size, "log_joint.rvs", "size", lo=0)
        rng = _checks.check_random_state(random_state, "log_joint.rvs")
        u = _draw_u(self, size, rng)
        xn = _draw_radial(1.0 - self.kappa, *ray_coefficients(self._lam, u), rng, self.tau)
        return np.column_stack([xn, u * xn])

    def coulomb_gap(self):
        """:class:`LogJointGap`: the law of ``y = xt - slope xn`` (Eq. 34 for this family)."""
        return LogJointGap(self)

    def moment(self, i, j):
        """``<xn^i xt^j>`` (``i + j - kappa > -2``)."""
        return math.exp(log_wedge(self._lam, self.slope, 1.0 - self.kappa + i + j, j, self.rtol,
                                  self.tau) - self.logZ)

    def mean_log_xn(self, h=1e-3):
        """``<log xn>``, the constraint that defines the family: ``d log Z / d nu`` at
        ``nu = 1 - kappa`` (``Z(nu) = int xn^(nu - 1) ...`` over the wedge), by the
        Richardson-extrapolated central difference of steps ``h`` and ``2 h`` (error
        ``O(h^4)`` plus the ray integrals' ``rtol / h``)."""
        nu = 1.0 - self.kappa

        def d(step):
            lo = log_wedge(self._lam, self.slope, nu - step, 0, self.rtol, self.tau)
            hi = log_wedge(self._lam, self.slope, nu + step, 0, self.rtol, self.tau)
            return (hi - lo) / (2.0 * step)
        return (4.0 * d(h) - d(2.0 * h)) / 3.0

    def moments(self):
        """``{"xn", "xt", "xn2", "xt2", "xnxt", "logxn"}``: the six constraints of the family."""
        return {"xn": self.moment(1, 0), "xt": self.moment(0, 1), "xn2": self.moment(2, 0),
                "xt2": self.moment(0, 2), "xnxt": self.moment(1, 1),
                "logxn": self.mean_log_xn()}


def log_joint(kappa, ln, lnn, lt, ltt, lc, slope, *, tau=0.0, rtol=1e-11):
    """The frozen :class:`LogJoint` (scipy-style constructor)."""
    return LogJoint(kappa, ln, lnn, lt, ltt, lc, slope, tau=tau, rtol=rtol)


@register("joint-log", aliases=("joint_log",))
class LogJointFamily(JointFamily):
    """The ``<log xn>`` extension as a family: parameters ``kappa`` and the joint's
    ``ln_s, lnn_s, lt_s, ltt_s, lc_s`` (units as :class:`~maxforce.families.JointFamily`).
    Sufficient statistics: the joint's five means and ``<log(Fn/unit_n)>``; the likelihood is
    O(1) in the data. ``kappa = 0`` is the paper's joint (:data:`maxforce.comparison.NESTED`).
    A ``threshold`` renormalizes the density on ``Fn >= threshold`` (as the joint's).
    ``tol``: score edge contacts by their band, as
    :class:`~maxforce.families.banded.BandedJointFamily` (``None``: not)."""

    name = "joint-log"
    param_names = ("kappa",) + JointFamily.param_names
    bounds = ((-math.inf, 2.0),) + ((-math.inf, math.inf),) * 5
    #: the faces :meth:`faces` reports
    face_names = ("kappa -> 2", "normalizability")
    face_advice = {"kappa -> 2": KAPPA_ADVICE, **JointFamily.face_advice}
    description = "the joint with the <log xn> constraint: xn^-kappa in front"
    contains = {"joint": Nesting(1, "regular", "kappa = 0")}
    sbc_prior = None

    @property
    def base_measure(self):
        return "wedge" if self.edge_tol is None else "wedge+edge"

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip"):
        super().__init__(mu, on_violation=on_violation)
        self.edge_tol = tol

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        xn = win.x[:, 0] / win.unit[0]
        win.cache["logxn"] = np.log(xn)
        win.cache["mean_logxn"] = float(np.mean(win.cache["logxn"]))
        band_window(win, self.edge_tol)
        return win

    def in_domain(self, theta):
        theta = np.asarray(theta, dtype=float)
        return np.all(np.isfinite(theta), axis=-1) & (theta[..., 0] < 2.0)

    def _logz(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        rows = theta.reshape(-1, 6)
        s, tau = win.cache["slope"], win.threshold / win.unit[0]
        out = np.array([log_wedge(r[1:], s, 1.0 - r[0], tau=tau)
                        if r[0] < 2 and np.all(np.isfinite(r)) else math.nan for r in rows])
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

    def faces(self, theta, win):
        """Dimensionless distances of rows ``theta`` to the faces of the domain (0 on the
        face): ``2 - kappa`` and :func:`normalizable_margin` of the multipliers."""
        theta = np.asarray(theta, dtype=float)
        return {"kappa -> 2": 2.0 - theta[..., 0],
                "normalizability": normalizable_margin(theta[..., 1:], win.cache["slope"])}

    def dist(self, theta, win):
        th = np.asarray(theta, dtype=float)
        return LogJoint(*(float(v) for v in th), win.cache["slope"],
                        tau=win.threshold / win.unit[0])

    def rvs(self, theta, size, rng, win):
        x = self.dist(theta, win).rvs(size, random_state=rng)
        un, ut = win.unit
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        """Maximum likelihood (the generic :meth:`Family.fit`) started at the paper's joint
        fit (``kappa = 0``) and at ``kappa = +-0.5`` from it."""
        win = data if isinstance(data, _fam.Window) else self.window(data, threshold, upper,
                                                                     unit)
        f = _fam.Family.fit(self, win)
        rep = dict(win.cache["repairs"])
        return dataclasses.replace(f, repairs=rep, message=f.message + repairs_note(rep))

    def _starts(self, win):
        J = JointFamily(win.cache["mu"], on_violation="clip")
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
        p = JointFamily.default_prior(self, win)      # (its names are this family's)
        p["kappa"] = stats.truncnorm(-np.inf, 2.0, loc=0.0, scale=1.0)
        return p


# --------------------------------------------------------------------------- draws, P(Y)
def _u_table(d, panels=128, nodes=8):
    """The ray variable ``u = xt/xn`` of a :class:`LogJoint`: its cumulative distribution on
    a table (Gauss-Legendre panels, cumulative in log space), for inverse-transform draws."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(0.0, d.slope, panels + 1)
    h = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    u = (mid[:, None] + h[:, None] * x[None, :])
    lp = logsumexp(d._log_ray(1.0 - d.kappa, u) + np.log(w)[None, :], axis=1) + np.log(h)
    cum = np.concatenate([[0.0], np.cumsum(np.exp(lp - lp.max()))])
    return edges, cum / cum[-1]


def _u_pdf(d, u):
    return np.exp(d._log_ray(1.0 - d.kappa, u) - d.logZ)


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
        G = cum[k] + a * (_u_pdf(d, pts) @ w)
        g = _u_pdf(d, u)
        u = np.clip(u - (G - q) / np.where(g > 0, g, 1.0), lo, hi)
    return u


def _draw_radial(nu, A, B, rng, tau=0.0):
    """``x`` from ``x^nu exp(-A x - B x^2)`` on ``x >= tau`` (arrays ``A, B``, ``B > 0`` or
    ``A > 0``): exact rejection from the gamma law of shape ``nu + 1`` and the (untruncated)
    target's mean, draws below ``tau`` rejected too; the bound of the ratio is exact
    (``exp((r - A)^2 / (4 B))`` where ``r > A``)."""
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
        ok = (np.log(rng.uniform(size=todo.size)) < la) & (x >= tau)
        out[todo[ok]] = x[ok]
        todo = todo[~ok]
    raise ConvergenceError("log-joint rvs: the rejection sampler left "  # pragma: no cover
                           f"{todo.size} draws after 10000 rounds (a threshold far in the "
                           "tail?)", what="log-joint rvs", iterations=10_000,
                           remaining=int(todo.size))


class LogJointGap(stats.rv_continuous):
    """The Coulomb gap ``y = xt - slope xn <= 0`` of a :class:`LogJoint`:
    ``p_Y(y) = int_{max(tau, -y/s)}^inf p(xn, s xn + y) dxn`` (adaptive quadrature per point,
    in ``log xn``); ``p_Y(0) = I_{-kappa}(A_e, B_e; tau) / Z`` along the edge
    (``A_e, B_e`` the ray coefficients at ``u = s``), finite for ``kappa < 1`` or ``tau > 0``."""

    def __init__(self, d):
        super().__init__(a=-np.inf, b=0.0, name="log_joint_gap")
        self._d = d

    def _pdf1(self, y):
        from scipy import integrate
        d = self._d
        s = d.slope
        if y >= 0:
            return self.pdf_at_zero()
        lo = max(-y / s, d.tau)
        # in v = log xn: the power law xn^-kappa near the lower end is smooth there
        f = lambda v: math.exp(float(d.logpdf(math.exp(v), s * math.exp(v) + y)) + v)  # noqa: E731
        top = math.log(lo + 80.0)
        pts = [v for v in (math.log(lo + 0.1), math.log(lo + 1.0)) if v < top]
        val, _ = integrate.quad(f, math.log(lo), top, epsabs=0.0, epsrel=1e-12, limit=400,
                                points=pts)
        return val

    def _pdf(self, y):
        return np.vectorize(self._pdf1, otypes=[float])(y)

    def _munp(self, n):
        """Raw moments 1 and 2 from the joint's: ``<Y> = <xt> - s <xn>``, ``<Y^2> = <xt^2>
        - 2 s <xn xt> + s^2 <xn^2>`` (exact; higher ones by scipy's quadrature)."""
        d = self._d
        if n == 0:
            return 1.0
        if n in (1, 2):
            m, s = d.moments(), d.slope
            return (m["xt"] - s * m["xn"] if n == 1
                    else m["xt2"] - 2.0 * s * m["xnxt"] + s * s * m["xn2"])
        return super()._munp(n)

    def _stats(self):
        m1, m2 = self._munp(1), self._munp(2)
        return m1, m2 - m1 * m1, None, None

    def pdf_at_zero(self):
        """``p_Y(0)``: ``inf`` for ``kappa >= 1`` without a threshold."""
        from scipy import integrate
        d = self._d
        A, B = ray_coefficients(d._lam, d.slope)
        if d.tau == 0:
            if d.kappa >= 1:
                return math.inf
            return math.exp(float(log_frac_radial(-d.kappa, A, B)) - d.logZ)
        if d.kappa < 1:
            return math.exp(float(log_frac_radial(-d.kappa, A, B, d.tau)) - d.logZ)
        f = lambda v: math.exp(-d.kappa * v - A * math.exp(v) - B * math.exp(2 * v) + v  # noqa: E731
                               - d.logZ)
        lo = math.log(d.tau)
        return integrate.quad(f, lo, math.log(d.tau + 80.0), epsabs=0.0, epsrel=1e-12,
                              limit=400)[0]
