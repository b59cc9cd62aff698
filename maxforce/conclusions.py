r"""What the results say, in plain sentences with their numbers.

:func:`conclusions` reads one result (a :class:`~maxforce.comparison.Comparison`, a marginal
or joint fit, any other fit, a failed fit, a :class:`maxforce.paper.Reproduction`) and
returns :class:`Conclusion` sentences: the best form by LOO (or AIC) and by how much, or
that the data cannot tell the first two apart; whether the best form fits at all (the
goodness-of-fit p-value, :mod:`maxforce.gof`); which joint family the data prefer and what
it means for the paper's claims; each claim's verdict of a reproduction; and, for any
result whose optimum is not certified (:attr:`~maxforce.families.FitResult.optimum_ok`),
that it is not a conclusion. The report opens with them (section "Conclusions").

The rules, fixed here:

* **cannot tell**: the first two ranked forms are not told apart when the LOO difference is
  within :data:`TIE_SE` (2) of its standard error, or Vuong's test of the pair does not
  separate them at the comparison's ``alpha`` (or names the other one); ranked by AIC
  (no LOO), by Vuong's test alone;
* **fits**: the best form is rejected when its goodness-of-fit p-value is below ``alpha``;
* a model left out of the ranking (its optimum not certified) is named with the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["conclusions", "Conclusion", "TIE_SE", "JOINT_MEANING", "pressure_trend"]

#: the LOO difference within this many of its standard errors: the data cannot tell
TIE_SE = 2.0

#: what each joint family is, and what its being preferred means for the paper's joint
#: (Eq. 28: the maximum-entropy density on the wedge with five moment constraints)
JOINT_MEANING = {
    "joint": ("the paper's joint (Eq. 28)",
              "the paper's maximum-entropy joint with its five constraints describes these "
              "contacts: no <log xn> constraint and no mass on the Coulomb edge is needed"),
    "joint-banded": ("the paper's joint (Eq. 28, edge contacts scored by their band)",
                     "the paper's maximum-entropy joint with its five constraints describes "
                     "these contacts: no <log xn> constraint and no mass on the Coulomb edge "
                     "is needed"),
    "joint-log": ("the <log xn> extension of the paper's joint",
                  "the contacts carry a <log xn> constraint the paper's joint lacks: its "
                  "Eq. 28 is not the maximum-entropy law of these data, and its predictions "
                  "built on Eq. 28 (the coulomb gap, the slip count) inherit that"),
    "joint-edge": ("the edge mixture (the paper's joint plus an atom on the Coulomb edge)",
                   "a finite fraction of the contacts sits on the Coulomb edge (sliding), "
                   "which the paper's smooth joint on the wedge cannot hold: its density "
                   "near the edge, and the coulomb-gap and slip predictions from it, miss "
                   "those contacts"),
    "joint-log-edge": ("the edge mixture with the <log xn> interior",
                       "the contacts want both a <log xn> constraint and an atom on the "
                       "Coulomb edge: neither is in the paper's joint (Eq. 28)"),
}


@dataclass(frozen=True)
class Conclusion:
    """One sentence of :func:`conclusions`.

    ``text`` the sentence (numbers in it rounded as shown); ``kind`` what it concludes
    (``"ranking"``, ``"tie"``, ``"gof"``, ``"excluded"``, ``"uncertainty"``, ``"loo"``,
    ``"joint"``, ``"fit"``, ``"claim"``, ``"trend"``); ``subject`` the result's label;
    ``numbers`` the numbers it states at full precision; ``certified`` false where the sentence reports a
    result that is not certified (not a conclusion)."""

    text: str
    kind: str
    subject: str = ""
    numbers: dict = field(default_factory=dict)
    certified: bool = True

    def __post_init__(self):
        # a sentence starts with a capital, unless with a model's name (spelled as registered)
        from .families import available
        first = self.text.split(" ", 1)[0].rstrip(":,")
        if self.text[:1].islower() and first not in available():
            object.__setattr__(self, "text", self.text[0].upper() + self.text[1:])

    def __str__(self):
        return self.text


def _g(v, d=3):
    if v is None:
        return "n/a"
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{d}g}"


def _pre(label):
    return f"{label}: " if label else ""


def conclusions(result, label=None, *, tested=False) -> list:
    """Plain sentences with their numbers from one result (module docstring): a
    :class:`~maxforce.comparison.Comparison`, a :class:`~maxforce.MarginalFit`, a
    :class:`~maxforce.JointFit`, any other :class:`~maxforce.families.FitResult`, a failed
    fit (an exception, or ``{"fit": exception}``), a :class:`maxforce.paper.Reproduction`,
    or a list of them; ``label`` names the result in each sentence; ``tested``: a
    comparison of the forms on the same forces is reported beside a marginal fit (its
    sentence points there instead of saying the form is not tested). Other objects give
    none. Returns a list of :class:`Conclusion`."""
    from .families.base import FitResult
    if isinstance(result, (list, tuple)):
        return [c for r in result for c in conclusions(r, label, tested=tested)]
    if isinstance(result, dict) and "fit" in result:
        return conclusions(result["fit"], result.get("label") or label, tested=tested)
    if isinstance(result, dict):
        return [c for k, v in result.items()
                for c in conclusions(v, str(k) if label is None else f"{label} / {k}")]
    if isinstance(result, BaseException):
        return [_failed(result, label)]
    if hasattr(result, "rows") and hasattr(result, "pairs") and hasattr(result, "ranked_by"):
        return _of_comparison(result, label)
    if hasattr(result, "verdicts") and hasattr(result, "paths"):
        return _of_reproduction(result, label)
    if isinstance(result, FitResult):
        if hasattr(result, "on_boundary") and hasattr(result, "multipliers") \
                and hasattr(result, "mean_ft"):
            return _of_joint_fit(result, label)
        if hasattr(result, "la") and hasattr(result, "self_consistency"):
            return _of_marginal(result, label, tested)
        return _of_fit(result, label)
    return []


# --------------------------------------------------------------------------- comparison
def _name(model):
    return JOINT_MEANING[model][0] if model in JOINT_MEANING else model


def _pair(comp, a, b):
    for p in comp.pairs:
        if {p["a"], p["b"]} == {a, b}:
            return p
    return None


def _p(pv):
    """A p-value as the sentences write it: ``p = 0.0123``, or ``p < 1e-300`` where it
    underflowed to 0 (never "p = 0")."""
    return "p < 1e-300" if pv is not None and float(pv) == 0.0 else f"p = {_g(pv)}"


def _separated(comp, best, second):
    """``(separated, words, p)``: Vuong's test of the pair names ``best``."""
    p = _pair(comp, best, second)
    if p is None:
        return None, "", None
    pv = p.get("p_value")
    test = {"nested": "nested likelihood-ratio", "overlapping": "Vuong (overlapping)",
            "vuong": "Vuong"}.get(p.get("test"), "Vuong")
    if p.get("winner") == best:
        return True, f"{test} test separates them ({_p(pv)})", pv
    if p.get("winner") == second:
        return False, f"but the {test} test favours {second} ({_p(pv)})", pv
    if p.get("test") == "nested":
        return False, (f"the {test} test does not separate them ({_p(pv)}: the smaller "
                       "form suffices)"), pv
    return False, f"the {test} test does not separate them ({_p(pv)})", pv


