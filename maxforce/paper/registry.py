r"""The paper's claims judged: a registry in which each claim owns its fixed criterion, the
reason for it, and the judge that applies it to a reproduction.

A claim is registered once, with :func:`claim`; :func:`verdicts` applies every registered
claim in order. Judges read the plain form of a :class:`~maxforce.paper.Reproduction`
(``Reproduction.to_dict()``, the JSON that ``benchmarks/reproduce_paper.py --json`` saves),
so a saved reproduction is judged again without rerunning; a judge that needs a number the
saved form lacks (a reproduction made before its criterion) says so and makes no statement.

The criteria were fixed before the runs they judge (docs/science.md gives each with its
reason and the counter-data test on which it must not say "holds"). Claims are decided on the
unloading path (the paper's decompression leg) unless the claim is about the two paths.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from scipy import special, stats

from ..errors import ArgumentError
from .claims import _Result
from .criteria import equivalence, weighted_trend
from .numbers import PAPER_TABLE

__all__ = [
    "ALPHA",
    "P2_MARGIN",
    "MIN_STEPS_BELOW_PMAX",
    "SLIP_B_PRECISION",
    "Verdict",
    "Claim",
    "CLAIMS",
    "claim",
    "verdicts",
]

#: The level of every test below (two-sided where a difference is the claim, one-sided
#: where a direction is).
ALPHA = 0.05
#: ``P2(0, 0; P) ~ P^k``: ``k`` within this of -2 is "like 1/P^2" (a factor 309^0.1 = 1.8 in
#: the normalized ``p2(0,0)`` over the paper's 0.27 to 83.5).
P2_MARGIN = 0.1
#: N_s(P): decompression stages needed between P_max and the lowest pressure.
MIN_STEPS_BELOW_PMAX = 8
#: N_s(P): the power-law exponent must be measured to this s.e. for a statement.
SLIP_B_PRECISION = 0.1

_Z2 = float(special.ndtri(1 - ALPHA / 2))   # 1.96
_Z1 = float(special.ndtri(1 - ALPHA))       # 1.645


@dataclass(frozen=True)
class Verdict(_Result):
    """One claim of the paper beside what was measured.

    ``holds``: ``True``/``False`` where the measurement decides at the stated criterion,
    ``None`` where it cannot (no maxent marginal, too few stages, a number the saved
    reproduction lacks); ``criterion`` says how it was decided, ``reason`` why that way;
    ``key`` the registered claim it comes from."""

    claim: str
    paper: str
    measured: str
    holds: bool | None
    criterion: str
    key: str = ""
    reason: str = ""


@dataclass(frozen=True)
class Claim:
    """A registered claim: ``key``, its title, what ``paper`` says, the fixed ``criterion``
    and its ``reason``, the ``counter`` data it is tested against (a test name), and
    ``judge(claim, d) -> list[Verdict]`` on ``d = Reproduction.to_dict()``."""

    key: str
    title: str
    paper: str
    criterion: str
    reason: str
    judge: Callable
    counter: str = ""

    def verdict(self, measured: str, holds, *, title: str | None = None, paper: str | None = None,
                criterion: str | None = None) -> Verdict:
        """A :class:`Verdict` of this claim (title, paper and criterion default to the claim's)."""
        return Verdict(title or self.title, paper or self.paper, measured,
                       None if holds is None else bool(holds), criterion or self.criterion, self.key,
                       self.reason)


#: Every registered claim, in the order of registration (the order of the verdicts).
CLAIMS: dict = {}


def claim(key: str, *, title: str, paper: str, criterion: str, reason: str, counter: str = ""):
    """Register ``judge(claim, d)`` as the claim ``key`` (a decorator); a key is registered once."""
    def deco(judge):
        if key in CLAIMS:
            raise ArgumentError("maxforce.paper.claim", "key", key,
                                "a claim key not yet registered (each claim is registered once)",
                                message=f"claim {key!r} is already registered; give another key")
        CLAIMS[key] = Claim(key, title, paper, criterion, reason, judge, counter)
        return judge
    return deco


def verdicts(rep) -> list:
    """Every registered claim judged on a :class:`~maxforce.paper.Reproduction` (or its
    ``to_dict()``); a list of :class:`Verdict`."""
    d = rep if isinstance(rep, dict) else rep.to_dict()
    out = []
    for c in CLAIMS.values():
        got = c.judge(c, d)
        out += [got] if isinstance(got, Verdict) else list(got or ())
    return out


# --------------------------------------------------------------------------- reading the plain form
def _x(v) -> float:
    return math.nan if v is None else float(v)


def _larger(se, ens) -> float:
    """The larger of a pooled s.e. and a snapshot-to-snapshot one (a missing one is ignored)."""
    se, ens = _x(se), _x(ens)
    return max(se if math.isfinite(se) else 0.0, ens if math.isfinite(ens) else 0.0) or math.nan


def _rows(pc, table) -> list:
    """The rows of one table of a path's plain form (``[]`` where it is missing)."""
    return list(((pc or {}).get(table) or {}).get("rows") or ())


def _path(d, name="unloading"):
    paths = d.get("paths") or {}
    return paths.get(name) or (next(iter(paths.values())) if paths and name == "unloading" else None)


def _top(d) -> float:
    """The top pressure: where the loading path ends (the loading top)."""
    rows = []
    for pc in (d.get("paths") or {}).values():
        for tab in ("multipliers", "gap", "correlation"):
            rows += [_x(r["pressure"]) for r in ((pc.get(tab) or {}).get("rows") or ())]
    return max(rows) if rows else math.nan


def _decompression(rows, top, rtol=0.05):
    """Rows of the unloading path measured below the loading top (the decompression stages)."""
    return sorted((r for r in rows if _x(r["pressure"]) < top * (1 - rtol)), key=lambda r: -_x(r["pressure"]))


def _f(v, e=None, d=3):
    v = _x(v)
    if not math.isfinite(v):
        return "n/a"
    e = None if e is None else _x(e)
    return f"{v:.{d}f}" + (f" ± {e:.2g}" if e is not None and math.isfinite(e) else "")


def _printed(v: float) -> float:
    """Half a unit of the last digit the paper printed ``v`` with (0.69 -> 0.005, 0.1 -> 0.05)."""
    txt = repr(float(v))
    return 0.5 * 10.0 ** -(len(txt.split(".")[1]) if "." in txt else 0)


def _agrees(x, e, v) -> bool:
    """``x ± e`` agrees with the paper's printed ``v``: within 2 e plus ``v``'s rounding."""
    return abs(x - v) <= 2 * e + _printed(v)


def _errors(r) -> tuple[float, float]:
    return _larger(r["la_se"], r["la_ens_se"]), _larger(r["lb_se"], r["lb_ens_se"])


def _log(p):
    return math.log(_x(p))


# --------------------------------------------------------------------------- 1. the lost maximum
@claim("maximum", title="the normal pdf loses its maximum at low P",
       paper="a maximum at high P, none at P = 0.27 (Figs. comsim1, low)",
       criterion=("along the decompression stages (below the loading top): the normal la rises as P "
                  "falls (weighted slope of la on log P < 0, one-sided 5 %), the highest decompression "
                  "stage has la < 0 and the lowest la > 0 (each by 1.645 of the larger of pooled and "
                  "snapshot-to-snapshot s.e.); does not hold if the lowest stage keeps a maximum "
                  "(la < 0 by that margin) or la falls as P falls; otherwise no statement"),
       reason=("endpoints that pair the loading top with the unloading bottom mix pressure with "
               "history (the first unloading step changes la by ~0.6 at P = 20); a trend within the "
               "decompression leg is the paper's statement"),
       counter="tests/test_verdicts.py::test_maximum_kept_does_not_hold")
def _maximum(c, d):
    pc = _path(d)
    if pc is None:
        return []
    rows = _decompression([r for r in _rows(pc, "multipliers") if r["component"] == "normal"
                           and r["la"] is not None], _top(d))
    if len(rows) < 2:
        return [c.verdict(f"{len(rows)} decompression stage(s) with a normal fit: no trend", None)]
    P = [_log(r["pressure"]) for r in rows]
    la = [_x(r["la"]) for r in rows]
    err = [_errors(r)[0] for r in rows]
    t = weighted_trend(P, la, err)
    hi, lo = rows[0], rows[-1]
    e_hi, e_lo = err[0], err[-1]
    meas = (f"la along decompression: " + ", ".join(f"{_x(r['pressure']):.3g}: {_f(r['la'], e, 2)}"
                                                  for r, e in zip(rows, err))
            + f"; slope d la/d log P = {_f(t.slope, t.se)}")
    has_max = _x(hi["la"]) < -_Z1 * e_hi
    lost = _x(lo["la"]) > _Z1 * e_lo
    kept = _x(lo["la"]) < -_Z1 * e_lo
    if kept or (math.isfinite(t.se) and t.slope - _Z1 * t.se > 0):
        return [c.verdict(meas, False)]
    if has_max and lost and t.slope + _Z1 * t.se < 0:
        return [c.verdict(meas, True)]
    return [c.verdict(meas, None)]


# --------------------------------------------------------------------------- 2. tangential limit
@claim("tangential-limit", title="the tangential multipliers go to (0.97, 0.01)",
       paper="(0.97, 0.01) at P = 0.27 (Fig. low)",
       criterion=("both multipliers at the lowest pressure within 2 s.e. (the larger of pooled and "
                  "snapshot-to-snapshot) plus half the last digit the paper printed"),
       reason="the paper prints two digits; the larger error carries the correlations within a packing",
       counter="tests/test_verdicts.py::test_table_verdicts_can_fail")
def _tangential(c, d):
    pc = _path(d)
    rows = sorted((r for r in _rows(pc, "multipliers") if r["component"] == "tangential"),
                  key=lambda r: _x(r["pressure"])) if pc else []
    if not rows:
        return []
    r = rows[0]
    if r.get("reason"):
        return [c.verdict(f"P = {_x(r['pressure']):.3g}: no maxent marginal exists (CV = {_x(r['cv']):.3f} >= 1)",
                          None)]
    ea, eb = _errors(r)
    ok = _agrees(_x(r["la"]), ea, 0.97) and _agrees(_x(r["lb"]), eb, 0.01)
    return [c.verdict(f"P = {_x(r['pressure']):.3g}: ({_f(r['la'], ea)}, {_f(r['lb'], eb)}), "
                      f"CV = {_x(r['cv']):.3f}", ok)]


# --------------------------------------------------------------------------- 3. <xn xt> beyond the wedge
@claim("xnxt", title="<xn xt> is never 1: the forces are correlated",
       paper="<xn xt> != 1 at every P (Eq. DlnZc)",
       criterion=("at every pressure of the unloading path, <xn xt> - <xn^2> (the excess over "
                  "1 + CV_n^2, the wedge's own value) has a 95 % interval, with the larger of pooled "
                  "and snapshot-to-snapshot s.e., that excludes 0"),
       reason=("Ft = mu Fn U with U independent of Fn (the wedge alone, no correlation of the ratio "
               "with Fn) gives <xn xt> = 1 + CV_n^2 > 1, so '<xn xt> != 1' cannot fail; the excess "
               "over 1 + CV_n^2 can"),
       counter="tests/test_verdicts.py::test_xnxt_wedge_null_does_not_hold")
def _xnxt(c, d):
    pc = _path(d)
    rows = _rows(pc, "correlation") if pc else []
    if not rows:
        return []
    if any(r.get("excess") is None for r in rows):
        # an older saved form: the point values from <xn xt> and the normal CV, without an error
        cv = {round(_x(r["pressure"]), 6): _x(r["cv"]) for r in _rows(pc, "multipliers")
              if r["component"] == "normal"}
        pts = [f"{_x(r['pressure']):.3g}: {_f(r['xnxt'])} vs 1 + CV^2 = "
               f"{1 + cv.get(round(_x(r['pressure']), 6), math.nan) ** 2:.3f}" for r in rows]
        return [c.verdict("; ".join(pts) + " (the saved reproduction has no error of <xn xt> - <xn^2>: "
                          "made before this criterion; rerun)", None)]
    cells, ok = [], []
    for r in rows:
        e = _larger(r["excess_se"], r.get("excess_ens_se"))
        cells.append(f"{_x(r['pressure']):.3g}: {_f(r['xnxt'])} vs 1 + CV^2 = {_f(r['xnxt_wedge'])}, "
                     f"excess {_f(r['excess'], e)}")
        ok.append(math.isfinite(e) and abs(_x(r["excess"])) > _Z2 * e)
    return [c.verdict("; ".join(cells), all(ok))]


# --------------------------------------------------------------------------- 4. lc nonzero
@claim("lc", title="lc is weak in P but clearly nonzero",
       paper="lc nonzero at every P (Eq. lmcorr)",
       criterion=("at every pressure of the unloading path: the likelihood-ratio test of lc = 0 in "
                  "the joint rejects at 5 %, its law from a parametric bootstrap (19 replicates from "
                  "the lc = 0 maximum-likelihood member: reject when the data's LR exceeds all 19), "
                  "and, with 3 or more snapshots, the per-snapshot lc's mean differs from 0 by a "
                  "two-sided t-test at 5 %"),
       reason=("the packings' joint fits lie on the domain's face lnn = 0, where the face's s.e. "
               "and Wilks' chi-square(1) are not the data's; the bootstrap draws from the null "
               "member itself, and the t-test over snapshots carries the correlations between "
               "contacts of one packing that the pooled likelihood ignores"),
       counter="tests/test_verdicts.py::test_lc_zero_data_do_not_hold")
def _lc(c, d):
    pc = _path(d)
    rows = _rows(pc, "correlation") if pc else []
    if not rows:
        return []
    if any(not r.get("lc_replicates") for r in rows):
        return [c.verdict("lc: " + ", ".join(f"{_x(r['pressure']):.3g}: {_f(r['lc'], r['lc_se'])}"
                                             f"{' (boundary)' if r['on_boundary'] else ''}" for r in rows)
                          + "; no likelihood-ratio test in this reproduction (made before the criterion, "
                            "or lc_test=0): rerun", None)]
    cells, ok = [], []
    for r in rows:
        rej = _x(r["lc_p"]) <= ALPHA
        legs = int(r.get("lc_legs") or 0)
        txt = (f"{_x(r['pressure']):.3g}: lc {_f(r['lc'])}{' (boundary)' if r['on_boundary'] else ''}, "
               f"LR {_x(r['lc_lr']):.3g}, bootstrap p = {_x(r['lc_p']):.2g}")
        if legs >= 3:
            m, se = _x(r["lc_ens_mean"]), _x(r["lc_ens_se"])
            tcrit = float(stats.t.ppf(1 - ALPHA / 2, legs - 1))
            leg_ok = math.isfinite(se) and se > 0 and abs(m) > tcrit * se
            txt += f", per snapshot {_f(m, se)} ({legs})"
            rej = rej and leg_ok
        cells.append(txt)
        ok.append(rej)
    return [c.verdict("; ".join(cells), all(ok))]


# --------------------------------------------------------------------------- 5. P2(0,0) ~ 1/P^2
@claim("origin", title="P2(0, 0; P) grows like 1/P^2",
       paper="P2(0,0;P) ~ 1/P^2",
       criterion=(f"equivalence: the exponent k of P2(0,0) ~ P^k (force units) within {P2_MARGIN} of -2 by "
                  "two one-sided tests at 5 % (its 90 % interval inside -2 ± margin: holds; wholly "
                  "outside: does not hold; else no statement); each pressure weighted by the larger of "
                  "pooled and snapshot-to-snapshot s.e., a boundary fit by its snapshot-to-snapshot s.e. "
                  "alone (left out without one); 3 or more pressures; the model-free estimate beside it"),
       reason=("-2 is what mean forces ~ P give with an unchanging normalized p2(0,0), so 'is -2 "
               "inside the interval' holds more easily the noisier the data; an equivalence margin "
               "states how close is 'like'. A boundary fit's pooled s.e. is the face's"),
       counter="tests/test_verdicts.py::test_origin_exponent_far_from_minus_two_does_not_hold")
def _origin(c, d):
    pc = _path(d)
    o = pc.get("origin") if pc else None
    if not o:
        return []
    if o.get("err") is None:
        return [c.verdict(f"exponent {_f(o['k'], o['k_se'])}: the saved reproduction lacks the "
                          "snapshot-to-snapshot errors (made before this criterion); rerun", None)]
    used = int(sum(bool(u) for u in (o.get("used") or ())))
    free = (f"; model-free (corner {_x(o['h']):g}): exponent {_f(o['k_free'], o['k_free_se'])}"
            if o.get("k_free") is not None else "")
    nb = sum(bool(b) for b in (o.get("on_boundary") or ()))
    meas = (f"exponent {_f(o['k'], o['k_se'])} over {used} pressures ({nb} boundary fits weighted by "
            f"their snapshot-to-snapshot s.e.){free}")
    if used < 3:
        return [c.verdict(meas + "; fewer than 3 pressures with an error", None)]
    return [c.verdict(meas, equivalence(_x(o["k"]), _x(o["k_se"]), -2.0, P2_MARGIN, ALPHA))]


# --------------------------------------------------------------------------- 6. the pile-up
@claim("pile-up", title="P(Y) piles up at Y = 0 as P falls",
       paper="a growing peak at Y = 0 as P falls (Figs. singplot, probslip)",
       criterion=("along the decompression stages (below the loading top), the mass within the band "
                  "below Y = 0 rises as P falls: weighted slope of the mass on log P < 0 at one-sided 5 % "
                  "(errors: the larger of binomial and snapshot-to-snapshot); 3 or more stages; "
                  "otherwise does not hold"),
       reason=("the loading top against the unloading bottom (the former criterion) mixes the first "
               "unloading step, which makes most of the pile-up, with the fall of pressure"),
       counter="tests/test_verdicts.py::test_pile_up_only_at_first_unloading_step_does_not_hold")
def _pile_up(c, d):
    pc = _path(d)
    if pc is None:
        return []
    rows = _decompression(_rows(pc, "gap"), _top(d))
    if len(rows) < 3:
        return [c.verdict(f"{len(rows)} decompression stage(s): no trend (need 3)", None)]
    err = [_larger(r["mass_se"], r.get("mass_ens_se")) for r in rows]
    t = weighted_trend([_log(r["pressure"]) for r in rows], [_x(r["mass"]) for r in rows], err)
    meas = (f"mass within {_x(rows[0]['band']):g} <Ft> of the limit along decompression: "
            + ", ".join(f"{_x(r['pressure']):.3g}: {_f(r['mass'], e, 4)}" for r, e in zip(rows, err))
            + f"; slope per unit log P {_f(t.slope, t.se, 4)}")
    return [c.verdict(meas, math.isfinite(t.se) and t.slope + _Z1 * t.se < 0)]


# --------------------------------------------------------------------------- 7. pressure, not history
def _slope_on(rows, key, errf):
    rows = [r for r in rows if r.get(key) is not None]
    return weighted_trend([_log(r["pressure"]) for r in rows], [_x(r[key]) for r in rows],
                          [errf(r) for r in rows]), rows


@claim("pressure-not-history", title="the changes come with pressure, not with unloading",
       paper="the pile-up and the lost maximum are effects of low pressure",
       criterion=("on the loading path (states reached by compression, with the loading top), the "
                  "pile-up mass and the normal la rise as P falls (weighted slope on log P < 0, "
                  "one-sided 5 %), each judged alone; needs 2 or more loading states spanning a "
                  "factor 4 in P; the loading-to-unloading difference at equal P is shown beside it"),
       reason=("on the unloading path pressure and history change together; only states reached "
               "by loading tell a change with pressure from one with unloading"),
       counter="tests/test_verdicts.py::test_history_only_change_does_not_hold")
def _history(c, d):
    load, unl = _path(d, "loading"), _path(d, "unloading")
    if load is None:
        return []
    out = []
    for what, tab, key, errf in (
            ("pile-up", "gap", "mass", lambda r: _larger(r["mass_se"], r.get("mass_ens_se"))),
            ("normal la", "multipliers", "la", lambda r: _errors(r)[0])):
        rows = _rows(load, tab)
        if tab == "multipliers":
            rows = [r for r in rows if r["component"] == "normal"]
        t, rows = _slope_on(rows, key, errf)
        title = f"the {what} comes with pressure (loading path), not with unloading"
        P = [_x(r["pressure"]) for r in rows]
        if len(rows) < 2 or max(P) / min(P) < 4:
            out.append(c.verdict(f"{len(rows)} loading state(s) ({', '.join(f'{p:.3g}' for p in P)}): "
                                 "too few or too close to tell pressure from history", None, title=title))
            continue
        diffs = []
        if unl is not None:
            urows = _rows(unl, tab) if tab == "gap" else [r for r in _rows(unl, tab) if r["component"] == "normal"]
            for r in rows:
                u = next((q for q in urows if abs(_x(q["pressure"]) / _x(r["pressure"]) - 1) <= 0.05
                          and q.get(key) is not None), None)
                if u is not None and abs(_x(r["pressure"]) - _top(d)) > 0.05 * _top(d):
                    diffs.append(f"{_x(r['pressure']):.3g}: {_f(_x(u[key]) - _x(r[key]), math.hypot(errf(u), errf(r)), 3)}")
        meas = (f"{what} on loading: " + ", ".join(f"{_x(r['pressure']):.3g}: {_f(r[key], errf(r), 3)}"
                                                  for r in rows)
                + f"; slope per unit log P {_f(t.slope, t.se, 4)}"
                + (f"; unloading minus loading at equal P: {'; '.join(diffs)}" if diffs else ""))
        out.append(c.verdict(meas, math.isfinite(t.se) and t.slope + _Z1 * t.se < 0, title=title))
    return out


# --------------------------------------------------------------------------- 8. N_s(P)
@claim("slips", title="N_s(P) diverges (apparently) as P -> 0",
       paper="an apparent divergence of N_s as P -> 0 (Fig. result, 10 legs, P_max = 35.4, N = 4000)",
       criterion=(f"at least {MIN_STEPS_BELOW_PMAX} decompression stages below P_max; N_s grows at every "
                  "step; the law A((Pmax/P)^b - 1)/b fitted to the increments (b = 0: the logarithm, "
                  "which diverges too) has b + 1.645 s.e. >= 0 (no convergent law, b < 0, at one-sided "
                  f"5 %), with its s.e. (Birge-inflated by the fit's chi2) at most {SLIP_B_PRECISION}; "
                  "does not hold if N_s stops growing or b < 0 at that level; N_s/N beside it"),
       reason=("any b >= 0 diverges as P -> 0 (b = 0 logarithmically), so a logarithm preferred over "
               "a power law (the former criterion's 'fails') is a divergence; only a convergent law, "
               "b < 0, refutes it, and that needs steps fine enough toward 0 to measure b"),
       counter="tests/test_verdicts.py::test_convergent_slips_do_not_hold")
def _slips(c, d):
    sl = d.get("slips")
    if not sl:
        return [c.verdict(f"no slips counted: {d.get('note', '')}", None)] if d.get("paths") else []
    P = [_x(p) for p in sl["pressure"]]
    mean = [_x(m) for m in sl["mean"]]
    n = _x(d.get("n"))
    steps = len(P) - 1
    pw = sl["power"]
    b, bse = _x(pw["b"]), _x(pw["b_se"])
    chi2, dof = _x(pw["chi2"]), int(pw["dof"] or 0)
    if math.isfinite(bse) and dof > 0 and chi2 > dof:
        bse *= math.sqrt(chi2 / dof)
    grows = all(b2 > a for a, b2 in zip(mean, mean[1:]))
    meas = (f"N_s({P[-1]:.3g}) = {mean[-1]:.4g} over {sl['legs']} legs from P_max = {P[0]:.3g}, "
            f"N_s/N = {mean[-1] / n:.3g}; {steps} stages below P_max; b = {_f(b, bse)} (Birge-inflated)")
    if not grows:
        return [c.verdict(meas + "; N_s does not grow at every step", False)]
    if steps < MIN_STEPS_BELOW_PMAX:
        return [c.verdict(meas + f"; fewer than {MIN_STEPS_BELOW_PMAX} stages: too coarse", None)]
    if not math.isfinite(bse) or bse > SLIP_B_PRECISION:
        return [c.verdict(meas + f"; b not measured to {SLIP_B_PRECISION}", None)]
    return [c.verdict(meas, b + _Z1 * bse >= 0)]


# --------------------------------------------------------------------------- 9. the paper's table
@claim("table", title="the paper's fitted multipliers", paper="Figs. comsim1, comsim2, low",
       criterion=("both multipliers within 2 s.e. (the larger of pooled and snapshot-to-snapshot) "
                  "plus half the last digit the paper printed, on either path"),
       reason="the paper prints two digits and does not say which path its states were reached by",
       counter="tests/test_verdicts.py::test_table_verdicts_can_fail")
def _table(c, d):
    out = []
    paths = d.get("paths") or {}
    for P, comps in PAPER_TABLE.items():
        for comp, (la, lb) in comps.items():
            cells, agree, any_fit = [], [], False
            for name, pc in paths.items():
                rows = [r for r in _rows(pc, "multipliers") if r["component"] == comp
                        and abs(_x(r["pressure"]) / P - 1) <= 0.05]
                if not rows:
                    continue
                r = min(rows, key=lambda r: abs(math.log(_x(r["pressure"]) / P)))
                if r.get("reason"):
                    cells.append(f"{name}: no maxent marginal (CV {_x(r['cv']):.3f})")
                    continue
                any_fit = True
                ea, eb = _errors(r)
                cells.append(f"{name}: ({_f(r['la'], ea, 2)}, {_f(r['lb'], eb, 2)})")
                if _agrees(_x(r["la"]), ea, la) and _agrees(_x(r["lb"]), eb, lb):
                    agree.append(name)
            if not cells:
                continue
            meas = "; ".join(cells) + (f" — consistent with {' and '.join(agree)}" if agree
                                       else " — agrees with neither path")
            out.append(c.verdict(meas, bool(agree) if any_fit else None, title=f"fit at P = {P:g}, {comp}",
                                 paper=f"(la, lb) = ({la}, {lb})"))
    return out
