"""The report's section for comparison tables (:class:`maxforce.comparison.Comparison` or any
object with ``to_markdown()`` and ``rows`` or ``to_dict()``).

Rows are shown and written in one fixed order, the order the models were requested in
(``Comparison.models``), not the rank: a model is in the same row at every pressure, the
``rank`` column says where it came. Each row names its model and carries ``converged``
(and the finer certification a fit states by name, :data:`CERTIFICATION`, when it has them):
in the numbers (``comparison/<k>/<i>/<column>``, ``i`` the model's place in that order and
``comparison/<k>/<i>/model`` its name) and in ``results.json``'s ``comparisons`` list (by
name: ``{"label", "ranked_by", "n", "models", "rows": [{"model", "converged", ...}], "pairs"}``). Each form keeps its colour and dash in every figure (the report's
:class:`~maxforce.reporting._styles.StyleMap`).
"""
from __future__ import annotations

import math

import numpy as np

from . import _figures as figs

__all__ = ["comparison_section", "is_table", "model_names", "MAIN", "CERTIFICATION"]

#: the columns of the first table (in this order, where the rows have them); every other
#: scalar column goes to the second ("diagnostics") table, so the first fits the page
MAIN = ("rank", "k", "loglike", "aic", "d_aic", "elpd_loo", "se", "d_loo", "dse", "weight",
        "pareto_k_max", "converged")
#: what a row (or its model's fit, read by attribute name) may say about the fit's
#: certification: ``converged`` and, where the fit splits it, the optimum and the uncertainty
CERTIFICATION = ("converged", "optimum_ok", "optimum", "uncertainty", "uncertainty_kind",
                 "uncertainty_ok", "certified", "ranked", "excluded", "reason")
#: headings of the columns whose names are terse
HEADINGS = {"rank": "rank", "k": "k", "loglike": "log-likelihood", "aic": "AIC",
            "d_aic": "\u0394AIC", "bic": "BIC", "d_bic": "\u0394BIC", "elpd_loo": "elpd (LOO)",
            "se": "s.e.", "d_loo": "\u0394elpd", "dse": "s.e. of \u0394", "weight": "weight",
            "pareto_k_max": "max Pareto k", "converged": "converged", "p_loo": "p (LOO)",
            "n_bad_k": "k > 0.7", "loo_converged": "chain converged", "n_tau": "chain (tau)",
            "optimum_ok": "optimum certified", "uncertainty": "uncertainty"}


def _table_rows(table):
    rows = getattr(table, "rows", None)
    if rows is None:
        d = table.to_dict()
        if isinstance(d, dict):  # column -> list
            cols = list(d)
            rows = [dict(zip(cols, vals)) for vals in zip(*(list(d[c]) for c in cols))]
        else:
            rows = list(d)
    return [dict(r) for r in rows]


def is_table(obj):
    """``matches`` of the comparison section."""
    return callable(getattr(obj, "to_markdown", None)) and (
        hasattr(obj, "rows") or callable(getattr(obj, "to_dict", None)))


def _name_column(rows):
    return "model" if any("model" in r for r in rows) else next(
        (c for c in rows[0] if c != "dist"), None)


def model_names(table) -> list:
    """The models of ``table`` in the order they were requested (``table.models``' order;
    a table without it: its rows' order)."""
    table = table["fit"] if isinstance(table, dict) else table
    rows = _table_rows(table)
    if not rows:
        return []
    col = _name_column(rows)
    given = [str(r.get(col)) for r in rows]
    asked = [str(m) for m in (getattr(table, "models", None) or {})]
    return [m for m in asked if m in given] + [m for m in given if m not in asked]


def _plain_value(v):
    """A certification value as JSON (bools, numbers, text; an object by its ``kind`` or
    its text)."""
    from .._plain import plain

    if v is None or isinstance(v, (bool, np.bool_, int, float, str, np.integer, np.floating, dict)):
        return plain(v)
    kind = getattr(v, "kind", None)
    return str(kind) if kind is not None else str(v)


def _certification(row, model):
    """``{attribute: value}`` of :data:`CERTIFICATION` from the row, else the model's fit."""
    fit = getattr(model, "fit", None)
    out = {}
    for a in CERTIFICATION:
        if a in row:
            v = row[a]
        elif fit is not None and hasattr(fit, a) and not callable(getattr(fit, a)):
            v = getattr(fit, a)
        elif a == "converged" and model is not None and hasattr(model, "converged"):
            v = model.converged
        else:
            continue
        out[a] = _plain_value(v)
    out.setdefault("converged", None)
    return out


def _key(name) -> str:
    return str(name).replace("/", "%2F")