def _joined(words, sep, within):
    """The Vuong test's words after the LOO gap of a tie: ``, and the ... does not separate
    them``, ``, but the ... favours B``, or, where LOO ties and the test separates them,
    ``, though the ... separates them``; ``; ...`` where LOO separates and the test does
    not."""
    if not words:
        return ""
    if words.startswith("but "):
        return f", {words}"
    if sep is True:
        return f", though the {words}"
    return f", and {words}" if within else f"; {words}"


def _of_comparison(comp, label):
    out = []
    pre = _pre(label)
    rows = [r for r in comp.rows if r.get("ranked", True)]
    by = comp.ranked_by
    if not rows:
        return [Conclusion(f"{pre}no form could be ranked: none has a certified optimum.",
                           "ranking", label or "", certified=False)]
    best = rows[0]["model"]
    nb = dict(n=comp.n)
    if len(rows) == 1:
        out.append(Conclusion(f"{pre}only {_name(best)} could be ranked (n = {comp.n}); there "
                              "is nothing to compare it with.", "ranking", label or "", nb))
    else:
        second = rows[1]["model"]
        sep, words, pv = _separated(comp, best, second)
        if by == "loo":
            d, dse = float(rows[1].get("d_loo", math.nan)), float(rows[1].get("dse", math.nan))
            within = not (d > TIE_SE * dse)
            nums = dict(n=comp.n, d_loo=d, dse=dse, vuong_p=pv)
            gap = f"{_g(d)} ± {_g(dse, 2)} in elpd (LOO)"
            if within or sep is False:
                why = (f"{_name(best)} leads by {gap}, "
                       + (f"within {TIE_SE:g} standard errors" if within else
                          f"{_g(d / dse if dse > 0 else math.inf, 2)} standard errors")
                       + _joined(words, sep, within))
                others = [r["model"] for r in rows[2:]
                          if not float(r.get("d_loo", math.inf)) > TIE_SE * float(r.get("dse", 0.0))]
                out.append(Conclusion(
                    f"{pre}the data cannot tell {_name(best)} from {_name(second)}"
                    + (f" (nor from {', '.join(_name(o) for o in others)})" if others else "")
                    + f": {why} (n = {comp.n}).", "tie", label or "", nums))
            else:
                out.append(Conclusion(
                    f"{pre}the best form by LOO is {_name(best)}, ahead of {_name(second)} by "
                    f"{gap}, {_g(d / dse, 2)} standard errors"
                    + (f"; the {words}" if words else "") + f" (n = {comp.n}).",
                    "ranking", label or "", nums))
        else:
            d = float(rows[1].get("d_aic", math.nan))
            nums = dict(n=comp.n, d_aic=d, vuong_p=pv)
            if sep:
                out.append(Conclusion(
                    f"{pre}the best form by AIC is {_name(best)}, {_g(d)} below {_name(second)}; "
                    f"the {words} (n = {comp.n}; no LOO: ranked by AIC).", "ranking",
                    label or "", nums))
            else:
                out.append(Conclusion(
                    f"{pre}the data cannot tell {_name(best)} from {_name(second)}: AIC "
                    f"{_g(d)} apart and {words or 'no test of the pair'} (n = {comp.n}; no LOO: "
                    "ranked by AIC).", "tie", label or "", nums))
        r0 = rows[0]
        if r0.get("n_bad_k"):
            out.append(Conclusion(
                f"{pre}PSIS-LOO is unreliable for {r0['n_bad_k']} observation(s) of "
                f"{_name(best)} (Pareto k up to {_g(r0.get('pareto_k_max'), 2)}): its LOO "
                "standing rests partly on them.", "loo", label or "",
                dict(n_bad_k=r0["n_bad_k"], pareto_k_max=r0.get("pareto_k_max")), False))
        if r0.get("loo_converged") is False:
            out.append(Conclusion(
                f"{pre}the LOO posterior of {_name(best)} stopped at the step cap "
                f"({_g(r0.get('n_tau'), 3)} autocorrelation times): its elpd rests on few "
                "effective draws.", "loo", label or "", dict(n_tau=r0.get("n_tau")), False))
    unc = rows[0].get("uncertainty")
    if unc == "profile":
        out.append(Conclusion(f"{pre}the errors of {_name(best)} are profile-likelihood "
                              "intervals: the observed information does not apply at its "
                              "optimum (a kink, a flat direction, or a face of its domain).",
                              "uncertainty", label or ""))
    elif unc == "none":
        out.append(Conclusion(f"{pre}{_name(best)} carries no error estimate (its maximum is on "
                              "a face of its domain, where the observed information does not "
                              "apply); its optimum is certified.", "uncertainty", label or ""))
    g = getattr(comp, "gof", {}).get(best)
    if g is not None:
        B = g.replicates - g.failed
        floor = g.p_value <= 1.0 / (B + 1) + 1e-12
        p_txt = f"p <= {_g(g.p_value)}" if floor else f"p = {_g(g.p_value)}"
        nums = dict(gof_p=g.p_value, gof_statistic=g.value, gof_replicates=B)
        if g.rejects(comp.alpha):
            out.append(Conclusion(
                f"{pre}{_name(best)} does not fit these data: the parametric-bootstrap "
                f"{g.name} test rejects it ({g.name.split()[-1]} = {_g(g.value)}, {p_txt}, "
                f"{B} refitted replicates), so even the best of these forms leaves the data "
                "unexplained.", "gof", label or "", nums))
        else:
            out.append(Conclusion(
                f"{pre}{_name(best)} fits: the parametric-bootstrap {g.name} test does not "
                f"reject it ({g.name.split()[-1]} = {_g(g.value)}, {p_txt}, {B} refitted "
                f"replicates, level {_g(comp.alpha)}).", "gof", label or "", nums))
    elif _is_marginal_comparison(comp):
        out.append(Conclusion(f"{pre}whether {_name(best)} fits at all was not tested "
                              "(compare(gof=0)).", "gof", label or "", certified=False))
    for name, why in getattr(comp, "excluded", {}).items():
        out.append(Conclusion(f"{pre}{_name(name)} is left out of the ranking: its optimum is "
                              f"not certified ({why}); it is not a result.", "excluded",
                              label or "", certified=False))
    if best in JOINT_MEANING:
        out += _joint_meaning(comp, rows, best, label)
    return out


