"""The reports opened in a real browser (headless Chromium through selenium): every image
loads, every number results.json says is shown is on the page, no console errors, no script
runs (a file named like an XSS payload shows as text), and a screenshot is kept.

Skips with the reason when Chromium, chromedriver or selenium is absent; in CI (``CI`` set)
their absence is a failure (.ci/run installs Debian's chromium and chromium-driver).
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

import maxforce

EVIL = "<img src=x onerror=alert(1)>"


def _need(what):
    if os.environ.get("CI"):
        pytest.fail(f"CI must have {what} (.ci/run installs it)")
    pytest.skip(f"{what} not available")


@pytest.fixture(scope="module")
def browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _need("selenium (pip install -e '.[test]')")
    chrome = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    driver_bin = shutil.which("chromedriver")
    if not chrome or not driver_bin:
        _need("chromium and chromedriver (apt-get install chromium chromium-driver)")
    profile = tempfile.mkdtemp(prefix="maxforce-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chrome
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              f"--user-data-dir={profile}", "--window-size=1400,1000"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(options=opts, service=Service(driver_bin))
    yield drv
    drv.quit()
    shutil.rmtree(profile, ignore_errors=True)


def _artifacts(tmp_path) -> Path:
    d = Path(os.environ.get("MAXFORCE_ARTIFACTS", tmp_path / "artifacts"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def _check(browser, page: Path, shot: Path):
    browser.get(page.resolve().as_uri())
    imgs = browser.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, "
        "i.naturalWidth])")
    assert imgs, "no images on the page"
    broken = [src for src, done, w in imgs if not (done and w > 0)]
    assert not broken, broken
    text = browser.find_element("tag name", "body").text
    doc = json.loads((page.parent / "results.json").read_text())
    missing = {k: t for k, t in doc["shown"].items() if t not in text}
    assert not missing, list(missing.items())[:5]
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 10000
    return text, imgs


@pytest.mark.parametrize("quick", [True, pytest.param(False, marks=pytest.mark.slow)])
def test_demo_reports_in_chromium(browser, tmp_path, quick):
    """``quick`` in the default suite (the scene demo's comparison without LOO, no joint
    families compared); the full demo's report is the slow run."""
    from maxforce import scenes
    from maxforce.cli import demo, scene_demo

    demo(n=2000, seed=3, out=str(tmp_path / "synthetic"), quiet=True)
    _check(browser, tmp_path / "synthetic" / "index.html",
           _artifacts(tmp_path) / "demo-synthetic-report.png")
    # the scene demo's report (a small scene): data, marginals, joint and simulation sections
    tiny = scenes.default(packing={"n": 60}, protocol={"compress": [4.0], "decompress": [2.0]})
    scene_demo(tiny, out=str(tmp_path / "scene"), quiet=True, quick=quick)
    doc = json.loads((tmp_path / "scene" / "results.json").read_text())
    assert {"data", "marginals", "simulation"} <= set(doc["sections"])
    _check(browser, tmp_path / "scene" / "index.html", _artifacts(tmp_path) / "demo-report.png")


def test_fit_report_with_a_hostile_file_name_in_chromium(browser, tmp_path):
    from maxforce.cli import main

    rng = np.random.default_rng(2)
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((800, 2), random_state=rng)
    f = tmp_path / f"{EVIL}.csv"
    np.savetxt(f, np.column_stack([x[:, 0], 0.2 * x[:, 1]]), delimiter=",", header="fn,ft",
               comments="")
    out = tmp_path / "fit"
    assert main(["fit", str(f), "--source", "table", "--option", 'fn="fn"', "--option",
                 'ft="ft"', "--mu", "0.5", "--joint", "--out", str(out), "--no-progress"]) == 0
    text, imgs = _check(browser, out / "index.html", _artifacts(tmp_path) / "fit-report.png")
    assert EVIL in text  # shown as text ...
    assert all(src.endswith(".png") for src, _, _ in imgs)  # ... not made an image
    assert browser.execute_script("return document.scripts.length") == 0


class _Conclusions:
    """A stand-in for the conclusions a report opens with (the "conclude" work registers the
    real section, id "conclusions", heading "Conclusions"); used only when it is absent."""

    sentences = ("The data cannot tell maxent from q-model (a stand-in sentence).",)


