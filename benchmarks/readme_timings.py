"""The README's commands timed as a user sees them: a new process each, in a fresh folder.

    python benchmarks/readme_timings.py [quick] [demo] [docs] [--cold] [--json FILE]

``quick`` is ``maxforce demo --quick``, ``demo`` is ``maxforce demo`` (the README's first
command, after its ``pip install -e .``), ``docs`` is the README's docs build
(``python -m sphinx -W -b html docs <tmp>``, the tutorials executed in their reduced mode,
with an empty execution cache). Each runs in a new temporary folder as its own process, so
its time holds the imports, numba's compilation or its cache, the simulation, the fits and the
report. ``--cold`` gives the commands an empty numba cache (``NUMBA_CACHE_DIR``): the first run
after an install.

Printed per command: the wall time, the CPU time of the process and its children (user +
system), the largest process's peak resident memory, and the load average sampled every 5 s
during the run (the 1-minute value: mean and range), with the machine (CPU model, cores).
On a machine shared with other jobs the wall time is the CPU time stretched by the load; the
CPU time is what an idle machine of the same kind would need, about.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def commands(tmp: Path) -> dict[str, list[str]]:
    mf = str(BIN / "maxforce") if (BIN / "maxforce").exists() else shutil.which("maxforce") or "maxforce"
    return {
        "quick": [mf, "demo", "--quick"],
        "demo": [mf, "demo"],
        "docs": [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(ROOT / "docs"), str(tmp / "html"),
                 "-d", str(tmp / "doctrees")],
    }


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> str:
    return f"{platform.node()}: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def run(cmd: list[str], cwd: Path, env: dict) -> dict:
    loads, done = [], threading.Event()

    def sample():
        while not done.is_set():
            loads.append(os.getloadavg()[0])
            done.wait(5.0)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    t0 = time.perf_counter()
    with open(cwd / "stdout.txt", "wb") as out, open(cwd / "stderr.txt", "wb") as err:
        p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out, stderr=err)
        _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    done.set()
    th.join()
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{(cwd / 'stderr.txt').read_text()[-3000:]}")
    return {"command": " ".join(Path(c).name if i == 0 else c for i, c in enumerate(cmd)),
            "wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "peak_rss_mb": ru.ru_maxrss / 1024,
            "load_mean": sum(loads) / len(loads), "load_min": min(loads), "load_max": max(loads)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("which", nargs="*", default=["quick", "demo"], choices=["quick", "demo", "docs"])
    ap.add_argument("--cold", action="store_true", help="an empty numba cache (the first run after install)")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers here")
    a = ap.parse_args(argv)
    print(machine())
    rows = []
    for name in a.which:
        with tempfile.TemporaryDirectory(prefix=f"maxforce-readme-{name}-") as d:
            tmp = Path(d)
            env = {**os.environ}
            env.pop("MAXFORCE_DOCS_EXECUTE", None)
            env["MAXFORCE_DOCS_CACHE"] = str(tmp / "jupyter_cache")   # the docs: executed, nothing cached
            if a.cold:
                env["NUMBA_CACHE_DIR"] = str(tmp / "numba_cache")
            r = run(commands(tmp)[name], tmp, env)
        r["name"], r["cold"] = name, a.cold
        rows.append(r)
        print(f"{r['command']}: {r['wall_s']:.1f} s wall ({r['wall_s'] / 60:.1f} min), CPU {r['cpu_s']:.1f} s, "
              f"largest process {r['peak_rss_mb']:.0f} MB; load average {r['load_mean']:.1f} "
              f"({r['load_min']:.1f}-{r['load_max']:.1f}){'; empty numba cache' if a.cold else ''}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps({"machine": machine(), "runs": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