def _is_marginal_comparison(comp):
    models = getattr(comp, "models", {}) or {}
    return bool(models) and all(getattr(getattr(m, "fam", None), "base_measure", "force")
                                == "force" for m in models.values())


def _joint_meaning(comp, rows, best, label):
    pre = _pre(label)
    second = rows[1]["model"] if len(rows) > 1 else None
    told = True
    if second is not None:
        if comp.ranked_by == "loo":
            d, dse = float(rows[1].get("d_loo", math.nan)), float(rows[1].get("dse", math.nan))
            told = d > TIE_SE * dse and _separated(comp, best, second)[0] is not False
        else:
            told = bool(_separated(comp, best, second)[0])
    if told:
        return [Conclusion(f"{pre}for the joint, the data prefer {JOINT_MEANING[best][0]}: "
                           f"{JOINT_MEANING[best][1]}.", "joint", label or "")]
    return [Conclusion(f"{pre}for the joint, the data do not choose between "
                       f"{JOINT_MEANING[best][0]} and {_name(second)}: neither the paper's "
                       "joint nor its extension is singled out by these contacts.", "joint",
                       label or "")]


# --------------------------------------------------------------------------- fits
def _failed(e, label):
    reason = getattr(e, "reason", type(e).__name__)
    pre = _pre(label)
    if reason == "cv_too_large":
        cv = (getattr(e, "values", None) or {}).get("cv", getattr(e, "cv", None))
        return Conclusion(f"{pre}no maxent marginal fits: the coefficient of variation "
                          f"{_g(cv, 4)} is at least 1, wider than every member (the exponential "
                          "is the widest): these forces need a heavier-tailed form (compare "
                          "the forms), or, if they pool states at several pressures, a fit of "
                          "each state apart.", "fit", label or "", dict(cv=cv), False)
    return Conclusion(f"{pre}not fitted ({reason}): {e}", "fit", label or "", {}, False)


