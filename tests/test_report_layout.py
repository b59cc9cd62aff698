"""Pages a physicist can read (issue 23, part 3): comparison rows in the order the models were
requested, named, each with ``converged``; one colour and line style per model in every
figure; tables that scroll in their own box; file paths shortened with the whole path kept;
figures no wider than the page; a pool's pressure written once; the Coulomb edge over the
contours."""
from __future__ import annotations

import html
import json
import re
import struct
import warnings

import numpy as np
import pytest

import maxforce
from maxforce.contacts import Provenance
from maxforce.reporting import _figures as figs
from maxforce.reporting._page import Abbrev, short_paths
from maxforce.reporting._styles import STYLES, StyleMap

ASKED = ("exponential", "maxent", "q-model")
LONG = "/a/very/long/path/to/a/simulation/run/folder/post/dump_with_a_long_name_{}.txt"


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def _idata(fit, rng, n=300):
    import arviz as az

    post = {p: rng.normal(v, s, (1, n)) for p, v, s in
            zip(("la", "lb", "scale"), (fit.la, fit.lb, fit.scale), fit.stderr)}
    return az.from_dict(posterior=post, attrs={"tau": [10.0, 11.0, 9.0], "n_tau": 60.0})


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    """Two pressures whose comparisons rank the forms differently."""
    rng = np.random.default_rng(11)
    res, comps = {}, []
    for k, (P, x) in enumerate(((3.526, maxforce.maxent_marginal(1.0, 0.02, scale=2.0)
                                          .rvs(700, random_state=rng)),
                                (9.99, maxforce.maxent_marginal(-0.6, 0.9, scale=7.0)
                                 .rvs(700, random_state=rng)))):
        lab = f"P = {P:.3g}"
        c = maxforce.Contacts(fn=x, ft=0.3 * x, mu=0.5, pressure=P,
                              provenance=Provenance("table", file=LONG.format(k), rows_in=700))
        fit = maxforce.fit_marginal(x)
        res[f"{lab} contacts"] = c
        res[f"{lab} normal"] = {"fit": fit, "forces": x, "component": "normal", "pressure": P}
        comp = maxforce.compare(x, models=ASKED, loo=False, bootstrap=0)
        comps.append(comp)
        res[f"{lab}: forms compared"] = comp
    res["P = 3.53 normal, posterior"] = _idata(res["P = 3.53 normal"]["fit"], rng)
    d = tmp_path_factory.mktemp("layout") / "r"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        maxforce.report(res, d)
    return d, json.loads((d / "results.json").read_text()), comps


def test_the_two_comparisons_rank_differently(two):
    _, _, comps = two
    assert comps[0].ranking != comps[1].ranking   # else the order test below proves nothing


def test_comparison_rows_in_the_order_asked_named_with_converged(two):
    _, doc, comps = two
    assert [c["label"] for c in doc["comparisons"]] == ["P = 3.53: forms compared",
                                                        "P = 9.99: forms compared"]
    for k, (entry, comp) in enumerate(zip(doc["comparisons"], comps)):
        assert entry["models"] == list(ASKED) and entry["ranked_by"] == "aic"
        assert [r["model"] for r in entry["rows"]] == list(ASKED)
        by = {r["model"]: r for r in comp.rows}
        for i, r in enumerate(entry["rows"]):
            assert r["converged"] is bool(by[r["model"]]["converged"])
            assert r["rank"] == by[r["model"]]["rank"] and r["aic"] == by[r["model"]]["aic"]
            assert doc["numbers"][f"comparison/{k}/{i}/model"] == r["model"]
            assert doc["numbers"][f"comparison/{k}/{i}/aic"] == by[r["model"]]["aic"]
            assert doc["numbers"][f"comparison/{k}/{i}/converged"] is r["converged"]
        assert {(p["a"], p["b"]) for p in entry["pairs"]} == {(p["a"], p["b"]) for p in comp.pairs}


