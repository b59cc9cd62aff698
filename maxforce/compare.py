r"""Model comparison of force-distribution families that decides: LOO, AIC/BIC and Vuong tests.

:func:`compare` fits every candidate form on the *same* observations — the window
``[threshold, upper)`` applied to all of them, each density renormalized there (the
families of :mod:`maxforce.families` and :mod:`maxforce.forms`) — and reports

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
    against chi-square with the difference in free parameters (Wilks; on a boundary of the
    larger domain this is conservative); a significant result names the larger model,
    otherwise the smaller one suffices and no winner is declared;
  - overlapping pairs (both contain a common form ``S``, e.g. the maxent marginal and the
    q-model both contain the exponential): Vuong's sequential procedure: unless both beat
    ``S`` in their nested tests, the two may coincide (at ``S``), where ``z`` is not normal:
    no winner is declared (test ``"overlapping"``; the nested tests against ``S`` decide).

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
from .errors import FitError, MaxforceError

__all__ = ["compare", "Comparison", "vuong", "recovery", "paper_truths", "NESTED", "DEFAULT_MODELS",
           "CompareError", "ParetoKWarning"]

#: The marginal forms :func:`compare` ranks by default.
DEFAULT_MODELS = ("exponential", "q-model", "radjai-roux", "blair", "maxent")

#: ``{(smaller, larger): extra free parameters}``: ``smaller`` is ``larger`` at a point of
#: its parameter space (the exponential is the maxent marginal at ``lb = 0``, the q-model at
#: ``k = 1``, Blair's form at ``b = 0`` — where ``c`` is not identified — and Radjai–Roux in
#: the limit of its break ``scale -> 0`` at fixed ``beta/scale``; for these two the chi-square
#: with the full difference in parameters is the count used, and its measured size is in
#: docs/compare.md). Extend it for new families (the joint extensions add theirs, below).
NESTED = {
    ("exponential", "maxent"): 1,
    ("exponential", "q-model"): 1,
    ("exponential", "blair"): 2,
    ("exponential", "radjai-roux"): 2,
}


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


def _maxent_face(fam, win):
    """The maxent MLE on its ``lb = 0`` face (the exponential, renormalized on the window):
    where the data's spread exceeds every interior member (``fit_marginal``'s
    ``cv_too_large``), the likelihood, concave in the natural parameters, peaks there."""
    from scipy import optimize

    def nll(la):
        return -float(fam.loglike(np.array([la, 0.0]), win))

    g = win.x - win.threshold
    la0 = win.unit / max(float(g.mean()), 1e-300)
    r = optimize.minimize_scalar(nll, bracket=(0.5 * la0, la0), tol=1e-12)
    return np.array([float(r.x), 0.0])


class _FaceFit:
    """A fit on the boundary face of a family's domain (see :func:`_maxent_face`)."""

    def __init__(self, theta, loglike, n, k):
        self.theta = theta
        self.loglike = loglike
        self.n = n
        self.converged = True
        self.aic = 2 * k - 2 * loglike
        self.bic = k * math.log(n) - 2 * loglike


class _MaxentClosed(_fam.MaxentFamily):
    """The maxent family with its MLE on the closed domain (the exponential face ``lb = 0``
    included), so that data wider than every interior member can be fitted and sampled."""

    def fit(self, data, threshold=None, upper=None, *, unit=None):
        win = data if isinstance(data, _fam.Window) else self.window(data, threshold, upper,
                                                                     unit)
        try:
            return super().fit(win)
        except FitError as e:
            if getattr(e, "reason", None) not in ("cv_too_large", None):
                raise
            th = _maxent_face(self, win)
            return _FaceFit(th, float(self.loglike(th, win)), win.n, self.k)

    def theta_of(self, fit, win):
        if isinstance(fit, _FaceFit):
            return fit.theta
        return super().theta_of(fit, win)


def _family(m):
    fam = _fam.get(m)
    if type(fam) is _fam.MaxentFamily:
        return _MaxentClosed()
    return fam


def _fit_one(fam, data, threshold, upper):
    win = fam.window(data, threshold, upper)
    fit = fam.fit(win)
    theta = np.asarray(fam.theta_of(fit, win), dtype=float)
    pw = np.asarray(fam.pointwise(theta, win), dtype=float)
    ll = float(fam.loglike(theta, win))   # the family's own (e.g. banded) likelihood
    conv = bool(getattr(fit, "converged", True))
    return _Model(name=fam.name, fam=fam, win=win, fit=fit, theta=theta, pointwise=pw,
                  loglike=ll, k=fam.k, converged=conv)


