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


@pytest.mark.parametrize("quick", [True, pytest.param(False, marks=pytest.mark.slow)])
def test_scene_demo_pools_an_ensemble_and_reports(tmp_path, capsys, quick):
    """``quick`` (the default suite's): the comparison without LOO and with 19 bootstrap
    replicates, no joint families' comparison; the full demo's path is the slow run."""
    from maxforce import scenes
    from maxforce.cli import scene_demo

    tiny = scenes.default(packing={"n": 50}, protocol={"compress": [4.0], "decompress": [2.0]})
    with ThreadPoolExecutor(1) as ex:
        ens, table = scene_demo(tiny, out=str(tmp_path / "d"), runs=2, executor=ex, quick=quick)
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
    P, ns = ens.slip_curve()[:2]
    assert doc["numbers"]["simulation/0/slips/1/Ns"] == ns[1]
    text = capsys.readouterr().out
    assert "N_s(P)" in text and "static states" in text and "2 packing(s)" in text
    assert ("LOO and bootstrap" in text) is not quick
    assert ("joint families compared" in text) is not quick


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
    # photoelastic frames carry no pressure: each frame (time step) is fitted on its own
    doc = _doc(out)
    for k, s in enumerate(snaps):
        fn = s.fn[~s.wall & (s.fn >= 0)]
        assert doc["numbers"][f"marginal/{2 * k}/la"] == maxforce.fit_marginal(fn).la
        assert doc["numbers"][f"marginal/{2 * k}/label"] == f"step {s.step} normal"
    assert doc["numbers"]["data/0/negative"] == int((snaps[0].fn[~snaps[0].wall] < 0).sum())
    assert "grouped by time step" in (out / "index.html").read_text()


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


@pytest.mark.parametrize("files, groups", [
    (("pair0.txt", "pair1000.txt", "pair4000.txt"), 2),
    pytest.param(("pair*.txt",), 8, marks=pytest.mark.slow)])
