"""The report's section for :class:`maxforce.paper.Reproduction`: every claim of the source
paper beside the measurement, the paper's table beside both paths, and one figure.

:func:`reproduction_figure` draws from ``Reproduction.to_dict()`` (or the JSON that
``benchmarks/reproduce_paper.py --json`` saves), so a figure is redrawn without rerunning.
"""
from __future__ import annotations

import math

import numpy as np

from . import _figures as figs

__all__ = ["reproduction_figure", "paper_section"]

_HOLDS = {True: "holds", False: "does not hold", None: "no statement"}


def _none_nan(xs):
    return np.array([math.nan if v is None else v for v in xs], float)


def reproduction_figure(d: dict):
    """Four panels from ``Reproduction.to_dict()``: (a) ``N_s(P)`` over the decompression legs
    with its ± 2 s.e. band and both fitted laws (Eq. (35), Fig. result); (b) the coulomb-gap
    density near 0 on the unloading path, measured and from the fitted joint (Fig. probslip);
    (c) the normal multipliers on both paths beside the paper's fits; (d) the pile-up mass
    against P, measured and predicted. Returns the matplotlib figure."""
    with figs.style():
        return _draw(d)


def _draw(d):
    from ..paper import PAPER_TABLE, slip_growth

    plt = figs._plt()
    fig, ax = plt.subplots(2, 2, figsize=(10, 7.6))
    a = ax[0, 0]
    sl = d.get("slips")
    if sl:
        P, m, se = (_none_nan(sl[k]) for k in ("pressure", "mean", "se"))
        a.fill_between(P, m - 2 * se, m + 2 * se, color="C0", alpha=0.25, lw=0, label="mean ± 2 s.e.")
        a.plot(P, m, "o", color="C0", label=f"N_s(P), {sl['legs']} legs")
        Pf = np.geomspace(P.min(), P.max(), 200)
        for law, c in ((sl["power"], "C1"), (sl["log"], "C2")):
            if law["A"] is not None and law["b"] is not None:
                lab = (f"A((Pmax/P)^b - 1)/b, b = {law['b']:.3f} ± {law['b_se']:.3f}"
                       if law["name"] == "power law" else "A log(Pmax/P)")
                a.plot(Pf, law["A"] * slip_growth(Pf, P[0], law["b"] or 0.0), color=c, label=lab)
        a.set_title(f"(a) slip onsets over decompression from P = {P[0]:.3g}")
        a.legend()
    else:
        a.set_title("(a) no slips counted")
    figs.log_axis(a, "x")
    a.set_xlabel("P")
    a.set_ylabel("cumulative slip onsets N_s")
    a = ax[0, 1]
    path = d["paths"].get("unloading") or next(iter(d["paths"].values()))
    rows = path["gap"]["rows"]
    for k, r in enumerate(rows):
        e = np.asarray(r["edges"], float)
        c = 0.5 * (e[1:] + e[:-1])
        a.step(c, _none_nan(r["hist"]), where="mid", color=f"C{k}", label=f"P = {r['pressure']:.3g}")
        a.plot(c, _none_nan(r["pdf_pred"]), "--", color=f"C{k}", lw=1)
    figs.log_axis(a, "y")
    a.set_xlabel("y = (Ft - mu Fn)/<Ft>")
    a.set_ylabel("density")
    a.set_title(f"(b) coulomb gap, {path['path']} (dashed: fitted joint)")
    a.legend()
    for panel, what in ((ax[1, 0], "multipliers"), (ax[1, 1], "gap")):
        for route, mk in (("loading", "s"), ("unloading", "o")):
            pc = d["paths"].get(route)
            if not pc:
                continue
            face = "none" if route == "loading" else None
            if what == "multipliers":
                rr = [r for r in pc["multipliers"]["rows"] if r["component"] == "normal" and r["la"] is not None]
                for name, col in (("la", "C0"), ("lb", "C3")):
                    panel.errorbar([r["pressure"] for r in rr], [r[name] for r in rr],
                                   yerr=[r[name + "_se"] for r in rr], fmt=mk, color=col,
                                   mfc=face or col, capsize=2, label=f"{name}, {route}")
            else:
                rr = pc["gap"]["rows"]
                pr = [r["pressure"] for r in rr]
                yerr = [2 * max(r["mass_se"], r.get("mass_ens_se") or 0.0) for r in rr]
                panel.errorbar(pr, [r["mass"] for r in rr], yerr=yerr, fmt=mk,
                               color="C0", mfc=face or "C0", capsize=2, label=f"measured, {route}")
                panel.plot(pr, [r["mass_pred"] for r in rr], mk + "--", color="C1", mfc=face or "C1",
                           label=f"fitted joint, {route}")
        figs.log_axis(panel, "x")
        panel.set_xlabel("P")
    a = ax[1, 0]
    top = max(PAPER_TABLE)
    for p_, v in PAPER_TABLE.items():
        a.plot([p_, p_], v["normal"], "k*", ms=9, ls="none", label="the paper" if p_ == top else None)
    a.axhline(0, color="0.6", lw=0.6)
    a.set_ylabel("normal (la, lb)")
    a.set_title("(c) normal multipliers ± s.e.; the paper's fits (*)")
    a.legend(ncol=2)
    a = ax[1, 1]
    a.set_ylabel(f"fraction with -{rows[0]['band']:g} < y <= 0" if rows else "fraction")
    a.set_title("(d) pile-up at the Coulomb limit (± 2 s.e., snapshot-to-snapshot)")
    a.legend()
    fig.suptitle(f"the paper's protocol: N = {d['n']}, {d['legs']} legs"
                 + (f"; {d['machine']}" if d.get("machine") else ""), fontsize=9)
    fig.tight_layout()
    return fig


