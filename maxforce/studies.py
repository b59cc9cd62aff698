r"""Studies of the model comparison: the recovery study and its true laws.

:func:`recovery` draws data from each true form and ranks the candidates with
:func:`maxforce.compare` (the MLE path: AIC and the Vuong tests); :func:`paper_truths` are
its true laws, one per form, each the form's maximum-likelihood approximation to the
paper's fit of the normal forces (Fig. 5 of V. S. Akella, M. M. Bandi, H. G. E. Hentschel,
I. Procaccia and S. Roy, *Force Distributions in Frictional Granular Media*). The results
are in docs/compare.md (benchmarks/compare_recovery.py).
"""
from __future__ import annotations

import math

import numpy as np

from . import families as _fam
from .comparison import BOOTSTRAP, DEFAULT_MODELS, NESTED, compare
from .marginal import maxent_marginal
from .paper.numbers import EXPERIMENT_TABLE

__all__ = ["recovery", "paper_truths"]


def paper_truths(n=50_000, seed=0, forms=("exponential", "q-model", "radjai-roux", "blair")):
    """The recovery study's true laws, one frozen distribution per form (mean force 1).

    The maxent marginal is the paper's fit of the normal forces (Fig. 5, upper panel:
    ``lambda_n = -0.65, lambda_nn = 0.58``); the paper fits no other form, so each of the
    others is its maximum-likelihood approximation to that law (the pseudo-true parameters,
    fitted to ``n`` draws from it): the laws a user would meet when these forms compete on
    the paper's data.
    """
    ref = maxent_marginal(*EXPERIMENT_TABLE[(0.4, 76.0)]["normal"])
    x = np.asarray(ref.rvs(n, random_state=np.random.default_rng(seed)))
    out = {"maxent": ref}
    for name in forms:
        out[name] = _fam.get(name).fit(x).dist
    return out


def recovery(truths=None, models=DEFAULT_MODELS, *, n=2000, repetitions=100, alpha=0.05,
             threshold=None, seed=None, bootstrap=BOOTSTRAP):
    """The recovery study: data from each true form, ranked by :func:`compare` (MLE path).

    Parameters
    ----------
    truths : dict, optional
        ``{form name: frozen distribution}`` (default :func:`paper_truths`).
    models, n, repetitions, alpha, threshold, seed
        The candidates, sample size, repetitions per true form, Vuong level, window, seed.
    bootstrap : int
        Replicates of :func:`compare`'s bootstrap. Without a threshold it is pivotal (the
        sub-form is the exponential, a scale family): drawn once, on the first data set, and
        reused for every other (the same draws :func:`compare` would make on each).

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
        contain it, and in ``omega2_rejections`` how often their variance test rejected:
        its size, out of ``contained_tested`` pair-repetitions); ``test`` and ``reference`` of the pair (in the last repetition that
        tested it); ``untested``: the repetitions where the pair was not tested because
        :func:`compare` left one of its forms out of the ranking (an uncertified optimum,
        ``Comparison.excluded``; e.g. Radjai–Roux on exponential data, whose supremum is the
        limit break -> 0), and ``excluded``: ``{form: repetitions}`` left out. The counts
        above are over the tested repetitions (``reps - untested``); ``first`` is over all.
    """
    truths = paper_truths() if truths is None else truths
    rng = np.random.default_rng(seed)
    models = list(models)
    out = []
    boot = bootstrap
    for tname, dist in truths.items():
        others = [m for m in models if m != tname]
        dist_ = {o: 0 for o in others}
        ahead = {o: 0 for o in others}
        right = {o: 0 for o in others}
        first = 0
        both = [(a, b) for i, a in enumerate(models) for b in models[i + 1:]
                if (tname, a) in NESTED and (tname, b) in NESTED]
        false_w = var_rej = both_tested = 0
        untested = {o: 0 for o in others}
        last = {}
        excluded = {}
        for _ in range(repetitions):
            x = np.asarray(dist.rvs(n, random_state=rng))
            c = compare(x, models, threshold, loo=False, alpha=alpha, bootstrap=boot,
                        gof=0)   # the study scores the ranking; no fit test needed
            if threshold is None and not c.excluded:   # a null for every form: reusable
                boot = c.null
            out_ = set(c.excluded)
            for m in out_:
                excluded[m] = excluded.get(m, 0) + 1
            rank = {r["model"]: r["rank"] for r in c.rows}
            first += c.best == tname
            for o in others:
                if tname in out_ or o in out_:
                    untested[o] += 1
                    continue
                p = last[o] = c.pair(tname, o)
                if p["winner"] is not None:
                    dist_[o] += 1
                    ahead[o] += rank[tname] < rank[o]
                    right[o] += p["winner"] == tname
            tested = [(a, b) for a, b in both if a not in out_ and b not in out_]
            both_tested += len(tested)
            false_w += sum(c.pair(a, b)["winner"] is not None for a, b in tested)
            var_rej += sum((c.pair(a, b).get("omega2_p") or 1.0) < alpha for a, b in tested)
        for o in others:
            d = dist_[o]
            p = last.get(o, {"test": None, "reference": None})
            out.append(dict(truth=tname, other=o, test=p["test"], reference=p["reference"],
                            reps=repetitions, untested=untested[o], excluded=dict(excluded),
                            distinguishable=d,
                            true_ahead=ahead[o] / d if d else math.nan,
                            vuong_right=right[o] / d if d else math.nan,
                            first=first / repetitions, contained_pairs=len(both),
                            false_winners=false_w, omega2_rejections=var_rej,
                            contained_tested=both_tested))
    return out
