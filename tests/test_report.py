"""maxforce.report: the directory it writes, every shown number in results.json, escaping."""
from __future__ import annotations

import html
import json
import re
import warnings

import numpy as np
import pytest

import maxforce
from maxforce.contacts import Provenance
from maxforce.reporting import ReportError, prepare_dir

EVIL = "<img src=x onerror=alert(1)>.dump"


def _idata(fit, rng, ntau=60.0, n=400):
    import arviz as az

    post = {"la": rng.normal(fit.la, fit.stderr[0], (4, n)),
            "lb": rng.normal(fit.lb, fit.stderr[1], (4, n)),
            "scale": rng.normal(fit.scale, fit.stderr[2], (4, n))}
    return az.from_dict(posterior=post, observed_data={"forces": np.ones(5)},
                        attrs={"tau": [12.0, 14.0, 11.0], "n_tau": ntau})


def _md_html(md: str) -> str:
    """``md`` rendered by a CommonMark parser with GitHub's tables (markdown-it-py)."""
    markdown_it = pytest.importorskip("markdown_it", reason="markdown-it-py (the docs extra) renders summary.md")
    return markdown_it.MarkdownIt("commonmark").enable(["table", "strikethrough"]).render(md)


def _md_text(md: str) -> str:
    """The text a reader of the rendered ``md`` sees (a figure's caption is its image's alt
    text; tags stripped, entities decoded)."""
    h = re.sub(r'<img [^>]*alt="([^"]*)"[^>]*>', r" \1 ", _md_html(md))
    return html.unescape(re.sub(r"<[^>]+>", " ", h))