def test_fit_liggghts_shared_serial_equals_scheduler(shared_data, tmp_path, files, groups):
    """The reduced run reads three of the nine dumps (step 0, which has no contacts, among
    them); the slow one all nine, as the README's example does."""
    distributed = pytest.importorskip("distributed")
    from maxforce.cli import fit_files
    from maxforce.mapreduce import fit_joint_sums, fit_marginal_sums, map_reduce, merge_all

    fcf = shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d")
    spec = [str(fcf / f) for f in files]
    opts = {"keywords": "id pos delta force"}
    res, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "a", progress=False, quiet=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cl, distributed.Client(cl) as client:
        remote, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "b", scheduler=client,
                              progress=False, quiet=True)
        remote_joint, _ = fit_files(spec, options=opts, mu=0.5, out=tmp_path / "c",
                                    scheduler=client, joint=True, progress=False, quiet=True)
    summ = map_reduce("liggghts", spec, options=opts, mu=0.5, joint=True)
    # grouped by measured pressure on both paths: the snapshots' pressures are 5 %+ apart, so
    # each snapshot with contacts is its own group (step 0 has none, set aside)
    live = [s for s in summ if s.rows]
    labels = [k for k in res if k.endswith(" normal")]
    assert len(labels) == len(live) == groups
    assert labels == [k for k in remote if k.endswith(" normal")]
    for lab, s in zip(labels, live):
        n_sums, _, j_sums = merge_all([s], joint=True)
        serial = fit_marginal_sums(n_sums)
        r = remote[lab]["fit"]
        assert lab == f"P = {s.pressure:.4g} normal"
        assert (r.la, r.lb, *r.stderr) == (serial.la, serial.lb, *serial.stderr)  # to the bit
        assert r.la == pytest.approx(res[lab]["fit"].la, rel=1e-12)
        rj, sj = remote_joint[lab.replace("normal", "joint")]["fit"], fit_joint_sums(j_sums)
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
    # a box periodic in x and y only: no pressure, so one fit per time step
    doc = _doc(tmp_path / "rep")
    live = [s for s in snaps if np.count_nonzero(s.statistics_mask())]
    for k, s in enumerate(live):
        assert doc["numbers"][f"marginal/{2 * k}/label"] == f"step {s.step} normal"
    last = live[-1]   # the settled packing (the pour's first contacts are too broad to fit)
    assert doc["numbers"][f"marginal/{2 * len(live) - 2}/n"] == \
        maxforce.fit_marginal(last.fn[last.statistics_mask()]).n
    assert "report:" in r.stdout
    # the folder itself: of the four decks the one whose compute has the dumps' columns is
    # used, the wall dump is merged into the pair snapshots (walls=), the rest left aside
    assert main(["fit", str(tmp_path), "--out", str(tmp_path / "folder"), "--no-progress"]) == 0
    page = (tmp_path / "folder" / "index.html").read_text()
    assert "as walls= (told from the files: wall_total.txt)" in page and "in.total" in page
    merged = maxforce.load("liggghts", tmp_path / "pair_total.txt", input_script=tmp_path / "in.total",
                           walls=tmp_path / "wall_total.txt")
    doc = _doc(tmp_path / "folder")
    assert [doc["numbers"][f"data/{k}/walls"] for k in range(len(merged))] == \
        [int(c.wall.sum()) for c in merged] and sum(int(c.wall.sum()) for c in merged) > 0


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
    nameless = tmp_path / "other.csv"
    nameless.write_text("a,b\n1,0.1\n2,0.3\n")
    (tmp_path / "afile").write_text("x")
    cases = [
        (["fit", tmp_path / "missing.txt"], "missing.txt"),
        (["fit", table, "--mu", "-1"], "--mu -1.0"),
        (["fit", table, "--threshold-frac", "1.5"], "--threshold-frac"),
        (["fit", table, "--out", tmp_path / "afile"], "is a file"),
        (["fit", nameless], "pass --source NAME"),
        (["fit", table, "--joint"], "pass --mu MU (the largest ft/fn among these contacts is 0.15"),
        (["fit", table, "--scheduler-timeout", "-1", "--scheduler", "x"], "--scheduler-timeout"),
        # (--bayes with --scheduler runs on the cluster: an unreachable one is named)
        (["fit", table, "--bayes", "--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout", "1"],
         "--scheduler"),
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
    assert not (tmp_path / "maxforce-fit").exists()   # no empty report folder left behind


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
    def compare(forces, threshold=None):
        calls.append(("compare", len(forces), threshold))
        return Table()

    monkeypatch.setattr(maxforce, "compare", compare, raising=False)
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((600, 2), random_state=3)
    f = tmp_path / "forces.csv"
    np.savetxt(f, x, delimiter=",", header="fn,ft", comments="")
    out = tmp_path / "r"
    assert main(["fit", str(f), "--source", "table", "--option", 'fn="fn"', "--option",
                 'ft="ft"', "--bayes", "--compare", "--threshold", "0.1", "--out", str(out),
                 "--no-progress"]) == 0
    # the comparison scores the window the marginal fit scores (the threshold given)
    assert calls == [("maxent", 600, 0.1), ("maxent", 600, None), ("compare", 600, 0.1)]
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


# ------------------------------------------------------------------------------ grouping
def _snap(p, n=4, target=None, stage=None, step=None, phase=None):
    meta = {} if target is None else {"target_pressure": target, "stage": stage, "phase": phase}
    return maxforce.Contacts(fn=np.ones(n), ft=np.zeros(n), pressure=p, step=step, meta=meta)


def test_grouping_by_measured_pressure_is_the_papers_rule():
    """Without targets the snapshots are clustered as maxforce.paper.group_by_pressure does
    (in decreasing pressure, within 5 % of the cluster's highest); groups in file order."""
    from maxforce import paper
    from maxforce.grouping import group_snapshots

    ps = [0.1, 10.0, 9.7, 1.0, 0.104, 9.4, 1.02, 3.0]
    snaps = [_snap(p, step=k) for k, p in enumerate(ps)]
    g = group_snapshots(snaps)
    assert g.by == "pressure" and [x.members for x in g.groups] == [(0, 4), (1, 2), (3, 6), (5,), (7,)]
    # 9.4 is 3 % from 9.7 but 6 % from 10: it starts its own group, as in the paper's rule
    ref = paper.group_by_pressure(snaps)
    assert sorted(len(x.members) for x in g.groups) == sorted(r.n_snapshots for r in ref)
    assert sorted(x.pressure for x in g.groups) == pytest.approx(sorted(r.pressure for r in ref))
    assert "within 5%" in g.note and "5 group(s)" in g.note
    assert group_snapshots(snaps, by="all").groups[0].members == tuple(range(8))


def test_grouping_by_target_leaves_undershoots_out_and_falls_back_to_steps():
    from maxforce.errors import DataError
    from maxforce.grouping import group_snapshots

    # two stages at the same target (loading and unloading) stay apart; 0.13 is an undershoot
    snaps = [_snap(1.0, target=1.0, stage=0, phase="compress"), _snap(2.01, target=2.0, stage=1),
             _snap(0.97, target=1.0, stage=0, phase="compress"), _snap(1.99, target=2.0, stage=1),
             _snap(0.13, target=1.0, stage=2, phase="decompress"),
             _snap(1.04, target=1.0, stage=2, phase="decompress"), _snap(0.2, n=0)]
    g = group_snapshots(snaps)
    assert g.by == "target" and g.empty == (6,) and g.left_out == 1
    assert [(x.members, x.left_out) for x in g.groups] == [((0, 2), ()), ((1, 3), ()), ((5,), (4,))]
    assert g.groups[0].pressure == pytest.approx(0.985) and g.groups[2].target == 1.0
    assert "1 left out" in g.note and "without contacts" in g.note
    # a snapshot without a pressure: by time step, shared steps pooled
    s = [_snap(None, step=5), _snap(None, step=5), _snap(None, step=9)]
    g = group_snapshots(s)
    assert g.by == "step" and [x.members for x in g.groups] == [(0, 1), (2,)]
    assert [x.label for x in g.groups] == ["step 5", "step 9"] and "no measured pressure" in g.note
    with pytest.raises(DataError, match="no measured pressure"):
        group_snapshots(s, by="pressure")


def test_fit_groups_the_readmes_example_per_pressure(shared_data, tmp_path, capsys):
    """`maxforce fit "post/pair*.txt"`: each pressure fitted on its own, the grouping said on
    the page; --pool pools raw."""
    fcf = shared_dataset(shared_data, "liggghts_forcechainfinder_compression2d")
    spec = str(fcf / "pair*.txt")
    kw = ["--option", "keywords=id pos delta force", "--no-progress"]
    assert main(["fit", spec, *kw, "--out", str(tmp_path / "g")]) == 0
    snaps = [s for s in maxforce.load("liggghts", spec, keywords="id pos delta force") if len(s)]
    doc = _doc(tmp_path / "g")
    for k, s in enumerate(snaps):
        assert doc["numbers"][f"marginal/{2 * k}/label"] == f"P = {s.pressure:.4g} normal"
        assert doc["numbers"][f"marginal/{2 * k}/la"] == maxforce.fit_marginal(s.fn[s.statistics_mask()]).la
    page = (tmp_path / "g" / "index.html").read_text()
    assert "grouped by their measured pressure" in page and "multipliers-pressure" in doc["figures"]
    assert "8 group(s)" in capsys.readouterr().out
    assert main(["fit", spec, *kw, "--pool", "--out", str(tmp_path / "p")]) == 0
    fn = np.concatenate([s.fn[s.statistics_mask()] for s in snaps])
    doc = _doc(tmp_path / "p")
    assert doc["numbers"]["marginal/0/label"] == "pooled normal"
    assert doc["numbers"]["marginal/0/la"] == maxforce.fit_marginal(fn).la
    page = (tmp_path / "p" / "index.html").read_text()
    assert "pooled raw" in page and "their pressures span 1069 to 7.752e+04" in page


# ------------------------------------------------------------------------------ run folders
# two atom types (1: the grains, 2: the floor mesh) and friction as a type-pair matrix, whose
# grain-grain entry is a variable; the dumps go to post/ as in the run folder
DECK2 = """\
variable mupp equal 0.4
atom_style granular
atom_modify map array
boundary p p f
newton off
communicate single vel yes
units si
region reg block 0 0.02 0 0.02 -0.001 0.03 units box
create_box 2 reg
neighbor 0.0005 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5.e6 5.e6
fix m2 all property/global poissonsRatio peratomtype 0.45 0.45
fix m3 all property/global coefficientRestitution peratomtypepair 2 0.5 0.5 0.5 0.5
fix m4 all property/global coefficientFriction peratomtypepair 2 ${mupp} 0.7 &
    0.7 0.9
pair_style gran model hertz tangential history
pair_coeff * *
timestep 2e-5
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix cad all mesh/surface file floor.stl type 2
fix walls all wall/gran model hertz tangential history mesh n_meshes 1 meshes cad
fix pts1 all particletemplate/sphere 15485863 atom_type 1 density constant 2500 radius constant 0.001
fix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0
region ins block 0 0.02 0 0.02 0.001 0.012 units box
fix ins all insert/pack seed 49979687 distributiontemplate pdd1 insert_every once overlapcheck yes all_in yes particles_in_region 120 region ins
fix integr all nve/sphere
compute pg all pair/gran/local id force pos
dump dp all local 3000 post/pair*.txt {cols}
run 9000
""".replace("{cols}", " ".join(f"c_pg[{k}]" for k in range(1, 13)))


@pytest.fixture
def run_folder(liggghts_bin, tmp_path):
    import gzip
    from pathlib import Path

    run = tmp_path / "run"
    (run / "post").mkdir(parents=True)
    shutil.copy(Path(__file__).parent / "data_liggghts" / "floor.stl", run)
    (run / "in.pour").write_text(DECK2)
    r = subprocess.run([liggghts_bin, "-in", "in.pour"], cwd=run, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout[-1000:]
    log = run / "log.liggghts"
    (run / "log.liggghts.gz").write_bytes(gzip.compress(log.read_bytes()))
    log.unlink()
    return run


def test_fit_a_liggghts_run_folder_without_options(run_folder, tmp_path, capsys):
    """The folder alone: dumps found in post/, the log and the deck left aside, the deck used
    for the columns and for mu (the grain-grain entry of a 2-type matrix, said which)."""
    assert main(["fit", str(run_folder), "--joint", "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    snaps = maxforce.load("liggghts", run_folder / "post", input_script=run_folder / "in.pour")
    assert {s.mu for s in snaps} == {0.4}
    page = (tmp_path / "r" / "index.html").read_text()
    assert "log.liggghts.gz" in page and "in.pour" in page
    assert "the particle-particle entry (types 1-1" in page and "(0.7, 0.9) not used" in page
    doc = _doc(tmp_path / "r")
    live = [s for s in snaps if np.count_nonzero(s.statistics_mask())]
    assert doc["numbers"]["marginal/0/label"] == f"step {live[0].step} normal"
    assert "joint" in doc["sections"]
    # the README's form, a glob of the dumps: the deck in the folder above post/ is found too
    assert main(["fit", str(run_folder / "post" / "pair*.txt"), "--joint", "--out",
                 str(tmp_path / "g"), "--no-progress"]) == 0
    assert "in.pour" in (tmp_path / "g" / "index.html").read_text()
    capsys.readouterr()


def test_deck_mu_forms(tmp_path):
    from maxforce_sources.liggghts import keywords_from_script

    def mu_of(text):
        (tmp_path / "in.x").write_text(text)
        info = keywords_from_script(tmp_path / "in.x")
        return info["mu"], info["mu_note"]

    assert mu_of("fix m4 all property/global coefficientFriction peratomtypepair 1 0.3\n") == (0.3, None)
    mu, note = mu_of("fix m all property/global coefficientFriction peratomtypepair 3 "
                     "0.2 0.2 0.6 0.2 0.2 0.6 0.6 0.6 0.1\nfix w all mesh/surface file a.stl type 3\n")
    assert mu == 0.2 and "types 1-1, 1-2, 2-2" in note and "no mesh/surface uses" in note
    mu, note = mu_of("fix m all property/global coefficientFriction peratomtypepair 2 0.2 0.5 0.5 0.3\n"
                     "fix p all particletemplate/sphere 1 atom_type 1 density constant 1 radius constant 1\n"
                     "fix q all particletemplate/sphere 3 atom_type 2 density constant 1 radius constant 1\n")
    assert mu is None and "differ" in note


def test_csv_header_maps_itself(tmp_path):
    x = maxforce.maxent_marginal(-0.5, 0.8).rvs((500, 2), random_state=4)
    f = tmp_path / "forces.csv"
    np.savetxt(f, np.column_stack([np.arange(500), x[:, 0], 0.1 * x[:, 1]]), delimiter=",",
               header="id,F_n [N],Tangential Force", comments="")
    assert main(["fit", str(f), "--out", str(tmp_path / "r"), "--no-progress"]) == 0
    assert _doc(tmp_path / "r")["numbers"]["marginal/0/la"] == maxforce.fit_marginal(x[:, 0]).la
    assert "columns told from the header" in (tmp_path / "r" / "index.html").read_text()
    g = tmp_path / "angles.tsv"
    a = np.arctan2(0.1 * x[:, 1], x[:, 0])
    np.savetxt(g, np.column_stack([np.hypot(x[:, 0], 0.1 * x[:, 1]), np.degrees(a)]),
               delimiter="\t", header="Force\tAngle (deg)", comments="")
    (c,) = maxforce.load("table", g)
    np.testing.assert_allclose(c.fn, x[:, 0], rtol=1e-6)
    from maxforce_sources.tables import header_columns
    assert header_columns(["FN", "fT"]) == {"fn": "FN", "ft": "fT"}
    assert header_columns(["fn", "f_n", "ft"]) == {}          # fn named twice: no guess
    assert header_columns(["x", "y"]) == {}


# ------------------------------------------------------------------------------ skips, warnings
def test_bayes_and_compare_skip_a_component_without_marginal(tmp_path, monkeypatch, capsys):
    import types

    calls = []

    def sample(model, data, *, threshold=None, progress=True, log_likelihood="auto"):
        calls.append(len(data))
        return None     # the report is a stand-in here too: only the calls are checked

    monkeypatch.setitem(sys.modules, "maxforce.bayes", types.SimpleNamespace(sample=sample))
    monkeypatch.setattr(maxforce, "compare", lambda forces, threshold=None: calls.append("compare"),
                        raising=False)
    rng = np.random.default_rng(5)
    fn = maxforce.maxent_marginal(-0.5, 0.8).rvs(400, random_state=rng)
    ft = 0.2 * fn * rng.lognormal(0, 1.2, 400)       # CV > 1: no maxent marginal
    f = tmp_path / "f.csv"
    np.savetxt(f, np.column_stack([fn, ft]), delimiter=",", header="fn,ft", comments="")
    monkeypatch.setattr("maxforce.reporting.report", lambda results, out, title=None: out)
    from maxforce.workflows import fit_files

    res, _ = fit_files([f], bayes=True, compare=True, out=tmp_path / "r", progress=False,
                       quiet=True)
    assert isinstance(res["all contacts tangential"]["fit"], Exception)
    assert calls == [400, "compare"]                 # the normal force only
    notes = res["f.csv #1"].provenance["notes"]
    assert any("--bayes: all contacts tangential skipped" in n for n in notes)


def test_large_coulomb_repair_is_a_warning_and_a_note(tmp_path, capsys):
    rng = np.random.default_rng(6)
    fn = maxforce.maxent_marginal(-0.5, 0.8).rvs(2000, random_state=rng)
    ft = fn * rng.uniform(0, 0.5, 2000)
    f = tmp_path / "f.csv"
    np.savetxt(f, np.column_stack([fn, ft]), delimiter=",", header="fn,ft", comments="")
    assert main(["fit", str(f), "--joint", "--mu", "0.25", "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    n = maxforce.fit_joint(fn, ft, 0.25, on_violation="clip", boundary="allow").repairs["clipped"]
    assert n > 0.01 * 2000
    err = capsys.readouterr().err
    assert f"warning: joint: {n} of 2000 contacts" in err and "a wrong mu" in err
    assert f"{n} of 2000 contacts" in (tmp_path / "r" / "index.html").read_text()
    assert main(["fit", str(f), "--joint", "--mu", "0.6", "--out", str(tmp_path / "s"),
                 "--no-progress"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_help_is_plain_text(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and ":func:" not in out and "maxforce fit SPEC" in out


def test_scheduler_timeout_reaches_the_client(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import distributed

    seen = {}

    class Refused(OSError):
        pass

    def client(address, timeout=None):
        seen.update(address=address, timeout=timeout)
        raise Refused("nothing listens")

    monkeypatch.setattr(distributed, "Client", client)
    f = tmp_path / "f.csv"
    f.write_text("fn,ft\n1,0.1\n2,0.3\n3,0.2\n")
    code, err = None, None
    import io
    from contextlib import redirect_stderr

    buf = io.StringIO()
    with redirect_stderr(buf):
        code = main(["fit", str(f), "--scheduler", "tcp://127.0.0.1:1", "--scheduler-timeout",
                     "2.5", "--out", str(tmp_path / "r"), "--no-progress"])
    assert code == 2 and seen == {"address": "tcp://127.0.0.1:1", "timeout": 2.5}
    assert "within 2.5 s" in buf.getvalue() and not (tmp_path / "r").exists()
