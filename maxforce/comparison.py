r"""Model comparison of force-distribution families that decides: LOO, AIC/BIC and Vuong tests.

:func:`compare` fits every candidate form on the *same* observations — the window
``[threshold, upper)`` applied to all of them, each density renormalized there (the
families of :mod:`maxforce.families`, one module each) — and reports

* PSIS-LOO (Vehtari, Gelman and Gabry 2017) from the posterior draws of
  :func:`maxforce.bayes.sample`, ranked by :func:`arviz.compare` with the relative
  efficiency ``reff`` from the autocorrelation times (:func:`maxforce.bayes.loo`); the
  Pareto-``k`` diagnostics of every model (the largest ``k`` and the count above arviz's
  ``good_k``, flagged);
* ``AIC = 2 k - 2 log L`` and ``BIC = k log n - 2 log L`` at the maximum-likelihood fits
  (``loo=False`` gives these and the Vuong tests alone, without sampling);
* Vuong's (1989) likelihood-ratio tests for every pair, from the pointwise log-likelihoods
  ``l_i`` at the MLEs, ``d_i = l_i^A - l_i^B``:

  - non-nested pairs: ``z = sum d_i / (sqrt(n) omega)``, ``omega`` the standard deviation
    of ``d_i``, asymptotically standard normal when both fit equally well (two-sided
    p-value); a significant ``z`` names the closer model;
  - nested pairs (``A`` a special case of ``B``, :data:`NESTED`, e.g. the exponential inside
    the maxent marginal at ``lb = 0`` and inside the q-model at ``k = 1``): ``2 sum d_i``
    against the law of its nesting point (:class:`Nesting`): chi-square with the difference
    in free parameters where it is regular (Wilks), the chi-bar-square on a boundary (Self
    and Liang 1987), and where a parameter is not identified under the smaller model
    (Blair's ``c`` at ``b = 0``: Davies 1977) or the smaller is only a limit (Radjai–Roux) a
    parametric bootstrap of ``2 LR`` under the fitted smaller model; a significant result
    names the larger model, otherwise the smaller one suffices and no winner is declared;
  - overlapping pairs (both contain a common form ``S``, e.g. the maxent marginal and the
    q-model both contain the exponential): Vuong's two-step procedure for overlapping models: the
    two may coincide (at ``S``), where ``omega^2 = 0``, ``n omega^2`` and ``2 LR`` have
    weighted chi-square laws (his Theorem 3.3) and ``z`` is not normal; so first the
    variance test of ``omega^2 = 0``, ``n omega^2`` against its law under the fitted ``S``
    (the same parametric bootstrap: the weights of Theorem 3.3 need regular nestings, which
    Blair's and Radjai–Roux's are not), and only if it rejects the ``z`` test (test
    ``"overlapping"``, ``omega2_p``; ``p_value`` the larger of the two).

The forms compared are those of the introduction of V. S. Akella, M. M. Bandi,
H. G. E. Hentschel, I. Procaccia and S. Roy, *Force Distributions in Frictional Granular
Media* (arXiv:1702.00236): the exponential, the q-model (Eq. 3), Radjai–Roux (Eqs. 1-2),
Blair et al. (Eq. 4) and the maxent marginal (Eq. 21).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from . import families as _fam
from . import loo as _loo
from .errors import ArgumentError, FitError, MaxforceError
from .families.base import OPTIMUM_LLTOL, Family, Nesting, Window, information_criteria
from .families.joint import repairs_note
from .gof import _DRAW_BLOCK, GOF_REPLICATES   # _DRAW_BLOCK: the bootstrap's too

__all__ = ["compare", "Comparison", "vuong", "NESTED", "Nesting", "NullDraws", "BOOTSTRAP",
           "DEFAULT_MODELS", "CompareError", "CompareArgumentError", "ParetoKWarning", "MAX_BOOTSTRAP"]

#: The marginal forms :func:`compare` ranks by default.
DEFAULT_MODELS = ("exponential", "q-model", "radjai-roux", "blair", "maxent")

#: ``{(smaller, larger): Nesting(df, point, at)}``: ``smaller`` is ``larger`` at a point of its
#: parameter space, as the families declare it (``contains``/``nested_in`` of
#: :mod:`maxforce.families`): the exponential is the maxent marginal at ``lb = 0`` (the
#: boundary of its domain), the q-model at ``k = 1`` (interior), Blair's form at ``b = 0``
#: (where ``c`` is not identified) and Radjai–Roux in the limit of its break ``scale -> 0``
#: at fixed ``beta/scale`` (both non-regular); the paper's joint is the ``<log xn>``
#: extension at ``kappa = 0``. The registry's own dict: a family registered later adds its
#: pairs; pairs no family declares can be added here (a plain ``int`` value means
#: ``Nesting(df, "regular")``).
NESTED = _fam.NESTED

#: The parametric bootstrap's default number of replicates (``alpha (B + 1)`` whole at the
#: usual levels; p-values resolve ``1/(B + 1) = 0.01``).
BOOTSTRAP = 99


def _nest(a, b):
    v = NESTED[(a, b)]
    return v if isinstance(v, Nesting) else Nesting(int(v), "regular")


class ParetoKWarning(UserWarning):
    """Some observations have Pareto ``k`` above arviz's ``good_k``: PSIS-LOO is unreliable
    for them. ``models`` names the models concerned."""

    def __init__(self, message, *, models=()):
        super().__init__(message)
        self.models = list(models)


class CompareError(MaxforceError, ValueError):
    """The models cannot be compared on these data.

    Attributes
    ----------
    model : str
        The model concerned.
    n : dict
        Observations each model scored (they must be equal).
    """

    def __init__(self, message, *, model=None, n=None):
        super().__init__(message)
        self.model = model
        self.n = n


class CompareArgumentError(ArgumentError, CompareError):
    """An argument of :func:`compare` it cannot take: an
    :class:`~maxforce.errors.ArgumentError` (``who``, ``name``, ``value``, ``expected``) and a
    :class:`CompareError`, raised before any fit."""


# --------------------------------------------------------------------------- fits
@dataclass
class _Model:
    name: str
    fam: object
    win: object
    fit: object
    theta: np.ndarray
    pointwise: np.ndarray
    loglike: float
    k: int
    converged: bool
    note: str = ""
    idata: object = None
    loo: object = None
    optimum_ok: bool = True
    uncertainty: str = "hessian"


#: the maxent family on its closed domain (:class:`maxforce.families.MaxentClosed`)
_MaxentClosed = _fam.MaxentClosed


def _family(m):
    """The family as the comparison fits it (:meth:`~maxforce.families.Family.comparable`)."""
    return _fam.get(m).comparable()


def _same_base_measure(fams):
    """Refuse joint models whose likelihoods live on different base measures (each family's
    ``base_measure``, ``edge_atom``, ``edge_tol``): a mixture with an atom on the Coulomb edge
    (``joint-edge``, ``joint-log-edge``) scores an edge contact by a probability, a density on
    the wedge by a density, so their log-likelihoods differ by ``log(tol mu fn)`` per edge
    contact unless the density is scored by its band (``joint-banded``,
    ``LogJointFamily(tol=...)``), with one ``tol`` for all."""
    joint = [f for f in fams if f.base_measure != "force"]
    if not any(f.edge_atom for f in joint):    # no atom: densities throughout
        return
    tols = {f.name: f.edge_tol for f in joint}
    plain = [f.name for f in joint if f.base_measure != "wedge+edge"]
    if plain:
        raise CompareError(f"compare: {', '.join(plain)} is a density on the wedge, but "
                           f"{', '.join(k for k, t in tols.items() if t is not None)} put an atom on "
                           "the Coulomb edge: their likelihoods are on different base measures. Use "
                           "'joint-banded' (or LogJointFamily(mu, tol=...)) for the densities",
                           model=plain[0])
    if len({float(t) for t in tols.values()}) > 1:
        raise CompareError(f"compare: the edge tolerances differ ({tols}); the edge contacts and "
                           "their bands must be the same for every model", model=next(iter(tols)))


def _takes_profile(fam):
    import inspect
    return "profile" in inspect.signature(fam.fit).parameters


def _fit_one(fam, data, threshold, upper, *, profile=False, win=None, fit=None):
    """One model's fit on the window; ``profile``: profile-likelihood intervals where the
    Hessian is not available (the ranked fits; a bootstrap replicate needs none)."""
    win = fam.window(data, threshold, upper) if win is None else win
    if fit is None:
        fit = fam.fit(win, profile=profile) if _takes_profile(fam) else fam.fit(win)
    theta = np.asarray(fam.theta_of(fit, win), dtype=float)
    pw = np.asarray(fam.pointwise(theta, win), dtype=float)
    ll = float(fam.loglike(theta, win))   # the family's own (e.g. banded) likelihood
    conv = bool(getattr(fit, "converged", True))
    note = repairs_note(getattr(fit, "repairs", None)).removeprefix("; ")
    return _Model(name=fam.name, fam=fam, win=win, fit=fit, theta=theta, pointwise=pw,
                  loglike=ll, k=fam.k, converged=conv,
                  optimum_ok=bool(getattr(fit, "optimum_ok", conv)),
                  uncertainty=str(getattr(fit, "uncertainty", "hessian" if conv else "none")),
                  note=note)


def _certified(m):
    """``m`` with its optimum certified where a retry can do it (:meth:`Family.refit
    <maxforce.families.Family.refit>`: more starts and Powell's derivative-free method),
    else as it is: ``(model, why not certified or "")``."""
    if m.optimum_ok:
        return m, ""
    why = getattr(m.fit, "optimum_note", "") or "the optimizer's convergence test failed"
    refit = getattr(m.fam, "refit", None)
    if refit is None or not hasattr(m.fit, "theta"):
        return m, why + " (no retry for this family)"
    try:
        f = refit(m.win, m.fit)
    except MaxforceError as e:
        return m, f"{why}; the retry failed: {e}"
    if not f.optimum_ok:
        return m, (f.optimum_note or why) + " (also after a retry with more starts and Powell)"
    m2 = _fit_one(m.fam, None, None, None, win=m.win, fit=f)
    m2.note = "optimum certified on a retry (more starts, Powell)"
    return m2, ""


def _global(m):
    """``m`` refitted where the family's own quasi-Newton search (:meth:`Family.mle
    <maxforce.families.Family.mle>`, the bootstrap's refit, from the fit and the form's
    starts) finds a log-likelihood higher than the fit's by more than ``OPTIMUM_LLTOL``: the
    fit stopped at a local maximum (seen for Blair et al. and Radjai-Roux, whose
    likelihoods are kinked or multimodal). The refit (:meth:`Family.refit`) starts from the
    higher point; where that refit is not certified the first fit stays, its row saying what
    the search found. ``(model, "")``. Families without a search of their own (``mle`` is
    :meth:`Family.fit` itself) are left as they are."""
    import dataclasses

    if type(m.fam).mle is Family.mle or not dataclasses.is_dataclass(m.fit) \
            or not hasattr(m.fit, "theta"):
        return m, ""
    try:
        theta = np.asarray(m.fam.mle(m.win, [m.theta]), dtype=float)
        ll = float(m.fam.loglike(theta, m.win))
    except (MaxforceError, ValueError, FloatingPointError):
        return m, ""
    if not ll > m.loglike + OPTIMUM_LLTOL:
        return m, ""
    gain = ll - m.loglike
    said = (f"a quasi-Newton search found log L higher by {gain:.3g} than this fit's, where no "
            "certified fit could be made (e.g. at the edge of the domain): this maximum may be "
            "local, its likelihood ratios against other forms too small")
    try:
        f = m.fam.refit(m.win, dataclasses.replace(m.fit, theta=theta))
    except MaxforceError:
        m.note = "; ".join(x for x in (m.note, said) if x)
        return m, ""
    m2 = _fit_one(m.fam, None, None, None, win=m.win, fit=f)
    if not (f.optimum_ok and m2.loglike >= ll - OPTIMUM_LLTOL):
        m.note = "; ".join(x for x in (m.note, said) if x)
        return m, ""
    m2.note = f"refitted at a higher maximum (log L + {m2.loglike - m.loglike:.3g}) than the first fit's"
    return m2, ""


# --------------------------------------------------------------------------- Vuong
def vuong(l_a, l_b, *, k_a=None, k_b=None, nested=None, point="regular", null=None,
          total=None):
    """Vuong's likelihood-ratio test of two models from their pointwise log-likelihoods.

    Parameters
    ----------
    l_a, l_b : array_like
        Per-observation log-likelihoods at the maximum-likelihood fits, same observations.
    k_a, k_b : int
        Free parameters (needed when ``nested``).
    nested : {None, "a", "b"}
        ``"a"``: model A is a special case of B (``"b"`` the reverse).
    point : {"regular", "boundary", "non-regular"}
        Where the smaller sits in the larger (:class:`Nesting`): the reference law of the
        nested test.
    null : array_like, optional
        Draws of the statistic under the null (a parametric bootstrap): nested, of ``2 LR``
        (larger over smaller) under the fitted smaller model — the reference of a
        ``"non-regular"`` nesting; not nested, of ``n omega^2`` under the models' common
        sub-form — the variance test of ``omega^2 = 0``. The p-value is
        ``(1 + #{draws >= observed}) / (1 + #draws)``.
    total : (float, int), optional
        ``(lr, n)``: the log-likelihood ratio and the number of observations of the whole
        sample, where ``l_a, l_b`` are a uniform random subsample of its pointwise terms (a
        comparison on statistics, :mod:`maxforce.mapreduce`): ``omega`` is then the
        subsample's estimate.

    Returns
    -------
    dict
        ``lr`` (``sum l_a - l_b``), ``omega`` (sd of the pointwise difference), ``omega2``
        (``n omega^2``), ``z`` (``lr / (sqrt(n) omega)``), ``p_value``, ``test``
        (``"vuong"``: two-sided normal p of ``z``; ``"nested"``: the larger model against the
        smaller) and ``reference`` (``"normal"``, ``"chi2"``, ``"chi-bar-square"``,
        ``"bootstrap"``); not nested, ``omega2_p``, the variance test's p-value (``None``
        without ``null``).
    """
    d = np.asarray(l_a, dtype=float) - np.asarray(l_b, dtype=float)
    n = d.size
    lr = float(d.sum())
    omega = float(np.std(d))
    if total is not None:
        lr, n = float(total[0]), int(total[1])
    z = lr / (math.sqrt(n) * omega) if omega > 0 else 0.0
    out = dict(lr=lr, omega=omega, omega2=n * omega ** 2, z=z)
    if nested is None:
        p = float(2.0 * stats.norm.sf(abs(z)))
        w2p = None if null is None else _boot_p(n * omega ** 2, null)
        return dict(out, p_value=p, test="vuong", reference="normal", omega2_p=w2p)
    df = abs(int(k_b) - int(k_a))
    gain = -lr if nested == "a" else lr      # log-likelihood gained by the larger model
    t = 2.0 * max(gain, 0.0)
    if null is not None:
        p, ref = _boot_p(t, null), "bootstrap"
    elif point == "boundary":      # chi2_(df-1)/2 + chi2_df/2 (chi2_0: the atom at 0)
        low = stats.chi2.sf(t, df - 1) if df > 1 else float(t <= 0)
        p, ref = float(0.5 * (low + stats.chi2.sf(t, df))), "chi-bar-square"
    else:
        p, ref = float(stats.chi2.sf(t, max(df, 1))), "chi2"
    return dict(out, p_value=p, test="nested", reference=ref, df=df)


def _boot_p(t, draws):
    """The bootstrap p-value ``(1 + #{T* >= t}) / (1 + B)`` over the finite draws (ties to
    rounding count as reached)."""
    draws = np.asarray(draws, dtype=float)
    draws = draws[np.isfinite(draws)]
    tol = 1e-9 * (1.0 + abs(t))
    return float((1 + np.count_nonzero(draws >= t - tol)) / (1 + draws.size))


def _nesting(a, b):
    if (a, b) in NESTED:
        return "a"
    if (b, a) in NESTED:
        return "b"
    return None


def _common_sub(a, b):
    return sorted({s for (s, big) in NESTED if big == a} & {s for (s, big) in NESTED if big == b})


# --------------------------------------------------------------------------- bootstrap
@dataclass
class NullDraws:
    """The parametric bootstrap under a fitted sub-form ``sub``: data sets of the observed size
    drawn on the window from ``sub`` at its MLE, every model containing it refitted.

    ``lr2[big]``: ``2 (log L_big - log L_sub)`` per replicate (the null law of the nested
    test); ``omega2[(a, b)]``: ``n omega^2`` of the pair per replicate (the null law of the
    variance test); ``nan`` where a fit failed (``failed`` counts them). ``window``: the window
    in units of the sub-form's scale (``None`` unless the sub-form is a one-parameter scale
    family, the exponential: draws and statistics are then the same for every data set with
    this ``n`` and standardized window, and a :class:`Comparison`'s ``null`` can be passed on
    as ``compare(bootstrap=...)``); ``seconds``: the time the replicates took.
    """

    sub: str
    models: tuple
    n: int
    count: int
    seed: int
    window: tuple
    lr2: dict
    omega2: dict
    failed: int
    seconds: float


def _std_window(S):
    """The window in units of the sub-form's scale, where the sub-form is a one-parameter
    scale family (its ``scale_family`` declaration: the bootstrap is pivotal in the scale)."""
    if not S.fam.scale_family:
        return None
    s = float(S.theta[0])
    return (S.win.threshold / s, S.win.upper / s)


def _refit_reference(fam, x, t, u):
    """The maximized log-likelihood and pointwise values of ``fam`` on ``x`` as the bootstrap
    computed them before the families declared their refits (:meth:`Family.mle`): the
    family's full fit where it has one (Nelder–Mead from every start, polished by BFGS, with
    the observed information), else Nelder–Mead from every start without the polish. Kept
    as the reference the fast path is tested and benchmarked against
    (``_bootstrap(..., reference=True)``)."""
    from scipy import optimize
    if type(fam).fit is not _fam.Family.fit:
        m = _fit_one(fam, x, t, u)
        return m.loglike, m.pointwise
    win = fam.window(x, t, u)
    n = win.n

    def nll(z):
        v = float(fam.loglike(fam._from_z(z), win))
        return -v / n if math.isfinite(v) else 1e300

    best = min((optimize.minimize(nll, fam._to_z(np.asarray(s0, dtype=float)),
                                  method="Nelder-Mead",
                                  options=dict(xatol=1e-6, fatol=1e-10, maxiter=4000))
                for s0 in fam._starts(win)), key=lambda r: r.fun)
    theta = fam._from_z(best.x)
    return float(fam.loglike(theta, win)), np.asarray(fam.pointwise(theta, win), dtype=float)


def _refit(fam, x, t, u, start=None):
    """The maximized log-likelihood and pointwise values of ``fam`` on ``x`` (a bootstrap
    replicate) by the family's declared refit path (:meth:`Family.mle
    <maxforce.families.Family.mle>`: sufficient statistics, closed forms, BFGS with
    analytic or compiled gradients), warm-started at ``start`` (the fitted values on the
    observed data); the value and the pointwise terms are the family's own likelihood at
    the maximum found."""
    win = fam.window(x, t, u)
    theta = fam.mle(win, [] if start is None else [start])
    ll = float(fam.loglike(theta, win))
    if not math.isfinite(ll):
        raise FitError(f"{fam.name}: the bootstrap refit ended at a non-finite "
                       f"log-likelihood ({ll}) at {theta}", reason="refit", n=win.n)
    return ll, np.asarray(fam.pointwise(theta, win), dtype=float)


def _replicate(fams, starts, x, t, u, reference=False):
    """One bootstrap replicate ``x``: every family of ``fams`` refitted (the sub-form first),
    ``(log L per family, n omega^2 per pair of fams[1:], failed fits)``; ``nan`` where a fit
    failed. A module-level function of plain arguments, so any executor can run it (a
    process pool pickles it, dask ships it)."""
    k = len(fams)
    ll = np.full(k, np.nan)
    pw = [None] * k
    failed = 0
    for j, (fam, st) in enumerate(zip(fams, starts)):
        try:
            ll[j], pw[j] = (_refit_reference(fam, x, t, u) if reference
                            else _refit(fam, x, t, u, st))
        except MaxforceError:
            failed += 1
    w2 = np.full((k, k), np.nan)
    for a in range(1, k):
        for b in range(a + 1, k):
            if pw[a] is not None and pw[b] is not None:
                w2[a, b] = pw[a].size * float(np.var(pw[a] - pw[b]))
    return ll, w2, failed



def _bootstrap(S, bigs, count, seed, executor=None, reference=False):
    """Draw ``count`` data sets from the fitted sub-form ``S`` and refit it and ``bigs``.

    The data sets are drawn here, in order, from one generator seeded by ``seed`` (the
    draws of the serial loop this replaced, bit for bit), in blocks of at most
    :data:`_DRAW_BLOCK` numbers; their refits (:func:`_replicate`) run here or on
    ``executor`` (anything with ``submit(fn, *args)`` returning a future with
    ``result()``: a :class:`concurrent.futures.Executor`, a dask ``Client``). Each
    replicate's result depends on its data set alone, so the draws are the same whatever
    runs them. ``reference=True``: the refits of the old path (:func:`_refit_reference`)."""
    import time
    t0 = time.perf_counter()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xB007]))
    win, theta = S.win, S.theta
    w = _std_window(S)
    factor = 1.0
    if w is not None:   # a scale family: the statistics are scale-free; run the standardized
        # problem (unit scale, window in its units), the same for every data set sharing n
        # and w whatever the optimizers' paths
        factor = float(S.theta[0])
        if S.win.complete:
            win = S.fam.window(S.win.x / factor, w[0], w[1] if math.isfinite(w[1]) else None)
        else:    # a window of statistics: the replicates need only its limits and n
            win = Window(x=np.empty(0), threshold=w[0], upper=w[1], unit=S.win.unit / factor,
                         n_excluded=S.win.n_excluded, count=S.win.n)
        theta = np.ones(1)
    names = [B.name for B in bigs]
    fams = [S.fam] + [B.fam for B in bigs]
    # warm starts: the fitted values (in the standardized units), to 6 significant digits, so
    # that the refits of a pivotal problem do not depend on the last digits of the fits to
    # the observed data (a null drawn for x holds bit for bit for 3.7 x)
    starts = [np.asarray(theta, dtype=float)] + [
        np.array([float(f"{v:.6g}") for v in B.fam.rescaled(B.theta, factor)]) for B in bigs]
    t, u = win.threshold, (win.upper if math.isfinite(win.upper) else None)
    ll = np.full((count, len(bigs) + 1), np.nan)
    w2 = {(a, b): np.full(count, np.nan) for i, a in enumerate(names) for b in names[i + 1:]}
    failed = 0
    block = max(1, _DRAW_BLOCK // max(win.n, 1))
    for r0 in range(0, count, block):
        xs = [S.fam.rvs(theta, win.n, rng, win) for _ in range(r0, min(count, r0 + block))]
        if executor is None:
            res = [_replicate(fams, starts, x, t, u, reference) for x in xs]
        else:
            res = [f.result() for f in [executor.submit(_replicate, fams, starts, x, t, u,
                                                        reference) for x in xs]]
        for r, (l, w2r, fl) in enumerate(res, r0):
            ll[r] = l
            failed += fl
            for i, a in enumerate(names):
                for k, b in enumerate(names[i + 1:], i + 1):
                    w2[(a, b)][r] = w2r[i + 1, k + 1]
    lr2 = {b: 2.0 * (ll[:, j + 1] - ll[:, 0]) for j, b in enumerate(names)}
    return NullDraws(sub=S.name, models=tuple(names), n=win.n, count=count, seed=seed,
                     window=w, lr2=lr2, omega2=w2, failed=failed,
                     seconds=time.perf_counter() - t0)


def _reuse(given, S, bigs):
    """``given`` (a :class:`NullDraws`) if it holds for ``S`` and ``bigs`` on these data."""
    w = _std_window(S)
    names = tuple(B.name for B in bigs)
    ok = (given.sub == S.name and set(names) <= set(given.models) and given.n == S.win.n
          and w is not None and given.window is not None
          and all(math.isclose(u, v, rel_tol=1e-12, abs_tol=1e-12) or u == v
                  for u, v in zip(w, given.window)))
    if not ok:
        raise CompareError(
            f"compare: the bootstrap draws given (under {given.sub!r}, n = {given.n}, models "
            f"{list(given.models)}, window {given.window} in units of its scale) do not hold for "
            f"these data (under {S.name!r}, n = {S.win.n}, models {list(names)}, window {w}): "
            "they carry over only for a one-parameter scale sub-form with the same n and "
            "standardized window; pass a replicate count instead", model=S.name,
            n={"given": given.n, "data": S.win.n})
    return given


# --------------------------------------------------------------------------- table
@dataclass
class Comparison:
    """The result of :func:`compare`: one row per model (``rows``), one per pair (``pairs``).

    ``rows`` (best first): ``model, rank, k, n, loglike, aic, bic, d_aic, d_bic`` and with LOO
    ``elpd_loo, se, p_loo, d_loo, dse, weight, pareto_k_max, n_bad_k, good_k, flag`` and the
    chain's ``n_tau`` (its length in autocorrelation times), ``steps``, ``loo_converged``
    (``False``: stopped at the step cap); ``converged`` (the MLE: optimum certified and an
    uncertainty), ``optimum_ok``, ``uncertainty`` (``"hessian"``, ``"profile"``, ``"none"``),
    ``ranked``, ``note``; rows of models left out of the ranking come last (``rank`` None,
    ``excluded``: ``{model: why}``). ``gof``: ``{model: GofResult}`` of the first-ranked
    form. ``pairs``:
    ``a, b, test`` (``"vuong"``, ``"nested"``, ``"overlapping"``), ``reference`` (the null law of the decisive statistic), ``z, lr, omega,
    omega2`` (``n omega^2``), ``omega2_p`` (the variance test of overlapping pairs), ``p_value``,
    ``winner`` (``None`` when not distinguishable at ``alpha``); nested pairs ``df`` and
    ``point``. ``ranked_by`` is ``"loo"`` or ``"aic"``; ``null``: the bootstrap draws
    (:class:`NullDraws`) by sub-form.
    """

    rows: list
    pairs: list
    n: int
    threshold: float | None
    upper: float | None
    alpha: float
    ranked_by: str
    models: dict = field(default_factory=dict, repr=False)
    null: dict = field(default_factory=dict, repr=False)
    excluded: dict = field(default_factory=dict)
    gof: dict = field(default_factory=dict)

    @property
    def best(self) -> str:
        """The first-ranked model (its optimum certified)."""
        return self.rows[0]["model"]

    @property
    def ranking(self) -> list:
        """The ranked models, best first (those left out, ``excluded``, are not in it)."""
        return [r["model"] for r in self.rows if r.get("ranked", True)]

    def pair(self, a, b) -> dict:
        """The test of ``a`` against ``b`` (either order; a model's former name, its
        family's ``former_names``, is accepted for one release with a DeprecationWarning)."""
        a, b = self._current_name(a), self._current_name(b)
        for p in self.pairs:
            if {p["a"], p["b"]} == {a, b}:
                return p
        raise CompareError(f"no pair ({a!r}, {b!r}) in this comparison; models: "
                           f"{', '.join(self.ranking)}", model=f"{a}, {b}")

    def _current_name(self, name):
        """``name``, or the model that was called ``name`` before this release."""
        if any(r["model"] == name for r in self.rows):
            return name
        for now, m in self.models.items():
            if name in getattr(getattr(m, "fam", None), "former_names", ()):
                warnings.warn(f"the model {name!r} is called {now!r} now; the old name goes in "
                              "the next release", DeprecationWarning, stacklevel=3)
                return now
        return name

    def to_dict(self) -> dict:
        return dict(rows=[dict(r) for r in self.rows], pairs=[dict(p) for p in self.pairs],
                    n=self.n, threshold=self.threshold, upper=self.upper, alpha=self.alpha,
                    ranked_by=self.ranked_by, excluded=dict(self.excluded),
                    gof={k: g.to_dict() for k, g in self.gof.items()})

    def to_dataframe(self):
        """The rows as a :class:`pandas.DataFrame` indexed by model (pandas needed)."""
        try:
            import pandas as pd
        except ImportError as e:   # pragma: no cover - arviz brings pandas
            raise ImportError("Comparison.to_dataframe needs pandas; use .rows or "
                              ".to_markdown() without it") from e
        return pd.DataFrame(self.rows).set_index("model")

    _ROW_COLS = (("model", "s"), ("rank", "d"), ("k", "d"), ("loglike", ".2f"),
                 ("aic", ".2f"), ("bic", ".2f"), ("elpd_loo", ".2f"), ("se", ".2f"),
                 ("d_loo", ".2f"), ("dse", ".2f"), ("weight", ".3f"), ("pareto_k_max", ".2f"),
                 ("uncertainty", "s"), ("flag", "s"))

    def to_markdown(self) -> str:
        cols = [(c, f) for c, f in self._ROW_COLS if any(c in r for r in self.rows)]
        win = (f"window [{self.threshold or 0:g}, "
               f"{self.upper if self.upper is not None else 'inf'})")
        out = [f"n = {self.n}, {win}, ranked by {self.ranked_by.upper()}", "",
               "| " + " | ".join(c for c, _ in cols) + " |",
               "|" + "|".join("---" for _ in cols) + "|"]
        for r in self.rows:
            out.append("| " + " | ".join(_fmt(r.get(c), f) for c, f in cols) + " |")
        for name, why in self.excluded.items():
            out += ["", f"{name}: left out of the ranking, the optimum is not certified ({why})"]
        for g in self.gof.values():
            out += ["", f"goodness of fit of {g}"]
        out += ["", f"Vuong tests (alpha = {self.alpha:g}):", "",
                "| A | B | test | reference | z | 2 LR | n omega^2 | omega2_p | p | winner |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        for p in self.pairs:
            w2p = p.get("omega2_p")
            out.append(f"| {p['a']} | {p['b']} | {p['test']} | {p['reference']} | "
                       f"{p['z']:.2f} | {2 * p['lr']:.2f} | {p['omega2']:.3g} | "
                       f"{'-' if w2p is None else format(w2p, '.3g')} | {p['p_value']:.3g} | "
                       f"{p['winner'] or '-'} |")
        return "\n".join(out)

    def __str__(self):
        return self.to_markdown()


def _fmt(v, f):
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else str(v)
    return format(v, f)


# --------------------------------------------------------------------------- compare
def compare(data, models=DEFAULT_MODELS, threshold=None, *, upper=None, loo=True, alpha=0.05,
            seed=None, sample_kwargs=None, bootstrap=BOOTSTRAP, loo_observations="auto",
            executor=None, gof=GOF_REPLICATES):
    """Rank force-distribution forms on the same observations and test every pair.

    Parameters
    ----------
    data : array_like, Contacts or list of them
        Force magnitudes (the marginal forms use ``fn`` of ``Contacts``); for joint
        families, ``Contacts`` with ``mu``.
    models : sequence of str or Family
        The candidates (default :data:`DEFAULT_MODELS`), names as
        :func:`maxforce.families.get` knows them or family objects.
    threshold, upper : float, optional
        The detection window ``[threshold, upper)``, applied to every form (each density
        renormalized there), so all score the same observations.
    loo : bool
        Sample each posterior (:func:`maxforce.bayes.sample`) and rank by PSIS-LOO
        (:func:`arviz.compare`); ``False``: the MLE-only path (AIC/BIC/Vuong), ranked by AIC.
    alpha : float
        Level of the Vuong tests.
    seed : int, optional
        Seed of the samplers and of the bootstrap (``None``: the bootstrap is seeded by 0, so
        the decisions are reproducible).
    sample_kwargs : dict, optional
        Passed to :func:`maxforce.bayes.sample` (e.g. ``max_steps``, ``n_tau``, ``walkers``,
        ``prior``; the chains run to ``n_tau = 50`` autocorrelation times by default). Each
        model's pointwise log-likelihood (``draws x n`` numbers) is dropped from its
        ``idata`` once its PSIS-LOO is computed, unless ``keep_log_likelihood=True`` is
        given here; the pointwise elpd stays in ``Comparison.models[name].loo``.
    bootstrap : int or dict
        Replicates of the parametric bootstrap under a fitted sub-form (default
        :data:`BOOTSTRAP` = 99; every model containing the sub-form refitted on each by its
        family's declared refit path, :meth:`Family.mle
        <maxforce.families.Family.mle>`: docs/compare.md gives the cost), the reference
        law of ``2 LR`` for non-regular nestings (Blair,
        Radjai–Roux inside the exponential) and of ``n omega^2`` for the variance test of
        overlapping pairs. Run only when such pairs are compared. ``0``: chi-square for every
        nesting and no decision on overlapping pairs. A previous :class:`Comparison`'s
        ``null`` is reused when it holds (same ``n``, models, and window in units of the
        exponential's scale: the bootstrap is then pivotal), else :class:`CompareError`.
    loo_observations : "auto", None or int
        PSIS-LOO's accuracy knob (:func:`maxforce.loo.loo`): ``None`` exact (arviz's
        ``loo`` on the ``draws x n`` pointwise log-likelihood); an integer ``m``: the
        subsampled difference estimator on ``m`` observations drawn once and shared by
        every model (memory ``draws x m``, the elpd's ``subsampling_se`` in the table);
        ``"auto"`` (default): exact up to :data:`maxforce.loo.EXACT_MAX` observations, else
        :data:`maxforce.loo.DEFAULT_OBSERVATIONS` of them (docs/compare.md, "LOO at scale").
    executor : concurrent.futures.Executor, optional
        Runs the bootstrap's replicates and those of the goodness of fit (their refits) in
        parallel: anything with
        ``submit(fn, *args)`` returning a future with ``result()`` (a thread or process
        pool, a dask ``Client``). The data sets are drawn in this process from the seeded
        generator, in order, so the result is the same with any executor or none
        (``None``: here, one after another).
    gof : int
        Replicates of the goodness-of-fit test of the first-ranked form
        (:func:`maxforce.gof.gof`: parametric-bootstrap Anderson–Darling, refitted per
        replicate; default :data:`GOF_REPLICATES` = 99); ``0``: none. In
        ``Comparison.gof``.

    Every model's optimum must be certified to be ranked (``FitResult.optimum_ok``,
    docs/compare.md "What converged means"): one that is not is fitted again (more starts,
    Powell's derivative-free method) and, if still not, left out of the ranking, of LOO and
    of the pairs, its row kept last with ``rank = None``, ``ranked = False`` and the reason in
    ``note`` and ``Comparison.excluded``.

    Returns
    -------
    Comparison

    Raises
    ------
    CompareArgumentError
        (an :class:`~maxforce.errors.ArgumentError` and a :class:`CompareError`) before any
        fit: ``models`` one string, ``loo`` not a boolean, ``alpha`` outside (0, 1), ``seed``
        not ``None`` or an integer >= 0, ``sample_kwargs`` with a name :func:`maxforce.bayes.sample`
        does not take or a value it refuses, ``bootstrap`` neither 0, a count in [19,
        :data:`MAX_BOOTSTRAP`] nor draws, ``loo_observations`` not ``"auto"``, ``None`` or an
        integer >= 1.
    CompareError
        Fewer than two models, models that scored different observations, draws given as
        ``bootstrap`` that do not hold for these data.
    """
    _check_compare_args(models, loo, alpha, seed, sample_kwargs, bootstrap, loo_observations)
    models = list(models)
    if len(models) < 2:
        raise CompareError(f"compare: need at least two models; got {len(models)}")
    if not 0 < alpha < 1:
        raise CompareError(f"compare: alpha must be in (0, 1); got {alpha!r}")
    fams = [_family(m) for m in models]
    names = [f.name for f in fams]
    if len(set(names)) != len(names):
        raise CompareError(f"compare: model names repeat: {names}")
    _same_base_measure(fams)
    wins = _stats_windows(data, names)
    if wins is not None:
        w0 = next(iter(wins.values()))
        threshold = w0.threshold or None
        upper = w0.upper if math.isfinite(w0.upper) else None

    def fit_of(f, **kw):
        if wins is None:
            return _fit_one(f, data, threshold, upper, **kw)
        if f.name not in wins:
            raise CompareError(f"compare: no window of statistics for {f.name!r} (given: "
                               f"{sorted(wins)})", model=f.name)
        return _fit_one(f, None, None, None, win=wins[f.name], **kw)

    fitted = {f.name: fit_of(f, profile=True) for f in fams}
    ns = {k: m.win.n for k, m in fitted.items()}
    if len(set(ns.values())) != 1:
        raise CompareError(f"compare: the models scored different observations ({ns}); "
                           "give them one window", n=ns)
    n = next(iter(ns.values()))
    # a form whose optimum is not certified is never ranked: retried, else left out (the
    # reason in Comparison.excluded and in its row)
    excluded = {}
    for name in list(fitted):
        fitted[name], why = _certified(fitted[name])
        if not why:   # certified, but perhaps a local maximum: the family's own search checks
            fitted[name], why = _global(fitted[name])
        if why:
            excluded[name] = why
    everyone = fitted
    fitted = {k: m for k, m in everyone.items() if k not in excluded}
    if not fitted:
        raise CompareError("compare: no model's optimum is certified, so none can be ranked: "
                           + "; ".join(f"{k}: {v}" for k, v in excluded.items())
                           + ". Check the data (units, window) or compare other forms",
                           model=next(iter(excluded)))
    names = [k for k in names if k in fitted]
    # the common sub-forms of overlapping pairs are fitted too (not ranked)
    subs = {s for a in names for b in names if a < b for s in _common_sub(a, b)} - set(names)
    extra = {s: fit_of(_family(s)) for s in subs}
    rows = []
    for name, m in everyone.items():
        rows.append(dict(model=name, k=m.k, n=n, loglike=m.loglike,
                         **information_criteria(m.loglike, m.k, n),
                         converged=m.converged, optimum_ok=m.optimum_ok,
                         uncertainty=m.uncertainty, ranked=name in fitted,
                         note=(f"left out of the ranking: the optimum is not certified "
                               f"({excluded[name]})" if name in excluded else m.note)))
    for key in ("aic", "bic"):
        lo = min(r[key] for r in rows if r["ranked"])
        for r in rows:
            r["d_" + key] = r[key] - lo
    out_rows = [r for r in rows if not r["ranked"]]
    rows = [r for r in rows if r["ranked"]]
    ranked_by = "aic"
    if loo:
        _add_loo(fitted, rows, seed, sample_kwargs or {}, loo_observations)
        ranked_by = "loo"
        rows.sort(key=lambda r: -r["elpd_loo"])
    else:
        rows.sort(key=lambda r: r["aic"])
    for i, r in enumerate(rows):
        r["rank"] = i
    for r in out_rows:
        r["rank"] = None
    rows += out_rows
    every = {**fitted, **extra}
    null = _nulls(names, every, bootstrap, seed, executor)
    pairs = _pairs(names, every, alpha, null)
    fits = _gof_best(fitted[rows[0]["model"]], gof, seed, executor)
    return Comparison(rows=rows, pairs=pairs, n=n, threshold=threshold, upper=upper,
                      alpha=alpha, ranked_by=ranked_by, models=everyone, null=null,
                      excluded=excluded, gof=fits)


def _gof_best(m, replicates, seed, executor=None):
    """``{name: GofResult}`` of the first-ranked form (:func:`maxforce.gof.gof`, a
    parametric-bootstrap Anderson–Darling test refitted per replicate) where it is a marginal
    form and ``replicates`` is not 0; ``{}`` otherwise. On a window of statistics the test
    runs on its subsample (the form refitted there; ``GofResult.n`` its size)."""
    if not replicates or m.fam.base_measure != "force":
        return {}
    from .gof import gof
    if not m.win.complete:
        if m.win.x.shape[0] < 3:
            return {}
        return {m.name: gof(m.fam, m.win.x, m.win.threshold or None,
                            m.win.upper if math.isfinite(m.win.upper) else None,
                            replicates=int(replicates), seed=0 if seed is None else int(seed),
                            executor=executor)}
    return {m.name: gof(m.fam, m.win, replicates=int(replicates),
                        seed=0 if seed is None else int(seed), fit=m.fit, executor=executor)}


def _stats_windows(data, names):
    """``data`` as ``{family name: Window}`` when it is a dict of windows (of statistics:
    :meth:`Family.window_from_stats <maxforce.families.Family.window_from_stats>`), else
    ``None``; the windows must share one window ``[t, u)``, ``n`` and subsample."""
    if not isinstance(data, dict):
        return None
    bad = [k for k, v in data.items() if not isinstance(v, _fam.Window)]
    if bad or not data:
        raise CompareArgumentError("compare", "data", f"<dict with {sorted(data)}>",
                                   "an array of forces, Contacts, or a dict {family name: "
                                   "Window} (Family.window_from_stats)")
    lim = {(w.threshold, w.upper, w.n, w.x.shape[0]) for w in data.values()}
    if len(lim) > 1:
        raise CompareError(f"compare: the windows of statistics differ in their window, n or "
                           f"subsample ({sorted(lim)}); build them from one reduction", n=len(lim))
    return {_fam.get(k).name: v for k, v in data.items()}


#: the most bootstrap replicates :func:`compare` runs (each refits every model)
MAX_BOOTSTRAP = 100_000


def _check_compare_args(models, loo, alpha, seed, sample_kwargs, bootstrap, loo_observations):
    """The arguments of :func:`compare` other than the data and the window (those are each
    family's window's), before any fit: an :class:`~maxforce.errors.ArgumentError` naming
    the first bad one. ``sample_kwargs`` is checked as :func:`maxforce.bayes.sample` checks
    its own arguments, so a bad ``steps`` fails here and not after every fit."""
    try:
        _compare_args(models, loo, alpha, seed, sample_kwargs, bootstrap, loo_observations)
    except ArgumentError as e:
        if isinstance(e, CompareArgumentError):
            raise
        raise CompareArgumentError(e.who, e.name, e.value, e.expected, message=str(e)) from None


def _compare_args(models, loo, alpha, seed, sample_kwargs, bootstrap, loo_observations):
    import inspect

    from . import _checks, bayes
    who = "compare"
    if isinstance(models, (str, bytes)) or not hasattr(models, "__iter__"):
        raise ArgumentError(who, "models", models, "a sequence of family names or Family objects "
                                                   "(a list, even for one name)")
    _checks.check_bool(loo, who, "loo")
    _checks.check_real(alpha, who, "alpha", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    if seed is not None:
        _checks.check_positive_int(seed, who, "seed", lo=0)
    allowed = set(inspect.signature(bayes.sample).parameters) - {
        "model", "data", "threshold", "upper", "seed", "mle"}
    kw = _checks.check_mapping(sample_kwargs, who, "sample_kwargs",
                               allowed=allowed | {"keep_log_likelihood"})
    if "keep_log_likelihood" in kw:
        _checks.check_bool(kw.pop("keep_log_likelihood"), who, "sample_kwargs['keep_log_likelihood']")
    if loo:
        defaults = dict(walkers=None, steps="auto", progress=False, chains=1, max_steps=20_000,
                        n_tau=50, log_likelihood="auto", predictive=False, draws=2000)
        defaults.update({k: v for k, v in kw.items() if k in defaults})
        _checks.check_sample_args(1, seed=None, mle=None, who="compare (sample_kwargs)", **defaults)
        _checks.check_prior_shapes(kw.get("prior"), (), who="compare (sample_kwargs)")
    if not isinstance(bootstrap, (dict, NullDraws)):
        if isinstance(bootstrap, (bool, np.bool_)) or not isinstance(bootstrap, (int, np.integer)) \
                or bootstrap < 0 or 0 < bootstrap < 19 or bootstrap > MAX_BOOTSTRAP:
            raise CompareArgumentError(who, "bootstrap", bootstrap,
                                f"0 (asymptotic references only), a replicate count in [19, "
                                f"{MAX_BOOTSTRAP}], or a Comparison's null")
    if not (loo_observations is None or (isinstance(loo_observations, str)
                                         and loo_observations == "auto")):
        _checks.check_positive_int(loo_observations, who, "loo_observations", lo=1)


def _nulls(names, fitted, bootstrap, seed, executor=None):
    """The bootstrap draws the pairs need, by sub-form: under ``S`` for a non-regular nested
    pair ``(S, B)`` and for an overlapping pair whose common sub-form is ``S``."""
    if isinstance(bootstrap, NullDraws):
        bootstrap = {bootstrap.sub: bootstrap}
    reuse = isinstance(bootstrap, dict)
    given = bootstrap if reuse else {}
    count = 0
    if not reuse:
        if (isinstance(bootstrap, bool) or not isinstance(bootstrap, (int, np.integer))
                or bootstrap < 0 or 0 < bootstrap < 19):
            raise CompareError(f"compare: bootstrap must be 0 (asymptotic references only), a "
                               f"replicate count >= 19, or a Comparison's null; got {bootstrap!r}")
        count = int(bootstrap)
    need = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            nest = _nesting(a, b)
            if nest is not None:
                sub, big = (a, b) if nest == "a" else (b, a)
                if _nest(sub, big).point == "non-regular":
                    need.setdefault(sub, set()).add(big)
            else:
                for sub in _common_sub(a, b):
                    need.setdefault(sub, set()).update((a, b))
    out = {}
    for sub, bigs in need.items():
        bigs = [fitted[m] for m in names if m in bigs]
        if reuse:
            if sub not in given:
                raise CompareError(f"compare: the bootstrap draws given have no sub-form "
                                   f"{sub!r} (they have {sorted(given)}); pass a replicate "
                                   "count instead", model=sub)
            out[sub] = _reuse(given[sub], fitted[sub], bigs)
        elif count:
            out[sub] = _bootstrap(fitted[sub], bigs, count, 0 if seed is None else int(seed),
                                  executor)
    return out


def _total(A, B):
    """``(lr, n)`` of the whole sample where the models' windows are of statistics (their
    pointwise terms a subsample), else ``None``."""
    if A.win.complete:
        return None
    return A.loglike - B.loglike, A.win.n


def _pairs(names, fitted, alpha, null):
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            A, B = fitted[a], fitted[b]
            nest = _nesting(a, b)
            winner = None
            if nest is not None:
                sub, big = (a, b) if nest == "a" else (b, a)
                nz = _nest(sub, big)
                draws = null[sub].lr2[big] if nz.point == "non-regular" and sub in null else None
                r = vuong(A.pointwise, B.pointwise, k_a=A.k, k_b=B.k, nested=nest,
                          point=nz.point, null=draws, total=_total(A, B))
                r["point"] = nz.point
                if r["p_value"] < alpha:
                    winner = big
            else:
                r = vuong(A.pointwise, B.pointwise, total=_total(A, B))
                common = _common_sub(a, b)
                if common:
                    # Vuong's two-step for overlapping models: both contain S, where they may
                    # coincide (omega^2 = 0: z is then not normal); first the variance test of
                    # omega^2 = 0 against its bootstrap law under the fitted S, and only if it
                    # rejects the z test. p: the larger of the two (both must reject).
                    r["test"] = "overlapping"
                    if all(s in null for s in common):
                        w2p = max(_boot_p(r["omega2"], null[s].omega2.get(
                            (a, b), null[s].omega2.get((b, a)))) for s in common)
                        r["omega2_p"] = w2p
                        r["reference"] = "bootstrap variance test, normal"
                        r["p_value"] = max(r["p_value"], w2p)
                    else:      # bootstrap=0: no reference for the variance test
                        r["reference"] = "none (bootstrap=0): no decision"
                        r["p_value"] = math.nan
                if r["p_value"] < alpha:
                    winner = a if r["z"] > 0 else b
            out.append(dict(a=a, b=b, **r, winner=winner))
    return out


def _posterior_theta(m):
    """The posterior draws of ``m`` as ``(S, k)`` rows in the family's coordinates."""
    post = m.idata.posterior
    th = np.stack([post[p].values for p in m.fam.param_names], axis=-1)
    return th.reshape(-1, th.shape[-1])


def _loo_on_stats(m, reff):
    """PSIS-LOO of a model on a window of statistics: the difference estimator
    (:func:`maxforce.loo.loo`) on the window's subsample (its ``m`` observations, a uniform
    random sample of the ``n``), with the control variate ``log p(x_i | posterior mean)``
    whose total over all ``n`` is the statistics' log-likelihood at that point; the ``n - m``
    observations outside the subsample enter through that total alone (the values given for
    them are the subsample's, shifted to it), so ``elpd_loo`` and its subsampling error are
    the estimator's and ``se`` (and the weights) rest on the subsample's spread."""
    draws = _posterior_theta(m)
    sub, n = int(m.win.x.shape[0]), int(m.win.n)
    if sub < 2:
        raise CompareError(f"compare: LOO on statistics needs a subsample of the contacts; "
                           f"{m.name!r}'s window has {sub}", model=m.name)
    point = draws.mean(axis=0)
    a_s = np.asarray(m.fam.pointwise(point, m.win), dtype=float).ravel()
    t_pi = float(m.fam.loglike(point, m.win))
    approx = np.empty(n)
    approx[:sub] = a_s
    if n > sub:
        rest = np.resize(a_s, n - sub)
        approx[sub:] = rest + (t_pi - a_s.sum() - rest.sum()) / (n - sub)
    return _loo.loo(lambda t, idx: m.fam.pointwise(t, m.win.subset(idx)), draws, n,
                    observations=np.arange(sub, dtype=np.int64) if sub < n else None,
                    reff=reff, approximation=approx)


def _add_loo(fitted, rows, seed, kw, observations="auto"):
    import arviz as az
    from . import bayes
    kw = dict(kw)
    keep_loglik = bool(kw.pop("keep_log_likelihood", False))
    kw.setdefault("progress", False)
    kw.setdefault("predictive", False)
    # each chain runs until it is n_tau = 50 autocorrelation times long (bayes.sample's
    # steps="auto"), at most max_steps; the walkers start from compare's own MLE (no refit)
    kw.setdefault("steps", "auto")
    kw.setdefault("n_tau", 50)
    kw.setdefault("max_steps", 20_000)
    # PSIS-LOO needs the pointwise log-likelihood (draws x n numbers): 2000 draws keep it at
    # 16 kB per contact whatever the chain's length
    kw.setdefault("draws", 2000)
    n = next(iter(fitted.values())).win.n
    if not next(iter(fitted.values())).win.complete:
        observations = "stats"        # the windows' subsample (_loo_on_stats)
    if isinstance(observations, str) and observations == "auto":
        observations = None if n <= _loo.EXACT_MAX else min(_loo.DEFAULT_OBSERVATIONS, n)
    subsampled = observations is not None
    # exact: arviz's loo on the draws x n pointwise log-likelihood; subsampled: never that
    # matrix (maxforce.loo calls the family's pointwise on the subsample's observations only)
    kw.setdefault("log_likelihood", not subsampled)
    ss = np.random.SeedSequence(seed)
    elpd = {}
    first = None
    for (name, m), s in zip(fitted.items(), ss.spawn(len(fitted))):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", bayes.ConvergenceWarning)
            m.idata = bayes.sample(m.fam, m.win, seed=int(s.generate_state(1)[0]),
                                   mle=m.theta, **kw)
        for w in caught:
            if not issubclass(w.category, bayes.ConvergenceWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        capped = [w.message for w in caught if issubclass(w.category, bayes.ConvergenceWarning)]
        if capped:
            c = capped[0]
            warnings.warn(bayes.ConvergenceWarning(
                f"compare: the LOO posterior of {name!r} "
                + (f"stopped at the step cap max_steps={kw['max_steps']}" if kw["steps"] == "auto"
                   else f"ran steps={kw['steps']}")
                + f" with its chain {m.idata.attrs['n_tau']:.1f} autocorrelation "
                f"times long (n_tau = {kw['n_tau']} wanted, {c.needed} steps): its elpd_loo "
                "rests on fewer effective draws; pass sample_kwargs=dict(max_steps=...) "
                "(or more steps) to run longer", tau=c.tau, steps=c.steps, needed=c.needed), stacklevel=3)
        with warnings.catch_warnings():   # arviz's high-k warning: ours below names the model
            warnings.filterwarnings("ignore", message="Estimated shape parameter of Pareto")
            if not m.win.complete:
                m.loo = _loo_on_stats(m, reff=bayes.reff(m.idata))
            elif subsampled:
                m.loo = _loo.loo(lambda t, idx, m=m: m.fam.pointwise(t, m.win.subset(idx)),
                                 _posterior_theta(m), n, reff=bayes.reff(m.idata),
                                 observations=observations if first is None else first,
                                 seed=int(s.generate_state(2)[1]))
                first = m.loo if first is None else first
            else:
                m.loo = bayes.loo(m.idata)
        elpd[name] = m.loo
        if not keep_loglik and "log_likelihood" in m.idata.groups():
            # draws x n numbers (480 MB for 30 000 contacts): the pointwise elpd in m.loo is
            # what the comparison needs, so only one model's matrix is held at a time
            del m.idata.log_likelihood
    if subsampled:
        table = _loo.compare(elpd)   # elpd_diff, dse from the difference estimator
    else:
        with warnings.catch_warnings():   # arviz's own pandas deprecations: nothing to act on
            warnings.filterwarnings("ignore", message=".*inplace keyword")
            table = az.compare(elpd, ic="loo")
    for r in rows:
        lo = elpd[r["model"]]
        t = table.loc[r["model"]]
        k = np.asarray(lo.pareto_k, dtype=float)
        good = float(getattr(lo, "good_k", 0.7))
        nbad = int(np.sum(k > good))
        at = fitted[r["model"]].idata.attrs
        r.update(n_tau=float(at["n_tau"]), steps=int(at["steps"]),
                 loo_converged=bool(at["converged"]))
        r.update(elpd_loo=float(lo.elpd_loo), se=float(lo.se), p_loo=float(lo.p_loo),
                 d_loo=float(t["elpd_diff"]), dse=float(t["dse"]), weight=float(t["weight"]),
                 pareto_k_max=float(np.max(k)), n_bad_k=nbad, good_k=good,
                 flag=(f"{nbad} obs. with Pareto k > {good:.2f}: LOO unreliable for them"
                       if nbad else ""))
        if subsampled:
            r.update(loo_observations=int(lo["subsample_size"]),
                     subsampling_se=float(lo["subsampling_SE"]),
                     subsampling_dse=float(t["subsampling_dse"]))
    bad = [f"{r['model']} ({r['n_bad_k']}, max k = {r['pareto_k_max']:.2f})" for r in rows
           if r["n_bad_k"]]
    if bad:
        warnings.warn(ParetoKWarning(
            "compare: PSIS-LOO is unreliable for observations with Pareto k above good_k in "
            + ", ".join(bad) + "; their LOO ranks are not to be trusted: check those points, "
            "use the AIC/Vuong columns, or refit with more data", models=[
                r["model"] for r in rows if r["n_bad_k"]]), stacklevel=3)