def _is_number(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _cell(page, key, v, digits=5):
    if isinstance(v, (bool, np.bool_)) or _is_number(v):
        return page.num(key, v, digits)
    if isinstance(v, dict):
        v = v.get("kind", v)
    return "" if v is None else str(v)


def comparison_section(page, out, entries, styles):
    """Show each comparison table of ``entries`` (``(label, table)``) in the fixed model order,
    its pairs' tests, and the compared forms' pdfs drawn in ``styles``."""
    page.section("comparison", "Comparison")
    comparisons = page.extra.setdefault("comparisons", [])
    for k, (lab, table) in enumerate(entries):
        table = table["fit"] if isinstance(table, dict) else table
        rows = _table_rows(table)
        if lab:
            page.sub(lab)
            page.numbers[f"comparison/{k}/label"] = lab
        if not rows:
            page.para("(empty comparison table)")
            continue
        col = _name_column(rows)
        names = model_names(table)
        by_name = {str(r.get(col)): r for r in rows}
        models = getattr(table, "models", None) or {}
        ordered = [(n, by_name[n]) for n in names]
        certs = {n: _certification(r, models.get(n)) for n, r in ordered}
        cols = [c for c in dict.fromkeys(c for _, r in ordered for c in r)
                if c not in (col, "dist", "model", "n", "note") and c not in CERTIFICATION]
        extra_cert = [a for a in CERTIFICATION if a != "converged"
                      and any(a in certs[n] for n in names)]
        main = [c for c in MAIN if c in cols or c == "converged"] + extra_cert
        rest = [c for c in cols if c not in main]
        ranked_by = getattr(table, "ranked_by", None)
        n_obs = getattr(table, "n", None)
        if n_obs is None:
            n_obs = next((r["n"] for _, r in ordered if _is_number(r.get("n"))), None)
        head = []
        if n_obs is not None:
            head.append(f"n = {page.num(f'comparison/{k}/n', n_obs)} observations")
        if ranked_by:
            head.append(f"ranked by {str(ranked_by).upper()}")
        page.para(("; ".join(head) + ". " if head else "")
                  + "Models in the order they were requested (the same at every pressure); "
                  "rank 0 is the best. 'converged' is the fit's own verdict on its optimum.")

        def value(n, r, c):
            return certs[n].get(c) if c in CERTIFICATION else r.get(c)

        for i, n in enumerate(names):
            page.numbers[f"comparison/{k}/{i}/model"] = n

        def table_of(columns):
            return [[n] + [_cell(page, f"comparison/{k}/{i}/{c}", value(n, r, c))
                           for c in columns] for i, (n, r) in enumerate(ordered)]

        page.table(["model"] + [HEADINGS.get(c, c) for c in main], table_of(main))
        if rest:
            page.para("Diagnostics of the same fits:", "note")
            page.table(["model"] + [HEADINGS.get(c, c) for c in rest], table_of(rest))
        notes = [(n, str(r["note"])) for n, r in ordered if r.get("note")]
        for n, t in notes:
            page.para(f"{n}: {t}", "note")
        pairs = list(getattr(table, "pairs", None) or [])
        if pairs:
            _pairs_table(page, k, pairs, names, getattr(table, "alpha", None))
        comparisons.append({
            "label": lab, "ranked_by": ranked_by, "n": n_obs, "models": names,
            "rows": [{"model": n, **{c: _plain_value(r.get(c)) for c in cols + ["note"]
                                     if c in r}, **certs[n]} for n, r in ordered],
            "pairs": [{c: _plain_value(v) for c, v in p.items()} for p in pairs]})
        forms = [(n, r["dist"]) for n, r in ordered if hasattr(r.get("dist"), "pdf")]
        hist = getattr(table, "hist", None)
        scale = getattr(table, "scale", 1.0)
        if not forms:
            forms, hist, scale = _compared_forms(table, ordered, hist, scale)
        if forms:
            figs.save(figs.comparison(forms, hist, scale, "$x = F/\\langle F\\rangle$", styles),
                      out, f"comparison-{k}")
            page.figure(f"comparison-{k}", "Every compared form's pdf on one plot (each form "
                        "in the same colour and line style in every figure of this report)")


def _pairs_table(page, k, pairs, names, alpha):
    pos = {n: i for i, n in enumerate(names)}
    pairs = sorted(pairs, key=lambda p: (pos.get(str(p.get("a")), len(pos)),
                                         pos.get(str(p.get("b")), len(pos))))
    rows = []
    for p in pairs:
        key = f"comparison/{k}/pairs/{_key(p.get('a'))}~{_key(p.get('b'))}"  # by name
        lr = p.get("lr")
        rows.append([f"{p.get('a')} vs {p.get('b')}", str(p.get("test", "")),
                     str(p.get("reference", "")),
                     _cell(page, f"{key}/z", p.get("z"), 3),
                     _cell(page, f"{key}/2lr", 2 * lr if _is_number(lr) else None, 4),
                     _cell(page, f"{key}/p_value", p.get("p_value"), 3),
                     str(p.get("winner") or "not separated")])
    a = f" at alpha = {alpha:g}" if _is_number(alpha) and math.isfinite(alpha) else ""
    page.para(f"Vuong tests of every pair{a} (the winner is the form the test prefers; 'not "
              "separated': the data cannot tell the two apart):", "note")
    page.table(["pair", "test", "reference law", "z", "2 LR", "p", "winner"], rows)


class _InUnitsOf:
    """A frozen distribution of forces shown as the density of ``x = F / scale``."""

    def __init__(self, dist, scale):
        self.dist, self.scale = dist, float(scale)

    def pdf(self, x):
        return self.dist.pdf(np.asarray(x) * self.scale) * self.scale


def _compared_forms(table, ordered, hist, scale):
    """The fitted forms of a :class:`maxforce.comparison.Comparison` (its ``models``), in units of
    the data's mean force, with the histogram of the compared observations."""
    from ..mapreduce import ForceHistogram

    models = getattr(table, "models", None) or {}
    forms, x = [], None
    for name, _ in ordered:
        m = models.get(name)
        dist = getattr(getattr(m, "fit", None), "dist", None)
        if dist is None or not hasattr(dist, "pdf"):
            continue
        if x is None:
            x = np.asarray(getattr(m.win, "x", ()), dtype=float)
        forms.append((name, dist))
    if not forms or x is None or x.ndim != 1 or not x.size:
        return [], hist, scale
    mean = float(np.mean(x))
    return [(n, _InUnitsOf(d, mean)) for n, d in forms], ForceHistogram.of(x), mean
