"""The Sphinx site in docs/ builds with warnings as errors (myst-nb pages, the tutorials
rendered from their percent scripts and executed, the numpydoc API reference of
maxforce.__all__).

The default suite builds the whole site executing one tutorial (``02_experiments``, the
cheapest, or ``01_marginals`` without the shared data; the others render without outputs,
each saying so; tests/test_tutorials.py runs all four as plain Python) and checks its page
shows its printed results and its figure, that long lines wrap in a 1280 px Chromium window,
and that a cell that raises or outruns the per-cell timeout fails the build.
``-m slow`` builds the site with every tutorial executed, as ``python -m sphinx`` does.

Skips with the reason when the docs tools are absent (they are in the ``test`` extra, so CI
has them)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

import maxforce

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SHARED = Path(os.environ.get("MAXFORCE_SHARED", ROOT.parent / "shared"))

for _mod in ("sphinx", "myst_nb", "numpydoc", "jupytext", "jupyter_cache", "ipykernel"):
    try:
        __import__(_mod)
    except ImportError:
        if os.environ.get("CI"):   # CI installs the test extra, which has them: never skipped there
            raise
        pytest.skip(f"{_mod} not installed (pip install -e '.[docs]')", allow_module_level=True)

from test_browser import browser  # noqa: E402,F401  (tests/ is on sys.path under pytest; the fixture)

# the tutorial the default suite executes in the docs build: the cheapest one there is data for
EXECUTED = "02_experiments" if (SHARED / "data").is_dir() else "01_marginals"


def build(src, out, tutorials=None, timeout=900, quiet=True, **env):
    """``python -m sphinx -W`` of ``src`` into ``out`` (its own execution cache); the process."""
    e = {**os.environ, "MAXFORCE_DOCS_CACHE": str(out / ".jupyter_cache"), **env}
    e.pop("MAXFORCE_DOCS_EXECUTE", None)     # the default: execute, cached
    if tutorials is not None:
        e["MAXFORCE_DOCS_TUTORIALS"] = tutorials
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", *(["-q"] if quiet else []),
                           "-b", "html", str(src), str(out / "html"), "-d", str(out / ".doctrees")],
                          capture_output=True, text=True, timeout=timeout, env=e)


class _Outputs(HTMLParser):
    """Collects the text and the image sources inside the page's ``cell_output`` blocks."""

    def __init__(self):
        super().__init__()
        self.depth, self.text, self.imgs = 0, [], []   # depth: open divs inside a cell_output

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if self.depth:
            self.depth += tag == "div"
            if tag == "img":
                self.imgs.append(a.get("src", ""))
        elif tag == "div" and "cell_output" in (a.get("class") or "").split():
            self.depth = 1

    def handle_endtag(self, tag):
        if self.depth and tag == "div":
            self.depth -= 1

    def handle_data(self, data):
        if self.depth:
            self.text.append(data)


def outputs(html):
    """The cell outputs of an executed page: (text of the printed outputs, images shown)."""
    p = _Outputs()
    p.feed(html)
    return "".join(p.text), p.imgs


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    r = build(DOCS, out, tutorials=EXECUTED)
    assert r.returncode == 0, f"sphinx -W failed:\n{r.stdout}\n{r.stderr}"
    return out / "html"


def test_site_builds_every_page(site):
    for page in ("index", "getting-started", "science", "accuracy", "api", "marginal", "joint",
                 "sources", "driver"):
        assert (site / f"{page}.html").is_file(), page
    for tut in sorted((ROOT / "tutorials").glob("[0-9]*.py")):
        html = (site / "tutorials" / f"{tut.stem}.html").read_text()
        title = next(ln for ln in tut.read_text().splitlines() if ln.startswith("# # "))[4:]
        assert title.split(". ", 1)[1] in html  # rendered from the percent script


def test_api_lists_every_public_name(site):
    html = (site / "api.html").read_text()
    for name in maxforce.__all__:
        if name.startswith("_"):
            continue
        assert f"maxforce.{name}" in html or f">{name}<" in html, name
    assert "Parameters" in html  # numpydoc sections rendered


def test_api_documents_the_public_modules_names(site):
    # each public submodule in maxforce.__all__ (families, comparison, bayes, ...) with the
    # callables of its own __all__ (e.g. maxforce.comparison.vuong, Nesting, CompareError)
    html = (site / "api.html").read_text()
    mods = [getattr(maxforce, n) for n in maxforce.__all__
            if type(getattr(maxforce, n)).__name__ == "module"]
    assert {m.__name__ for m in mods} >= {"maxforce.families", "maxforce.comparison",
                                          "maxforce.bayes", "maxforce.studies"}
    for mod in mods:
        for k in getattr(mod, "__all__", []):
            if callable(getattr(mod, k)):
                # indexed once (its anchor); a re-export shown again with its module prefix
                assert f"{mod.__name__}.{k}" in html or (
                    f">{mod.__name__}.<" in html and f">{k}<" in html), f"{mod.__name__}.{k}"
    for k in ("vuong", "CompareError", "ParetoKWarning"):     # indexed under comparison
        assert f"maxforce.comparison.{k}" in html, k
    assert ">maxforce.comparison.<" in html and "maxforce.families.Nesting" in html


