"""Reports write only where told (issue 22, part 6): inside the output directory, never
through a symbolic link, nothing left behind when they fail, names a file system takes; and
``summary.md`` is Markdown in which every data string reads as written (issue 23, part 3)."""
from __future__ import annotations

import html
import json
import os
import re

import numpy as np
import pytest

import maxforce
from maxforce.contacts import Provenance
from maxforce.errors import ArgumentError
from maxforce.reporting import ReportError, prepare_dir
from maxforce.reporting._page import md_esc

pytestmark = pytest.mark.skipif(not hasattr(os, "symlink"), reason="the file system has no symbolic links")


@pytest.fixture(scope="module")
def fit():
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs(400, random_state=2)
    return maxforce.fit_marginal(x)


def _victim(tmp_path, name="victim.txt"):
    v = tmp_path / name
    v.write_text("precious\n")
    return v


def test_planted_links_in_an_earlier_report_are_replaced_not_followed(tmp_path, fit):
    out = tmp_path / "rep"
    maxforce.report(fit, out)
    names = ["index.html", "summary.md", "results.json"] + [f"{n}.{e}" for n in json.loads(
        (out / "results.json").read_text())["figures"] for e in ("png", "svg")]
    victims = {}
    for k, name in enumerate(names):
        v = _victim(tmp_path, f"victim{k}.txt")
        (out / name).unlink()
        (out / name).symlink_to(v)
        victims[name] = v
    # a planted results.json is not an earlier report: refused, its target untouched
    with pytest.raises(ReportError, match="no earlier"):
        maxforce.report(fit, out)
    assert victims["results.json"].read_text() == "precious\n"
    (out / "results.json").unlink()
    (out / "results.json").write_text("{}")
    maxforce.report(fit, out)
    for name, v in victims.items():
        assert v.read_text() == "precious\n", name                 # the target is untouched
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 0, name
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]    # no temporary file left


