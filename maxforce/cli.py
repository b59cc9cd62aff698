"""The ``maxforce`` command: argument parsing; the work is in :mod:`maxforce.workflows`.

``maxforce fit SPEC...``       load force files through the source registry, fit the maxent
                               marginals (and the joint) per pressure, write a report directory
``maxforce demo``              simulate the default scene as an ensemble, fit at every
                               pressure, count slips, write the report ./maxforce-demo/
``maxforce demo --synthetic``  sample forces at the paper's multipliers and fit them
``maxforce sources``           list the registered force sources

Bad input gets one line naming the problem and exit status 2; ``--debug`` shows the
traceback instead.
"""
from __future__ import annotations

import argparse
import json
import sys

__all__ = ["main", "demo", "scene_demo", "fit_files", "guess_source", "UsageError"]

from ._demosize import DEMO_RUNS, DEMO_RUNS_QUICK
from .errors import MaxforceError

# The work and the names tests, benchmarks and users imported from here before the workflows
# moved out are in maxforce.workflows, imported when a command runs (or one of these names
# is asked for): ``maxforce --help`` imports neither scipy.stats nor arviz nor matplotlib.
_FROM_WORKFLOWS = ("PAPER_NORMAL", "PAPER_TANGENTIAL", "UsageError", "_pool_stage", "_table_notes",
                   "_unit_mean_multipliers", "check_number", "demo", "fit_files", "guess_source",
                   "scene_demo")


def __getattr__(name):
    """The names of :mod:`maxforce.workflows` (and ``POOL_RTOL`` of
    :mod:`maxforce.grouping`) this module re-exports, imported on first use (PEP 562)."""
    if name in _FROM_WORKFLOWS:
        from . import workflows
        return getattr(workflows, name)
    if name == "POOL_RTOL":
        from .grouping import POOL_RTOL
        return POOL_RTOL
    raise AttributeError(f"module 'maxforce.cli' has no attribute {name!r}")

#: the text ``maxforce --help`` prints above the commands (plain text, no markup)
DESCRIPTION = """\
Maximum-entropy statistics of contact forces in frictional granular media.

commands:
  maxforce fit SPEC...          read force files (or a run folder), fit the maxent marginals
                                (and the joint) per pressure, write a report directory
  maxforce demo                 simulate the default scene as an ensemble, fit at every
                                pressure, count slips, write the report ./maxforce-demo/
  maxforce demo --synthetic     sample forces at the paper's multipliers and fit them
  maxforce sources              list the registered force sources

Bad input gets one line naming the problem and exit status 2; --debug shows the traceback."""


def _option(text):
    from .workflows import UsageError
    if "=" not in text:
        raise UsageError(f"--option {text!r}: expected KEY=VALUE (e.g. fn=5)", option="--option",
                         value=text)
    k, v = text.split("=", 1)
    try:
        val = json.loads(v)
    except ValueError:
        val = v
    return k.strip(), val


def _check_fit_args(a):
    from .workflows import UsageError, check_number
    check_number("--mu", a.mu)
    check_number("--threshold", a.threshold)
    check_number("--threshold-frac", a.threshold_frac, 0.0, 1.0)
    check_number("--scheduler-timeout", a.scheduler_timeout, 0.0)
    if a.scheduler_timeout == 0:
        raise UsageError("--scheduler-timeout 0: give the seconds to wait for the scheduler (> 0)",
                         option="--scheduler-timeout", value=0)


# ------------------------------------------------------------------------------ commands
def _sources(_args):
    from . import registry

    print(registry.format_available(), end="")
    return 0


def _demo(a):
    from .workflows import UsageError, demo, scene_demo
    if a.n is not None and (a.n < 3 or not a.synthetic):
        if not a.synthetic:
            raise UsageError("-n is the sample size of --synthetic; use it with --synthetic",
                             option="-n", value=a.n)
        raise UsageError(f"-n {a.n}: need at least 3 samples per component", option="-n",
                         value=a.n)
    if a.seed < 0:
        raise UsageError(f"--seed {a.seed}: seeds are integers >= 0", option="--seed",
                         value=a.seed)
    if a.synthetic:
        demo(a.n or 5000, a.seed, a.out or None)
        return 0
    from . import scenes

    scene = scenes.default()
    if a.scene:
        from .scene import Scene

        scene = Scene.from_toml(a.scene)
    scene_demo(scene, a.out or None, progress=not a.no_progress,
               runs=a.runs or (DEMO_RUNS_QUICK if a.quick else DEMO_RUNS), quick=a.quick)
    return 0


