r"""Fitting many force files as a map-reduce of additive sufficient statistics.

The maxent marginal of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and
S. Roy, "Force Distributions in Frictional Granular Media" (the source paper; its text
gives no arXiv id), Eq. (21), is an exponential family in ``(F, F**2)``: its maximum-likelihood fit needs only the count, the mean and the sum of
squared deviations of the forces in the fit window. Those merge exactly (Chan, Golub and
LeVeque's pairwise update), so a sweep of thousands of files is fitted by

* **map** -- read one file and reduce each of its snapshots to a :class:`SnapshotSummary`
  (counts of what was read and dropped, :class:`MarginalSums` of normal and tangential
  forces, and :class:`ForceHistogram` counts for the report), on any worker;
* **reduce** -- merge the summaries in file order, here, and fit the merged statistics
  (:func:`fit_marginal_sums`).

Only the summaries travel. The merge order is the file order whatever order the workers
finish in, so a run on a ``dask.distributed`` cluster gives the same numbers, to the last
bit, as the same map-reduce run serially (``client=None``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .contacts import COULOMB_FIT_TOL, beyond_coulomb
from .errors import ArgumentError, DataError, FitError, quote
# the maxent marginal's additive statistics and the histogram grid are the families' own
# (:mod:`maxforce.families._sums`: one statistics type per family, used by its window too)
from .families._sums import PER_OCTAVE, ForceHistogram, MarginalSums  # noqa: F401

__all__ = ["ForceHistogram", "MarginalSums", "JointSums", "SnapshotSummary", "ForceSample",
           "SAMPLE_SIZE", "summarize", "summarize_file", "map_reduce", "merge_all",
           "merge_inference", "stats_windows", "fit_marginal_sums", "fit_joint_sums", "connect", "CONNECT_TIMEOUT"]

def fit_marginal_sums(s: MarginalSums, *, rtol=1e-13, maxiter=100):
    """Fit the maxent marginal (Eq. (21)) from merged statistics: the
    :class:`~maxforce.MarginalFit` that :func:`maxforce.fit_marginal` gives on the pooled
    forces (equal to it within rounding, tested to 1e-12 relative: the variance is accumulated in
    another order). The fit itself is :func:`maxforce.fitting.fit_window_moments`, the one
    ``fit_marginal`` uses.
    """
    from .fitting import fit_window_moments

    n, t, u = s.n, s.threshold, s.upper
    if n < 3:
        raise FitError(f"fit_marginal_sums: {n} force(s) in the window [{t:g}, {u:g}); need at "
                       "least 3", reason="too_few", n=n)
    return fit_window_moments(n, s.mean, s.m2 / n, s.n_excluded, t, u,
                              threshold=None if t == 0 else t,
                              upper=None if math.isinf(u) else u, rtol=rtol, maxiter=maxiter,
                              who="fit_marginal_sums",
                              how="moment matching (exact MLE) on merged statistics")


@dataclass(frozen=True, eq=False)
class JointSums:
    """The joint's sufficient statistics of the contacts with ``fn >= threshold`` (and
    ``fn > 0``) on the Coulomb wedge ``ft <= mu fn``: ``n`` contacts, the means ``mn``, ``mt``
    and the co-moments ``snn``, ``stt``, ``snt`` (sums of products of deviations; merged by
    Chan et al.'s update); ``n_excluded`` below the threshold or with ``fn <= 0``;
    ``repairs`` as :class:`~maxforce.JointFit` counts them (contacts over the limit by more
    than ``tol`` are put on the edge, ``"clipped"``; by less, ``"edge_rounded"``).
    """

    n: int = 0
    mn: float = 0.0
    mt: float = 0.0
    snn: float = 0.0
    stt: float = 0.0
    snt: float = 0.0
    n_excluded: int = 0
    mu: float = 1.0
    threshold: float = 0.0
    repairs: tuple = (0, 0)  # (clipped, edge_rounded)

    @classmethod
    def of(cls, fn, ft, mu, *, threshold=None, tol=COULOMB_FIT_TOL) -> "JointSums":
        fn = np.asarray(fn, dtype=float).ravel()
        ft = np.asarray(ft, dtype=float).ravel()
        mu = float(mu)
        if fn.shape != ft.shape or not (math.isfinite(mu) and mu > 0):
            raise FitError(f"JointSums: fn and ft of equal length and mu > 0 needed; got "
                           f"{fn.size}, {ft.size} and mu = {mu!r}", reason="shape", mu=mu)
        if not (np.isfinite(fn).all() and np.isfinite(ft).all()) or (ft < 0).any():
            raise FitError("JointSums: forces must be finite and ft >= 0", reason="nonfinite")
        t = 0.0 if threshold is None else float(threshold)
        keep = (fn >= t) & (fn > 0)
        fn, ft = fn[keep], ft[keep]
        excess = ft - mu * fn
        over = excess > tol * mu * fn
        rounded = int(((excess > 0) & ~over).sum())
        ft = np.minimum(ft, mu * fn)
        n = int(fn.size)
        if not n:
            return cls(0, 0.0, 0.0, 0.0, 0.0, 0.0, int(keep.size), mu, t, (0, 0))
        mn, mt = float(np.add.reduce(fn)) / n, float(np.add.reduce(ft)) / n
        dn, dt = fn - mn, ft - mt
        return cls(n, mn, mt, float(dn @ dn), float(dt @ dt), float(dn @ dt),
                   int(keep.size - n), mu, t, (int(over.sum()), rounded))

    def __add__(self, o: "JointSums") -> "JointSums":
        if not isinstance(o, JointSums):
            return NotImplemented
        if (o.mu, o.threshold) != (self.mu, self.threshold):
            raise DataError(f"cannot merge joint statistics with mu/threshold {self.mu}/"
                                f"{self.threshold} and {o.mu}/{o.threshold}", reason='mismatch', mu=(self.mu, o.mu), threshold=(self.threshold, o.threshold))
        rep = (self.repairs[0] + o.repairs[0], self.repairs[1] + o.repairs[1])
        exc = self.n_excluded + o.n_excluded
        if o.n == 0 or self.n == 0:
            a = self if o.n == 0 else o
            return JointSums(a.n, a.mn, a.mt, a.snn, a.stt, a.snt, exc, self.mu, self.threshold, rep)
        n = self.n + o.n
        f = self.n * o.n / n
        dn, dt = o.mn - self.mn, o.mt - self.mt
        return JointSums(n, self.mn + dn * (o.n / n), self.mt + dt * (o.n / n),
                         self.snn + o.snn + dn * dn * f, self.stt + o.stt + dt * dt * f,
                         self.snt + o.snt + dn * dt * f, exc, self.mu, self.threshold, rep)


def fit_joint_sums(s: JointSums, *, rtol=1e-12, order=None):
    """Fit the Coulomb-masked joint (Eq. (28)) from merged :class:`JointSums`: the
    :class:`~maxforce.JointFit` that ``fit_joint(fn, ft, mu, threshold=...,
    on_violation="clip", boundary="allow")`` gives on the pooled contacts, equal to it within
    rounding (the moments are accumulated in another order). The fit itself is
    :func:`maxforce.jointfit.fit_joint_moments`, the one ``fit_joint`` uses."""
    from ._checks import check_order
    from .jointfit import fit_joint_moments

    n = s.n
    if n < 10:
        raise FitError(f"fit_joint_sums: {n} contacts; need at least 10", reason="too_few", n=n)
    if not s.mt > 0:
        raise FitError("fit_joint_sums: every tangential force is zero (frictionless data?)",
                       reason="constant", n=n)
    cn, ct = s.mn, s.mt
    means = np.array([1.0, 1.0 + s.snn / (n * cn * cn), 1.0, 1.0 + s.stt / (n * ct * ct),
                      1.0 + s.snt / (n * cn * ct)])
    return fit_joint_moments(
        means, n, cn, ct, s.mu, threshold=s.threshold or None, n_excluded=s.n_excluded,
        repairs={"clipped": s.repairs[0], "dropped": 0, "edge_rounded": s.repairs[1]},
        rtol=rtol, nodes=check_order(order, "fit_joint_sums"), boundary="allow", who="fit_joint_sums")


@dataclass(frozen=True, eq=False)
class ForceSample:
    """A uniform random subsample of at most ``size`` forces, mergeable (priority sampling):
    each force carries a key drawn uniform on (0, 1) by a generator seeded with ``(seed,
    part)`` (``part``: the file's and the snapshot's identity, not the worker's), and the
    sample is the ``size`` forces of smallest key. The union of parts keeps the ``size``
    smallest keys of both, so the merge is exact in any order and the subsample is the same
    whether the parts were summarized serially or on a cluster: a simple random sample
    without replacement of the ``n`` forces seen (all of them when ``n <= size``).

    ``values`` and ``keys`` sorted by key; ``n`` the forces seen; ``seed``, ``size`` as given.
    """

    size: int
    seed: int
    n: int = 0
    keys: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def of(cls, values, size, *, seed=0, part=(0,)) -> "ForceSample":
        """The sample of ``values`` (one part: a snapshot), keys from ``(seed, *part)``."""
        v = np.asarray(values, dtype=float).ravel()
        size = int(size)
        if size < 1:
            raise ArgumentError("ForceSample", "size", size, "a whole number >= 1")
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), *map(int, part)]))
        k = rng.random(v.size)
        keep = np.argsort(k, kind="stable")[:size]
        return cls(size, int(seed), int(v.size), k[keep], v[keep])

    def __add__(self, o: "ForceSample") -> "ForceSample":
        if not isinstance(o, ForceSample):
            return NotImplemented
        if (o.size, o.seed) != (self.size, self.seed):
            raise DataError(f"cannot merge subsamples of size/seed {self.size}/{self.seed} and "
                            f"{o.size}/{o.seed}", reason="mismatch")
        k = np.concatenate([self.keys, o.keys])
        v = np.concatenate([self.values, o.values])
        keep = np.argsort(k, kind="stable")[:self.size]
        return ForceSample(self.size, self.seed, self.n + o.n, k[keep], v[keep])


#: the subsample of contacts the inference layer keeps per component under ``--scheduler``
#: (what needs observations: LOO, the Vuong variance, the GOF, the posterior predictive)
SAMPLE_SIZE = 4000


@dataclass(frozen=True, eq=False)
class SnapshotSummary:
    """What the report and the fits need from one snapshot, without its contacts.

    ``rows``: contacts the source gave; ``walls``, ``negative``: particle-wall contacts
    and negative normal forces left out (counted); ``over_coulomb``: contacts with
    ``ft > mu fn`` (kept; counted); ``normal``, ``tangential``: :class:`MarginalSums`;
    ``joint``: :class:`JointSums` when ``mu`` is known.
    """

    file: str | None
    step: int | None
    pressure: float | None
    mu: float | None
    rows: int
    walls: int
    negative: int
    over_coulomb: int | None
    normal: MarginalSums
    tangential: MarginalSums
    provenance: dict = field(default_factory=dict)
    joint: JointSums | None = None
    #: ``{family name: its additive statistics of the normal forces in the window}``
    #: (:attr:`maxforce.families.Family.stats_type`), for the families asked for
    stats: dict = field(default_factory=dict)
    #: ``{"normal", "tangential": ForceSample}`` of the forces in the windows, when asked for
    samples: dict = field(default_factory=dict)


def summarize(c, *, threshold=None, mu=None, joint=False, families=(), sample=0, seed=0,
              part=(0,)) -> SnapshotSummary:
    """Reduce one :class:`~maxforce.Contacts` to a :class:`SnapshotSummary`: walls and
    negative normal forces are left out (counted), ``threshold`` applies to ``fn``; with
    ``joint=True`` (and ``mu`` known) the joint's statistics too. ``families``: names whose
    additive statistics of the normal forces are kept (``stats``; a family without any is
    skipped); ``sample`` > 0: a mergeable uniform subsample of that many normal and
    tangential forces of the windows (:class:`ForceSample`, keys seeded by ``seed`` and
    ``part``, the snapshot's identity)."""
    rows = len(c)
    walls = int(c.wall.sum()) if c.wall is not None else 0
    keep = c.statistics_mask()
    neg = int(np.count_nonzero(c.fn < 0 if c.wall is None else (c.fn < 0) & ~c.wall))
    fn, ft = np.asarray(c.fn)[keep], np.asarray(c.ft)[keep]
    mu = c.mu if mu is None else mu
    over = None if mu is None else int(np.count_nonzero(beyond_coulomb(fn, ft, mu)))
    where = c.provenance.file or c.provenance.source
    stats, samples = {}, {}
    if families or sample:
        from . import families as _fams
        t = 0.0 if threshold is None else float(threshold)
        wn = fn[fn >= t] if t > 0 else fn
        for name in families:
            fam = _fams.get(name)
            if fam.stats_type is not None:
                stats[fam.name] = fam.stats_type.of(fn, threshold=threshold,
                                                    what=f"{where}: normal forces")
        if sample:
            samples = {"normal": ForceSample.of(wn, sample, seed=seed, part=(*part, 0)),
                       "tangential": ForceSample.of(ft, sample, seed=seed, part=(*part, 1))}
    return SnapshotSummary(
        file=c.provenance.file, step=c.step, pressure=c.pressure, mu=mu, rows=rows, walls=walls,
        negative=neg, over_coulomb=over,
        normal=MarginalSums.of(fn, threshold=threshold, what=f"{where}: normal forces"),
        tangential=MarginalSums.of(ft, what=f"{where}: tangential forces"),
        provenance=c.provenance.to_dict(),
        joint=JointSums.of(fn, ft, mu, threshold=threshold) if (joint and mu) else None,
        stats=stats, samples=samples)


def _part_of(path) -> int:
    """A file's identity for the subsample's keys: a CRC of its path (not of the worker)."""
    import zlib
    return zlib.crc32(str(path).encode())


def summarize_file(source: str, path, options=None, threshold=None, mu=None,
                   joint=False, families=(), sample=0, seed=0) -> list:
    """The map step: every snapshot of one file read through ``source``, summarized (with
    ``families``' statistics and a subsample of ``sample`` forces, :func:`summarize`)."""
    from .registry import iter_load

    return [summarize(c, threshold=threshold, mu=mu, joint=joint, families=families,
                      sample=sample, seed=seed, part=(_part_of(path), j))
            for j, c in enumerate(iter_load(source, str(path), **(options or {})))]


def merge_inference(summaries):
    """The reduce step of the inference layer: ``(stats, samples)``, the families'
    statistics (``{name: merged}``, the names every summary has) and the components'
    subsamples (``{"normal", "tangential": ForceSample}``) merged."""
    summaries = list(summaries)
    if not summaries:
        raise ArgumentError("merge_inference", "summaries", 0, "at least one summary")
    names = set(summaries[0].stats).intersection(*(s.stats for s in summaries[1:]))
    stats = {k: summaries[0].stats[k] for k in summaries[0].stats if k in names}
    samples = dict(summaries[0].samples)
    for s in summaries[1:]:
        for k in stats:
            stats[k] = stats[k] + s.stats[k]
        for k in samples:
            samples[k] = samples[k] + s.samples[k]
    return stats, samples


def merge_all(summaries, *, joint=False):
    """The reduce step: normal and tangential statistics (and with ``joint=True`` the
    joint's) merged in the given order."""
    summaries = list(summaries)
    if not summaries:
        raise ArgumentError("merge_all", "summaries", 0, "at least one summary",
                            message="merge_all: no snapshots to merge")
    n, t, j = summaries[0].normal, summaries[0].tangential, summaries[0].joint
    for s in summaries[1:]:
        n, t = n + s.normal, t + s.tangential
        if joint:
            if j is None or s.joint is None:
                raise DataError("merge_all: the joint needs mu for every snapshot (pass mu)", reason='missing', missing=('mu',))
            j = j + s.joint
    if joint and j is None:
        raise DataError("merge_all: the joint needs mu (pass mu)", reason='missing', missing=('mu',))
    return (n, t, j) if joint else (n, t)


def stats_windows(stats, sample=None) -> dict:
    """``{family name: Window}`` of merged statistics (:func:`merge_inference`), each
    :meth:`Family.window_from_stats <maxforce.families.Family.window_from_stats>` with the
    subsample's forces (a :class:`ForceSample`, or ``None``) as its observations: what
    :func:`maxforce.bayes.sample` and :func:`maxforce.compare` take in place of the contacts."""
    from . import families as _fams

    x = None if sample is None else sample.values
    return {name: _fams.get(name).window_from_stats(s, sample=x) for name, s in stats.items()}


#: seconds :func:`connect` waits for a scheduler by default (dask's own default is 30)
CONNECT_TIMEOUT = 10.0


def connect(address: str, *, timeout: float = CONNECT_TIMEOUT):
    """A ``dask.distributed.Client`` of the scheduler at ``address`` (``"tcp://host:port"``),
    or an :class:`~maxforce.errors.ArgumentError` naming the address after ``timeout``
    seconds (a finite number > 0) without a connection."""
    if not isinstance(address, str) or not address.strip():
        raise ArgumentError("connect", "address", address, "a scheduler address such as 'tcp://host:8786'")
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not (math.isfinite(timeout) and timeout > 0):
        raise ArgumentError("connect", "timeout", timeout, "a finite number of seconds > 0")
    from distributed import Client

    try:
        return Client(address, timeout=float(timeout))
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        raise ArgumentError("connect", "address", address, "the address of a running dask scheduler",
                            message=f"cannot connect to the dask scheduler at {quote(address)} within {timeout:g} s "
                                    f"({type(e).__name__}: {str(e)[:200]}); check that it runs and the address, "
                                    "or wait longer (timeout=)") from e


def map_reduce(source: str, spec, *, options=None, threshold=None, mu=None, joint=False,
               client=None, progress=False, timeout: float = CONNECT_TIMEOUT, families=(),
               sample=0, seed=0) -> list:
    """Summaries of every snapshot of ``spec`` (files in natural order), read serially or,
    with a ``dask.distributed`` ``client`` (a Client, or a scheduler address that
    :func:`connect` reaches within ``timeout`` seconds), one file per task on its workers.
    ``families``, ``sample``, ``seed``: the families' statistics and the subsample of
    :func:`summarize` (for :func:`merge_inference`).

    Returns the :class:`SnapshotSummary` list in file order (whatever order tasks
    finish in): ``merge_all`` of it is the same to the last bit either way.
    """
    from .registry import expand_spec

    if isinstance(client, str):
        client = connect(client, timeout=timeout)
    paths = [str(p) for p in expand_spec(spec)]
    if client is None:
        it = paths
        if progress:
            from tqdm.auto import tqdm
            it = tqdm(paths, desc="reading", unit="file")
        parts = [summarize_file(source, p, options, threshold, mu, joint, families, sample, seed)
                 for p in it]
    else:
        k = len(paths)
        futs = client.map(summarize_file, [source] * k, paths, [options] * k, [threshold] * k,
                          [mu] * k, [joint] * k, [tuple(families)] * k, [sample] * k,
                          [seed] * k, pure=False)
        if progress:
            from distributed import as_completed
            from tqdm.auto import tqdm
            for _ in tqdm(as_completed(futs), total=len(futs), desc="reading", unit="file"):
                pass
        parts = client.gather(futs)
    return [s for part in parts for s in part]