class _Table:
    """A comparison table as maxforce.compare will give it (duck-typed)."""

    def __init__(self, rows):
        self.rows = rows

    def to_markdown(self):
        return "\n".join(str(r) for r in self.rows)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    rng = np.random.default_rng(5)
    j = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0)
    x = j.rvs(2000, random_state=rng)
    c = maxforce.Contacts(fn=3 * x[:, 0], ft=0.5 * x[:, 1], mu=2.0 * 0.5 / 3, pressure=3.25,
                          provenance=Provenance("table", file=EVIL, rows_in=2000,
                                                notes=("<b>bold</b> & note",)))
    fn, ft = maxforce.fit_marginal(c.fn), maxforce.fit_marginal(c.ft, threshold=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        jf = maxforce.fit_joint(c.fn, c.ft, c.mu, on_violation="clip", boundary="allow")
    idata = _idata(fn, rng)
    table = _Table([{"form": "maxent", "loo": -1234.5, "aic": 2.0,
                     "dist": maxforce.maxent_marginal(fn.la, fn.lb)},
                    {"form": "<exponential>", "loo": -1300.25, "aic": 130.0}])
    d = tmp_path_factory.mktemp("rep") / "report"
    page = maxforce.report({"data": c, "normal": {"fit": fn, "posterior": idata},
                            "tangential": ft, "joint": jf, "posterior": idata,
                            "comparison": table}, d, title="<script>alert('t')</script>")
    return d, page, dict(fn=fn, ft=ft, jf=jf, c=c)


def test_layout_and_figures(written):
    d, page, _ = written
    assert page == d / "index.html"
    doc = json.loads((d / "results.json").read_text())
    assert doc["sections"] == ["conclusions", "data", "marginals", "bayes", "comparison", "joint"]
    assert doc["figures"], "no figures written"
    for name in doc["figures"]:
        assert (d / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (d / f"{name}.svg").read_bytes()[:2000]
    text = (d / "index.html").read_text()
    for name in doc["figures"]:  # figures beside the page, linked relatively
        assert f'src="{name}.png"' in text
    assert "http://" not in text.replace("http://www.w3.org", "") and "https://" not in text
    assert (d / "summary.md").read_text().startswith("# ")


def test_every_number_is_the_fits_and_is_shown(written):
    d, _, r = written
    doc = json.loads((d / "results.json").read_text())
    nums, shown = doc["numbers"], doc["shown"]
    assert nums["marginal/0/la"] == r["fn"].la and nums["marginal/0/la.stderr"] == r["fn"].stderr[0]
    assert nums["marginal/1/lb"] == r["ft"].lb and nums["marginal/1/n"] == r["ft"].n
    assert nums["joint/0/lc"] == r["jf"].multipliers["lc"]
    assert nums["data/0/rows"] == 2000 and nums["data/0/pressure"] == 3.25
    assert nums["comparison/0/1/loo"] == -1300.25 and nums["comparison/0/1/model"] == "<exponential>"
    assert nums["pressure/0"] == 3.25 and shown["data/0/pressure"] == "3.25"
    # the HTML's text holds every shown string (tags stripped, entities decoded)
    body = html.unescape(re.sub(r"<[^>]+>", " ", (d / "index.html").read_text()))
    missing = [k for k, t in shown.items() if t not in body]
    assert not missing, missing[:5]
    md = _md_text((d / "summary.md").read_text())
    missing = [k for k, t in shown.items() if t not in md]
    assert not missing, missing[:5]


def test_data_strings_are_escaped_and_no_script_ships(written):
    d, _, _ = written
    text = (d / "index.html").read_text()
    assert "<script" not in text.lower()
    assert EVIL not in text and html.escape(EVIL) in text
    assert "<b>bold</b>" not in text and "&lt;b&gt;bold&lt;/b&gt; &amp; note" in text
    assert "onerror=alert" not in re.sub(r"&lt;.*?&gt;", "", text)
    assert "script-src 'none'" in text  # the CSP forbids any script at all
    md = (d / "summary.md").read_text()
    assert "&lt;" not in md and "&#x27;" not in md   # Markdown, not HTML entities
    rendered = _md_html(md)
    assert "<script" not in rendered and "onerror" not in re.sub(r"&lt;.*?&gt;", "", rendered)
    # each data string reads as written: the title, the file name, the note
    text = _md_text(md)
    assert "<script>alert('t')</script>" in text and EVIL in text and "<b>bold</b> & note" in text


def test_bayes_verdict_and_failed_fit(tmp_path):
    rng = np.random.default_rng(1)
    f = maxforce.fit_marginal(rng.gamma(3.0, 1.0, 500))
    short = _idata(f, rng, ntau=8.0)
    bad = maxforce.errors.FitError("fit_marginal: all 5 forces equal", reason="constant")
    maxforce.report({"posterior": short, "broken": {"fit": bad}}, tmp_path / "r")
    text = (tmp_path / "r" / "index.html").read_text()
    assert "Not converged: the chain is only 8 autocorrelation times long" in text
    assert "constant" in text and "all 5 forces equal" in text


def test_simulation_section(tmp_path):
    from maxforce import scenes

    run = maxforce.simulate(scenes.default(packing={"n": 40}, protocol={
        "compress": [4.0], "decompress": [2.0]}))
    maxforce.report(run, tmp_path / "s")
    doc = json.loads((tmp_path / "s" / "results.json").read_text())
    assert doc["sections"] == ["conclusions", "simulation"]
    P, ns = run.slip_curve()[:2]
    assert [doc["numbers"][f"simulation/0/slips/{i}/Ns"] for i in range(len(P))] == ns.tolist()
    assert doc["numbers"]["simulation/0/stage/0/pressure"] == run.stages["pressure_walls"][0]


def test_loose_fits_find_their_data(tmp_path):
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((3000, 2), random_state=9)
    c = maxforce.Contacts(fn=x[:, 0], ft=x[:, 1])
    fits = [maxforce.fit_marginal(c.fn), maxforce.fit_marginal(c.ft, threshold=0.2)]
    maxforce.report([c, *fits], tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["numbers"]["marginal/0/label"].endswith("normal")
    assert doc["numbers"]["marginal/1/label"].endswith("tangential")
    assert {"marginal-0", "marginal-1"} <= set(doc["figures"])  # each drawn over its data


def test_refuses_what_it_cannot_write(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ReportError, match="is a file"):
        prepare_dir(f)
    other = tmp_path / "other"
    other.mkdir()
    (other / "thesis.tex").write_text("x")
    with pytest.raises(ReportError, match="not empty") as e:
        maxforce.report(maxforce.fit_marginal([1.0, 2.0, 0.5, 3.0]), other)
    assert e.value.path == str(other)
    with pytest.raises(ReportError, match="cannot show a str"):
        maxforce.report("forces.txt", tmp_path / "new")


def test_log_tick_labels_are_matplotlibs_in_plain_text():
    # every label matplotlib's own log formatter gives on a drawn axis, rewritten with
    # superscripts; the reference spells each tick's value from its mantissa and exponent,
    # the exponent digit by digit by the Unicode names of the superscripts
    import unicodedata

    from maxforce.reporting._figures import _plt, plain_power

    plt = _plt()
    fig, ax = plt.subplots(figsize=(2, 3), dpi=50)
    checked = 0
    for lo, hi in ((1e-13, 1e17), (2e-4, 3e-3), (0.5, 40)):
        ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        fig.canvas.draw()
        for locs, labels in ((ax.yaxis.get_majorticklocs(), ax.get_yticklabels()),
                             (ax.yaxis.get_minorticklocs(), ax.get_yticklabels(minor=True))):
            for v, t in zip(locs, labels):
                if not t.get_text():
                    continue
                exp = int(np.floor(np.log10(v) + 1e-9))
                mant = round(v / 10.0 ** exp)
                sup = "".join(unicodedata.lookup("SUPERSCRIPT " + (
                    "MINUS" if ch == "-" else unicodedata.name(ch).split()[-1])) for ch in str(exp))
                assert plain_power(t.get_text()) == (f"{mant}\u00d7" if mant != 1 else "") + \
                    "10" + sup, (v, t.get_text())
                checked += 1
    plt.close(fig)
    assert checked > 20
    assert plain_power("0.5") == "0.5" and plain_power("$x$") == "$x$"


def test_log_axes_carry_no_mathtext(written):
    d, _, _ = written
    svg = (d / "marginal-0.svg").read_text()
    assert "\\mathdefault" not in svg and "10\u207b" in svg   # e.g. 10⁻² on the log axis


@pytest.mark.parametrize("which,lims,replaced", [("y", (1e-7, 3.0), True),
                                                 ("x", (0.02, 400.0), True),
                                                 ("y", (0.2, 1.5), False)])  # labelled minors
def test_one_artist_minor_marks_draw_matplotlibs_ticks(which, lims, replaced):
    # the reference is matplotlib drawing its own Tick objects: the same pixels
    from maxforce.reporting._figures import _plt, log_axis, unlabelled_minor_marks

    plt = _plt()
    pngs = []
    for light in (False, True):
        fig, ax = plt.subplots(figsize=(4, 4), dpi=50)
        ax.plot([1, 2], [1, 2])
        log_axis(ax, which)
        (ax.set_ylim if which == "y" else ax.set_xlim)(*lims)
        assert len((ax.yaxis if which == "y" else ax.xaxis).get_minor_locator()()) > 8
        if light:
            unlabelled_minor_marks(fig)
            minor = (ax.yaxis if which == "y" else ax.xaxis).get_minor_locator()
            assert (type(minor).__name__ == "NullLocator") == replaced
        fig.canvas.draw()
        pngs.append(np.asarray(fig.canvas.buffer_rgba()).copy())
        plt.close(fig)
    assert np.array_equal(pngs[0], pngs[1])


def test_a_real_comparison_draws_every_form(tmp_path):
    """A maxforce.compare table (no LOO) is shown with all its forms on one plot, over the
    compared observations' histogram."""
    x = maxforce.maxent_marginal(-0.65, 0.58, scale=3.0).rvs(1500, random_state=np.random.default_rng(4))
    c = maxforce.compare(x, loo=False, bootstrap=0)   # the plot needs no test references
    maxforce.report({"comparison": c}, tmp_path / "r")
    assert (tmp_path / "r" / "comparison-0.png").stat().st_size > 0
    assert (tmp_path / "r" / "comparison-0.svg").stat().st_size > 0
    shown = json.loads((tmp_path / "r" / "results.json").read_text())
    assert "comparison" in json.dumps(shown)


def test_report_leaves_the_callers_matplotlib_settings(tmp_path):
    import matplotlib

    before = dict(matplotlib.rcParams)
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs(500, random_state=1)
    maxforce.report(maxforce.fit_marginal(x), tmp_path / "r")
    after = dict(matplotlib.rcParams)
    assert {k for k in before if before[k] != after[k]} <= {"backend"}
    assert (tmp_path / "r" / "index.html").exists()


@pytest.mark.parametrize("chains", [1, 2])
def test_real_bayes_sample_is_reported_by_its_own_attrs(tmp_path, chains):
    """bayes.sample -> report through the keys both read (bayes.SampleAttrs): with two
    independent ensembles r_hat is judged; with one, the note says why it is not."""
    from maxforce import bayes
    K = bayes.SampleAttrs
    x = maxforce.maxent_marginal(-0.65, 0.58).rvs(300, random_state=np.random.default_rng(7))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = bayes.sample("maxent", x, steps=300, chains=chains, seed=1, progress=False,
                             predictive=False, log_likelihood=False)
    assert idata.attrs[K.CHAINS] == chains and idata.attrs[K.FAMILY] == "maxent"
    assert idata.posterior.sizes["chain"] == chains
    assert list(idata.attrs[K.PARAMETERS]) == ["la_s", "lb_s"]
    maxforce.report({"posterior": idata}, tmp_path / "r")
    text = (tmp_path / "r" / "index.html").read_text()
    assert ("r_hat of the independent ensembles is" in text) == (chains == 2)
    assert ("walkers of one emcee ensemble" in text) == (chains == 1)


def test_every_fit_can_be_reported(tmp_path):
    """A form's fit and a fit on the maxent family's face (FitResults, not MarginalFit or
    JointFit) get the generic section: their parameters, errors and criteria."""
    from maxforce import families
    rng = np.random.default_rng(3)
    q = families.get("q-model").fit(rng.gamma(2.0, 1.5, 800))
    wide = np.r_[rng.exponential(1.0, 600), rng.exponential(6.0, 200)]   # cv > 1: the face
    face = families.MaxentClosed().fit(wide)
    assert isinstance(face, families.FitResult) and face.theta[1] == 0.0
    maxforce.report({"q": q, "face": face}, tmp_path / "r")
    text = (tmp_path / "r" / "index.html").read_text()
    assert "Other fits" in text and "lb = 0" in text
    # each fit's certification in the one rule: the q-model's optimum with Hessian errors, the
    # face fit's as its FitResult says (certified on the face, errors by profile or Hessian)
    assert q.optimum_ok and q.uncertainty == "hessian"
    assert "optimum certified; errors from the observed information" in text
    assert ("NOT certified" in text) == (not (q.optimum_ok and face.optimum_ok))
    shown = json.loads((tmp_path / "r" / "results.json").read_text())
    assert json.dumps(shown).count("loglike") >= 2
    nums = json.dumps(shown)
    assert f"{q.theta[0]:.4g}"[:4] in nums
