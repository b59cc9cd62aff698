r"""The Coulomb-masked joint (the paper's Eq. P2,a) of ``(fn, ft)`` as a family.

Parameters ``ln_s, lnn_s, lt_s, ltt_s, lc_s``: the multipliers of ``(Fn/unit_n, Ft/unit_t)``
on the wedge. The distribution is :func:`maxforce.coulomb_joint` (:mod:`maxforce.joint` and
its ``_*`` kernels), the sufficient statistics :class:`~maxforce.jointfit.JointStats` and
the fit :func:`~maxforce.fit_joint` (:mod:`maxforce.jointfit`): this module imports them.
Declared here: a density on the wedge (``base_measure``), its one face (normalizability:
exponential along a ray of the wedge) with its advice, and the calibration study's prior.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats

from .._jointdomain import normalizable_margin
from ..contacts import COULOMB_FIT_TOL, Contacts
from ..errors import ArgumentError, FitError
from ..joint import coulomb_joint
# the module, not its names: maxforce.jointfit imports families.base, so that whichever of
# the two is imported first (``import maxforce`` is lazy) the other finds it
from .. import jointfit as _jointfit
from .._checks import check_choice, check_real, check_unit
# the rows' checks and the Coulomb rule of every joint window, fit_joint's too (a leaf)
from .._jointrows import check_pairs, coulomb_repairs, wedge_rows

from .base import Family, Window, check_count, check_limits, joint_normalized, register

__all__ = ["JointFamily", "NORMALIZABILITY_ADVICE", "coulomb_repairs", "repairs_note"]

def JointStats(**kw):  # noqa: N802  (the names of maxforce.jointfit, looked up at call)
    return _jointfit.JointStats(**kw)


def fit_joint(*args, **kw):
    return _jointfit.fit_joint(*args, **kw)


def joint_loglike(*args, **kw):
    return _jointfit.joint_loglike(*args, **kw)


#: What to do when a posterior piles against the normalizability face.
NORMALIZABILITY_ADVICE = (
    "the density is exponential (not Gaussian) along some direction of the wedge: the "
    "quadratic constraints are not identified there; report the MLE on the face "
    "(fit_joint(boundary=...)) rather than the posterior's interior mean")


# --------------------------------------------------------------------------- violations
def repairs_note(repairs):
    """The words a fit's message adds for its Coulomb repairs (empty when there were none)."""
    if not repairs or not (repairs.get("clipped") or repairs.get("dropped")):
        return ""
    parts = []
    if repairs.get("clipped"):
        parts.append(f"{repairs['clipped']} contact(s) beyond the Coulomb limit put on the edge")
    if repairs.get("dropped"):
        parts.append(f"{repairs['dropped']} contact(s) beyond the Coulomb limit left out")
    return "; " + ", ".join(parts) + " (repairs)"