def paper_section(page, out, entries):
    """The claims beside the measurement, the paper's table, and the figure."""
    page.section("paper", "The paper's claims")
    for k, (lab, rep) in enumerate(entries):
        key = f"paper/{k}"
        page.sub(lab or f"the paper's protocol: N = {rep.n}, {rep.legs} independent legs")
        page.para(f"{page.num(f'{key}/legs', rep.legs)} independent packings of "
                  f"{page.num(f'{key}/disks', rep.n)} disks"
                  + (f", {page.num(f'{key}/wall_time', rep.wall_time, 3)} s wall" if rep.wall_time else "")
                  + ". Claims are decided on the unloading path (the paper's decompression leg); "
                    "each row says its criterion.")
        rows = []
        for i, v in enumerate(rep.verdicts()):
            page.numbers[f"{key}/verdict/{i}/holds"] = v.holds
            rows.append([v.claim, v.paper, v.measured, _HOLDS[v.holds], v.criterion])
        page.table(["claim", "the paper", "measured", "verdict", "criterion"], rows)
        page.para("The paper's fitted multipliers beside the measured ones on each path:")
        page.table(["P", "component", "the paper"] + [f"{p} (la, lb)" for p in rep.paths],
                   _table_rows(page, key, rep))
        figs.save(reproduction_figure(rep.to_dict()), out, f"paper-{k}")
        page.figure(f"paper-{k}", "N_s(P) with its band and both fitted laws; the coulomb gap near 0; "
                    "the normal multipliers beside the paper's; the pile-up against P")


def _table_rows(page, key, rep):
    from ..paper import PAPER_TABLE

    rows = []
    for P, comps in PAPER_TABLE.items():
        for comp, (la, lb) in comps.items():
            line = [f"{P:g}", comp, f"({la}, {lb})"]
            for name, pc in rep.paths.items():
                r = pc.multipliers.at(P, comp)
                if r is None:
                    line.append("not measured")
                elif r.reason:
                    line.append(f"no maxent marginal (CV {r.cv:.3f})")
                else:
                    k2 = f"{key}/{name}/{P:g}/{comp}"
                    line.append(f"({page.num(k2 + '/la', r.la, 3, r.la_se)}, "
                                f"{page.num(k2 + '/lb', r.lb, 3, r.lb_se)})")
            rows.append(line)
    return rows
