"""The paper's pressures without units, and its size and friction (issue 20, parts 2 and 5).

    python benchmarks/paper_scan.py --json docs/figures/paper_scan.json      # everything (~25 min, 2 shared cores)
    python benchmarks/paper_scan.py --only scan --json out.json               # the stiffness scan only
    python benchmarks/paper_scan.py --from-json docs/figures/paper_scan.json --figure docs/figures/paper_scan.png

**Stiffness scan.** The paper's protocol (``maxforce.paper.protocol_scene``, servo drive, the
paper's stages) at ``kn'`` in :data:`KN` (two decades around the default 2e5) and at
``kt'/kn'`` in :data:`KT_RATIOS` (2/7, the scene's default ``kt = None``, and LIGGGHTS' 1.2),
at the paper's pressures. With Hertz-Mindlin, ``kn' -> c kn'`` at fixed ``P`` is the same
packing as ``P -> P/c`` at fixed ``kn'`` once every rate is rescaled: forces scale by ``1/c``,
overlaps are unchanged, so time scales by ``sqrt(c)``; the contact damping
``(gamma'/2) sqrt(delta R) v`` and the global damping ``-damping m v`` stay in proportion
only with ``gamma_n'`` and ``damping`` multiplied by ``sqrt(c)`` (:func:`scan_scene` does).
The snapshot's state is then a function of ``p* = P/kn'`` alone (``Contacts.meta``), and a
paper state at ``P`` sits at ``p* = s P`` for one unknown scale ``s`` (``s = 1/kn'`` of the
run that is the paper's). :func:`scale_fit` finds ``s``: each of our 12 numbers (la, lb of
both components at 83.5, 20 and 0.27 on the unloading path; 83.5 is the top) is interpolated
linearly in ``log s`` between the scan's points, with its covariance (``la, lb`` correlated as
in the pooled fit, standard errors the larger of pooled and leg-to-leg), and

    chi2(s) = sum_pairs (ours(s) - paper)^T (C(s) + R)^{-1} (ours(s) - paper),

``R`` the paper's rounding (uniform over half its last printed digit: variance ``h^2/3``).
``s`` is the minimum, its interval ``chi2 <= chi2_min + 1``, the p-value ``chi2.sf(chi2_min,
n_used - 1)``. Four comparisons: the MLE (unit-mean) against the paper's renormalized
(``unit_mean_multipliers``) values and against the printed ones (a mismatch of kind, shown
because asked), the histogram fit as fitted against the printed, the histogram fit
renormalized against the renormalized.

**Size and friction.** ``benchmarks/reproduce_paper.py``'s reduced stages (10 unloading
stages below ``P_max``) at ``N`` in :data:`SIZES` and at ``mu`` in :data:`MUS` (N = 500):
``N_s(P_min)/N``, the pile-up mass at the Coulomb limit along decompression, and the CVs.
N = 4000 is left out of the default for its cost; ``--only sizes --sizes 4000 --mus "" --legs 2``
adds it to a saved ``--json``.

Every configuration is written to ``--json`` as soon as it is done (a partial run keeps its
numbers; ``--checkpoints DIR`` resumes the legs themselves).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import os
import sys
import time

import numpy as np
from scipy import optimize, stats

#: ``kn'`` of the scan: two decades around the default 2e5.
KN = (2.0e4, 6.3e4, 2.0e5, 6.3e5, 2.0e6)
KN_DEFAULT = 2.0e5
#: ``kt'/kn'``: the scene's default (``kt = None``: 2/7) and LIGGGHTS' 1.2 (docs/driver.md).
KT_RATIOS = (2.0 / 7.0, 1.2)
SIZES = (500, 1000, 2000)
MUS = (0.1, 0.27, 0.4)
METHODS = ("mle", "histogram")
COMPARISONS = (("mle", "unit_mean"), ("mle", "printed"), ("histogram", "printed"), ("histogram", "unit_mean"))


# --------------------------------------------------------------------------- the scale fit
def _half_digit(v: float) -> float:
    txt = repr(float(v))
    return 0.5 * 10.0 ** -(len(txt.split(".")[1]) if "." in txt else 0)


def paper_targets(kind: str) -> dict:
    """``{(P, comp): (value(2,), rounding variance(2,))}``: the paper's table printed or
    renormalized to unit mean (``maxforce.histfit.unit_mean_multipliers``; its rounding carried
    through as the same half-digit)."""
    from maxforce.histfit import unit_mean_multipliers
    from maxforce.paper.numbers import SIMULATION_TABLE

    out = {}
    for P, comps in SIMULATION_TABLE.items():
        for comp, (la, lb) in comps.items():
            h = np.array([_half_digit(la), _half_digit(lb)])
            if kind == "printed":
                v = np.array([la, lb], float)
                var = h ** 2 / 3
            elif kind == "unit_mean":
                la1, lb1, _ = unit_mean_multipliers(la, lb)
                v = np.array([float(la1), float(lb1)])
                # rounding propagated by finite differences of the renormalization
                J = np.empty((2, 2))
                for k in range(2):
                    d = np.zeros(2)
                    d[k] = 1e-6
                    a1, b1, _ = unit_mean_multipliers(la + d[0], lb + d[1])
                    J[:, k] = (np.array([float(a1), float(b1)]) - v) / 1e-6
                var = np.diag(J @ np.diag(h ** 2 / 3) @ J.T)
            else:
                raise ValueError(f"kind {kind!r}: 'printed' or 'unit_mean'")
            out[(float(P), comp)] = (v, var)
    return out


def _linear_model(lsk, m, c):
    """Weighted straight lines in ``log10 s`` through one pair's scan points, ``la`` and ``lb``
    each (weights ``1/se^2``), their scatter beyond the errors carried (Birge factor
    ``max(1, chi2/dof)``): ``(beta (2, 2), cov_beta (2, 2, 2))``."""
    X = np.stack([np.ones_like(lsk), lsk], axis=1)
    beta, covb = np.empty((2, 2)), np.empty((2, 2, 2))
    for j in range(2):
        w = 1.0 / c[:, j, j]
        A = X.T @ (w[:, None] * X)
        cb = np.linalg.inv(A)
        b = cb @ (X.T @ (w * m[:, j]))
        dof = len(lsk) - 2
        birge = max(1.0, float(np.sum(w * (m[:, j] - X @ b) ** 2)) / dof) if dof > 0 else 1.0
        beta[j], covb[j] = b, cb * birge
    return beta, covb


def scale_fit(s_points, ours: dict, targets: dict, *, n_grid: int = 400, model: str = "interp") -> dict:
    """The one pressure scale ``s`` (our ``P/kn'`` = ``s`` x the paper's ``P``) that best
    matches every pair of ``targets`` jointly.

    Parameters
    ----------
    s_points : (K,) array
        The scan's scales, ascending or not (``s_k = 1/kn'_k``).
    ours : dict
        ``{(P, comp): (means (K, 2), covs (K, 2, 2))}``; a ``nan`` mean drops that point.
    targets : dict
        ``{(P, comp): (value (2,), variance (2,))}`` (:func:`paper_targets`).

    Returns
    -------
    dict with ``s``, ``interval`` (``chi2 <= min + 1``; an end at the scan's edge is
    ``censored``), ``chi2``, ``dof``, ``p_value``, ``pairs`` (each pair's chi2 at ``s``),
    ``grid`` (``log10 s`` and chi2 on it).

    ``model``: ``"interp"`` (default) interpolates each number and its covariance linearly in
    ``log10 s`` between the scan's points (every point's own noise kept); ``"linear"`` puts
    a weighted straight line in ``log10 s`` through them (:func:`_linear_model`; the noise
    between points averaged, the line's own covariance used, correlation ``rho`` of ``la, lb``
    interpolated): the check that a minimum is not one point's noise.
    """
    if model not in ("interp", "linear"):
        raise ValueError(f"model {model!r}: 'interp' or 'linear'")
    ls = np.log10(np.asarray(s_points, float))
    order = np.argsort(ls)
    ls = ls[order]
    use = {}
    for key, (v, var) in targets.items():
        if key not in ours:
            continue
        m, c = (np.asarray(a, float)[order] for a in ours[key])
        ok = np.all(np.isfinite(m), axis=1) & np.all(np.isfinite(c.reshape(len(c), -1)), axis=1)
        if ok.sum() >= 2:
            use[key] = (ls[ok], m[ok], c[ok], np.asarray(v, float), np.asarray(var, float))
    if not use:
        raise ValueError("no pair has two or more finite scan points")
    lo = max(u[0][0] for u in use.values())
    hi = min(u[0][-1] for u in use.values())

    lines = {k: _linear_model(*u[:3]) for k, u in use.items()} if model == "linear" else {}

    def pair_chi2(x, key):
        # vectorized over x: the 2x2 systems solved in closed form
        lsk, m, c, v, var = use[key]
        x = np.atleast_1d(np.asarray(x, float))
        if model == "interp":
            d0 = np.interp(x, lsk, m[:, 0]) - v[0]
            d1 = np.interp(x, lsk, m[:, 1]) - v[1]
            a = np.interp(x, lsk, c[:, 0, 0])
            b = np.interp(x, lsk, 0.5 * (c[:, 0, 1] + c[:, 1, 0]))
            e = np.interp(x, lsk, c[:, 1, 1])
        else:
            beta, covb = lines[key]
            X = np.stack([np.ones_like(x), x], axis=1)
            d0, d1 = X @ beta[0] - v[0], X @ beta[1] - v[1]
            a = np.einsum("ni,ij,nj->n", X, covb[0], X)
            e = np.einsum("ni,ij,nj->n", X, covb[1], X)
            rho = np.interp(x, lsk, c[:, 0, 1] / np.sqrt(c[:, 0, 0] * c[:, 1, 1]))
            b = rho * np.sqrt(a * e)
        a, e = a + var[0], e + var[1]
        return (e * d0 ** 2 - 2 * b * d0 * d1 + a * d1 ** 2) / (a * e - b ** 2)

    def chi2(x):
        return sum(pair_chi2(x, k) for k in use)

    grid = np.linspace(lo, hi, n_grid)
    vals = chi2(grid)
    k = int(np.argmin(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    best = optimize.minimize_scalar(lambda x: float(chi2(x)[0]), bounds=(a, b), method="bounded") if b > a else None
    x0, c0 = (float(best.x), float(best.fun)) if best is not None and best.fun <= vals[k] else (float(grid[k]), float(vals[k]))
    inside = grid[vals <= c0 + 1.0]
    dof = 2 * len(use) - 1
    return {"s": 10 ** x0, "log10_s": x0,
            "interval": [10 ** float(inside.min()), 10 ** float(inside.max())],
            "censored": [bool(inside.min() <= lo), bool(inside.max() >= hi)],
            "chi2": c0, "dof": dof, "p_value": float(stats.chi2.sf(c0, dof)),
            "pairs": {f"{P:g} {comp}": float(pair_chi2(x0, (P, comp))[0]) for (P, comp) in use},
            "n_pairs": len(use), "range": [10 ** lo, 10 ** hi], "model": model,
            # every 4th point of the grid, for the figure
            "grid": {"log10_s": [round(float(x), 4) for x in grid[::4]],
                     "chi2": [float(f"{v:.4g}") for v in vals[::4]]}}


# --------------------------------------------------------------------------- the runs
def scan_scene(n: int, kn: float, kt_ratio: float, legs_stages: str = "paper", mu: float | None = None):
    """The paper's protocol with ``kn'`` (``gamma_n'`` and ``damping`` scaled by
    ``sqrt(kn'/2e5)``, so the run is the default one at pressures ``P 2e5/kn'``) and ``kt'/kn'``."""
    from maxforce import paper
    from maxforce.scene import Physics

    ph = Physics()
    c = math.sqrt(kn / KN_DEFAULT)
    phys = {"kn": kn, "gamma_n": ph.gamma_n * c, "damping": ph.damping * c}
    if abs(kt_ratio - 2.0 / 7.0) > 1e-12:
        phys["kt"] = kt_ratio * kn
    if mu is not None:
        phys["mu"] = mu
    if legs_stages == "paper":
        sc = paper.protocol_scene(n=n)
    else:
        from reproduce_paper import _scene
        sc = _scene(n, False)
    return sc.replace(physics=phys)


def _cov2(f, meth):
    if meth == "mle":
        return np.asarray(f.cov, float)[:2, :2]
    return np.asarray(f.cov_sandwich, float)[:2, :2]


def _fit(x, meth):
    from maxforce import FitError, fit_marginal
    try:
        return fit_marginal(x, method=meth)
    except FitError:
        return None


def _stat(pooled_v, pooled_cov, per):
    """Mean (the pooled fit), and a covariance whose standard errors are the larger of the
    pooled and the leg-to-leg ones, with the pooled fit's correlation."""
    per = np.asarray([p for p in per if np.all(np.isfinite(p))], float).reshape(-1, 2)
    se_p = np.sqrt(np.clip(np.diag(pooled_cov), 0, None))
    se_e = per.std(axis=0, ddof=1) / math.sqrt(len(per)) if len(per) >= 2 else np.full(2, np.nan)
    se = np.fmax(se_p, np.nan_to_num(se_e, nan=0.0))
    rho = pooled_cov[0, 1] / (se_p[0] * se_p[1]) if se_p.all() else 0.0
    rho = float(np.clip(rho, -0.999, 0.999))
    cov = np.array([[se[0] ** 2, rho * se[0] * se[1]], [rho * se[0] * se[1], se[1] ** 2]])
    return {"value": [float(v) for v in pooled_v], "cov": cov.tolist(), "se_pooled": se_p.tolist(),
            "se_legs": [float(v) for v in se_e], "legs": per.tolist(), "rho": rho}


def table_fits(ens) -> dict:
    """Both methods at the paper's table pressures on the unloading path (83.5: the top),
    pooled over legs, with leg-to-leg spreads; and each state's dimensionless numbers."""
    from maxforce import paper

    snaps = paper.split_paths(ens)["unloading"]
    # a snapshot that lost its pressure (the packing came apart at a low P/kn') is no state:
    # left out and counted
    n_all = len(snaps)
    snaps = [s for s in snaps if s.pressure is not None and s.pressure > 0]
    out = {}
    table_fits.dropped = n_all - len(snaps)
    for P in paper.PAPER_TABLE:
        groups = [g for g in paper.group_by_pressure(snaps) if abs(g.pressure / P - 1) <= 0.05]
        if not groups:
            continue
        g = groups[0]
        near = [s for s in snaps if s.pressure is not None and abs(s.pressure / P - 1) <= 0.05]
        meta = {k: float(np.mean([s.meta[k] for s in near])) for k in ("p_over_kn", "overlap", "phi", "coordination")}
        row = {"pressure": g.pressure, "snapshots": g.n_snapshots, "meta": meta}
        for k, comp in enumerate(("normal", "tangential")):
            x = g.fn if k == 0 else g.ft
            parts = [p[k] for p in g.parts]
            r = {"n": int(x.size), "cv": float(x.std() / x.mean()),
                 "cv_legs": [float(np.std(y) / np.mean(y)) for y in parts]}
            for meth in METHODS:
                f = _fit(x, meth)
                if f is None:
                    r[meth] = None
                    continue
                per = [_fit(y, meth) for y in parts]
                r[meth] = {"unit_mean": _stat((f.la, f.lb), _cov2(f, meth),
                                              [(q.la, q.lb) if q is not None else (math.nan, math.nan) for q in per])}
                if meth == "histogram":
                    r[meth]["printed"] = _stat((f.la_fit, f.lb_fit), np.asarray(f.cov_fit_sandwich, float),
                                               [(q.la_fit, q.lb_fit) if q is not None else (math.nan, math.nan)
                                                for q in per])
                    r[meth]["on_boundary"] = bool(f.on_boundary)
                else:
                    r[meth]["printed"] = r[meth]["unit_mean"]
            row[comp] = r
        out[f"{P:g}"] = row
    return out


def ours_from(configs) -> dict:
    """``{kt_ratio: (s_points, {(meth, kind): ours-dict for scale_fit})}`` from the scan's configs."""
    out = {}
    for ratio in sorted({c["kt_ratio"] for c in configs}):
        cs = sorted((c for c in configs if c["kt_ratio"] == ratio), key=lambda c: c["kn"])
        s_points = np.array([1.0 / c["kn"] for c in cs])
        per = {}
        for meth, kind in COMPARISONS:
            ours = {}
            for P in (83.5, 20.0, 0.27):
                for comp in ("normal", "tangential"):
                    m, c = [], []
                    for cfg in cs:
                        row = cfg["fits"].get(f"{P:g}", {}).get(comp, {})
                        r = (row.get(meth) or {}).get(kind) if row else None
                        if r is None:
                            m.append([math.nan] * 2)
                            c.append([[math.nan] * 2] * 2)
                        else:
                            m.append(r["value"])
                            c.append(r["cov"])
                    ours[(P, comp)] = (np.array(m), np.array(c))
            per[(meth, kind)] = ours
        out[ratio] = (s_points, per)
    return out


def scale_fits(configs) -> list:
    res = []
    for ratio, (s_points, per) in ours_from(configs).items():
        if len(s_points) < 2:
            continue
        for model in ("interp", "linear"):
            for (meth, kind), ours in per.items():
                try:
                    r = scale_fit(s_points, ours, paper_targets(kind), model=model)
                except ValueError as e:
                    r = {"reason": str(e), "model": model}
                r.update(kt_ratio=ratio, method=meth, against=kind)
                res.append(r)
    return res


def size_summary(rep, n, mu, wall) -> dict:
    sl = rep.slips
    un = rep.paths["unloading"]
    return {"n": n, "mu": mu, "legs": rep.legs, "wall_time": wall,
            "ns_per_disk": None if sl is None else {"pressure": sl.pressure.tolist(), "mean": (sl.mean / n).tolist(),
                                                    "se": (sl.se / n).tolist(), "preferred": sl.preferred,
                                                    "p_log": sl.p_log},
            "pileup": [{"pressure": r.pressure, "mass": r.mass, "mass_se": r.mass_se, "mass_pred": r.mass_pred,
                        "at_limit": r.at_limit} for r in un.gap.rows],
            "cv": [{"pressure": r.pressure, "component": r.component, "cv": r.cv} for r in un.multipliers.rows],
            "verdicts": [v.to_dict() for v in rep.verdicts()]}


# --------------------------------------------------------------------------- output
def markdown(d) -> str:
    out = []
    if d.get("scan"):
        out += ["| kt'/kn' | kn' | P | P/kn' | delta/d | phi | Z | normal MLE | normal hist (as fitted) "
                "| tang. MLE | tang. hist (as fitted) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in d["scan"]:
            for P, row in c["fits"].items():
                cells = []
                for comp in ("normal", "tangential"):
                    for meth, kind in (("mle", "unit_mean"), ("histogram", "printed")):
                        r = (row[comp].get(meth) or {}).get(kind)
                        cells.append("none" if r is None else f"({r['value'][0]:.2f}, {r['value'][1]:.2f})")
                m = row["meta"]
                out.append(f"| {c['kt_ratio']:.3g} | {c['kn']:.2g} | {P} | {m['p_over_kn']:.3g} | {m['overlap']:.3g} "
                           f"| {m['phi']:.3f} | {m['coordination']:.2f} | " + " | ".join(cells) + " |")
    if d.get("scale"):
        out += ["", "| kt'/kn' | in log s | ours | paper's | s | interval (chi2 <= min + 1) | 1/s = kn' | chi2 / dof "
                "| p | worst pair (chi2) |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in d["scale"]:
            if "reason" in r:
                out.append(f"| {r['kt_ratio']:.3g} | {r['model']} | {r['method']} | {r['against']} "
                           f"| none: {r['reason']} ||||||")
                continue
            iv = r["interval"]
            cen = "".join(("<" if r["censored"][0] else "", ">" if r["censored"][1] else ""))
            worst = max(r["pairs"], key=r["pairs"].get)
            out.append(f"| {r['kt_ratio']:.3g} | {r['model']} | {r['method']} | {r['against']} | {r['s']:.3g} "
                       f"| [{iv[0]:.3g}, {iv[1]:.3g}]{' (at scan edge ' + cen + ')' if cen else ''} "
                       f"| {1 / r['s']:.3g} | {r['chi2']:.1f} / {r['dof']} | {r['p_value']:.2g} "
                       f"| {worst} ({r['pairs'][worst]:.1f}) |")
    if d.get("sizes"):
        out += ["", "| N | mu | legs | N_s(P_min)/N | N_s: preferred (p of the log) | pile-up mass at 35.4 / 0.27 "
                "| its slope per unit log P | CV_n, CV_t at 35.4 | CV_n, CV_t at 0.27 | wall (s) |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        for c in d["sizes"]:
            ns = c["ns_per_disk"]
            nsv = "n/a" if ns is None else f"{ns['mean'][-1]:.1f} ± {ns['se'][-1]:.1f} (P = {ns['pressure'][-1]:.2g})"
            pref = "n/a" if ns is None else f"{ns['preferred']} ({ns['p_log']:.2g})"
            un = [r for r in c["pileup"] if r["pressure"] <= 35.4 * 1.05]

            def at(p, rows=un):
                r = min(rows, key=lambda r: abs(math.log(r["pressure"] / p)))
                return f"{r['mass']:.3f}"

            def cv(p):
                rows = [r for r in c["cv"] if abs(math.log(r["pressure"] / p)) < 0.05]
                v = {r["component"]: r["cv"] for r in rows}
                return f"{v.get('normal', math.nan):.3f}, {v.get('tangential', math.nan):.3f}"
            slope = next((v["measured"].rsplit("slope per unit log P", 1)[-1].strip() for v in c["verdicts"]
                          if v.get("key") == "pile-up"), "n/a")
            out.append(f"| {c['n']} | {c['mu']:g} | {c['legs']} | {nsv} | {pref} | {at(35.4)} / {at(0.27)} | {slope} "
                       f"| {cv(35.4)} | {cv(0.27)} | {c['wall_time']:.0f} |")
    return "\n".join(out)


def figure(d, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from maxforce.paper.numbers import SIMULATION_TABLE

    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for c in d.get("scan", []):
        mk = "o" if c["kt_ratio"] < 1 else "s"
        for P, row in c["fits"].items():
            for comp, color in (("normal", "C0"), ("tangential", "C1")):
                r = (row[comp].get("histogram") or {}).get("printed")
                if r is None:
                    continue
                ax[0].errorbar(row["meta"]["p_over_kn"], r["value"][0], yerr=math.sqrt(r["cov"][0][0]), fmt=mk,
                               color=color, ms=4, alpha=0.7)
    best = [r for r in d.get("scale", []) if r.get("method") == "histogram" and r.get("against") == "printed"
            and "s" in r and r["kt_ratio"] < 1]
    for P, comps in SIMULATION_TABLE.items():
        for comp, color in (("normal", "C0"), ("tangential", "C1")):
            if best:
                ax[0].plot(best[0]["s"] * P, comps[comp][0], "*", color=color, ms=12, mec="k")
    ax[0].set_xscale("log")
    ax[0].set_xlabel("P / kn'")
    ax[0].set_ylabel("la (histogram fit, as fitted)")
    ax[0].set_title("scan (o: kt'/kn' = 2/7, s: 1.2); * paper at best s")
    for r in d.get("scale", []):
        if "grid" not in r or r.get("model") != "interp":
            continue
        ax[1].plot(10 ** np.array(r["grid"]["log10_s"]), r["grid"]["chi2"],
                   ls="-" if r["kt_ratio"] < 1 else "--",
                   label=f"{r['method']} vs {r['against']}, kt/kn {r['kt_ratio']:.2g}")
    ax[1].set_xscale("log")
    ax[1].set_yscale("log")
    ax[1].set_xlabel("s (our P/kn' = s x paper's P)")
    ax[1].set_ylabel("chi2 (interpolated in log s)")
    ax[1].legend(fontsize=6)
    for c in d.get("sizes", []):
        ns = c["ns_per_disk"]
        if ns is None:
            continue
        lab = f"N = {c['n']}, mu = {c['mu']:g}"
        ax[2].errorbar(ns["pressure"], ns["mean"], yerr=ns["se"], marker="o", ms=3, label=lab)
    ax[2].set_xscale("log")
    ax[2].set_xlabel("P (unloading from P_max = 35.4)")
    ax[2].set_ylabel("N_s / N")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _save(d, path):
    if path:
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(d, f, separators=(",", ":"))
        os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=500, help="disks in the scan and the friction runs (default 500)")
    ap.add_argument("--legs", type=int, default=3, help="legs per configuration (default 3)")
    ap.add_argument("--kn", default=",".join(f"{k:g}" for k in KN))
    ap.add_argument("--sizes", default=",".join(str(n) for n in SIZES))
    ap.add_argument("--mus", default=",".join(f"{m:g}" for m in MUS))
    ap.add_argument("--only", choices=("scan", "sizes"), default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--checkpoints", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--from-json", default=None)
    ap.add_argument("--figure", default=None)
    a = ap.parse_args(argv)
    if a.from_json:
        with open(a.from_json) as f:
            d = json.load(f)
        d["scale"] = scale_fits(d.get("scan", []))
        print(markdown(d))
        if a.figure:
            print("figure:", figure(d, a.figure))
        if a.json:
            _save(d, a.json)
        return 0
    from maxforce import paper, simulate_ensemble
    from reproduce_paper import machine

    d = {"machine": machine(), "date": time.strftime("%Y-%m-%d"), "n": a.n, "legs": a.legs, "scan": [], "sizes": [],
         "scale": [], "note": ("kn' scanned at the paper's pressures, gamma_n' and damping x sqrt(kn'/2e5); "
                              "s = 1/kn' (d = 1); the paper's stages; unloading path, 83.5 the top")}
    if a.json and os.path.exists(a.json):
        with open(a.json) as f:
            old = json.load(f)
        d["scan"], d["sizes"] = old.get("scan", []), old.get("sizes", [])
        # the header describes the scan; each size entry carries its own legs
        d["n"], d["legs"] = old.get("n", d["n"]), old.get("legs", d["legs"])
    done_scan = {(c["kn"], round(c["kt_ratio"], 6)) for c in d["scan"]}
    done_sizes = {(c["n"], c["mu"]) for c in d["sizes"]}
    workers = a.workers or max(1, min(a.legs, os.cpu_count() or 1))
    ex = cf.ProcessPoolExecutor(max_workers=workers)

    def ck(name):
        return os.path.join(a.checkpoints, name) if a.checkpoints else None
    try:
        if a.only in (None, "scan"):
            for ratio in KT_RATIOS:
                for kn in (float(x) for x in a.kn.split(",")):
                    if (kn, round(ratio, 6)) in done_scan:
                        continue
                    t0 = time.perf_counter()
                    ens = simulate_ensemble(scan_scene(a.n, kn, ratio), a.legs, ex,
                                            checkpoint_dir=ck(f"scan_{kn:g}_{ratio:.3f}"))
                    wall = time.perf_counter() - t0
                    fits = table_fits(ens)
                    d["scan"].append({"kn": kn, "kt_ratio": ratio, "wall_time": wall, "fits": fits,
                                      "no_pressure": table_fits.dropped, "undershoots": paper.undershoots(ens)[1]})
                    d["scale"] = scale_fits(d["scan"])
                    _save(d, a.json)
                    print(f"scan kn' = {kn:g}, kt'/kn' = {ratio:.3g}: {wall:.0f} s", flush=True)
        if a.only in (None, "sizes"):
            # friction before the largest N: the costliest configuration last
            ns = sorted(int(n) for n in a.sizes.split(","))
            plan = ([(n, 0.1) for n in ns[:-1]] + [(a.n, float(m)) for m in a.mus.split(",") if m]
                    + [(ns[-1], 0.1)])
            for n, mu in plan:
                if (n, mu) in done_sizes or any(c["n"] == n and c["mu"] == mu for c in d["sizes"]):
                    continue
                t0 = time.perf_counter()
                sc = scan_scene(n, KN_DEFAULT, 2.0 / 7.0, legs_stages="reduced", mu=mu)
                ens = simulate_ensemble(sc, a.legs, ex, checkpoint_dir=ck(f"size_{n}_{mu:g}"))
                wall = time.perf_counter() - t0
                rep = paper.evaluate(ens, scene=sc, wall_time=wall, lc_test=0)
                d["sizes"].append(size_summary(rep, n, mu, wall))
                _save(d, a.json)
                print(f"N = {n}, mu = {mu:g}: {wall:.0f} s", flush=True)
    finally:
        ex.shutdown()
    d["scale"] = scale_fits(d["scan"])
    _save(d, a.json)
    print(markdown(d))
    if a.figure:
        print("figure:", figure(d, a.figure))
    return 0


if __name__ == "__main__":
    sys.exit(main())