def _not_certified(fit, label, what):
    note = getattr(fit, "optimum_note", "") or getattr(fit, "message", "")
    return Conclusion(f"{_pre(label)}the {what} is NOT certified ({note}): it is not a result.",
                      "fit", label or "", {}, False)


#: what a marginal fit alone says of whether its form fits (and, ``tested``, where a
#: comparison of the forms at the same pressure says it)
_UNTESTED = ("whether the form fits at all is not tested by this fit (a comparison of the "
             "forms tests it)")
_TESTED = "whether the form fits at all: the comparison of the forms on these forces, above"


def _of_marginal(fit, label, tested=False):
    if not fit.optimum_ok:
        return [_not_certified(fit, label, "maxent marginal fit")]
    se = fit.stderr
    tail = ("a Gaussian tail (lb > 0 by more than 2 standard errors)" if fit.lb > 2 * se[1]
            else "no significant Gaussian tail (lb within 2 standard errors of 0: close to the "
                 "exponential)")
    return [Conclusion(
        f"{_pre(label)}the maxent marginal's maximum-likelihood fit is la = {_g(fit.la)} ± "
        f"{_g(se[0], 2)}, lb = {_g(fit.lb)} ± {_g(se[1], 2)} (n = {fit.n}): {tail}; "
        f"{_TESTED if tested else _UNTESTED}.",
        "fit", label or "",
        dict(la=fit.la, la_se=float(se[0]), lb=fit.lb, lb_se=float(se[1]), n=fit.n))]


