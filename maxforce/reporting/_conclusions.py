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
    said = []
    for kind in ORDER:
        for lab, obj in ctx["by"].get(kind, ()):
            said += conclusions(obj, lab)
    if not said:
        page.para("This report holds no fit, comparison or reproduction: nothing to conclude.",
                  "conclusion")
    for i, c in enumerate(said):
        for k, v in c.numbers.items():   # at full precision; the sentence shows them rounded
            if v is not None and not isinstance(v, str):
                page.numbers[f"conclusions/{i}/{k}"] = _json_value(v)
        page.para(c.text, "conclusion" if c.certified else "conclusion note")
    page.conclusions = [c.text for c in said]