def test_the_write_test_never_follows_a_planted_link(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    v = _victim(tmp_path)
    (out / "results.json").write_text("{}")                         # an earlier report
    (out / ".maxforce-write-test").symlink_to(v)                     # the old fixed name
    prepare_dir(out)
    assert v.read_text() == "precious\n"
    assert sorted(os.listdir(out)) == [".maxforce-write-test", "results.json"]


def test_an_output_folder_that_is_a_link_is_refused_unless_told(tmp_path, fit):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    link = tmp_path / "out"
    link.symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(ReportError, match="symbolic link") as ei:
        maxforce.report(fit, link)
    assert ei.value.what == "symlink" and os.listdir(elsewhere) == []
    with pytest.raises(ReportError, match="allow_symlink"):
        prepare_dir(link)
    page = maxforce.report(fit, link, allow_symlink=True)
    assert page == elsewhere / "index.html" and page.is_file()


@pytest.mark.parametrize("name", ["bad\x00name", "x" * 300, "a/" + "é" * 130])
def test_names_no_file_system_takes_are_argument_errors(tmp_path, fit, name):
    with pytest.raises(ArgumentError) as ei:
        maxforce.report(fit, tmp_path / name)
    assert ei.value.name == "path" and len(str(ei.value)) < 400
    with pytest.raises(ArgumentError):
        prepare_dir(str(tmp_path / name))
    assert os.listdir(tmp_path) == []


def test_a_failed_report_leaves_no_directory(tmp_path, fit, monkeypatch):
    new = tmp_path / "a" / "b" / "rep"
    prepare_dir(new)                                     # checks, creates nothing
    assert not (tmp_path / "a").exists()
    with pytest.raises(ReportError, match="cannot show a str"):
        maxforce.report("forces.txt", new)
    assert os.listdir(tmp_path) == []
    # a failure after the figures were written: what it made is removed again
    from maxforce.reporting import _page

    written = []
    real = _page.Page.write

    def broken(self, out, meta):
        written.extend(os.listdir(out.path))
        raise ReportError("writing failed", what="page")

    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((300, 2), random_state=1)
    c = maxforce.Contacts(fn=x[:, 0], ft=x[:, 1])
    items = [c, maxforce.fit_marginal(c.fn)]
    monkeypatch.setattr(_page.Page, "write", broken)
    with pytest.raises(ReportError, match="writing failed"):
        maxforce.report(items, new)
    assert any(n.endswith(".png") for n in written)       # it had written the figures
    assert os.listdir(tmp_path) == []
    # an earlier report's directory is kept, with what it held
    monkeypatch.setattr(_page.Page, "write", real)
    maxforce.report(items, new)
    before = sorted(os.listdir(new))
    monkeypatch.setattr(_page.Page, "write", broken)
    with pytest.raises(ReportError):
        maxforce.report(items, new)
    assert sorted(os.listdir(new)) == before


def test_files_are_readable_like_any_the_user_writes(tmp_path, fit):
    page = maxforce.report(fit, tmp_path / "rep")
    umask = os.umask(0)
    os.umask(umask)
    assert page.stat().st_mode & 0o777 == 0o666 & ~umask


# ---------------------------------------------------------------------- Markdown
EVIL_MD = "![t](https://evil.example/t.png)"


def _render(md: str) -> str:
    markdown_it = pytest.importorskip("markdown_it", reason="markdown-it-py (the docs extra) renders summary.md")
    return markdown_it.MarkdownIt("commonmark").enable(["table", "strikethrough"]).render(md)


def test_markdown_in_data_strings_renders_as_text(tmp_path):
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((600, 2), random_state=4)
    strings = {"title": EVIL_MD + " *bold* <b>x</b> &amp; | `code`",
               "file": "[click](https://evil.example/)_run_1.dump",
               "note": "1. <img src=https://evil.example/i.png> ~~gone~~ # not a heading",
               "label": "- a [ref]: https://evil.example/ref |pipe|"}
    c = maxforce.Contacts(fn=x[:, 0], ft=x[:, 1], provenance=Provenance(
        "table", file=strings["file"], rows_in=600, notes=(strings["note"],)))
    out = tmp_path / "rep"
    maxforce.report({strings["label"]: [c, maxforce.fit_marginal(c.fn)]}, out, title=strings["title"])
    md = (out / "summary.md").read_text()
    # Markdown, not HTML: no entities (a literal "&amp;" in the data stays as written)
    assert not re.search(r"&(gt|lt|#x27|#39|quot);", md)
    rendered = _render(md)
    figures = set(json.loads((out / "results.json").read_text())["figures"])
    imgs = re.findall(r'<img src="([^"]*)"', rendered)
    assert imgs and all(s.removesuffix(".png") in figures for s in imgs)    # only our own figures
    assert "evil.example" not in "".join(re.findall(r'(?:href|src)="([^"]*)"', rendered))
    # the only markup is the report's own: headings, paragraphs, tables, its figures
    tags = set(re.findall(r"</?([a-z0-9]+)", rendered))
    assert tags <= {"h1", "h2", "h3", "p", "table", "thead", "tbody", "tr", "th", "td", "img"}, tags
    text = html.unescape(re.sub(r"<[^>]+>", " ", re.sub(r'<img [^>]*alt="([^"]*)"[^>]*>', r" \1 ", rendered)))
    for k, s in strings.items():
        assert s in text, (k, s)
    h1 = re.search(r"<h1>(.*?)</h1>", rendered).group(1)
    assert html.unescape(h1) == strings["title"]
    # the pipes inside table cells keep the table's columns
    for table in re.findall(r"<table>.*?</table>", rendered, flags=re.S):
        rows = re.findall(r"<tr>(.*?)</tr>", table, flags=re.S)
        assert len({len(re.findall(r"<t[hd]", r)) for r in rows}) == 1


def test_one_markdown_escape_and_one_html_escape():
    from maxforce.reporting._page import esc

    for s in [EVIL_MD, "<script>x</script>", "a & b", "x86_64 _e_ *s*", "1. item", "- item", "a|b",
              "back\\slash", "www.evil.example", "http://evil.example"]:
        rendered = _render(md_esc(s, start=True))
        assert html.unescape(re.sub(r"<[^>]+>", "", rendered)).strip() == s, s
        assert rendered.startswith("<p>") and "<a " not in rendered and "<img" not in rendered
        assert html.unescape(esc(s)) == s and "<" not in esc(s)
    cell = _render("| h |\n|---|\n| " + md_esc("a|b", cell=True) + " |\n")
    assert "<td>a|b</td>" in cell


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

_TEXT = st.text(st.characters(min_codepoint=32, max_codepoint=0x24F, blacklist_categories=("Cs", "Cc")),
                max_size=40)


@settings(max_examples=300, deadline=None)
@given(s=_TEXT, cell=st.booleans())
def test_any_text_renders_as_itself(s, cell):
    # md_esc is the one Markdown escape: whatever the string, CommonMark (with GitHub's
    # tables) shows it as written, in a paragraph and in a table cell, with no markup
    s = " ".join(s.split())
    if not s:
        return
    md = ("| h |\n|---|\n| " + md_esc(s, cell=True) + " |\n") if cell else md_esc(s, start=True)
    rendered = _render(md)
    inner = re.sub(r"^<(p|table)>|</(p|table)>$", "", rendered.strip())
    if cell:
        inner = re.search(r"<td>(.*)</td>", rendered, flags=re.S).group(1)
    assert not re.search(r"<(?!/?(thead|tbody|tr|th|td)\b)", inner), (s, md, rendered)
    assert html.unescape(inner) == s, (s, md, rendered)
