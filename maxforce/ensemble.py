"""Running a scene: the ``Run`` result (stages, snapshots, slips ``n(P)`` and ``N_s(P)``) and
``simulate_ensemble`` over any ``concurrent.futures.Executor`` (local processes, dask).

The slip count ``N_s(P)`` and its density ``n(P)`` are those of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force Distributions in Frictional Granular Media",
Eq. (35).

The core never imports a driver: ``simulate`` and ``simulate_ensemble`` reach the engine
through the source registry (``maxforce.registry.get_driver(source)``, by default the
``driver`` source's entry point), which follows the ``maxforce.registry.Driver`` protocol:
``simulate(scene, *, progress, checkpoint) -> Run``. ``Run`` is the core's type, so a driver
imports it from here (sources depend on the core; the core never on a source).
"""
from __future__ import annotations

import concurrent.futures as cf
import math
import os
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .contacts import Contacts
from .errors import ArgumentError, DataError, SourceError
from .scene import Scene

__all__ = ["Run", "Ensemble", "SlipCurve", "simulate", "simulate_ensemble", "ensemble_seeds"]


class SlipCurve(NamedTuple):
    """``N_s(P)`` along the decompression leg (Eq. (35)), the same on a ``Run`` and an ``Ensemble``.

    ``pressure``: measured pressure of each stage from ``P_max`` down (the mean over the runs of
    an ensemble); ``n_s``: cumulative slip onsets since ``P_max`` (``n_s[0] = 0``; the mean over
    the runs); ``stderr``: the standard error of that mean over the runs (NaN for one run);
    ``runs``: how many runs it averages."""

    pressure: np.ndarray
    n_s: np.ndarray
    stderr: np.ndarray
    runs: int


_OLD_SLIPS = ("cumulative_slips() returns (P, N_s) on a Run and (P, mean N_s, s.e.) on an Ensemble; "
              "use slip_curve(), which returns the same SlipCurve(pressure, n_s, stderr, runs) on both")


@dataclass(frozen=True, eq=False)
class Run:
    """One simulated packing through a scene's protocol.

    Attributes
    ----------
    scene : Scene
        The scene, with the seed this run used.
    stages : dict of ndarray
        One entry per stage, in protocol order: ``phase`` ("compress"/"decompress"),
        ``target`` (pressure), ``pressure_walls``, ``pressure_stress`` (NaN when ``stress``
        is not measured), ``phi`` (packing fraction), ``slips`` and ``wall_slips`` (slip
        onsets during the stage: contacts going from sticking to sliding; -1 when ``slips``
        is not measured), ``steps``, ``dt`` (the stage's time step, ``Scene.time_step``),
        ``static``, ``residual`` (RMS net force / <Fn>), ``ke`` (kinetic energy per disk /
        (<Fn> d)); for hertz-mindlin also ``pressure_top`` (top wall ``s_yy``), ``undershoot`` (a decompression that ended below its target),
        ``servo_v_min/max`` and ``p_min/max`` (extremes of the servo speed and of
        ``P/target`` over the stage's steps), ``slip_distance``, ``slip_work`` (plastic
        tangential displacement and spring energy removed by the Coulomb cap) and ``capped``
        (capped contact-steps: grows as 1/dt, unlike the onsets).
    snapshots : list of Contacts
        The contacts read out at the stages the scene asked for (``Scene.snapshot_stage``);
        ``snapshot_stage[k]`` is the stage index of ``snapshots[k]``.
    events : ndarray, shape (m, 3) or None
        Particle-particle slip onsets as ``(step, i, j)`` (``slips`` measured only), at most
        ``protocol.slip_log`` of them (``cost["slip_log_dropped"]`` counts the rest).
    cost : dict
        Work done per effect (steps, pair evaluations, slip checks, read-outs, ...).
    """

    scene: Scene
    stages: dict
    snapshots: list = field(default_factory=list)
    snapshot_stage: tuple = ()
    events: Any = None
    cost: dict = field(default_factory=dict)

    @property
    def seed(self) -> int:
        return self.scene.seed

    def _need_slips(self):
        if "slips" not in self.scene.measure:
            raise DataError("this run did not measure slips; add 'slips' to scene.measure", reason='not_measured', missing=('slips',))

    def decompression(self) -> np.ndarray:
        """Indices of the stages of the decompression leg, preceded by the last compression stage."""
        ph = np.asarray(self.stages["phase"])
        dec = np.flatnonzero(ph == "decompress")
        if dec.size == 0:
            raise DataError("this scene has no decompression leg (protocol.decompress / decompress_steps)", reason='missing', missing=('decompression',))
        return np.concatenate(([dec[0] - 1], dec))

    def slip_curve(self) -> SlipCurve:
        """:class:`SlipCurve`: measured pressures of the decompression leg (from ``P_max`` down)
        and the cumulative number of slip onsets since ``P_max`` (Eq. (35); ``N_s(P_max) = 0``);
        ``stderr`` is NaN (one run)."""
        self._need_slips()
        k = self.decompression()
        p = np.asarray(self.stages["pressure_walls"])[k]
        s = np.asarray(self.stages["slips"])[k].astype(float)
        s[0] = 0.0
        return SlipCurve(p, np.cumsum(s), np.full(p.shape, np.nan), 1)

    def cumulative_slips(self) -> tuple[np.ndarray, np.ndarray]:
        """Deprecated: ``(P, N_s)``, the first two fields of :meth:`slip_curve` (an
        ``Ensemble``'s returns three values; ``slip_curve`` is the same on both)."""
        warnings.warn(_OLD_SLIPS, DeprecationWarning, stacklevel=2)
        c = self.slip_curve()
        return c.pressure, c.n_s

    def slip_density(self) -> tuple[np.ndarray, np.ndarray]:
        """``(P, n)``: slips per unit pressure ``n = -dN_s/dP`` for each decompression step,
        at the step's mid pressure (finite difference of :meth:`slip_curve`)."""
        p, ns = self.slip_curve()[:2]
        return 0.5 * (p[1:] + p[:-1]), np.diff(ns) / -np.diff(p)

    def snapshot(self, pressure: float) -> Contacts:
        """The snapshot at the stage whose target pressure is ``pressure``
        (the last such stage if the protocol visits it twice)."""
        tg = np.asarray(self.stages["target"])
        for snap, k in zip(reversed(self.snapshots), reversed(self.snapshot_stage)):
            if math.isclose(tg[k], pressure, rel_tol=1e-9):
                return snap
        have = ", ".join(f"{tg[k]:g}" for k in self.snapshot_stage)
        raise ArgumentError("Run.snapshot_at", "pressure", pressure, "a pressure at which a snapshot was taken",
                            message=f"no snapshot at pressure {pressure:g}; snapshots were taken at {have or '(none)'}")

    def __repr__(self):
        n = len(self.stages["target"])
        return f"Run(seed={self.seed}, stages={n}, snapshots={len(self.snapshots)})"