# --------------------------------------------------------------------------- Vuong
def vuong(l_a, l_b, *, k_a=None, k_b=None, nested=None):
    """Vuong's likelihood-ratio test of two models from their pointwise log-likelihoods.

    Parameters
    ----------
    l_a, l_b : array_like
        Per-observation log-likelihoods at the maximum-likelihood fits, same observations.
    k_a, k_b : int
        Free parameters (needed when ``nested``).
    nested : {None, "a", "b"}
        ``"a"``: model A is a special case of B (``"b"`` the reverse).

    Returns
    -------
    dict
        ``lr`` (``sum l_a - l_b``), ``omega`` (sd of the pointwise difference), ``z``
        (``lr / (sqrt(n) omega)``), ``p_value`` and ``test`` (``"vuong"``: two-sided normal;
        ``"nested"``: ``chi2.sf(2 |lr|, |k_b - k_a|)``, the larger model against the smaller).
    """
    d = np.asarray(l_a, dtype=float) - np.asarray(l_b, dtype=float)
    n = d.size
    lr = float(d.sum())
    omega = float(np.std(d))
    z = lr / (math.sqrt(n) * omega) if omega > 0 else 0.0
    if nested is None:
        p = float(2.0 * stats.norm.sf(abs(z)))
        return dict(lr=lr, omega=omega, z=z, p_value=p, test="vuong")
    df = abs(int(k_b) - int(k_a))
    gain = -lr if nested == "a" else lr      # log-likelihood gained by the larger model
    p = float(stats.chi2.sf(2.0 * max(gain, 0.0), max(df, 1)))
    return dict(lr=lr, omega=omega, z=z, p_value=p, test="nested", df=df)


def _nesting(a, b):
    if (a, b) in NESTED:
        return "a"
    if (b, a) in NESTED:
        return "b"
    return None


def _common_sub(a, b):
    return sorted({s for (s, big) in NESTED if big == a} & {s for (s, big) in NESTED if big == b})


