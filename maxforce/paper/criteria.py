r"""The statistics behind the verdicts' fixed criteria (:mod:`maxforce.paper.registry`), each
a function of forces or of a table's numbers, and each with a null it can be wrong against.

* :func:`wedge_excess` — ``<xn xt> - <xn^2>``: the correlation of ``xn`` and ``xt`` beyond
  what the Coulomb wedge alone gives. If ``Ft = mu Fn U`` with ``U`` independent of ``Fn``
  (any law on ``[0, 1]``, e.g. uniform), ``<Fn Ft> = mu <U> <Fn^2>`` and
  ``<Ft> = mu <U> <Fn>``, so ``<xn xt> = <Fn Ft>/(<Fn><Ft>) = <Fn^2>/<Fn>^2 = 1 + CV_n^2``:
  ``<xn xt> != 1`` says nothing by itself; the excess over ``1 + CV_n^2`` is the claim.
* :func:`lc_lr_test` — the likelihood-ratio test of ``lc = 0`` in the joint (Eq. P2,a),
  calibrated by a parametric bootstrap from the ``lc = 0`` maximum-likelihood member, so it
  holds its size where Wilks' chi-square does not: when either maximum lies on the domain's
  boundary (the face ``B(u) = 0``, where the simulated packings' fits sit).
  :func:`restricted_joint_fit` is the ``lc = 0`` maximum. :func:`lc_lr_test_log` is the
  same test in the ``<log xn>`` extension (:mod:`maxforce.logjoint`).
* :func:`equivalence` — a two one-sided tests (TOST) statement: an estimate within a
  margin of a value, outside it, or undecided.
* :func:`weighted_trend` — a weighted least-squares slope with its error (Birge-inflated).
* :func:`origin_density_free` — a model-free estimate of ``p2(0, 0)``: contacts in the
  wedge's corner triangle ``xn < h``, extrapolated in ``h`` to 0 (Richardson).
* :func:`monte_carlo_p` — ``(1 + #{T* >= T}) / (B + 1)``: the Monte Carlo p-value (exact size for a fully specified null).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from .._checks import check_forces
from .._plain import plain
from ..errors import FitError, MaxforceError
from ..joint import coulomb_joint
from ..jointfit import JointStats, fit_joint, fit_joint_moments, joint_loglike

__all__ = [
    "wedge_excess",
    "restricted_joint_fit",
    "LRTest",
    "lc_lr_test",
    "lc_lr_test_log",
    "monte_carlo_p",
    "equivalence",
    "Trend",
    "weighted_trend",
    "origin_density_free",
]

_Z95 = float(special.ndtri(0.975))
_Z90 = float(special.ndtri(0.95))


# --------------------------------------------------------------------------- <xn xt> vs the wedge
def wedge_excess(fn, ft) -> tuple[float, float]:
    """``<xn xt> - <xn^2>`` (``xn = Fn/<Fn>``, ``xt = Ft/<Ft>``) and its delta-method s.e.

    Zero in expectation when ``Ft/Fn`` is independent of ``Fn`` (the wedge alone: module
    docstring); the influence function of ``<ab>/(<a><b>)`` minus that of ``<a^2>/<a>^2``.
    """
    a = np.asarray(fn, float).ravel()
    b = np.asarray(ft, float).ravel()
    if a.size < 3 or a.shape != b.shape:
        raise FitError(f"wedge_excess: need >= 3 (fn, ft) pairs of one length; got {a.size}, {b.size}",
                       reason="too_few", n=int(a.size))
    check_forces(a, "wedge_excess: fn")
    check_forces(b, "wedge_excess: ft")
    ma, mb = a.mean(), b.mean()
    if not (ma > 0 and mb > 0):
        raise FitError(f"wedge_excess: the mean normal and tangential forces must be > 0 (got "
                       f"<fn> = {ma:g}, <ft> = {mb:g}): xn = fn/<fn> and xt = ft/<ft> are "
                       "undefined", reason="zero_mean", mean_fn=float(ma), mean_ft=float(mb))
    r1 = float(np.mean(a * b) / (ma * mb))
    r2 = float(np.mean(a * a) / ma**2)
    infl = (a * b / (ma * mb) - r1 * a / ma - r1 * b / mb) - (a * a / ma**2 - 2 * r2 * a / ma)
    return r1 - r2, float(infl.std(ddof=1) / math.sqrt(a.size))


# --------------------------------------------------------------------------- lc = 0 in the joint
def _check_stats(stats: JointStats):
    if stats.tau > 0:
        raise FitError("restricted_joint_fit: a threshold (tau > 0) is not supported; the paper's "
                       "groups have none", reason="bad_threshold", tau=stats.tau)


def restricted_joint_fit(stats: JointStats, start=None) -> tuple[np.ndarray, float]:
    """The maximum likelihood of the joint with ``lc = 0``, from sufficient statistics.

    ``stats`` as :class:`~maxforce.JointStats` (``JointFit.stats``); returns the multipliers
    ``(ln, lnn, lt, ltt, 0)`` in its units and the log-likelihood (:func:`~maxforce.joint_loglike`,
    so comparable with ``joint_loglike(fit.natural, fit.stats)``). With ``lc = 0`` the
    quadratic part along the ray ``xt = u xn`` is ``lnn + ltt u^2``, so the closed domain is
    the cone ``lnn >= 0``, ``lnn + ltt s^2 >= 0``: the fit runs in ``p = lnn``,
    ``q = lnn + ltt s^2`` by a projected Newton method (a coordinate at 0 whose gradient
    points out of the cone is held: the maximum on a face is reached). The
    log-likelihood is concave (an exponential family), so the maximum is global.
    """
    _check_stats(stats)
    s = float(stats.slope)
    m = np.asarray(stats.means, float)
    n = float(stats.n)

    J = np.zeros((5, 4))                            # d lam / d (ln, p, lt, q)
    J[0, 0] = J[1, 1] = J[2, 2] = 1.0
    J[3, 1], J[3, 3] = -1.0 / s**2, 1.0 / s**2

    def lam_of(z):
        return J @ z

    def value(z):
        v = float(joint_loglike(lam_of(z), stats))
        return -v / n if math.isfinite(v) else math.inf

    def grad_hess(z):
        mean, cov = coulomb_joint(*lam_of(z), s).suffstats_mean_cov()
        g = m - np.asarray(mean)                    # d(-ll/n)/d lam = <T>_data - <T>_model
        return J.T @ g, J.T @ np.asarray(cov) @ J   # and its Hessian: Cov(T)

    starts = []
    if start is not None:
        ln, lnn, lt, ltt = (float(v) for v in np.asarray(start)[:4])
        starts.append(np.array([ln, max(lnn, 1e-3), lt, max(lnn + ltt * s**2, 1e-3)]))
    starts.append(np.array([0.0, 0.5, 0.0, 0.5 + 0.5 * s**2]))
    best, fbest = None, math.inf
    bounded = np.array([False, True, False, True])
    for z in starts:
        f = value(z)
        if not math.isfinite(f):
            continue
        # projected Newton on the cone p, q >= 0: a coordinate at 0 whose gradient points
        # out is held there (the active face); backtracking keeps the iterate normalizable
        for _ in range(200):
            try:
                g, H = grad_hess(z)
            except MaxforceError:
                break
            held = bounded & (z <= 0.0) & (g > 0)
            free = ~held
            try:
                step = np.zeros(4)
                step[free] = np.linalg.solve(H[np.ix_(free, free)], -g[free])
            except np.linalg.LinAlgError:
                break
            t, moved = 1.0, False
            for _ls in range(40):
                zn = z + t * step
                zn[bounded] = np.maximum(zn[bounded], 0.0)
                fn_ = value(zn)
                if fn_ <= f - 1e-4 * t * max(-float(g @ step), 0.0):
                    moved = True
                    break
                t *= 0.5
            if not moved:
                break
            done = f - fn_ < 1e-15 * max(1.0, abs(f))
            z, f = zn, fn_
            if done:
                break
        if f < fbest:
            best, fbest = z, f
    if best is None:
        raise FitError("restricted_joint_fit: no normalizable start", reason="no_solution")
    lam = lam_of(best)
    return lam, float(joint_loglike(lam, stats))


def monte_carlo_p(t: float, replicates) -> float:
    """``(1 + #{T* >= t}) / (B + 1)``: exact size for a Monte Carlo test of a fully specified
    null (Barnard 1963; Dufour 2006) when ``(B + 1) alpha`` is an integer (``B = 19`` at 0.05)."""
    r = np.asarray(replicates, float)
    return float((1 + np.count_nonzero(r >= t)) / (r.size + 1))


@dataclass(frozen=True)
class LRTest:
    """A likelihood-ratio test of ``lc = 0``: ``statistic = 2 (ll_full - ll_null)``, its
    bootstrap ``p`` (:func:`monte_carlo_p` over ``replicates`` draws from the null member
    ``null``, in the units of the fit's statistics), whether each maximum is on the domain
    boundary, and the Wilks chi-square(1) p-value beside it (not valid on a boundary);
    ``redrawn``: replicates whose unrestricted fit did not converge, drawn again."""

    statistic: float
    p: float
    replicates: int
    null: tuple
    full_on_boundary: bool
    null_on_boundary: bool
    p_wilks: float
    family: str = "joint"
    redrawn: int = 0

    def to_dict(self) -> dict:
        return {k: plain(getattr(self, k)) for k in self.__dataclass_fields__}


def _lr_joint(stats, fit_natural, start=None):
    ll_full = float(joint_loglike(fit_natural, stats))
    lam0, ll0 = restricted_joint_fit(stats, start=fit_natural if start is None else start)
    return max(2.0 * (ll_full - ll0), 0.0), lam0


def _fit_means(x, slope):
    """The joint's MLE on draws ``x`` (columns xn, xt; wedge slope ``slope``), boundary allowed."""
    cn, ct = float(x[:, 0].mean()), float(x[:, 1].mean())
    xn, xt = x[:, 0] / cn, x[:, 1] / ct
    means = np.array([1.0, float(xn @ xn) / xn.size, 1.0, float(xt @ xt) / xt.size,
                      float(xn @ xt) / xn.size])
    return fit_joint_moments(means, int(xn.size), cn, ct, slope, boundary="allow")


def lc_lr_test(fn, ft, mu, *, replicates: int = 19, seed=0, fit=None) -> LRTest:
    """The likelihood-ratio test of ``lc = 0`` in the paper's joint, calibrated by a parametric
    bootstrap (valid on the domain's boundary).

    Parameters
    ----------
    fn, ft, mu
        Forces and friction, as :func:`~maxforce.fit_joint` (violations clipped onto the edge).
    replicates : int
        Bootstrap draws ``B`` from the ``lc = 0`` maximum-likelihood member, each of the
        data's size, each fitted both ways; ``p = (1 + #{LR* >= LR})/(B + 1)``. ``B = 19``
        gives a 5 % test (reject when the data's LR exceeds every replicate's), exact for a fully
        specified null; the nuisance multipliers are estimated here, so its size is measured
        (benchmarks/lc_test_size.py, tests/test_verdicts.py).
    fit : JointFit, optional
        The unrestricted fit of ``(fn, ft)``, if already made.

    Notes
    -----
    Wilks' chi-square(1) needs both maxima interior; the simulated packings' fits lie on
    the face ``B(u) = 0`` (docs/joint.md), where the LR's law is a chi-bar-square mixture whose
    weights depend on the face. The bootstrap draws from the fitted null member itself, so
    it takes whatever law the LR has there (asymptotically the chi-bar-square). Contacts are
    taken as independent: the leg-to-leg test of :mod:`maxforce.paper.registry` sits beside it.
    """
    if fit is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            fit = fit_joint(fn, ft, mu, on_violation="clip", boundary="allow")
    stats = fit.stats
    t, lam0 = _lr_joint(stats, fit.natural)
    s = float(stats.slope)
    rng = np.random.default_rng(seed)
    null = coulomb_joint(*lam0, s)
    reps = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        failed = 0
        while len(reps) < int(replicates):
            x = null.rvs(stats.n, random_state=rng)
            try:
                f = _fit_means(x, s)
            except FitError:    # the joint's solver did not converge on this draw: redrawn, counted
                failed += 1
                if failed > int(replicates):
                    raise
                continue
            reps.append(_lr_joint(f.stats, f.natural, start=lam0)[0])
    from scipy import stats as st
    lam0_on_face = bool(lam0[1] <= 1e-9 * max(1.0, abs(lam0[0])) or lam0[1] + lam0[3] * s**2 <= 1e-9)
    return LRTest(t, monte_carlo_p(t, reps), int(replicates), tuple(float(v) for v in lam0),
                  bool(fit.on_boundary), lam0_on_face, float(st.chi2.sf(t, 1)), "joint", failed)


# --------------------------------------------------------------------------- the <log xn> extension
def _fit_family(fam, win, theta0, free):
    """Maximise ``fam.loglike`` over the coordinates ``free`` of ``theta0`` (others fixed),
    Nelder-Mead polished by BFGS on ``-ll/n``; concave in the natural parameters."""
    n = win.n
    th = np.asarray(theta0, float).copy()

    def nll(z):
        t = th.copy()
        t[free] = z
        v = float(fam.loglike(t, win))
        return -v / n if math.isfinite(v) else 1e30

    z0 = th[free]
    r = optimize.minimize(nll, z0, method="Nelder-Mead",
                          options=dict(xatol=1e-9, fatol=1e-13, maxiter=6000, adaptive=True))
    r2 = optimize.minimize(nll, r.x, method="BFGS", options=dict(gtol=1e-9))
    if r2.fun < r.fun:
        r = r2
    t = th.copy()
    t[free] = r.x
    return t, -r.fun * n


def lc_lr_test_log(fn, ft, mu, *, replicates: int = 19, seed=0) -> LRTest:
    """:func:`lc_lr_test` in the ``<log xn>`` extension (:class:`~maxforce.logjoint.LogJointFamily`:
    the extra factor ``xn^-kappa``, ``kappa`` free in both fits), calibrated the same way: a
    parametric bootstrap from the ``lc = 0`` member (:meth:`LogJointFamily.rvs`).

    Both maxima are found by :func:`_fit_family` from the paper's joint fit (``kappa = 0``);
    the law's draws are exact but slow (about a second per 6000 contacts) and each fit is a
    simplex search: this is the expensive test, ~5 CPU-s per replicate at 1000 contacts.
    """
    from ..logjoint import LogJointFamily

    fam = LogJointFamily(mu=float(mu))
    fn = np.asarray(fn, float)
    ft = np.minimum(np.asarray(ft, float), mu * fn)
    win = fam.window(np.column_stack([fn, ft]))

    def both(w, start):
        full, ll1 = _fit_family(fam, w, start, [0, 1, 2, 3, 4, 5])
        t0 = full.copy()
        t0[5] = 0.0
        null, ll0 = _fit_family(fam, w, t0, [0, 1, 2, 3, 4])
        return max(2.0 * (ll1 - ll0), 0.0), full, null

    J = fam._starts(win)[0]
    t, full, null = both(win, J)
    rng = np.random.default_rng(seed)
    reps = []
    for _ in range(int(replicates)):
        x = fam.rvs(null, win.n, rng, win)
        w = fam.window(x, unit=win.unit)
        reps.append(both(w, full)[0])
    from scipy import stats as st
    margin = fam.faces(full, win)["normalizability"]
    margin0 = fam.faces(null, win)["normalizability"]
    return LRTest(float(t), monte_carlo_p(t, reps), int(replicates), tuple(float(v) for v in null),
                  bool(margin < 1e-6), bool(margin0 < 1e-6), float(st.chi2.sf(t, 1)), "joint-log")


# --------------------------------------------------------------------------- equivalence, trends
def equivalence(est: float, se: float, target: float, margin: float, alpha: float = 0.05):
    """Two one-sided tests (TOST) at level ``alpha``: ``True`` when the ``1 - 2 alpha`` interval
    of ``est`` lies within ``target ± margin`` (equivalent), ``False`` when it lies wholly
    outside (different by more than the margin), ``None`` when it straddles an edge of the
    margin or ``se`` is not finite (undecided)."""
    if not (math.isfinite(est) and math.isfinite(se) and se >= 0):
        return None
    z = float(special.ndtri(1 - alpha))
    d = abs(est - target)
    if d + z * se <= margin:
        return True
    if d - z * se > margin:
        return False
    return None


@dataclass(frozen=True)
class Trend:
    """``y = a + slope x`` by weighted least squares: ``slope``, ``se`` (inflated by
    ``sqrt(chi2/dof)`` when that exceeds 1), ``chi2``, ``dof``, ``n`` points."""

    slope: float
    se: float
    intercept: float
    chi2: float
    dof: int
    n: int


def weighted_trend(x, y, err) -> Trend:
    """The weighted least-squares line through ``(x, y)`` with errors ``err`` (points with a
    non-finite or non-positive error are left out); NaN slope with fewer than 2 points."""
    x, y, e = (np.asarray(v, float) for v in (x, y, err))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(e) & (e > 0)
    k = int(np.count_nonzero(ok))
    if k < 2:
        return Trend(math.nan, math.nan, math.nan, math.nan, 0, k)
    X = np.column_stack([np.ones(k), x[ok]])
    w = 1.0 / e[ok] ** 2
    cov = np.linalg.inv(X.T @ (w[:, None] * X))
    beta = cov @ (X.T @ (w * y[ok]))
    dof = k - 2
    chi2 = float(np.sum(w * (y[ok] - X @ beta) ** 2))
    inflate = math.sqrt(chi2 / dof) if dof > 0 and chi2 > dof else 1.0
    return Trend(float(beta[1]), float(math.sqrt(cov[1, 1]) * inflate), float(beta[0]), chi2, dof, k)


# --------------------------------------------------------------------------- p2(0, 0), model-free
def origin_density_free(fn, ft, mu, h: float = 0.2) -> tuple[float, float]:
    """A model-free ``p2(0, 0)`` of the mean-normalized forces and its s.e.

    Counts the contacts in the wedge's corner triangles ``xn < h`` and ``xn < h/2`` (area
    ``s h^2/2`` and a quarter of it, ``s = mu <Fn>/<Ft>``); a density smooth at the corner has
    ``count/(n area) = p2(0,0) + O(h)``, so the Richardson combination
    ``2 d(h/2) - d(h) = (7 c1 - c2)/(n area)`` (``c1`` inside ``h/2``, ``c2`` between) removes the
    linear term. Its variance treats counts as Poisson: ``(49 c1 + c2)/(n area)^2``.
    """
    fn = np.asarray(fn, float)
    ft = np.asarray(ft, float)
    mn, mt = fn.mean(), ft.mean()
    s = mu * mn / mt
    xn = fn / mn
    n = xn.size
    area = s * h * h / 2
    c1 = int(np.count_nonzero(xn < h / 2))
    c2 = int(np.count_nonzero((xn >= h / 2) & (xn < h)))
    d = (7 * c1 - c2) / (n * area)
    return float(d), float(math.sqrt(49 * c1 + c2) / (n * area))
