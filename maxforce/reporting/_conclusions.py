"""The report's first section, "Conclusions": the sentences of :func:`maxforce.conclusions`
for every result shown, before any figure; the same sentences in ``summary.md`` and as the
``conclusions`` list of ``results.json``, their numbers under ``conclusions/<i>/<name>``."""
from __future__ import annotations

from ._page import _json_value

__all__ = ["conclusions_section", "ORDER"]

#: the result kinds concluded from, in the order their sentences are shown
ORDER = ("paper", "comparison", "joint", "marginal", "fit")


def conclusions_section(page, out, entries, ctx):
    """Render the Conclusions (``entries`` is empty: the section reads every result of the
    report from ``ctx["by"]``). Records the sentences on ``page.conclusions``."""
    from ..conclusions import conclusions

    page.section("conclusions", "Conclusions")
    by = ctx["by"]
    said = _trends(by.get("marginal", ()))
    tested = _tested(by.get("comparison", ()))
    for kind in ORDER:
        for lab, obj in by.get(kind, ()):
            said += conclusions(obj, lab, tested=kind == "marginal" and tested(lab, obj))
    if not said:
        page.para("This report holds no fit, comparison or reproduction: nothing to conclude.",
                  "conclusion")
    for i, c in enumerate(said):
        for k, v in c.numbers.items():   # at full precision; the sentence shows them rounded
            if v is not None and not isinstance(v, str):
                page.numbers[f"conclusions/{i}/{k}"] = _json_value(v)
        page.para(c.text, "conclusion" if c.certified else "conclusion note")
    page.conclusions = [c.text for c in said]


def _trends(marginals):
    """The sentences on how each component's maxent marginal changes with the pressure
    (:func:`maxforce.conclusions.pressure_trend`), from the report's marginal fits that
    carry a pressure."""
    from ..conclusions import pressure_trend

    out = []
    for comp in ("normal", "tangential"):
        fits = [(obj.get("pressure"), obj.get("fit")) for _, obj in marginals
                if isinstance(obj, dict) and obj.get("component") == comp]
        out += pressure_trend(fits, comp)
    return out


def _key(label, suffix):
    return label[: -len(suffix)] if label.endswith(suffix) else None


def _tested(comparisons):
    """``tested(label, entry)``: whether a comparison of the forms in the report was run on
    that normal-force fit's forces (the comparison labelled ``"<pool>: forms compared"``
    beside the fit ``"<pool> normal"``, or the one ``"comparison"`` on as many forces)."""
    keys = {_key(lab, ": forms compared") for lab, _ in comparisons} - {None}
    ns = {getattr(c, "n", None) for lab, c in comparisons if lab == "comparison"}

    def tested(label, entry):
        if not isinstance(entry, dict) or entry.get("component") != "normal":
            return False
        k = _key(label, " normal")
        return (k is not None and k in keys) or getattr(entry.get("fit"), "n", -1) in ns
    return tested
