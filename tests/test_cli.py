"""The `maxforce` command: the demo as a report, `maxforce fit` end to end on real files,
and bad input (one line, exit status 2, no traceback unless --debug)."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import shared_dataset

import maxforce
from maxforce.cli import PAPER_NORMAL, PAPER_TANGENTIAL, _unit_mean_multipliers, demo, main


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "maxforce.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def test_synthetic_demo_fits_the_truth_and_writes_a_report(tmp_path, capsys):
    out = tmp_path / "demo"
    fits = demo(n=4000, seed=7, out=str(out))
    for name, (la, lb) in (("normal", PAPER_NORMAL), ("tangential", PAPER_TANGENTIAL)):
        f = fits[name]
        la1, lb1 = _unit_mean_multipliers(la, lb)
        assert abs(f.la - la1) < 5 * f.stderr[0] and abs(f.lb - lb1) < 5 * f.stderr[1]
    doc = json.loads((out / "results.json").read_text())
    assert doc["numbers"]["marginal/0/la"] == fits["normal"].la
    assert (out / "marginal-0.png").read_bytes()[:4] == b"\x89PNG"
    text = capsys.readouterr().out
    assert "+/-" in text and "wrote" in text


def test_console_script_entry_point(tmp_path):
    r = _cli("demo", "--synthetic", "-n", "500", "--out", "")
    assert r.returncode == 0, r.stderr
    assert "maxent marginal fit" in r.stdout
    assert main(["demo", "--synthetic", "-n", "300", "--out", str(tmp_path / "x")]) == 0
    assert (tmp_path / "x" / "index.html").stat().st_size > 1000


def test_scene_demo_pools_an_ensemble_and_reports(tmp_path, capsys):
    from maxforce import scenes
    from maxforce.cli import scene_demo

    tiny = scenes.default(packing={"n": 50}, protocol={"compress": [4.0], "decompress": [2.0]})
    with ThreadPoolExecutor(1) as ex:
        ens, table = scene_demo(tiny, out=str(tmp_path / "d"), runs=2, executor=ex)
    assert len(ens) == 2 and [round(r["target"], 1) for r in table] == [4.0, 2.0]
    for k, r in enumerate(table):
        parts = [run.snapshots[k].drop_walls() for run in ens]
        assert r["n"] == sum(p.fn.size for p in parts)  # pooled over both packings
        assert r["pressure"] == pytest.approx(np.mean([p.pressure for p in parts]), rel=1e-12)
        f = r["normal"]
        if not isinstance(f, Exception):
            assert f.n == r["n"]
        assert r["joint_excluded"] == int((r["contacts"].fn <= 0).sum())
    doc = json.loads((tmp_path / "d" / "results.json").read_text())
    assert "simulation" in doc["sections"] and "marginals" in doc["sections"]
    P, ns, _ = ens.cumulative_slips()
    assert doc["numbers"]["simulation/0/slips/1/Ns"] == ns[1]
    text = capsys.readouterr().out
    assert "N_s(P)" in text and "static states" in text and "2 packing(s)" in text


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


# ------------------------------------------------------------------------------ maxforce fit
def _doc(out):
    return json.loads((out / "results.json").read_text())


def test_fit_pegs2_shared(shared_data, tmp_path):
    step09 = shared_dataset(shared_data, "pegs2_step09_testdata") / "Adjacency_list.txt"
    out = tmp_path / "r"
    assert main(["fit", str(step09), "--out", str(out), "--no-progress"]) == 0
    snaps = maxforce.load("pegs", step09)
    fn = np.concatenate([s.fn[~s.wall & (s.fn >= 0)] for s in snaps])
    doc = _doc(out)
    assert doc["numbers"]["marginal/0/la"] == maxforce.fit_marginal(fn).la
    assert doc["numbers"]["data/0/negative"] == int((snaps[0].fn[~snaps[0].wall] < 0).sum())


def test_fit_rigidlibrary_shared(shared_data, tmp_path, capsys):
    ann = shared_dataset(shared_data, "rigidlibrary_annulus_photoelastic")
    adj = next(ann.rglob("Adjacency_list.txt"))
    assert main(["fit", str(adj), "--out", str(tmp_path / "a"), "--per-snapshot",
                 "--no-progress"]) == 0
    assert _doc(tmp_path / "a")["numbers"]["data/19/rows"] > 0  # 20 frames, per snapshot
    sim = shared_dataset(shared_data, "rigidlibrary_sim_frictional_disks_2d")
    assert main(["fit", str(sim / "Contact5000.dat"), "--source", "table", "--option", "fn=5",
                 "--option", "ft=6", "--mu", "0.1", "--joint", "--out", str(tmp_path / "s"),
                 "--no-progress"]) == 0
    (c,) = maxforce.load("table", sim / "Contact5000.dat", fn=5, ft=6, mu=0.1)
    doc = _doc(tmp_path / "s")
    assert doc["numbers"]["marginal/0/la"] == maxforce.fit_marginal(c.fn[c.fn >= 0]).la
    assert "joint" in doc["sections"]
    assert "report:" in capsys.readouterr().out


def test_fit_liggghts_shared_serial_equals_scheduler(shared_data, tmp_path):
    distributed = pytest.importorskip("distributed")
    from maxforce.cli import fit_files
    from maxforce.mapreduce import fit_joint_sums, fit_marginal_sums, map_reduce, merge_all

    fcf = shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d")
    spec = [str(fcf / "pair*.txt")]
    opts = {"keywords": "id pos delta force"}
    res, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "a", progress=False, quiet=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cl, distributed.Client(cl) as client:
        remote, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "b", scheduler=client,
                              progress=False, quiet=True)
        remote_joint, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "c",
                                    scheduler=client, joint=True, progress=False, quiet=True)
    n_sums, _, j_sums = merge_all(map_reduce("liggghts", spec, options=opts, mu=0.5, joint=True),
                                  joint=True)
    serial = fit_marginal_sums(n_sums)
    r = remote["pooled normal"]["fit"]
    assert (r.la, r.lb, *r.stderr) == (serial.la, serial.lb, *serial.stderr)  # to the bit
    assert r.la == pytest.approx(res["pooled normal"]["fit"].la, rel=1e-12)
    rj, sj = remote_joint["joint"]["fit"], fit_joint_sums(j_sums)
    assert list(rj.multipliers.values()) == list(sj.multipliers.values())  # to the bit
    assert "joint" in _doc(tmp_path / "c")["sections"]


def test_fit_dumps_the_real_liggghts_writes(liggghts_bin, tmp_path):
    from pathlib import Path

    data = Path(__file__).parent / "data_liggghts"
    for f in data.iterdir():
        shutil.copy(f, tmp_path)
    r = subprocess.run([liggghts_bin, "-in", "in.total"], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-1000:]
    r = _cli("fit", "pair_total.txt", "--input-script", "in.total", "--joint", "--out", "rep",
             "--no-progress", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    snaps = maxforce.load("liggghts", tmp_path / "pair_total.txt",
                          input_script=tmp_path / "in.total")
    fn = np.concatenate([s.fn[~s.wall & (s.fn >= 0)] for s in snaps])
    assert _doc(tmp_path / "rep")["numbers"]["marginal/0/n"] == maxforce.fit_marginal(fn).n
    assert "report:" in r.stdout


def _inproc(args, capsys, cwd, monkeypatch):
    monkeypatch.chdir(cwd)
    try:
        code = main([str(a) for a in args])
    except SystemExit as e:  # argparse
        code = e.code
    return code, capsys.readouterr().err


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    table = tmp_path / "forces.csv"
    table.write_text("fn,ft\n1,0.1\n2,0.3\n")
    (tmp_path / "afile").write_text("x")
    cases = [
        (["fit", tmp_path / "missing.txt"], "missing.txt"),
        (["fit", table, "--mu", "-1"], "--mu -1.0"),
        (["fit", table, "--threshold-frac", "1.5"], "--threshold-frac"),
        (["fit", table, "--out", tmp_path / "afile"], "is a file"),
        (["fit", table], "pass --source NAME"),
        (["fit", table, "--bayes", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
        (["fit", table, "--source", "table", "--option", "fn"], "KEY=VALUE"),
        (["fit", table, "--source", "nosuch"], "no force source named 'nosuch'"),
        (["demo", "--synthetic", "-n", "-5"], "-n -5"),
        (["demo", "--seed", "-1"], "--seed -1"),
        (["demo", "--out", tmp_path / "afile"], "is a file"),
        (["fit"], "SPEC"),
    ]
    for args, needle in cases:
        code, err = _inproc(args, capsys, tmp_path, monkeypatch)
        assert code == 2, (args, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (args, err)
    r = _cli("fit", tmp_path / "missing.txt", cwd=tmp_path)  # the installed command, too
    assert r.returncode == 2 and "Traceback" not in r.stderr and "missing.txt" in r.stderr
    bad = tmp_path / "bad.csv"
    bad.write_text("fn,ft\n1,0.1\n2,zz\n")
    r = _cli("fit", bad, "--source", "table", "--option", "fn=\"fn\"", "--option", "ft=\"ft\"",
             cwd=tmp_path)
    assert r.returncode == 2 and "bad.csv, line 3" in r.stderr and "Traceback" not in r.stderr
    r = _cli("fit", tmp_path / "missing.txt", "--debug", cwd=tmp_path)
    assert r.returncode != 0 and "Traceback" in r.stderr
    assert not (tmp_path / "maxforce-fit").exists() or not any((tmp_path / "maxforce-fit").iterdir())


def test_fit_wires_bayes_and_compare(tmp_path, monkeypatch):
    """--bayes and --compare call maxforce.bayes.sample / maxforce.compare with the data and
    threshold given (fast stand-ins here with the real functions' signatures; the real ones
    run through scene_demo in tests/test_browser.py)."""
    import types

    import arviz as az

    calls = []

    def sample(model, data, *, threshold=None, progress=True, log_likelihood="auto"):
        calls.append((model, len(data), threshold))
        f = maxforce.fit_marginal(data, threshold=threshold)
        rng = np.random.default_rng(0)
        return az.from_dict(posterior={"la": rng.normal(f.la, f.stderr[0], (2, 300)),
                                       "lb": rng.normal(f.lb, f.stderr[1], (2, 300))},
                            attrs={"tau": [10.0, 11.0], "n_tau": 55.0})

    class Table:
        rows = [{"form": "maxent", "aic": 1.0}, {"form": "exponential", "aic": 9.5}]

        def to_markdown(self):
            return "| form | aic |"

    monkeypatch.setitem(sys.modules, "maxforce.bayes", types.SimpleNamespace(sample=sample))
    monkeypatch.setattr(maxforce, "compare", lambda forces: Table(), raising=False)
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((600, 2), random_state=3)
    f = tmp_path / "forces.csv"
    np.savetxt(f, x, delimiter=",", header="fn,ft", comments="")
    out = tmp_path / "r"
    assert main(["fit", str(f), "--source", "table", "--option", 'fn="fn"', "--option",
                 'ft="ft"', "--bayes", "--compare", "--threshold", "0.1", "--out", str(out),
                 "--no-progress"]) == 0
    assert calls == [("maxent", 600, 0.1), ("maxent", 600, None)]
    doc = _doc(out)
    assert {"bayes", "comparison"} <= set(doc["sections"])
    assert doc["numbers"]["comparison/0/1/aic"] == 9.5 and "trace-0" in doc["figures"]


def test_demo_pools_only_snapshots_at_their_target():
    """An undershoot snapshot (the packing rearranged at a fixed wall and ended far below the
    target) is another state: pooled raw it would mix force scales, so it is left out and
    counted; a lone packing's state is kept."""
    from maxforce import Contacts
    from maxforce.cli import POOL_RTOL, _pool_stage

    snaps = [Contacts(fn=np.ones(3), ft=np.zeros(3), pressure=p) for p in (1.0, 0.97, 0.13, 1.04)]
    kept, left = _pool_stage(snaps, 1.0)
    assert [q.pressure for q in kept] == [1.0, 0.97, 1.04] and left == 1 and POOL_RTOL == 0.05
    kept, left = _pool_stage(snaps[2:3], 1.0)
    assert len(kept) == 1 and left == 0
