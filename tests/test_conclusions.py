"""maxforce.conclusions and the report's Conclusions section: sentences right for
constructed data and constructed comparisons, first on the page, in summary.md and
results.json."""
from __future__ import annotations

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest

import maxforce
from maxforce.comparison import Comparison, compare
from maxforce.conclusions import conclusions
from maxforce.errors import FitError


def _row(model, rank, **kw):
    return dict(model=model, rank=rank, k=2, n=500, loglike=-700.0, aic=1404.0, bic=1410.0,
                ranked=True, uncertainty="hessian", **kw)


def _comp(rows, pairs, ranked_by="loo", **kw):
    return Comparison(rows=rows, pairs=pairs, n=500, threshold=None, upper=None, alpha=0.05,
                      ranked_by=ranked_by, **kw)


def _pair(a, b, winner, p):
    return dict(a=a, b=b, test="vuong", reference="normal", z=1.0, lr=1.0, omega=1.0,
                omega2=1.0, p_value=p, winner=winner)


@pytest.fixture(scope="module")
def exp_comparison():
    x = np.random.default_rng(11).exponential(3.0, 400)
    return compare(x, ["exponential", "maxent"], loo=False, bootstrap=0, gof=39)


def test_exponential_data_exponential_and_maxent(exp_comparison):
    said = conclusions(exp_comparison)
    first = said[0]
    # the maxent marginal contains the exponential (lb = 0): either the data cannot tell
    # them apart, or the exponential is the better
    if first.kind == "tie":
        assert "cannot tell" in first.text and "exponential" in first.text and "maxent" in first.text
    else:
        assert first.text.startswith("The best form by AIC is exponential")
    gof = [c for c in said if c.kind == "gof"]
    assert len(gof) == 1 and " fits: " in gof[0].text
    assert gof[0].numbers["gof_p"] == exp_comparison.gof[exp_comparison.best].p_value > 0.05


def test_a_form_that_does_not_fit_gets_a_small_p():
    heavy = np.random.default_rng(12).weibull(0.5, 400)
    c = compare(heavy, ["exponential", "maxent"], loo=False, bootstrap=0, gof=39)
    g = [s for s in conclusions(c) if s.kind == "gof"][0]
    assert "does not fit these data" in g.text and "p <= 0.025" in g.text
    assert g.numbers["gof_p"] == pytest.approx(1 / 40)


def test_tie_within_two_standard_errors():
    c = _comp([_row("q-model", 0, d_loo=0.0, dse=0.0), _row("weibull", 1, d_loo=1.5, dse=1.0)],
              [_pair("q-model", "weibull", "q-model", 0.001)])
    s = conclusions(c)[0]
    assert s.kind == "tie"
    assert s.text.startswith("The data cannot tell q-model from weibull: q-model leads by 1.5 ± 1")
    assert "within 2 standard errors" in s.text and s.numbers["d_loo"] == 1.5
    # LOO ties, the test separates them: said as the two disagreeing, with its article
    assert "within 2 standard errors, though the Vuong test separates them (p = 0.001)" \
        in s.text, s.text


def test_tie_when_vuong_favours_the_second():
    c = _comp([_row("q-model", 0, d_loo=0.0, dse=0.0), _row("weibull", 1, d_loo=1.5, dse=1.0)],
              [_pair("q-model", "weibull", "weibull", 0.01)])
    s = conclusions(c)[0]
    assert s.kind == "tie"
    assert "within 2 standard errors, but the Vuong test favours weibull (p = 0.01)" in s.text, \
        s.text


def test_tie_when_vuong_does_not_separate():
    c = _comp([_row("q-model", 0, d_loo=0.0, dse=0.0), _row("weibull", 1, d_loo=9.0, dse=2.0)],
              [_pair("q-model", "weibull", None, 0.3)])
    s = conclusions(c)[0]
    assert s.kind == "tie" and "does not separate them (p = 0.3)" in s.text


def test_clear_winner_by_loo():
    c = _comp([_row("q-model", 0, d_loo=0.0, dse=0.0), _row("weibull", 1, d_loo=9.0, dse=2.0),
               _row("blair", 2, d_loo=30.0, dse=5.0)],
              [_pair("q-model", "weibull", "q-model", 0.001)])
    s = conclusions(c)[0]
    assert s.kind == "ranking"
    assert s.text.startswith("The best form by LOO is q-model, ahead of weibull by 9 ± 2 in elpd")
    assert "4.5 standard errors" in s.text and "separates them (p = 0.001)" in s.text


