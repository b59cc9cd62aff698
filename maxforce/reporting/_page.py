"""The report page: every number and string goes through here, so that what a person reads
on ``index.html`` or in ``summary.md`` is what ``results.json`` holds, and every string that
comes from data is escaped."""
from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import numpy as np

from .._plain import plain

# no script may run on the page, whatever a file name or a note contains; images only from
# beside the page (or data: URLs), styles only the one inline sheet shipped here
CSP = ("default-src 'none'; script-src 'none'; object-src 'none'; img-src 'self' file: data:; "
       "style-src 'unsafe-inline'; base-uri 'none'; form-action 'none'")

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 1.5rem auto;
       padding: 0 1rem; color: #111; line-height: 1.45; }
h1 { font-size: 1.6rem; } h2 { border-bottom: 1px solid #999; margin-top: 2.2rem; }
table { border-collapse: collapse; font-size: 0.9rem; }
div.scroll { overflow-x: auto; max-width: 100%; margin: 0.6rem 0 1rem; }
p, h2, h3, figcaption, li { overflow-wrap: anywhere; }
td[title] { text-decoration: underline dotted #888; }
th, td { border: 1px solid #bbb; padding: 0.2rem 0.55rem; text-align: right; }
th { background: #eee; } td.text, th.text { text-align: left; }
figure { margin: 1rem 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd;
                                       box-sizing: border-box; }
figcaption { font-size: 0.9rem; color: #333; }
.verdict { font-weight: 600; } .note { color: #333; font-size: 0.92rem; }
nav a { margin-right: 1rem; }
"""


def esc(s) -> str:
    """HTML-escaped text (quotes included): data strings never become markup. The one
    escaping of ``index.html``."""
    return html.escape(str(s), quote=True)


# what CommonMark (and GitHub's tables, strikethrough) reads as markup anywhere in a line: a
# backslash before any of them makes it the character itself; "&" would start an entity, "<"
# raw HTML or an autolink (so ">" is markup only at the start: a quote)
# ("_" inside a word is not; "://" and "www." are where GitHub starts an autolink)
_MD_INLINE = re.compile(r"([\\`*\[\]<&~#]|(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])|(?<=www)\.|:(?=//))")
# what is markup at the start of a paragraph: a list item, a heading underline, a quote
_MD_START = re.compile(r"^([-+=>]|\d+(?=[.)]))")


def md_esc(s, *, cell: bool = False, start: bool = False) -> str:
    """Text for Markdown, shown as written: every character CommonMark reads as markup is
    backslash-escaped (links and images ``[..](..)``, emphasis, code, raw HTML ``<..>``,
    entities ``&..;``, headings), line ends become spaces; ``cell=True`` also escapes ``|``
    (a GitHub table cell), ``start=True`` what is markup at the start of a paragraph (``-``,
    ``+``, ``=``, ``>``, ``1.``). No HTML entities: ``summary.md`` is Markdown, not HTML. The one
    escaping of ``summary.md``."""
    t = " ".join(str(s).replace("\x00", "\ufffd").splitlines()).strip()
    t = _MD_INLINE.sub(r"\\\1", t)
    if cell:
        t = t.replace("|", "\\|")
    if start:
        t = _MD_START.sub(lambda m: m.group(1) + "\\" if m.group(1).isdigit() else "\\" + m.group(1), t)
    return t


def fmt(v, digits=4) -> str:
    """A number as shown: integers whole, floats to ``digits`` significant digits."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{digits}g}"


class Abbrev(str):
    """A table cell shown short (``str`` of it) whose whole text is ``full``: the page gives
    it as a tooltip (``title=``), ``summary.md`` as a footnote under the table."""

    def __new__(cls, short, full):
        self = super().__new__(cls, short)
        self.full = str(full)
        return self


def short_paths(paths) -> list:
    """Each path as an :class:`Abbrev`: its file name, or as many trailing components as
    tell it from the others given; ``None`` stays ``None``."""
    parts = [None if p is None else Path(str(p)).parts for p in paths]
    out = []
    for p, full in zip(parts, paths):
        if p is None or not p:
            out.append(None if full is None else Abbrev(str(full), full))
            continue
        k = 1
        while k < len(p) and sum(1 for q in parts if q is not None and q[-k:] == p[-k:]) > 1:
            k += 1
        short = str(Path(*p[-k:]))
        out.append(Abbrev(short if short == str(full) else "…/" + short
                          if k < len(p) else str(full), full))
    return out


_P_IN_LABEL = re.compile(r"\bP\s*=\s*([-+]?\d[\d.]*(?:[eE][-+]?\d+)?)")


def _label_pressure(label, value):
    """The text ``label`` gives ``value`` as (``"P = 3.53 normal"`` -> ``"3.53"``), if it is
    ``value`` rounded to the digits written; else None."""
    m = _P_IN_LABEL.search(str(label or ""))
    if m is None:
        return None
    t = m.group(1)
    digits = len(re.sub(r"[eE].*$", "", t).replace(".", "").lstrip("+-0")) or 1
    try:
        return t if float(t) == float(f"{float(value):.{digits}g}") else None
    except (ValueError, OverflowError):
        return None


def _json_value(v):
    """A number of ``results.json``: the one plain conversion (:func:`maxforce._plain.plain`),
    a NaN or infinite value by its name (``"nan"``, ``"inf"``: ``null`` would not tell them
    apart)."""
    return plain(v, nonfinite="text")


class Page:
    """Sections of HTML and Markdown, the numbers they show and the figures they embed."""

    def __init__(self, title: str):
        self.title = title
        self.html: list[str] = []
        self.md: list[str] = []
        self.numbers: dict = {}
        self.shown: dict = {}
        self.figures: list[str] = []
        self.sections: list[str] = []
        #: further top-level entries of results.json (e.g. ``comparisons``, ``styles``)
        self.extra: dict = {}
        #: the pools' pressures, each defined once (:meth:`pressure`)
        self.pressures: list[dict] = []

    # -- content -------------------------------------------------------------------------
    def num(self, key: str, value, digits=4, err=None) -> str:
        """Record ``value`` (and its error) under ``key``; return the text shown (escaped)."""
        text = fmt(value, digits)
        self.numbers[key] = _json_value(value)
        if err is not None:
            etext = fmt(err, 2)
            self.numbers[key + ".stderr"] = _json_value(err)
            self.shown[key + ".stderr"] = etext
            self.shown[key] = text
            return f"{text} ± {etext}"
        self.shown[key] = text
        return text

    def pressure(self, value, label=None) -> str:
        """The text of a pool's pressure, defined once for the report: the first call with a
        value (equal within 1e-9, relative) fixes its text, as the pool's label writes it
        (``"P = 3.53 ..."``) when a label does, else to 4 significant digits; every later
        call gets that text. Recorded under ``pressure/<i>`` and in ``results.json``'s
        ``pressures``; ``None`` and non-finite values are ``"n/a"``."""
        if value is None or not math.isfinite(float(value)):
            return "n/a"
        value = float(value)
        for i, p in enumerate(self.pressures):
            if math.isclose(p["value"], value, rel_tol=1e-9, abs_tol=0.0):
                if label is not None and label not in p["labels"]:
                    p["labels"].append(str(label))
                return p["shown"]
        text = _label_pressure(label, value) or fmt(value, 4)
        i = len(self.pressures)
        self.pressures.append({"value": value, "shown": text,
                               "labels": [] if label is None else [str(label)]})
        self.numbers[f"pressure/{i}"] = value
        self.shown[f"pressure/{i}"] = text
        return text

    def section(self, anchor: str, heading: str):
        self.sections.append(anchor)
        self.html.append(f'<h2 id="{esc(anchor)}">{esc(heading)}</h2>')
        self.md.append(f"\n## {md_esc(heading)}\n")

    def sub(self, heading: str):
        self.html.append(f"<h3>{esc(heading)}</h3>")
        self.md.append(f"\n### {md_esc(heading)}\n")

    def para(self, text: str, cls: str = ""):
        c = f' class="{esc(cls)}"' if cls else ""
        self.html.append(f"<p{c}>{esc(text)}</p>")
        self.md.append(md_esc(text, start=True) + "\n")

    def table(self, header, rows):
        """``rows`` of cells; a cell is shown text (numbers already through ``num``), an
        :class:`Abbrev` is shown short with its whole text as a tooltip (and a footnote in
        ``summary.md``). The table scrolls inside its own box when it is wider than the page."""
        def cell(tag, c, k):
            cls = ' class="text"' if k == 0 or isinstance(c, Abbrev) else ""
            tip = f' title="{esc(c.full)}"' if isinstance(c, Abbrev) and c.full != str(c) else ""
            return f"<{tag}{cls}{tip}>{esc(c)}</{tag}>"

        h = "".join(cell("th", c, k) for k, c in enumerate(header))
        body = ["<tr>" + "".join(cell("td", c, k) for k, c in enumerate(r)) + "</tr>"
                for r in rows]
        self.html.append(f'<div class="scroll"><table><thead><tr>{h}</tr></thead>'
                         f"<tbody>{''.join(body)}</tbody></table></div>")
        self.md.append("| " + " | ".join(md_esc(c, cell=True) for c in header) + " |")
        self.md.append("|" + "---|" * len(header))
        notes = {}
        for r in rows:
            for c in r:
                if isinstance(c, Abbrev) and c.full != str(c):
                    notes.setdefault(str(c), c.full)
            self.md.append("| " + " | ".join(md_esc(c, cell=True) for c in r) + " |")
        self.md.append("")
        if notes:   # the whole paths, as a note under the table
            self.md.append(md_esc("Full paths: " + "; ".join(f"{k} = {v}" for k, v in notes.items())
                                  + ".", start=True) + "\n")

    def figure(self, name: str, caption: str):
        """Embed the figure written as ``name``.png/.svg beside the page."""
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", name):
            from ._files import ReportError
            raise ReportError(f"figure name {name!r} is not a plain file name", what=name)
        self.figures.append(name)
        self.html.append(f'<figure><img src="{esc(name)}.png" alt="{esc(caption)}">'
                         f'<figcaption>{esc(caption)} (<a href="{esc(name)}.svg">SVG</a>)'
                         "</figcaption></figure>")
        self.md.append(f"![{md_esc(caption)}]({name}.png)\n")

    # -- output --------------------------------------------------------------------------
    def write(self, out: Path, meta: dict):
        nav = "".join(f'<a href="#{esc(a)}">{esc(a)}</a>' for a in self.sections)
        page = (
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{esc(self.title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{esc(self.title)}</h1><p class=\"note\">{esc(meta['made'])}</p>"
            f"<nav>{nav}</nav>\n" + "\n".join(self.html) + "\n</body></html>\n")
        from ._files import write

        write(out, "index.html", page)
        write(out, "summary.md", f"# {md_esc(self.title)}\n\n{md_esc(meta['made'], start=True)}\n"
                                 + "\n".join(self.md) + "\n")
        doc = {"format": "maxforce.report", "version": 1, "title": self.title, **meta,
               "sections": self.sections, "figures": self.figures, **self.extra,
               "pressures": self.pressures,
               "numbers": self.numbers, "shown": self.shown}
        write(out, "results.json", json.dumps(doc, indent=1, allow_nan=False))