def test_the_page_shows_the_rows_in_that_order(two):
    d, _, _ = two
    text = (d / "index.html").read_text()
    for section in text.split("<h3>")[1:]:
        if "forms compared" not in section.split("</h3>")[0]:
            continue
        first = re.search(r"<tbody>(.*?)</tbody>", section).group(1)
        names = re.findall(r'<tr><td class="text">([^<]*)</td>', first)
        assert names == list(ASKED)


def test_certification_attributes_are_read_by_name(tmp_path):
    """A row or its model's fit that says more than ``converged`` (the optimum, the
    uncertainty) has it carried to results.json and shown."""
    class Fit:
        optimum_ok = False
        uncertainty = "profile"

    class Model:
        fit = Fit()

    class Table:
        models = {"b": Model(), "a": None}
        rows = [{"model": "a", "rank": 0, "aic": 1.0, "converged": True},
                {"model": "b", "rank": 1, "aic": 3.0, "converged": False}]

        def to_markdown(self):
            return ""

    maxforce.report({"c": Table()}, tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    rows = doc["comparisons"][0]["rows"]
    assert [r["model"] for r in rows] == ["b", "a"]          # the models' order, not the rank
    assert rows[0] == {"model": "b", "rank": 1, "aic": 3.0, "converged": False,
                       "optimum_ok": False, "uncertainty": "profile"}
    assert "optimum_ok" not in rows[1] and rows[1]["converged"] is True
    body = (tmp_path / "r" / "index.html").read_text()
    assert "optimum certified" in body and ">profile<" in body


def test_one_style_per_model_in_every_figure():
    m = StyleMap(["maxent"])
    assert m("maxent") == STYLES[0]
    a = [m(n) for n in ("exponential", "q-model", "blair")]
    assert [m(n) for n in ("blair", "q-model", "exponential")] == a[::-1]   # fixed at first ask
    many = StyleMap(f"m{i}" for i in range(36))
    assert len({(c, str(ls)) for c, ls in (many(f"m{i}") for i in range(36))}) == 36
    assert m.to_dict()["maxent"] == {"color": "#000000", "linestyle": "-"}
    # the comparison figure draws each form in its style, whatever the order given
    d = maxforce.maxent_marginal(-0.5, 0.8)
    with figs.style():
        lines = []
        for order in (("q-model", "blair", "exponential"), ("exponential", "blair", "q-model")):
            fig = figs.comparison([(n, d) for n in order], None, 1.0, "x", m)
            lines.append({ln.get_label(): (ln.get_color(), ln.get_linestyle())
                          for ln in fig.axes[0].lines})
            figs._plt().close(fig)
    assert lines[0] == lines[1]
    assert lines[0]["blair"][0] == m("blair")[0]


def test_figures_take_the_reports_map_when_given_none():
    """While a report draws, its map is the current one: the marginal figure's maxent curve
    is in the colour the map gives maxent (here not the first)."""
    from maxforce.mapreduce import ForceHistogram
    from maxforce.reporting._styles import current, using

    x = maxforce.maxent_marginal(-0.5, 0.8).rvs(400, random_state=2)
    fit = maxforce.fit_marginal(x)
    m = StyleMap(["exponential", "maxent"])
    with figs.style(), using(m):
        assert current() is m
        fig, _ = figs.marginal(fit, ForceHistogram.of(x), "x")
        colours = {ln.get_color() for ln in fig.axes[0].lines if ln.get_label().startswith("maxent")}
        figs._plt().close(fig)
    assert colours == {m("maxent")[0]} and m("maxent") == STYLES[1]
    assert current() is not m and current()("maxent") == STYLES[0]


def test_styles_in_results_json_follow_the_requested_order(two):
    _, doc, _ = two
    assert list(doc["styles"]) == ["maxent", "exponential", "q-model"]   # the paper's, then as asked
    assert doc["styles"]["maxent"] == {"color": STYLES[0][0], "linestyle": "-"}
    assert doc["styles"]["exponential"]["color"] == STYLES[1][0]


def test_every_table_scrolls_in_its_own_box(two):
    d, _, _ = two
    text = (d / "index.html").read_text()
    assert text.count("<table>") == text.count('<div class="scroll"><table>') > 3
    assert re.search(r"div\.scroll\s*\{[^}]*overflow-x:\s*auto", text)


def test_paths_shortened_whole_path_kept(two):
    d, doc, _ = two
    text = (d / "index.html").read_text()
    for k in range(2):
        full, short = LONG.format(k), f"\u2026/dump_with_a_long_name_{k}.txt"
        assert f'title="{html.escape(full)}">{html.escape(short)}</td>' in text
        assert f">{full}<" not in text
        md = (d / "summary.md").read_text().replace("\\", "")   # as the Markdown reads
        assert f"{short} = {full}" in md                         # a note under the table
    cut = short_paths(["/x/a/f.txt", "/x/b/f.txt", "g.txt", "/r/h.txt"])
    assert [str(c) for c in cut] == ["\u2026/a/f.txt", "\u2026/b/f.txt", "g.txt", "\u2026/h.txt"]
    assert all(isinstance(c, Abbrev) for c in cut) and cut[0].full == "/x/a/f.txt"


def test_a_pools_pressure_is_written_once(two):
    d, doc, _ = two
    assert [(p["value"], p["shown"]) for p in doc["pressures"]] == [(3.526, "3.53"), (9.99, "9.99")]
    assert doc["shown"]["data/0/pressure"] == "3.53" and doc["numbers"]["data/0/pressure"] == 3.526
    assert "3.526" not in re.sub(r"<[^>]+>", " ", (d / "index.html").read_text())
    assert set(doc["pressures"][0]["labels"]) >= {"P = 3.53 contacts", "P = 3.53 normal"}


def test_a_pressure_without_a_label_gets_four_digits(tmp_path):
    c = maxforce.Contacts(fn=np.linspace(0.1, 3, 200), ft=np.linspace(0, 1, 200), pressure=3.14159)
    maxforce.report({"run": c}, tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["pressures"] == [{"value": 3.14159, "shown": "3.142", "labels": ["run"]}]


def test_figures_are_no_wider_than_the_page(two):
    d, doc, _ = two
    assert {"trace-0", "pair-0", "comparison-0", "marginal-0"} <= set(doc["figures"])
    for name in doc["figures"]:
        w, h = _png_size(d / f"{name}.png")
        assert w <= 1152, (name, w)   # the page's column: 72rem at 16 px
    assert _png_size(d / "pair-0.png")[0] < 1000   # three parameters: 2.6 in each


def test_trace_titles_clear_the_ticks_above():
    rng = np.random.default_rng(3)
    fit = maxforce.fit_marginal(rng.exponential(1.0, 300))
    idata = _idata(fit, rng)
    with figs.style(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        fig = figs.trace(idata, ["la", "lb", "scale"])
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        titles = [ax.title.get_window_extent(r) for ax in fig.axes if ax.get_title()]
        ticks = [t.get_window_extent(r) for ax in fig.axes
                 for t in ax.get_xticklabels() + ax.get_yticklabels() if t.get_text()]
        sizes = {ax.title.get_fontsize() for ax in fig.axes}
        figs._plt().close(fig)
    assert len(titles) == 6 and ticks
    assert sizes == {figs.STYLE["font.size"]}
    assert not any(a.overlaps(b) for a in titles for b in ticks)


def test_the_coulomb_edge_is_drawn_over_the_contours():
    from matplotlib.collections import Collection

    rng = np.random.default_rng(5)
    j = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0)
    x = j.rvs(1500, random_state=rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        jf = maxforce.fit_joint(3 * x[:, 0], 0.5 * x[:, 1], 2.0 * 0.5 / 3, on_violation="clip",
                                boundary="allow")
    with figs.style():
        fig = figs.joint(jf, 3 * x[:, 0] / jf.mean_fn, 0.5 * x[:, 1] / jf.mean_ft, "s", StyleMap())
        ax = fig.axes[0]
        edge = [ln for ln in ax.lines if ln.get_label().startswith("Coulomb edge")]
        under = [c.get_zorder() for c in ax.get_children() if isinstance(c, Collection)]
        w = fig.get_size_inches()[0] * 100
        figs._plt().close(fig)
    assert edge and under and edge[0].get_zorder() > max(under)
    assert w <= 1152
