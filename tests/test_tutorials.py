"""The tutorials (tutorials/*.py, jupytext percent scripts) run as plain Python in their
reduced mode (MAXFORCE_TUTORIAL_QUICK=1), and their key numbers say what their text says."""
from __future__ import annotations

import math
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUT = ROOT / "tutorials"


def run_tutorial(name, monkeypatch, tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    monkeypatch.setenv("MAXFORCE_TUTORIAL_QUICK", "1")
    monkeypatch.setenv("MAXFORCE_TUTORIAL_OUT", str(tmp_path))
    try:
        return runpy.run_path(str(TUT / name), run_name="__main__")
    finally:
        plt.close("all")


def test_every_tutorial_is_tested():
    assert sorted(p.name for p in TUT.glob("[0-9]*.py")) == [
        "01_marginals.py", "02_experiments.py", "03_joint_and_slips.py", "04_liggghts.py"]


def test_tutorial_1_marginals(monkeypatch, tmp_path):
    g = run_tutorial("01_marginals.py", monkeypatch, tmp_path)
    assert g["SELF_CONSISTENCY"] < 1e-10
    hi, lo = g["fits"][83.5, "normal"], g["fits"][0.27, "normal"]
    # the normal pdf has its maximum at high pressure and loses it at 0.27
    assert hi.la < 0 < lo.la and lo.la - hi.la > 3 * math.hypot(hi.stderr[0], lo.stderr[0])
    # the emcee posterior agrees with the MLE: mean within 3 sd, sd within 35% of the s.e.
    for k, i in (("la", 0), ("lb", 1)):
        m, sd = g["POSTERIOR"][k]
        mle = getattr(lo, k)
        assert abs(m - mle) < 3 * sd and abs(sd / lo.stderr[i] - 1) < 0.35
    assert all(math.isfinite(v) for d in g["AIC"].values() for v in d.values())
    assert (tmp_path / "01_normal_fits.png").stat().st_size > 1000


def test_tutorial_2_experiments(shared_data, monkeypatch, tmp_path):
    g = run_tutorial("02_experiments.py", monkeypatch, tmp_path)
    assert g["CV_T"] > 1.5 and g["TANGENTIAL"] == "cv_too_large"
    t = g["THRESHOLD_FITS"]
    assert t[0][1] == t[0][5]  # no threshold: the two fits are one
    # the text's claim: the thresholded fits move by many standard errors (a misfit)
    assert abs(t[-1][1] - t[0][1]) > 5 * math.hypot(t[-1][2], t[0][2])
    assert g["ROWS"]["table"] > g["ROWS"]["pegs"] and g["NEGATIVE"] == 2
    assert g["OVER_COULOMB"] > 0.01


def test_tutorial_3_joint_and_slips(monkeypatch, tmp_path):
    g = run_tutorial("03_joint_and_slips.py", monkeypatch, tmp_path)
    assert g["GAP_LO"] > g["GAP_HI"]  # the pile-up at the Coulomb limit grows as P falls
    assert g["NS_GROWS"]
    un = g["un"]
    assert all(r.one_excluded for r in un.correlation.rows)  # <xn xt> is never 1
    assert un.origin.k < -1.5


@pytest.mark.liggghts
def test_tutorial_4_liggghts(liggghts_bin, monkeypatch, tmp_path):
    g = run_tutorial("04_liggghts.py", monkeypatch, tmp_path)
    assert 0 < g["KS"] < 0.2
    d, lg = g["MULTIPLIERS"]["driver"], g["MULTIPLIERS"]["liggghts"]
    assert abs(d[0] - lg[0]) < 3 * math.hypot(d[2], lg[2])
    assert (tmp_path / "pair.txt").is_file()
