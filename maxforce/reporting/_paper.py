"""The report's section for :class:`maxforce.paper.Reproduction`: every claim of the source
paper beside the measurement, the paper's table beside both paths, and one figure.

:func:`reproduction_figure` draws from ``Reproduction.to_dict()`` (or the JSON that
``benchmarks/reproduce_paper.py --json`` saves), so a figure is redrawn without rerunning.
"""
from __future__ import annotations

import math

import numpy as np

from . import _figures as figs

__all__ = ["reproduction_figure", "paper_section", "panel", "PANELS"]

_HOLDS = {True: "holds", False: "does not hold", None: "no statement"}


def _none_nan(xs):
    return np.array([math.nan if v is None else v for v in xs], float)


#: The figure's panels, in order: ``(title, draw)`` with ``draw(ax, d) -> bool`` drawing from
#: ``Reproduction.to_dict()`` (``False``: nothing to draw, the panel is left out). Register
#: one with :func:`panel`; the grid is sized to the panels drawn.
PANELS: list = []


def panel(title: str):
    """Register ``draw(ax, d) -> bool`` as a panel of :func:`reproduction_figure`."""
    def deco(draw):
        PANELS.append((title, draw))
        return draw
    return deco


def reproduction_figure(d: dict):
    """The panels of :data:`PANELS` from ``Reproduction.to_dict()``, two per row: ``N_s(P)``
    with its band and both fitted laws (Fig. result); the coulomb-gap density near 0 on the
    unloading path, measured and from the fitted joint (Fig. probslip); the normal
    multipliers on both paths beside the paper's fits; the pile-up against P; ``<xn xt>``
    beside the wedge's own ``1 + CV_n^2``. Returns the matplotlib figure."""
    with figs.style():
        return _draw(d)


def _draw(d):
    plt = figs._plt()
    n = len(PANELS)
    rows = max(1, math.ceil(n / 2))
    fig, ax = plt.subplots(rows, 2, figsize=(10, 3.8 * rows), squeeze=False)
    axes = list(ax.ravel())
    used = 0
    for title, draw in PANELS:
        a = axes[used]
        if draw(a, d):
            a.set_title(f"({chr(ord('a') + used)}) {title}" if not a.get_title() else
                        f"({chr(ord('a') + used)}) {a.get_title()}")
            used += 1
        else:
            a.clear()
    for a in axes[used:]:
        a.set_visible(False)
    fig.suptitle(f"the paper's protocol: N = {d['n']}, {d['legs']} legs"
                 + (f"; {d['machine']}" if d.get("machine") else ""), fontsize=9)
    fig.tight_layout()
    return fig


def _unloading(d):
    return d["paths"].get("unloading") or next(iter(d["paths"].values()))


@panel("slip onsets over decompression")
def _slips_panel(a, d):
    from ..paper import slip_growth

    sl = d.get("slips")
    if not sl:
        return False
    P, m, se = (_none_nan(sl[k]) for k in ("pressure", "mean", "se"))
    a.fill_between(P, m - 2 * se, m + 2 * se, color="C0", alpha=0.25, lw=0, label="mean ± 2 s.e.")
    a.plot(P, m, "o", color="C0", label=f"N_s(P), {sl['legs']} legs")
    Pf = np.geomspace(P.min(), P.max(), 200)
    for law, c in ((sl["power"], "C1"), (sl["log"], "C2")):
        if law["A"] is not None and law["b"] is not None:
            lab = (f"A((Pmax/P)^b - 1)/b, b = {law['b']:.3f} ± {law['b_se']:.3f}"
                   if law["name"] == "power law" else "A log(Pmax/P)")
            a.plot(Pf, law["A"] * slip_growth(Pf, P[0], law["b"] or 0.0), color=c, label=lab)
    a.set_title(f"slip onsets over decompression from P = {P[0]:.3g}")
    a.legend()
    figs.log_axis(a, "x")
    a.set_xlabel("P")
    a.set_ylabel("cumulative slip onsets N_s")
    return True


@panel("coulomb gap")
def _gap_panel(a, d):
    path = _unloading(d)
    rows = path["gap"]["rows"]
    if not rows:
        return False
    for k, r in enumerate(rows):
        e = np.asarray(r["edges"], float)
        c = 0.5 * (e[1:] + e[:-1])
        a.step(c, _none_nan(r["hist"]), where="mid", color=f"C{k}", label=f"P = {r['pressure']:.3g}")
        a.plot(c, _none_nan(r["pdf_pred"]), "--", color=f"C{k}", lw=1)
    figs.log_axis(a, "y")
    a.set_xlabel("y = (Ft - mu Fn)/<Ft>")
    a.set_ylabel("density")
    a.set_title(f"coulomb gap, {path['path']} (dashed: fitted joint)")
    a.legend()
    return True