def test_excluded_and_uncertified_are_said():
    rows = [_row("q-model", 0, d_loo=0.0, dse=0.0), _row("weibull", 1, d_loo=9.0, dse=2.0),
            dict(_row("radjai-roux", None), ranked=False)]
    c = _comp(rows, [_pair("q-model", "weibull", "q-model", 0.001)],
              excluded={"radjai-roux": "scale at the edge of the domain"})
    said = conclusions(c)
    ex = [s for s in said if s.kind == "excluded"]
    assert len(ex) == 1 and not ex[0].certified
    assert ex[0].text.startswith("radjai-roux is left out of the ranking")
    assert "scale at the edge of the domain" in ex[0].text
    f = dataclasses_replace_uncertified()
    s = conclusions(f, "normal")[0]
    assert not s.certified and "NOT certified" in s.text and s.text.startswith("Normal: ")


def dataclasses_replace_uncertified():
    import dataclasses
    f = maxforce.fit_marginal(np.random.default_rng(1).gamma(3.0, 1.0, 300))
    return dataclasses.replace(f, optimum_ok=False, optimum_note="stalled")


def test_a_marginal_fit_alone_does_not_claim_the_form_fits():
    # gamma(3) data: maxent fits it with a Gaussian tail; a fit alone has no goodness-of-fit
    # test, so the sentence gives the numbers and says the form is not tested
    x = np.random.default_rng(4).gamma(3.0, 1.0, 2000)
    f = maxforce.fit_marginal(x)
    (s,) = conclusions({"fit": f}, "normal")
    assert s.certified and f"la = {f.la:.3g}" in s.text and "not tested" in s.text
    assert ("a Gaussian tail" in s.text) == (f.lb > 2 * f.stderr[1])


def test_joint_families_say_what_they_mean_for_the_paper():
    c = _comp([_row("joint-edge", 0, d_loo=0.0, dse=0.0), _row("joint", 1, d_loo=40.0, dse=6.0)],
              [_pair("joint", "joint-edge", "joint-edge", 1e-6)])
    said = conclusions(c)
    assert said[0].text.startswith("The best form by LOO is the edge mixture")
    j = [s for s in said if s.kind == "joint"][0]
    assert "prefer the edge mixture" in j.text and "Coulomb edge" in j.text
    c2 = _comp([_row("joint", 0, d_loo=0.0, dse=0.0), _row("joint-log", 1, d_loo=1.0, dse=2.0)],
               [_pair("joint", "joint-log", None, 0.4)])
    j2 = [s for s in conclusions(c2) if s.kind == "joint"][0]
    assert "do not choose between the paper's joint (Eq. 28) and the <log xn> extension" in j2.text


def test_failed_fit_and_reproduction():
    e = FitError("wide", reason="cv_too_large", cv=1.004)
    s = conclusions({"fit": e}, "tangential")[0]
    assert "no maxent marginal fits" in s.text and "1.004" in s.text and not s.certified
    v = [SimpleNamespace(claim="N_s diverges", paper="b > 0", measured="b = 0.1 ± 0.01",
                         holds=True, criterion="b > 2 s.e."),
         SimpleNamespace(claim="lc = 0", paper="0", measured="no data", holds=None,
                         criterion="LR test")]
    rep = SimpleNamespace(verdicts=lambda: v, paths={})
    said = conclusions(rep)
    assert said[0].text == ('The paper\'s claim "N_s diverges" holds: measured b = 0.1 ± 0.01 '
                            "(the paper: b > 0; criterion: b > 2 s.e.).")
    assert "cannot be decided" in said[1].text and not said[1].certified


def test_report_opens_with_the_conclusions(exp_comparison, tmp_path):
    x = np.random.default_rng(11).exponential(3.0, 400)
    fit = maxforce.fit_marginal(np.random.default_rng(2).gamma(3.0, 1.0, 500))
    page = maxforce.report({"comparison": exp_comparison, "normal": {"fit": fit, "forces":
                            np.random.default_rng(2).gamma(3.0, 1.0, 500)}}, tmp_path / "r")
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert doc["sections"][0] == "conclusions"
    want = [c.text for c in conclusions(exp_comparison, "comparison")] + \
        [c.text for c in conclusions(fit, "normal")]
    assert doc["conclusions"] == want and len(want) >= 3
    assert doc["numbers"]["conclusions/0/n"] == x.size
    html = page.read_text()
    assert html.index('<h2 id="conclusions">Conclusions</h2>') < html.index("<figure")
    assert all(re.sub("&", "&amp;", t).replace("<", "&lt;").replace(">", "&gt;")
               .replace('"', "&quot;").replace("'", "&#x27;") in html for t in want)
    md = (tmp_path / "r" / "summary.md").read_text()
    assert md.index("## Conclusions") < md.index("![")


def test_report_without_fits_says_so(tmp_path):
    c = maxforce.Contacts(fn=np.random.default_rng(0).exponential(1.0, 50),
                          ft=np.random.default_rng(1).exponential(0.3, 50), mu=0.5)
    maxforce.report(c, tmp_path / "d")
    doc = json.loads((tmp_path / "d" / "results.json").read_text())
    assert doc["sections"][:2] == ["conclusions", "data"] and doc["conclusions"] == []
    assert "nothing to conclude" in (tmp_path / "d" / "summary.md").read_text()