# --------------------------------------------------------------------------- family
@register("joint")
class JointFamily(Family):
    """The Coulomb-masked joint (Eq. P2,a) of ``(fn, ft)`` with friction ``mu``.

    Parameters ``ln_s, lnn_s, lt_s, ltt_s, lc_s``: the multipliers of
    ``(Fn/unit_n, Ft/unit_t)`` on the wedge ``Ft <= mu Fn`` (slope ``mu unit_n/unit_t``);
    reported as on :class:`~maxforce.JointFit` (normalized by the model's mean forces):
    ``ln, lnn, lt, ltt, lc, slope, mean_fn, mean_ft``. The likelihood is
    :func:`~maxforce.joint_loglike` (one compiled quadrature per row, O(1) in the data).
    ``mu=None`` takes ``mu`` from the ``Contacts``. Contacts beyond the Coulomb limit by
    more than ``tol`` (relative) are an error unless ``on_violation="clip"``.
    """

    name = "joint"
    param_names = ("ln_s", "lnn_s", "lt_s", "ltt_s", "lc_s")
    bounds = ((-math.inf, math.inf),) * 5
    description = "the Coulomb-masked joint of (fn, ft) on the wedge (Eq. P2,a)"
    base_measure = "wedge"
    face_names = ("normalizability",)
    face_advice = {"normalizability": NORMALIZABILITY_ADVICE}
    sbc_prior = {"ln_s": stats.norm(0.8, 0.2), "lnn_s": stats.norm(0.6, 0.15),
                 "lt_s": stats.norm(0.5, 0.2), "ltt_s": stats.norm(0.4, 0.15),
                 "lc_s": stats.norm(0.3, 0.15)}

    def __init__(self, mu=None, *, on_violation="raise", tol=COULOMB_FIT_TOL):
        who = type(self).__name__
        if mu is not None:
            mu = check_real(mu, who, "mu", lo=0.0, lo_open=True, hi=math.inf, hi_open=True)
        self.mu = mu
        self.on_violation = check_choice(on_violation, who, "on_violation", ("raise", "clip", "drop"))
        self.tol = check_real(tol, who, "tol", lo=0.0, hi=1.0, hi_open=True)

    @property
    def reported_names(self):
        return ("ln", "lnn", "lt", "ltt", "lc", "slope", "mean_fn", "mean_ft")

    def _pairs(self, data):
        """``(fn, ft, mu, n_masked)``: rows with a masked entry are left out and counted."""
        mu = self.mu
        n_masked = 0
        if isinstance(data, Contacts):
            data = [data]
        if isinstance(data, (list, tuple)) and data and isinstance(data[0], Contacts):
            mus = {c.mu for c in data}
            if mu is None:
                if len(mus) != 1 or None in mus:
                    raise FitError("joint: the Contacts do not carry one friction coefficient "
                                   f"(mu = {sorted(map(str, mus))}); pass "
                                   "JointFamily(mu=...)", reason="mu")
                mu = mus.pop()
            fn = np.concatenate([c.fn for c in data])
            ft = np.concatenate([c.ft for c in data])
        else:
            mask = None
            if np.ma.isMaskedArray(data):
                mask = np.ma.getmaskarray(data)
                data = np.ma.getdata(data)
            raw = np.asarray(data)
            if raw.dtype.kind not in "iuf":
                raise ArgumentError("joint", "data", f"<array of dtype {raw.dtype}>",
                                    "an (n, 2) array of real (fn, ft) or Contacts")
            arr = raw.astype(float)
            if mask is not None and arr.ndim == 2 and mask.shape == arr.shape:
                n_masked = int(mask.any(axis=1).sum())   # rows with a masked entry: left out
                arr = arr[~mask.any(axis=1)]
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise FitError(f"joint: data must be Contacts or an (n, 2) array of (fn, ft); "
                               f"got shape {arr.shape}", reason="shape")
            fn, ft = arr[:, 0], arr[:, 1]
        if mu is None:
            raise FitError("joint: raw (fn, ft) arrays need JointFamily(mu=...)", reason="mu")
        return fn, ft, float(mu), n_masked

    def window(self, data, threshold=None, upper=None, unit=None):
        if upper is not None:
            raise FitError("joint: an upper window limit is not supported (threshold only)",
                           reason="bad_upper", upper=upper)
        fn, ft, mu, n_masked = self._pairs(data)
        n0 = fn.size + n_masked
        check_limits(threshold, None, self.name)
        if not (math.isfinite(mu) and mu > 0):
            raise FitError(f"{self.name}: mu must be finite and > 0; got {mu!r}", reason="mu", mu=mu)
        check_pairs(fn, ft, self.name)
        if threshold is not None:
            keep = fn >= threshold
            fn, ft = fn[keep], ft[keep]
        check_count(fn.shape[0], threshold, math.inf, self.name, 3)
        fn, ft, repairs = wedge_rows(fn, ft, mu, self.tol, self.on_violation, self.name,
                                     minimum=3)
        un, ut = check_unit(unit, self.name, (float(fn.mean()), float(ft.mean())))
        x = np.column_stack([fn, ft])
        win = Window(x=x, threshold=0.0 if threshold is None else float(threshold),
                     upper=math.inf, unit=(un, ut), n_excluded=int(n0 - fn.size))
        win.cache["repairs"] = repairs
        xn, xt = fn / un, ft / ut
        T = np.column_stack([xn, xn * xn, xt, xt * xt, xn * xt])
        s = mu * un / ut
        tau = win.threshold / un
        win.cache.update(mu=mu, T=T, slope=s, stats=JointStats(
            n=fn.size, means=tuple(T.mean(axis=0)), unit_n=un, unit_t=ut, slope=s, tau=tau),
            unit_stats=JointStats(n=1, means=(0.0,) * 5, unit_n=1.0, unit_t=1.0, slope=s,
                                  tau=tau))
        return win

    def in_domain(self, theta):
        # the normalizable domain is not a box: the likelihood says (-inf outside)
        return np.all(np.isfinite(np.asarray(theta, dtype=float)), axis=-1)

    def admissible(self, theta, win):
        return bool(np.isfinite(self.loglike(np.asarray(theta, dtype=float)[None], win)[0]))

    def faces(self, theta, win):
        """The distance to the normalizability face (:func:`~maxforce.families.logjoint.normalizable_margin`)."""
        return {"normalizability": normalizable_margin(theta, win.cache["slope"])}

    def template_window(self, threshold=None, unit=1.0):
        """A window of 100 synthetic contacts (the slope, the units and the threshold are
        what draws from the model need)."""
        rng = np.random.default_rng(0)
        fn = rng.exponential(1.0, 100) + 0.1
        ft = rng.uniform(0, 1, 100) * self.mu * fn
        return self.window(np.column_stack([fn, ft]), threshold, None, unit)

    def loglike(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        return np.asarray(joint_loglike(theta, win.cache["stats"]))

    def pointwise(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        mlogz = np.asarray(joint_loglike(theta, win.cache["unit_stats"]))
        un, ut = win.unit
        return -(theta @ win.cache["T"].T) + mlogz[..., None] - math.log(un * ut)

    def reported(self, theta, win):
        theta = np.asarray(theta, dtype=float)
        rows = theta.reshape(-1, 5)
        s = win.cache["slope"]
        out = np.empty((rows.shape[0], 8))
        un, ut = win.unit
        for i, lam in enumerate(rows):
            m = coulomb_joint(*lam, s).moments()
            norm, slope = joint_normalized(lam, s, m["xn"], m["xt"])
            out[i] = [*norm, slope, un * m["xn"], ut * m["xt"]]
        out = out.reshape(theta.shape[:-1] + (8,))
        return {k: out[..., i] for i, k in enumerate(self.reported_names)}

    def dist(self, theta, win):
        r = self.reported(np.asarray(theta, dtype=float), win)
        return coulomb_joint(*(float(r[k]) for k in self.reported_names[:6]))

    def rvs(self, theta, size, rng, win):
        d = coulomb_joint(*np.asarray(theta, dtype=float), win.cache["slope"])
        un, ut = win.unit
        tau = win.threshold / un
        out, need = [], size
        while need > 0:
            x = d.rvs(need + 16 if tau == 0 else 2 * need + 64, random_state=rng)
            x = x[x[:, 0] >= tau][:need]
            out.append(x)
            need -= x.shape[0]
        x = np.concatenate(out)
        return np.column_stack([x[:, 0] * un, x[:, 1] * ut])

    def fit(self, data, threshold=None, upper=None, *, unit=None, boundary="allow"):
        """:func:`~maxforce.fit_joint` (moment matching; boundary maxima flagged). The
        contacts beyond the Coulomb limit are handled by the family's ``on_violation`` and
        counted in the result's ``repairs`` (:func:`coulomb_repairs`, the rule of every joint
        family)."""
        check_choice(boundary, self.name, "boundary", ("warn", "allow", "raise"))
        if not isinstance(data, Window):
            check_limits(threshold, None if upper is None else math.inf, self.name)
        if not isinstance(data, Window) and (unit is not None or upper is not None):
            data = self.window(data, threshold, upper, unit)     # the unit checked, not used
        if isinstance(data, Window):
            fn, ft = data.x.T
            f = fit_joint(fn, ft, data.cache["mu"], threshold=data.threshold or None,
                          boundary=boundary, on_violation="clip")
            rep = dict(data.cache["repairs"])
            return dataclasses.replace(f, n_excluded=data.n_excluded, repairs=rep,
                                       message=f.message + repairs_note(rep))
        fn, ft, mu, n_masked = self._pairs(data)
        f = fit_joint(fn, ft, mu, threshold=threshold, boundary=boundary,
                      on_violation=self.on_violation, tol=self.tol)
        return dataclasses.replace(f, n_excluded=f.n_excluded + n_masked,
                                   message=f.message + repairs_note(f.repairs))

    def theta_of(self, fit, win):
        lam = np.asarray(fit.natural, dtype=float)
        rn = win.unit[0] / fit.stats.unit_n
        rt = win.unit[1] / fit.stats.unit_t
        return lam * np.array([rn, rn * rn, rt, rt * rt, rn * rt])

    def _starts(self, win):
        return [np.array([0.5, 0.5, 0.5, 0.5, 0.0])]

    def default_prior(self, win):
        """``Normal(0, 10)`` on each multiplier of the sample-mean-normalized forces,
        truncated to the normalizable domain (the likelihood is ``-inf`` outside, so the
        truncation is part of the prior): the paper's multipliers are O(1); 10 is flat there."""
        return {k: stats.norm(0.0, 10.0) for k in self.param_names}
