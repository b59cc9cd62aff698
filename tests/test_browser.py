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


def test_demo_reports_in_chromium(browser, tmp_path):
    from maxforce import scenes
    from maxforce.cli import demo, scene_demo

    demo(n=2000, seed=3, out=str(tmp_path / "synthetic"), quiet=True)
    _check(browser, tmp_path / "synthetic" / "index.html",
           _artifacts(tmp_path) / "demo-synthetic-report.png")
    # the scene demo's report (a small scene): data, marginals, joint and simulation sections
    tiny = scenes.default(packing={"n": 60}, protocol={"compress": [4.0], "decompress": [2.0]})
    scene_demo(tiny, out=str(tmp_path / "scene"), quiet=True)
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