# --------------------------------------------------------------------------- table
@dataclass
class Comparison:
    """The result of :func:`compare`: one row per model (``rows``), one per pair (``pairs``).

    ``rows`` (best first): ``model, rank, k, n, loglike, aic, bic, d_aic, d_bic`` and with LOO
    ``elpd_loo, se, p_loo, d_loo, dse, weight, pareto_k_max, n_bad_k, good_k, flag``;
    ``converged``, ``note``. ``pairs``: ``a, b, test`` (``"vuong"``, ``"nested"``,
    ``"overlapping"``), ``z, lr, omega, p_value, winner`` (``None`` when not
    distinguishable at ``alpha``). ``ranked_by`` is ``"loo"`` or ``"aic"``.
    """

    rows: list
    pairs: list
    n: int
    threshold: float | None
    upper: float | None
    alpha: float
    ranked_by: str
    models: dict = field(default_factory=dict, repr=False)

    @property
    def best(self) -> str:
        """The first-ranked model."""
        return self.rows[0]["model"]

    @property
    def ranking(self) -> list:
        return [r["model"] for r in self.rows]

    def pair(self, a, b) -> dict:
        """The test of ``a`` against ``b`` (either order)."""
        for p in self.pairs:
            if {p["a"], p["b"]} == {a, b}:
                return p
        raise CompareError(f"no pair ({a!r}, {b!r}) in this comparison; models: "
                           f"{', '.join(self.ranking)}", model=f"{a}, {b}")

    def to_dict(self) -> dict:
        return dict(rows=[dict(r) for r in self.rows], pairs=[dict(p) for p in self.pairs],
                    n=self.n, threshold=self.threshold, upper=self.upper, alpha=self.alpha,
                    ranked_by=self.ranked_by)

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
                 ("flag", "s"))

    def to_markdown(self) -> str:
        cols = [(c, f) for c, f in self._ROW_COLS if any(c in r for r in self.rows)]
        win = (f"window [{self.threshold or 0:g}, "
               f"{self.upper if self.upper is not None else 'inf'})")
        out = [f"n = {self.n}, {win}, ranked by {self.ranked_by.upper()}", "",
               "| " + " | ".join(c for c, _ in cols) + " |",
               "|" + "|".join("---" for _ in cols) + "|"]
        for r in self.rows:
            out.append("| " + " | ".join(_fmt(r.get(c), f) for c, f in cols) + " |")
        out += ["", f"Vuong tests (alpha = {self.alpha:g}):", "",
                "| A | B | test | z | 2 LR | p | winner |", "|---|---|---|---|---|---|---|"]
        for p in self.pairs:
            out.append(f"| {p['a']} | {p['b']} | {p['test']} | {p['z']:.2f} | "
                       f"{2 * p['lr']:.2f} | {p['p_value']:.3g} | {p['winner'] or '-'} |")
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
            seed=None, sample_kwargs=None):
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
        Seed of the samplers.
    sample_kwargs : dict, optional
        Passed to :func:`maxforce.bayes.sample` (e.g. ``steps``, ``walkers``, ``prior``).

    Returns
    -------
    Comparison

    Raises
    ------
    CompareError
        Fewer than two models, or models that scored different observations.
    """
    models = list(models)
    if len(models) < 2:
        raise CompareError(f"compare: need at least two models; got {len(models)}")
    if not 0 < alpha < 1:
        raise CompareError(f"compare: alpha must be in (0, 1); got {alpha!r}")
    fams = [_family(m) for m in models]
    names = [f.name for f in fams]
    if len(set(names)) != len(names):
        raise CompareError(f"compare: model names repeat: {names}")
    fitted = {f.name: _fit_one(f, data, threshold, upper) for f in fams}
    ns = {k: m.win.n for k, m in fitted.items()}
    if len(set(ns.values())) != 1:
        raise CompareError(f"compare: the models scored different observations ({ns}); "
                           "give them one window", n=ns)
    n = next(iter(ns.values()))
    # the common sub-forms of overlapping pairs are fitted too (not ranked)
    subs = {s for a in names for b in names if a < b for s in _common_sub(a, b)} - set(names)
    extra = {s: _fit_one(_family(s), data, threshold, upper) for s in subs}
    rows = []
    for name, m in fitted.items():
        rows.append(dict(model=name, k=m.k, n=n, loglike=m.loglike,
                         aic=2 * m.k - 2 * m.loglike, bic=m.k * math.log(n) - 2 * m.loglike,
                         converged=m.converged, note=m.note))
    for key in ("aic", "bic"):
        lo = min(r[key] for r in rows)
        for r in rows:
            r["d_" + key] = r[key] - lo
    ranked_by = "aic"
    if loo:
        _add_loo(fitted, rows, seed, sample_kwargs or {})
        ranked_by = "loo"
        rows.sort(key=lambda r: -r["elpd_loo"])
    else:
        rows.sort(key=lambda r: r["aic"])
    for i, r in enumerate(rows):
        r["rank"] = i
    pairs = _pairs(names, {**fitted, **extra}, alpha)
    return Comparison(rows=rows, pairs=pairs, n=n, threshold=threshold, upper=upper,
                      alpha=alpha, ranked_by=ranked_by, models=fitted)


def _pairs(names, fitted, alpha):
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            A, B = fitted[a], fitted[b]
            nest = _nesting(a, b)
            r = vuong(A.pointwise, B.pointwise, k_a=A.k, k_b=B.k, nested=nest)
            winner = None
            if nest is not None:
                if r["p_value"] < alpha:
                    winner = b if nest == "a" else a
            else:
                common = [s for s in _common_sub(a, b) if s in fitted]
                beats = {a: 1.0, b: 1.0}    # smallest p of each beating a common sub-form
                for s in common:
                    S = fitted[s]
                    for name, M in ((a, A), (b, B)):
                        p = vuong(S.pointwise, M.pointwise, k_a=S.k, k_b=M.k,
                                  nested="a")["p_value"]
                        beats[name] = min(beats[name], p)
                if common and max(beats.values()) >= alpha:
                    # one of them (at least) is not distinguishable from the common sub-form:
                    # the pair may coincide there, z is not normal; the nested tests against
                    # the sub-form carry the decision
                    r["test"] = "overlapping"
                    r["p_value"] = max(r["p_value"], max(beats.values()))
                elif r["p_value"] < alpha:
                    winner = a if r["z"] > 0 else b
            out.append(dict(a=a, b=b, **r, winner=winner))
    return out


def _add_loo(fitted, rows, seed, kw):
    import arviz as az
    from . import bayes
    kw = dict(kw)
    kw.setdefault("progress", False)
    kw.setdefault("predictive", False)
    # PSIS-LOO needs the pointwise log-likelihood (draws x n numbers): 2000 draws keep it at
    # 16 kB per contact whatever the chain's length
    kw.setdefault("draws", 2000)
    kw.setdefault("log_likelihood", True)
    ss = np.random.SeedSequence(seed)
    elpd = {}
    for (name, m), s in zip(fitted.items(), ss.spawn(len(fitted))):
        m.idata = bayes.sample(m.fam, m.win, seed=int(s.generate_state(1)[0]), **kw)
        with warnings.catch_warnings():   # arviz's high-k warning: ours below names the model
            warnings.filterwarnings("ignore", message="Estimated shape parameter of Pareto")
            m.loo = bayes.loo(m.idata)
        elpd[name] = m.loo
    with warnings.catch_warnings():   # arviz's own pandas deprecations: nothing to act on
        warnings.filterwarnings("ignore", message=".*inplace keyword")
        table = az.compare(elpd, ic="loo")
    for r in rows:
        lo = elpd[r["model"]]
        t = table.loc[r["model"]]
        k = np.asarray(lo.pareto_k, dtype=float)
        good = float(getattr(lo, "good_k", 0.7))
        nbad = int(np.sum(k > good))
        r.update(elpd_loo=float(lo.elpd_loo), se=float(lo.se), p_loo=float(lo.p_loo),
                 d_loo=float(t["elpd_diff"]), dse=float(t["dse"]), weight=float(t["weight"]),
                 pareto_k_max=float(np.max(k)), n_bad_k=nbad, good_k=good,
                 flag=(f"{nbad} obs. with Pareto k > {good:.2f}: LOO unreliable for them"
                       if nbad else ""))
    bad = [f"{r['model']} ({r['n_bad_k']}, max k = {r['pareto_k_max']:.2f})" for r in rows
           if r["n_bad_k"]]
    if bad:
        warnings.warn(ParetoKWarning(
            "compare: PSIS-LOO is unreliable for observations with Pareto k above good_k in "
            + ", ".join(bad) + "; their LOO ranks are not to be trusted: check those points, "
            "use the AIC/Vuong columns, or refit with more data", models=[
                r["model"] for r in rows if r["n_bad_k"]]), stacklevel=3)


# --------------------------------------------------------------------------- recovery
def paper_truths(n=50_000, seed=0, forms=("exponential", "q-model", "radjai-roux", "blair")):
    """The recovery study's true laws, one frozen distribution per form (mean force 1).

    The maxent marginal is the paper's fit of the normal forces (Fig. 5, upper panel:
    ``lambda_n = -0.65, lambda_nn = 0.58``); the paper fits no other form, so each of the
    others is its maximum-likelihood approximation to that law (the pseudo-true parameters,
    fitted to ``n`` draws from it): the laws a user would meet when these forms compete on
    the paper's data.
    """
    from .marginal import maxent_marginal
    ref = maxent_marginal(-0.65, 0.58)
    x = np.asarray(ref.rvs(n, random_state=np.random.default_rng(seed)))
    out = {"maxent": ref}
    for name in forms:
        out[name] = _fam.get(name).fit(x).dist
    return out


def recovery(truths=None, models=DEFAULT_MODELS, *, n=2000, repetitions=100, alpha=0.05,
             threshold=None, seed=None):
    """The recovery study: data from each true form, ranked by :func:`compare` (MLE path).

    Parameters
    ----------
    truths : dict, optional
        ``{form name: frozen distribution}`` (default :func:`paper_truths`).
    models, n, repetitions, alpha, threshold, seed
        The candidates, sample size, repetitions per true form, Vuong level, window, seed.

    Returns
    -------
    list of dict
        One row per (true form, other form): ``truth, other, reps, distinguishable`` (the
        repetitions where the pair's Vuong test named a winner), ``true_ahead`` (of those,
        the fraction with the true form ranked above the other), ``vuong_right`` (of those,
        the fraction naming the true form), ``first`` (fraction of all repetitions with the
        true form ranked first), ``contained_pairs`` (the true form is nested in both ``truth``'s
        competitor and ``other``: rows with ``truth`` the sub-form carry, in
        ``false_winners``, the count of significant winners among pairs of forms that both
        contain it).
    """
    truths = paper_truths() if truths is None else truths
    rng = np.random.default_rng(seed)
    models = list(models)
    out = []
    for tname, dist in truths.items():
        others = [m for m in models if m != tname]
        dist_ = {o: 0 for o in others}
        ahead = {o: 0 for o in others}
        right = {o: 0 for o in others}
        first = 0
        both = [(a, b) for i, a in enumerate(models) for b in models[i + 1:]
                if (tname, a) in NESTED and (tname, b) in NESTED]
        false_w = 0
        for _ in range(repetitions):
            x = np.asarray(dist.rvs(n, random_state=rng))
            c = compare(x, models, threshold, loo=False, alpha=alpha)
            rank = {r["model"]: r["rank"] for r in c.rows}
            first += c.best == tname
            for o in others:
                p = c.pair(tname, o)
                if p["winner"] is not None:
                    dist_[o] += 1
                    ahead[o] += rank[tname] < rank[o]
                    right[o] += p["winner"] == tname
            false_w += sum(c.pair(a, b)["winner"] is not None for a, b in both)
        for o in others:
            d = dist_[o]
            out.append(dict(truth=tname, other=o, reps=repetitions, distinguishable=d,
                            true_ahead=ahead[o] / d if d else math.nan,
                            vuong_right=right[o] / d if d else math.nan,
                            first=first / repetitions, contained_pairs=len(both),
                            false_winners=false_w))
    return out


# the joint extensions of maxforce.jointext: the paper's joint is the <log xn> extension at
# kappa = 0 (an interior point: Wilks' chi-square with one degree of freedom applies)
NESTED[("joint", "joint-log")] = 1
# the edge mixture with the paper's interior is the combination's at kappa = 0
NESTED[("joint-edge", "joint-log-edge")] = 1