def _by_path(a, d, rows_of, draw):
    for route, mk in (("loading", "s"), ("unloading", "o")):
        pc = d["paths"].get(route)
        if pc:
            draw(rows_of(pc), route, mk, "none" if route == "loading" else None)
    figs.log_axis(a, "x")
    a.set_xlabel("P")


@panel("normal multipliers ± s.e.; the paper's fits (*)")
def _multipliers_panel(a, d):
    from ..paper import PAPER_TABLE

    def draw(rr, route, mk, face):
        for name, col in (("la", "C0"), ("lb", "C3")):
            a.errorbar([r["pressure"] for r in rr], [r[name] for r in rr], yerr=[r[name + "_se"] for r in rr],
                       fmt=mk, color=col, mfc=face or col, capsize=2, label=f"{name}, {route}")
    _by_path(a, d, lambda pc: [r for r in pc["multipliers"]["rows"] if r["component"] == "normal"
                               and r["la"] is not None], draw)
    top = max(PAPER_TABLE)
    for p_, v in PAPER_TABLE.items():
        a.plot([p_, p_], v["normal"], "k*", ms=9, ls="none", label="the paper" if p_ == top else None)
    a.axhline(0, color="0.6", lw=0.6)
    a.set_ylabel("normal (la, lb)")
    a.legend(ncol=2)
    return True


@panel("pile-up at the Coulomb limit (± 2 s.e., snapshot-to-snapshot)")
def _pile_up_panel(a, d):
    def draw(rr, route, mk, face):
        pr = [r["pressure"] for r in rr]
        yerr = [2 * max(r["mass_se"], r.get("mass_ens_se") or 0.0) for r in rr]
        a.errorbar(pr, [r["mass"] for r in rr], yerr=yerr, fmt=mk, color="C0", mfc=face or "C0", capsize=2,
                   label=f"measured, {route}")
        a.plot(pr, [r["mass_pred"] for r in rr], mk + "--", color="C1", mfc=face or "C1",
               label=f"fitted joint, {route}")
    _by_path(a, d, lambda pc: pc["gap"]["rows"], draw)
    rows = _unloading(d)["gap"]["rows"]
    a.set_ylabel(f"fraction with -{rows[0]['band']:g} < y <= 0" if rows else "fraction")
    a.legend()
    return True


@panel("<xn xt> beside the wedge's own 1 + CV_n^2 (± 2 s.e.)")
def _xnxt_panel(a, d):
    rows = _unloading(d)["correlation"]["rows"]
    if not rows or rows[0].get("xnxt_wedge") is None:
        return False

    def draw(rr, route, mk, face):
        pr = [r["pressure"] for r in rr]
        a.errorbar(pr, [r["xnxt"] for r in rr], yerr=[2 * max(r["xnxt_se"], r.get("xnxt_ens_se") or 0.0)
                                                      for r in rr],
                   fmt=mk, color="C0", mfc=face or "C0", capsize=2, label=f"<xn xt>, {route}")
        a.plot(pr, [r["xnxt_wedge"] for r in rr], mk + "--", color="C2", mfc=face or "C2",
               label=f"1 + CV_n^2, {route}")
    _by_path(a, d, lambda pc: pc["correlation"]["rows"], draw)
    a.axhline(1, color="0.6", lw=0.6)
    a.set_ylabel("<xn xt>")
    a.legend()
    return True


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
            rows.append([v.claim, v.paper, v.measured, _HOLDS[v.holds], v.criterion, v.reason])
        page.table(["claim", "the paper", "measured", "verdict", "criterion", "why this criterion"], rows)
        if rep.undershoots:
            page.para(f"{page.num(f'{key}/undershoots', rep.undershoots)} snapshot(s) that ended more "
                      "than 5 % from their target (undershoots) are left out of the pools.")
        page.para("The paper's fitted multipliers beside the measured ones on each path:")
        page.table(["P", "component", "the paper"] + [f"{p} (la, lb)" for p in rep.paths],
                   _table_rows(page, key, rep))
        figs.save(reproduction_figure(rep.to_dict()), out, f"paper-{k}")
        page.figure(f"paper-{k}", "; ".join(t for t, _ in PANELS))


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