def test_accuracy_page_gathers_the_tables(site):
    html = (site / "accuracy.html").read_text()
    assert "joint_accuracy.png" in html and "dblquad" in html and "force_tol" in html and "rtol" in html
    for script in ("bench_marginal.py", "bench_joint.py", "bench_driver.py"):
        assert script in html and (ROOT / "benchmarks" / script).is_file()


def test_executed_tutorial_shows_its_outputs_and_figure(site):
    html = (site / "tutorials" / f"{EXECUTED}.html").read_text()
    text, imgs = outputs(html)
    assert imgs, "no figure in the executed tutorial's outputs"
    for src in imgs:
        assert (site / "tutorials" / src).resolve().stat().st_size > 5000, src   # a drawn PNG
    if EXECUTED == "02_experiments":
        # its printed results: the frames read, the CV, the tangential FitError, the PeGS2 rows
        assert re.search(r"\d+ frames; first: Contacts\(", text)
        assert re.search(r"CV of Fn = 0\.\d+, CV of Ft = \d\.\d+", text)
        assert re.search(r"coefficient of variation \d\.\d+ >= 1", text)   # the FitError's message
        assert "pegs provenance" in text
    else:
        assert re.search(r"P = 83\.5: \d+ particle contacts", text) and "posterior la =" in text
    assert "Traceback" not in text and "Error" not in text.replace("FitError", "")
    assert "built without running its code" not in html
    assert "from the reduced run" in html        # the page says its numbers are the reduced run's


def test_tutorials_not_executed_say_so(site):
    for tut in sorted((ROOT / "tutorials").glob("[0-9]*.py")):
        if tut.stem == EXECUTED:
            continue
        html = (site / "tutorials" / f"{tut.stem}.html").read_text()
        assert "built without running its code" in html, tut.stem
        assert outputs(html) == ("", []), tut.stem


def test_long_lines_wrap_in_a_1280px_window(site, browser):
    browser.set_window_size(1280, 1000)
    for page in (f"tutorials/{EXECUTED}.html", "report.html"):
        browser.get((site / page).resolve().as_uri())
        width, cut = browser.execute_script(
            "return [document.documentElement.scrollWidth, Array.from(document.querySelectorAll('pre'))"
            ".filter(p => p.scrollWidth > p.clientWidth + 1).length]")
        assert width <= 1280 and cut == 0, (page, width, cut)
    # the wrapping is the stylesheet's: without it the same code overflows its box
    browser.get((site / f"tutorials/{EXECUTED}.html").resolve().as_uri())
    cut = browser.execute_script(
        "document.querySelectorAll('pre').forEach(p => p.style.whiteSpace = 'pre');"
        "return Array.from(document.querySelectorAll('pre')).filter(p => p.scrollWidth > p.clientWidth + 1).length")
    assert cut > 0


BAD_CELLS = {"raises": "1 / 0", "outruns the timeout": "import time\ntime.sleep(60)"}


def small_site(tmp_path, cell):
    """A site of one page and one percent-script tutorial ending in ``cell``, with the docs'
    own conf.py and stylesheet."""
    src = tmp_path / "src"
    (src / "tutorials").mkdir(parents=True)
    shutil.copy(DOCS / "conf.py", src / "conf.py")
    shutil.copytree(DOCS / "_static", src / "_static")
    (src / "index.md").write_text("# t\n\n```{toctree}\ntutorials/t\n```\n")
    (src / "tutorials" / "t.py").write_text(
        "# %% [markdown]\n# # A tutorial\n\n# %%\nprint('first cell')\n\n# %%\n" + cell + "\n")
    return src


def test_a_rebuild_takes_the_executed_tutorial_from_the_cache(tmp_path):
    src = small_site(tmp_path, "import time\nprint(f'ran at {time.time_ns()}')")
    runs = [build(src, tmp_path, quiet=False) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[-1].stderr
    assert "Executed notebook" in runs[0].stdout and "Using cached notebook" in runs[1].stdout
    text = outputs((tmp_path / "html" / "tutorials" / "t.html").read_text())[0]
    assert "first cell" in text and "ran at " in text


@pytest.mark.parametrize("cell", BAD_CELLS)
def test_a_failing_cell_fails_the_build(cell, tmp_path):
    src = small_site(tmp_path, BAD_CELLS[cell])
    r = build(src, tmp_path, timeout=300, MAXFORCE_DOCS_TIMEOUT="5")
    assert r.returncode != 0
    assert "Executing notebook failed" in r.stderr and "t.py" in r.stderr, r.stderr[-2000:]
    assert ("ZeroDivisionError" if cell == "raises" else "Timeout") in r.stderr, r.stderr[-2000:]
    assert not (tmp_path / "html" / "tutorials" / "t.html").exists()


@pytest.mark.slow
def test_site_with_every_tutorial_executed(tmp_path):
    r = build(DOCS, tmp_path, timeout=1800)
    assert r.returncode == 0, f"sphinx -W failed:\n{r.stdout}\n{r.stderr}"
    for tut in sorted((ROOT / "tutorials").glob("[0-9]*.py")):
        html = (tmp_path / "html" / "tutorials" / f"{tut.stem}.html").read_text()
        if "built without running its code" in html:   # its inputs are absent here: say which
            assert tut.stem in ("02_experiments", "04_liggghts") and not os.environ.get("CI"), tut.stem
            continue
        text, imgs = outputs(html)
        assert text.strip(), tut.stem
        assert imgs or tut.stem == "04_liggghts", tut.stem     # 04 prints its comparison, draws none