def _with_conclusions(monkeypatch):
    """The report registry with a Conclusions section first: the real one when registered,
    else :class:`_Conclusions`'s stand-in, put before every other section."""
    from maxforce import reporting

    if "conclusions" in reporting._SECTIONS:
        return []
    def render(page, out, entries, ctx):
        page.section("conclusions", "Conclusions")
        for _, c in entries:
            for s in c.sentences:
                page.para(s, "verdict")
    monkeypatch.setattr(reporting, "_SECTIONS", {
        "conclusions": (render, lambda o: isinstance(o, _Conclusions), -1),
        **reporting._SECTIONS})
    return [_Conclusions()]


def test_page_fits_a_1280px_window_and_opens_with_conclusions(browser, tmp_path, monkeypatch):
    """A small report with the widest things a report holds (the comparison's tables, a long
    file path, the arviz figures, the joint): no wider than a 1280 px window, every table
    inside it (a table wider than the page scrolls in its own box), every image shown at no
    more than its own size; the Conclusions come before the first figure."""
    import arviz as az

    from maxforce.contacts import Provenance

    rng = np.random.default_rng(8)
    j = maxforce.coulomb_joint(0.5, 0.6, 0.5, 0.3, 0.2, 2.0)
    x = j.rvs(600, random_state=rng)
    path = "/" + "/".join(["a-rather-long-folder-name"] * 12) + "/pair_dump_with_a_long_name.txt"
    c = maxforce.Contacts(fn=3 * x[:, 0], ft=0.5 * x[:, 1], mu=2.0 * 0.5 / 3, pressure=3.526,
                          provenance=Provenance("table", file=path, rows_in=600))
    fit = maxforce.fit_marginal(c.fn)
    comp = maxforce.compare(c.fn, models=("exponential", "maxent", "q-model", "weibull"),
                            loo=False, bootstrap=0)
    post = {p: rng.normal(v, s, (1, 300)) for p, v, s in
            zip(("la", "lb", "scale"), (fit.la, fit.lb, fit.scale), fit.stderr)}
    idata = az.from_dict(posterior=post, attrs={"tau": [9.0, 9.0, 9.0], "n_tau": 60.0})
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        jf = maxforce.fit_joint(c.fn, c.ft, c.mu, on_violation="clip", boundary="allow")
    results = {"P = 3.53 contacts": c,
               "P = 3.53 normal": {"fit": fit, "component": "normal", "pressure": 3.526},
               "P = 3.53 normal, posterior": idata, "P = 3.53: forms compared": comp,
               "P = 3.53 joint": jf}
    stand_in = _with_conclusions(monkeypatch)
    if stand_in:
        results = {"conclusions": stand_in[0], **results}
    out = tmp_path / "r"
    maxforce.report(results, out)
    browser.set_window_size(1280, 1000)
    try:
        browser.get((out / "index.html").resolve().as_uri())
        inner = browser.execute_script("return window.innerWidth")
        assert inner <= 1280
        width = browser.execute_script("return document.documentElement.scrollWidth")
        assert width <= inner, f"the page is {width} px wide in a {inner} px window"
        # every table's box inside the page; what does not fit scrolls in that box
        boxes = browser.execute_script(
            "return Array.from(document.querySelectorAll('table')).map(t => "
            "[t.parentElement.className, t.parentElement.getBoundingClientRect().right])")
        assert boxes and all(cls == "scroll" and right <= inner for cls, right in boxes), boxes
        imgs = browser.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), "
            "i.naturalWidth, i.clientWidth, i.getBoundingClientRect().right])")
        assert imgs and all(0 < shown <= natural and right <= inner
                            for _, natural, shown, right in imgs), imgs
        # the figures are drawn for the page: shown at (nearly) their own size, not shrunk
        assert all(shown >= 0.95 * natural for _, natural, shown, _ in imgs), imgs
        # the Conclusions section, by id and heading, before the first figure or image
        order = browser.execute_script(
            "const c = document.getElementById('conclusions');"
            "const f = document.querySelector('img, figure');"
            "return c === null ? null : [c.tagName, c.textContent, "
            "!!(c.compareDocumentPosition(f) & Node.DOCUMENT_POSITION_FOLLOWING)]")
        assert order is not None, "no element with id 'conclusions'"
        assert order[1] == "Conclusions" and order[2], order
        browser.save_screenshot(str(_artifacts(tmp_path) / "fit-report-1280.png"))
    finally:
        browser.set_window_size(1400, 1000)