def _fit(a):
    from .workflows import fit_files
    _check_fit_args(a)
    opts = dict(_option(o) for o in a.option or ())
    if a.input_script:
        opts["input_script"] = a.input_script
    fit_files(a.spec, source=a.source, options=opts, mu=a.mu, threshold=a.threshold,
              threshold_frac=a.threshold_frac, joint=a.joint, bayes=a.bayes, compare=a.compare,
              per_snapshot=a.per_snapshot, group="all" if a.pool else a.group_by, out=a.out,
              title=a.title, scheduler=a.scheduler, scheduler_timeout=a.scheduler_timeout,
              progress=False if a.no_progress else None)
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser():
    parser = _Parser(prog="maxforce", description=DESCRIPTION,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    p = sub.add_parser("demo", help="simulate the default scene, fit, count slips, write a report")
    p.add_argument("--out", default="maxforce-demo", metavar="DIR",
                   help="report directory to write (default ./maxforce-demo; '' for none)")
    p.add_argument("--quick", action="store_true",
                   help=f"{DEMO_RUNS_QUICK} packings instead of {DEMO_RUNS}, posteriors at the highest "
                        "and lowest pressure only, forms compared without LOO: a first look")
    p.add_argument("--runs", type=int, help=argparse.SUPPRESS)
    p.add_argument("--scene", metavar="FILE", help="a scene TOML file instead of the built-in default")
    p.add_argument("--synthetic", action="store_true",
                   help="no simulation: sample forces at the paper's multipliers and fit them")
    p.add_argument("-n", type=int, default=None, help="--synthetic: samples per component (5000)")
    p.add_argument("--seed", type=int, default=2024, help="--synthetic: random seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    p.set_defaults(func=_demo)
    f = sub.add_parser("fit", help="fit force files and write a report")
    f.add_argument("spec", nargs="+", metavar="SPEC",
                   help="files, globs or directories (a run folder: its force files are found by "
                        "their contents, logs and decks left aside, the deck used)")
    f.add_argument("--source", metavar="NAME", help="the registered source (default: told from the files)")
    f.add_argument("--input-script", metavar="FILE", help="LIGGGHTS input script (columns, mu, units)")
    f.add_argument("--option", action="append", metavar="KEY=VALUE",
                   help="a source option (repeatable; VALUE as JSON when it parses, e.g. fn=5)")
    f.add_argument("--mu", type=float, metavar="MU", help="friction coefficient (when the files lack it)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--threshold", type=float, metavar="T", help="detection threshold on fn (force units)")
    g.add_argument("--threshold-frac", type=float, metavar="F",
                   help="detection threshold as a fraction of the mean normal force")
    f.add_argument("--joint", action="store_true", help="fit the Coulomb-masked joint too")
    f.add_argument("--bayes", action="store_true", help="sample the posteriors (maxforce.bayes)")
    f.add_argument("--compare", action="store_true", help="compare forms (maxforce.compare)")
    f.add_argument("--per-snapshot", action="store_true", help="fit every snapshot too")
    h = f.add_mutually_exclusive_group()
    h.add_argument("--group-by", choices=("auto", "pressure", "step"), default="auto",
                   help="how snapshots are pooled for the fits: by pressure (within 5%%; the "
                        "default when every snapshot has one) or by time step (default otherwise)")
    h.add_argument("--pool", action="store_true",
                   help="pool every snapshot raw into one fit, whatever their pressures")
    f.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask.distributed scheduler: read and reduce the files on its workers "
                        "(with --bayes/--compare also the forms' statistics and a subsample of "
                        "the contacts)")
    f.add_argument("--scheduler-timeout", type=float, default=10.0, metavar="SECONDS",
                   help="seconds to wait for the scheduler to answer (default 10)")
    f.add_argument("--out", default="maxforce-fit", metavar="DIR", help="report directory (default ./maxforce-fit)")
    f.add_argument("--title", help="the report's title")
    f.add_argument("--no-progress", action="store_true", help="no progress bars")
    f.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks")
    f.set_defaults(func=_fit)
    s = sub.add_parser("sources", help="list the registered force sources")
    s.set_defaults(func=_sources)
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    debug = bool(getattr(args, "debug", False))   # top level or subcommand: one flag
    try:
        return int(args.func(args) or 0)
    except (MaxforceError, OSError) as e:
        if debug:
            raise
        print(f"maxforce {args.cmd}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"maxforce {args.cmd}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