@dataclass(frozen=True, eq=False)
class Ensemble:
    """Independent runs of one scene (seeds from ``ensemble_seeds``)."""

    runs: tuple

    def __len__(self):
        return len(self.runs)

    def __iter__(self):
        return iter(self.runs)

    def __getitem__(self, k):
        return self.runs[k]

    def slip_curve(self) -> SlipCurve:
        """:class:`SlipCurve` over the runs, stage by stage (the paper's Fig. "result" averages
        10 legs): the mean measured pressure and the mean ``N_s`` of each stage, and the
        standard error of that mean (NaN for one run)."""
        ps, ns = zip(*(r.slip_curve()[:2] for r in self.runs))
        ps, ns = np.array(ps), np.array(ns)
        se = ns.std(axis=0, ddof=1) / math.sqrt(len(ns)) if len(ns) > 1 else np.full(ns.shape[1], np.nan)
        return SlipCurve(ps.mean(axis=0), ns.mean(axis=0), se, len(ns))

    def cumulative_slips(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Deprecated: ``(P, mean N_s, standard error)``, the first three fields of
        :meth:`slip_curve` (a ``Run``'s returns two values; ``slip_curve`` is the same on both)."""
        warnings.warn(_OLD_SLIPS, DeprecationWarning, stacklevel=2)
        return tuple(self.slip_curve()[:3])

    def snapshots(self, pressure: float) -> list[Contacts]:
        """Every run's snapshot at ``pressure``."""
        return [r.snapshot(pressure) for r in self.runs]


def ensemble_seeds(scene: Scene, n: int) -> list[int]:
    """``n`` independent seeds derived from ``scene.seed`` (``numpy.random.SeedSequence.spawn``);
    the same scene always gives the same seeds, and run ``k`` of a larger ensemble is run
    ``k`` of a smaller one."""
    ss = np.random.SeedSequence(scene.seed)
    return [int(c.generate_state(1, np.uint32)[0]) for c in ss.spawn(n)]


def _driver(source: str):
    from .registry import get_driver
    return get_driver(source)


def simulate(scene: Scene, *, source: str = "driver", **options) -> Run:
    """Run ``scene`` once through the protocol with the driver registered as ``source``.

    ``options`` go to the driver (``progress=True`` for a tqdm bar, ``checkpoint=path``
    to write a checkpoint after each stage and resume from it after an interruption).
    Raises ``NotADriverError`` when ``source`` is a file reader and ``MaxforceError`` when
    the driver returns something other than a ``Run``.
    """
    if not isinstance(scene, Scene):
        raise ArgumentError("simulate", "scene", type(scene).__name__, "a Scene",
                            message=f"simulate needs a Scene; got {type(scene).__name__}")
    run = _driver(source).simulate(scene, **options)
    if not isinstance(run, Run):
        raise SourceError(f"driver {source!r} returned {type(run).__name__} from simulate(scene); "
                            "a driver returns a maxforce.ensemble.Run", reason='driver_result', source=source, returned=type(run).__name__)
    return run


def _run_one(scene_dict: dict, source: str, options: dict) -> Run:
    return simulate(Scene.from_dict(scene_dict), source=source, **options)


#: how often (seconds) a worker of ``simulate_ensemble``'s own pool checks that its parent lives
PARENT_POLL = 0.5


def _end_with_parent():
    """Initializer of ``simulate_ensemble``'s own worker processes: a daemon thread that ends
    the worker as soon as its parent process is gone (killed, SIGTERM, a timeout: the parent
    then runs no cleanup, and an orphaned worker would compute its run to the end). The
    compiled kernel releases the GIL, so the thread runs during long steps too."""
    parent = os.getppid()

    def watch():
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="maxforce-parent-watch", daemon=True).start()


def _stop_workers(executor: cf.ProcessPoolExecutor):
    """Terminate the pool's worker processes now (an interrupt in the parent: Ctrl-C, an
    exception), instead of waiting for their runs to finish."""
    procs = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()


def simulate_ensemble(scene: Scene, n: int, executor: cf.Executor | Any = None, *,
                      source: str = "driver", progress: bool = False,
                      checkpoint_dir: str | os.PathLike | None = None) -> Ensemble:
    """Run ``n`` independent packings of ``scene`` (seeds from ``ensemble_seeds``).

    Parameters
    ----------
    scene : Scene
    n : int
        Number of runs.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where to run them. ``None``: a local ``ProcessPoolExecutor`` (one worker per core,
        at most ``n``), shut down afterwards; its workers end with the call: an exception or
        ``KeyboardInterrupt`` in this process terminates them, and each worker exits on its
        own within ``PARENT_POLL`` seconds once this process is gone (SIGTERM, SIGKILL). A dask ``Client`` is used through
        ``client.get_executor()``; an executor you pass is left running.
    source : str
        The registered driver (``"driver"``; see ``maxforce.sources.drivers()``).
    progress : bool
        A tqdm bar over finished runs.
    checkpoint_dir : path, optional
        Each run writes ``<dir>/run-<k>.ckpt`` after every stage and resumes from it, so
        an interrupted ensemble picks up where it stopped.

    Returns
    -------
    Ensemble
        Runs in seed order, whatever order they finished in.
    """
    if not isinstance(scene, Scene):
        raise ArgumentError("simulate_ensemble", "scene", type(scene).__name__, "a Scene",
                            message=f"simulate_ensemble needs a Scene; got {type(scene).__name__}")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ArgumentError("simulate_ensemble", "n", n, "a positive integer number of runs",
                            message=f"n must be a positive integer number of runs; got {n!r}")
    _driver(source)  # fail early, in this process, if the driver is missing
    seeds = ensemble_seeds(scene, n)
    own = executor is None
    if own:
        executor = cf.ProcessPoolExecutor(max_workers=max(1, min(n, os.cpu_count() or 1)),
                                          initializer=_end_with_parent)
    elif hasattr(executor, "get_executor") and not isinstance(executor, cf.Executor):
        executor = executor.get_executor()
    try:
        futs = {}
        for k, sd in enumerate(seeds):
            opts = {}
            if checkpoint_dir is not None:
                Path(checkpoint_dir).mkdir(parents=True, exist_ok=True)
                opts["checkpoint"] = str(Path(checkpoint_dir) / f"run-{k}.ckpt")
            futs[executor.submit(_run_one, scene.with_seed(sd).to_dict(), source, opts)] = k
        runs: list = [None] * n
        it = cf.as_completed(futs)
        if progress:
            from tqdm.auto import tqdm
            it = tqdm(it, total=n, desc="ensemble", unit="run")
        for f in it:
            runs[futs[f]] = f.result()
    except BaseException:
        # KeyboardInterrupt, a failed run, ...: no worker of our own pool outlives the call
        if own:
            _stop_workers(executor)
        raise
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return Ensemble(tuple(runs))
