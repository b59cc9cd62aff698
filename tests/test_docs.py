"""The Sphinx site in docs/ builds with warnings as errors (myst-nb pages, the tutorials
rendered from their percent scripts, the numpydoc API reference of maxforce.__all__).

Skips with the reason when the docs tools are absent (they are in the ``test`` extra, so CI
has them)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import maxforce

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

for _mod in ("sphinx", "myst_nb", "numpydoc", "jupytext"):
    pytest.importorskip(_mod, reason=f"{_mod} not installed (pip install -e '.[docs]')")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("html")
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
                        str(DOCS), str(out), "-d", str(out / ".doctrees")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"sphinx -W failed:\n{r.stdout}\n{r.stderr}"
    return out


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