def pressure_trend(fits, component="normal"):
    """One sentence on how the maxent marginal changes with the pressure: ``fits`` is a list
    of ``(pressure, MarginalFit)`` of one ``component`` at three or more pressures. Only
    certified fits at finite pressures count. It states ``lb`` (the Gaussian tail's weight,
    dimensionless: ``x = F/<F>``) at the highest and the lowest pressure, their difference
    in standard errors (``z = (lb_hi - lb_lo) / sqrt(se_hi^2 + se_lo^2)``, the two pools
    independent), and in how many steps between neighbouring pressures ``lb`` moves the
    same way. ``|z| <= 2``: ``lb`` does not change beyond its errors. Returns a list of
    :class:`Conclusion` (empty with fewer than three usable fits)."""
    use = sorted(((float(p), f) for p, f in fits
                  if p is not None and math.isfinite(float(p))
                  and getattr(f, "optimum_ok", False) and hasattr(f, "lb")),
                 key=lambda t: -t[0])
    if len(use) < 3:
        return []
    (p_hi, hi), (p_lo, lo) = use[0], use[-1]
    se_hi, se_lo = float(hi.stderr[1]), float(lo.stderr[1])
    d = float(hi.lb - lo.lb)
    z = d / math.hypot(se_hi, se_lo) if (se_hi > 0 or se_lo > 0) else math.inf
    steps = [b.lb - a.lb for (_, a), (_, b) in zip(use, use[1:])]
    same = sum(1 for v in steps if v * -d > 0)
    nums = dict(lb_high=float(hi.lb), lb_high_se=se_hi, p_high=p_hi, lb_low=float(lo.lb),
                lb_low_se=se_lo, p_low=p_lo, z=z, pressures=len(use), steps_same_way=same)
    head = (f"{component} forces at {len(use)} pressures, P = {_g(p_hi)} down to {_g(p_lo)}: "
            f"lb is {_g(hi.lb)} ± {_g(se_hi, 2)} at the highest and {_g(lo.lb)} ± "
            f"{_g(se_lo, 2)} at the lowest")
    if not abs(z) > TIE_SE:
        return [Conclusion(f"{head}, within {TIE_SE:g} standard errors of each other "
                           f"({_g(z, 2)}): the shape of the distribution does not change with "
                           "the pressure beyond its errors.", "trend", component, nums)]
    way = ("weakens as the pressure drops, towards the exponential (lb = 0)" if d > 0 else
           "grows as the pressure drops")
    return [Conclusion(f"{head} ({_g(abs(z), 2)} standard errors apart; lb moves that way in "
                       f"{same} of {len(steps)} steps down in pressure): the Gaussian tail "
                       f"{way}.", "trend", component, nums)]


def _of_joint_fit(fit, label):
    pre = _pre(label)
    if not fit.optimum_ok:
        return [_not_certified(fit, label, "joint fit")]
    if fit.on_boundary:
        return [Conclusion(
            f"{pre}the paper's joint (Eq. 28) does not describe these contacts: its likelihood "
            "maximum lies on the boundary of the family's domain (along xt/xn = "
            f"{_g(fit.direction)}), the data are broader than every member with their moments, "
            f"which are not matched (n = {fit.n}; errors conditional on that face).", "joint",
            label or "", dict(direction=fit.direction, n=fit.n))]
    return [Conclusion(
        f"{pre}the paper's joint (Eq. 28) fits inside its domain and matches the data's five "
        f"moments (n = {fit.n}, wedge slope s = {_g(fit.slope)}); whether the data want more "
        "(a <log xn> constraint, an edge atom) a comparison of the joint families tells.",
        "joint", label or "", dict(n=fit.n, slope=fit.slope))]


def _of_fit(fit, label):
    name = getattr(fit, "family", "") or type(fit).__name__
    if not fit.optimum_ok:
        return [_not_certified(fit, label, f"{name} fit")]
    kind = {"hessian": "errors from the observed information",
            "profile": "errors from profile-likelihood intervals (the observed information "
                       "does not apply at the optimum)",
            "none": "no error estimate"}[fit.uncertainty]
    return [Conclusion(f"{_pre(label)}the {name} fit is certified (n = {fit.n}, log L = "
                       f"{_g(fit.loglike, 7)}); {kind}.", "fit", label or "",
                       dict(n=fit.n, loglike=fit.loglike))]


# --------------------------------------------------------------------------- the paper
_HOLDS = {True: "holds", False: "does not hold", None: "cannot be decided"}


def _of_reproduction(rep, label):
    out = []
    for v in rep.verdicts():
        out.append(Conclusion(
            f"{_pre(label)}the paper's claim \"{v.claim}\" {_HOLDS[v.holds]}: measured "
            f"{v.measured} (the paper: {v.paper}; criterion: {v.criterion}).", "claim",
            label or "", dict(holds=v.holds), v.holds is not None))
    return out
