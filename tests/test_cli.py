"""The `maxforce demo` command: real sampling, fitting and a PNG."""
from __future__ import annotations

import subprocess
import sys

import pytest

from maxforce.cli import PAPER_NORMAL, PAPER_TANGENTIAL, _unit_mean_multipliers, demo, main


def test_demo_fits_the_truth_and_writes_png(tmp_path, capsys):
    out = tmp_path / "demo.png"
    fits = demo(n=4000, seed=7, out=str(out))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name, (la, lb) in (("normal", PAPER_NORMAL), ("tangential", PAPER_TANGENTIAL)):
        f = fits[name]
        la1, lb1 = _unit_mean_multipliers(la, lb)
        assert abs(f.la - la1) < 5 * f.stderr[0] and abs(f.lb - lb1) < 5 * f.stderr[1]
    text = capsys.readouterr().out
    assert "+/-" in text and "wrote" in text


def test_console_script_entry_point(tmp_path):
    r = subprocess.run([sys.executable, "-m", "maxforce.cli", "demo", "--synthetic", "-n", "500",
                        "--out", ""],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "maxent marginal fit" in r.stdout
    assert main(["demo", "--synthetic", "-n", "300", "--out", str(tmp_path / "x.png")]) == 0
    assert (tmp_path / "x.png").stat().st_size > 1000


def test_scene_demo_runs_the_driver_fits_and_counts_slips(tmp_path, capsys):
    from maxforce import scenes
    from maxforce.cli import scene_demo

    tiny = scenes.default(packing={"n": 60}, protocol={"compress": [4.0], "decompress": [2.0, 1.0]})
    out = tmp_path / "scene.png"
    run, table = scene_demo(tiny, out=str(out))
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert [round(r["pressure"], 1) for r in table] == [4.0, 2.0, 1.0]
    for r in table:
        assert r["n"] == r["contacts"].fn.size > 0
        f = r["normal"]
        if not isinstance(f, Exception):  # the fit used every particle-particle contact
            assert f.n == r["n"] and float(f.dist.mean()) == pytest.approx(f.scale, rel=1e-12)
        # zero-force contacts never reach the joint fit (its support is fn > 0)
        j = r["joint"]
        assert r["joint_excluded"] == int((r["contacts"].fn <= 0).sum())
        assert not (isinstance(j, Exception) and getattr(j, "reason", "") == "negative")
    text = capsys.readouterr().out
    assert "N_s(P)" in text and "static states" in text


def test_table_notes_explain_every_flag():
    from maxforce.cli import _table_notes
    from maxforce.errors import FitError

    class Fit:
        on_boundary = True
    table = [{"joint": Fit(), "joint_excluded": 2, "normal": None,
              "tangential": FitError("x", reason="cv_too_large")}]
    notes = "\n".join(_table_notes(table))
    assert "b: " in notes and "2 contact(s) with fn = 0" in notes and "cv_too_large" in notes
    assert _table_notes([{"joint": FitError("x", reason="no_solution"), "normal": None,
                          "tangential": None}]) == []
