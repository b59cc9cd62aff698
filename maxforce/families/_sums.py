r"""Additive statistics of force samples: what a family's likelihood needs, merged across parts.

Every family declares one statistics type (``Family.stats_type``), built from the forces of
a window by ``Type.of(x, threshold=, upper=)`` and merged by ``+`` across parts of the data
(files, snapshots, workers): the statistics of a split sample summed equal those of the
whole, to rounding (Chan, Golub and LeVeque's pairwise update where a plain sum would
cancel). The family's :class:`~maxforce.families.Window` cache, its fits and
:mod:`maxforce.mapreduce` use the same type.

* :class:`MarginalSums` -- ``n``, the mean and the sum of squared deviations of ``G = F -
  threshold`` (and a :class:`ForceHistogram`): sufficient for the maxent marginal (the
  paper's Eq. P, an exponential family in ``(F, F^2)``) and the exponential (``sum F``).
* :class:`BinnedSums` -- for forms with no sufficient statistics of fixed size (Blair's
  Eq. 4, Weibull's shape): binned Lagrange moments that make ``sum_i log f(x_i)`` an
  O(bins) sum at a stated accuracy (:meth:`BinnedSums.logsum`).
* the q-model's :class:`~maxforce.families.qmodel.QModelSums` lives with its family.

The histogram's bins are fixed in advance (``2**(k/per_octave)``), so parts agree on them
without knowing the data's mean.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._checks import check_forces, check_limits
from ..errors import ArgumentError, DataError

__all__ = ["PER_OCTAVE", "BINNED_DEGREE", "BINNED_MIN_RATIO", "ForceHistogram", "MarginalSums", "BinnedSums",
           "merge", "interpolation_bound"]

#: bins per octave of :class:`ForceHistogram` (and of :class:`BinnedSums`)
PER_OCTAVE = 32
#: the degree ``K`` of :class:`BinnedSums`' interpolation in a bin (``K + 1`` nodes)
BINNED_DEGREE = 3
#: a binned family's refits run on its binned moments where ``n`` is at least this many
#: times the nodes an evaluation visits (``Family.binned_view``); the exact sum below
BINNED_MIN_RATIO = 4.0


def merge(parts):
    """The sum of additive statistics ``parts`` (one type), in the given order; an
    :class:`~maxforce.errors.ArgumentError` when there are none."""
    parts = list(parts)
    if not parts:
        raise ArgumentError("merge", "parts", 0, "at least one statistics object")
    out = parts[0]
    for p in parts[1:]:
        out = out + p
    return out


def _window_of(x, threshold, upper, what):
    """``(t, u, x inside, n outside)`` of finite magnitudes ``x >= 0``: the one window
    validator's checks (:func:`maxforce._checks.check_limits`, :func:`~maxforce._checks.check_forces`),
    else FitError; the whole ``x`` itself (no copy: the statistics only read it) when the
    window is ``[0, inf)``."""
    t, u = check_limits(threshold, upper, what)
    check_forces(x, what)
    w = x[(x >= t) & (x < u)] if (t > 0 or math.isfinite(u)) else x
    return t, u, w, int(x.size - w.size)


def sums_of(cls, forces, threshold=None, upper=None, what="forces"):
    """``cls``'s statistics (a class with ``_inside(w, t, u, n_excluded)``) of ``forces``
    (magnitudes: finite and ``>= 0``, else FitError) in the window ``[threshold, upper)``:
    the one constructor of the families' additive statistics."""
    x = np.asarray(forces, dtype=float).ravel()
    t, u, w, n_ex = _window_of(x, threshold, upper, what)
    return cls._inside(w, t, u, n_ex)


def _same_window(a, b, what):
    if (a.threshold, a.upper) != (b.threshold, b.upper):
        raise DataError(f"cannot merge {what} of windows [{a.threshold}, {a.upper}) and "
                        f"[{b.threshold}, {b.upper})", reason="mismatch",
                        windows=((a.threshold, a.upper), (b.threshold, b.upper)))


def _aligned(off_a, a, off_b, b):
    """Arrays ``a`` (first index ``off_a``) and ``b`` added on the union of their first axes:
    ``(offset, sum)``."""
    if not a.shape[0]:
        return off_b, b.copy()
    if not b.shape[0]:
        return off_a, a.copy()
    lo = min(off_a, off_b)
    hi = max(off_a + a.shape[0], off_b + b.shape[0])
    out = np.zeros((hi - lo,) + a.shape[1:], dtype=np.result_type(a, b))
    out[off_a - lo:off_a - lo + a.shape[0]] += a
    out[off_b - lo:off_b - lo + b.shape[0]] += b
    return lo, out


@dataclass(frozen=True, eq=False)
class ForceHistogram:
    """Counts of positive magnitudes in logarithmic bins fixed in advance, plus the zeros.

    Bin ``k`` covers ``[2**(k/per_octave), 2**((k+1)/per_octave))``; ``counts[i]`` is bin
    ``offset + i``. The bins do not depend on the data, so histograms of different files
    merge by integer addition (``a + b``), in any order, exactly.
    """

    offset: int = 0
    counts: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    zeros: int = 0
    per_octave: int = PER_OCTAVE

    @staticmethod
    def bins(pos, per_octave=PER_OCTAVE):
        """The bin index ``floor(per_octave log2 x)`` of each positive ``x``."""
        return np.floor(np.log2(pos) * per_octave).astype(np.int64)

    @classmethod
    def of(cls, values, *, per_octave: int = PER_OCTAVE) -> "ForceHistogram":
        """The histogram of ``values`` (finite, ``>= 0``)."""
        x = np.asarray(values, dtype=float).ravel()
        pos = x[x > 0]
        zeros = int(x.size - pos.size)
        if not pos.size:
            return cls(0, np.zeros(0, np.int64), zeros, per_octave)
        k = cls.bins(pos, per_octave)
        lo = int(k.min())
        return cls(lo, np.bincount(k - lo).astype(np.int64), zeros, per_octave)

    @property
    def n(self) -> int:
        return int(self.counts.sum()) + self.zeros

    def edges(self) -> np.ndarray:
        """Bin edges in force units (``len(counts) + 1`` of them)."""
        k = self.offset + np.arange(self.counts.size + 1)
        return np.exp2(k / self.per_octave)

    def __add__(self, other: "ForceHistogram") -> "ForceHistogram":
        if not isinstance(other, ForceHistogram):
            return NotImplemented
        if other.per_octave != self.per_octave:
            raise DataError(f"cannot merge histograms with {self.per_octave} and "
                            f"{other.per_octave} bins per octave", reason='mismatch',
                            per_octave=(self.per_octave, other.per_octave))
        lo, c = _aligned(self.offset, self.counts, other.offset, other.counts)
        return ForceHistogram(lo, c.astype(np.int64), self.zeros + other.zeros, self.per_octave)

    def to_dict(self) -> dict:
        return {"offset": self.offset, "per_octave": self.per_octave, "zeros": self.zeros,
                "counts": self.counts.tolist()}


@dataclass(frozen=True, eq=False)
class MarginalSums:
    """The sufficient statistics of the forces in a window ``[threshold, upper)``: the maxent
    marginal's (Eq. P: ``sum G``, ``sum G^2``) and the exponential's (``sum F``).

    ``n`` forces in the window, ``mean`` of ``G = F - threshold`` and ``m2``, the sum of
    squared deviations of ``G`` from ``mean`` (two-pass within a part, Chan et al.'s update
    across parts); ``n_excluded`` forces outside the window; ``hist`` of the forces in it;
    ``rel_m2`` the same sum in units of ``mean**2``, scale-free (``m2`` under- or overflows
    for forces beyond ``1e+-154``; the families' likelihoods read ``rel_m2``).

    The histogram is the seventh argument (``_hist``). Statistics a family builds of its own
    window's forces (``_inside(..., defer_hist=True)``) take it on first use of :attr:`hist`
    (the window holds the forces): a bootstrap replicate's refits read only ``n``, the mean
    and ``m2``, and at 1e6 forces the histogram was a fifth of a replicate. A pickled copy
    carries the histogram, never the forces.
    """

    n: int = 0
    mean: float = 0.0
    m2: float = 0.0
    n_excluded: int = 0
    threshold: float = 0.0
    upper: float = math.inf
    _hist: object = field(default_factory=ForceHistogram, repr=False)
    rel_m2: float = 0.0

    @property
    def hist(self) -> ForceHistogram:
        """The :class:`ForceHistogram` of the forces in the window (taken here on first use
        where it was deferred)."""
        h = self._hist
        if not isinstance(h, ForceHistogram):
            h = ForceHistogram.of(h)
            object.__setattr__(self, "_hist", h)
        return h

    def __getstate__(self):
        self.hist                       # resolve a deferred histogram: ship counts, not forces
        return dict(self.__dict__)

    @classmethod
    def of(cls, forces, *, threshold=None, upper=None, what="forces") -> "MarginalSums":
        """The statistics of ``forces`` in ``[threshold, upper)`` (:func:`sums_of`)."""
        return sums_of(cls, forces, threshold, upper, what)

    @classmethod
    def _inside(cls, w, t, u, n_ex, defer_hist=False):
        """The statistics of forces ``w`` already inside ``[t, u)`` (``defer_hist``: the
        histogram taken from ``w`` on first use, for ``w`` that nothing will modify: a
        window's own forces)."""
        g = w - t if t > 0 else w
        n = int(g.size)
        mean = float(np.add.reduce(g)) / n if n else 0.0
        d = g - mean
        r = d / mean if mean > 0 else d
        with np.errstate(over="ignore", under="ignore"):   # m2 of forces beyond 1e+-154: the
            m2 = float(np.dot(d, d))                      # fits read rel_m2, which does not
        return cls(n, mean, m2, n_ex, t, u, w if defer_hist else ForceHistogram.of(w),
                   float(np.dot(r, r)) if mean > 0 else 0.0)

    @property
    def total(self) -> float:
        """``sum F`` over the window (the exponential's sufficient statistic)."""
        return self.n * (self.mean + self.threshold)

    @property
    def force_mean(self) -> float:
        """The mean force in the window (the default unit of a family's window)."""
        return self.mean + self.threshold

    def __add__(self, other: "MarginalSums") -> "MarginalSums":
        if not isinstance(other, MarginalSums) or type(other) is not type(self):
            return NotImplemented
        _same_window(self, other, "statistics")
        n = self.n + other.n
        exc = self.n_excluded + other.n_excluded
        if other.n == 0 or self.n == 0:
            a = self if other.n == 0 else other
            return self._with(a.n, a.mean, a.m2, exc, self.hist + other.hist, other, a.rel_m2)
        delta = other.mean - self.mean
        mean = self.mean + delta * (other.n / n)
        m2 = self.m2 + other.m2 + delta * delta * (self.n * other.n / n)
        rel = 0.0
        if mean > 0:     # the same update in ratios of the means (no square of a force)
            ra, rb, dr = self.mean / mean, other.mean / mean, delta / mean
            rel = self.rel_m2 * ra * ra + other.rel_m2 * rb * rb + dr * dr * (self.n * other.n / n)
        return self._with(n, mean, m2, exc, self.hist + other.hist, other, rel)

    def _with(self, n, mean, m2, exc, hist, other, rel):
        return MarginalSums(n, mean, m2, exc, self.threshold, self.upper, hist, rel)


# --------------------------------------------------------------------------- binned moments
def _nodes(degree):
    """The ``K + 1`` Chebyshev nodes of the first kind in ``[0, 1]`` (``K = degree``)."""
    j = np.arange(degree + 1)
    return 0.5 * (1.0 - np.cos((2 * j + 1) * math.pi / (2 * degree + 2)))


def _basis(t, nodes):
    """The Lagrange basis ``L_j(t)`` at the ``nodes``, shape ``(len(t), K + 1)``."""
    out = np.ones((t.size, nodes.size))
    for j, tj in enumerate(nodes):
        for m, tm in enumerate(nodes):
            if m != j:
                out[:, j] *= (t - tm) / (tj - tm)
    return out


def interpolation_bound(degree=BINNED_DEGREE, per_octave=PER_OCTAVE):
    r"""The bound per observation of :meth:`BinnedSums.logsum`'s error for ``log x``:
    ``2 (r/4)^(K+1) / (K+1)``, ``r = 2^(1/per_octave) - 1`` the bins' relative width.

    The interpolation remainder on a bin ``[l, l (1 + r))`` at Chebyshev nodes is
    ``|f(x) - p_K(x)| <= 2 ((w/4)^(K+1) / (K+1)!) max |f^(K+1)|``, ``w = r l``; for ``f = log
    x``, ``|f^(K+1)| = K!/x^(K+1) <= K!/l^(K+1)``, which gives this bound whatever the bin:
    a term ``a log x`` of ``log f`` is summed with an error at most ``|a|`` times it per
    observation; terms polynomial of degree ``<= K`` in ``x`` exactly; a smooth term
    ``g(x)`` within ``2 (w/4)^(K+1) max |g^(K+1)| / (K+1)!``."""
    r = 2.0 ** (1.0 / per_octave) - 1.0
    return 2.0 * (r / 4.0) ** (degree + 1) / (degree + 1)


@dataclass(frozen=True, eq=False)
class BinnedSums(MarginalSums):
    r"""Binned Lagrange moments: :class:`MarginalSums` and, per bin ``b`` of the histogram's
    grid, ``W[b, j] = sum_i L_j(x_i)`` over the forces in the bin, ``L_j`` the Lagrange basis
    of degree ``K`` at the bin's ``K + 1`` Chebyshev nodes ``x_{b,j}``.

    Then ``sum_i g(x_i) = sum_{b,j} W[b, j] g(x_{b,j})`` (:meth:`logsum`) exactly when ``g`` is
    a polynomial of degree ``<= K`` in each bin, and otherwise within the interpolation
    remainder (:func:`interpolation_bound`): the log-likelihood of a form with no sufficient
    statistics of fixed size (Blair's, Weibull's) costs ``O(bins (K + 1))`` per evaluation
    instead of ``O(n)``. ``W`` sums over parts (same grid, same nodes), so it merges exactly
    as the histogram does. Zeros are counted by the histogram (``g(0)`` times them).
    """

    W: np.ndarray = field(default_factory=lambda: np.zeros((0, BINNED_DEGREE + 1)))
    degree: int = BINNED_DEGREE

    #: rows of the basis evaluated at once (bounds the memory of :meth:`of`)
    _CHUNK = 1 << 18

    @classmethod
    def of(cls, forces, *, threshold=None, upper=None, what="forces", degree=BINNED_DEGREE,
           per_octave=PER_OCTAVE) -> "BinnedSums":
        """The statistics of ``forces`` (magnitudes: finite and ``>= 0``, else FitError)."""
        x = np.asarray(forces, dtype=float).ravel()
        t, u, w, n_ex = _window_of(x, threshold, upper, what)
        return cls._inside(w, t, u, n_ex, degree=degree, per_octave=per_octave)

    @classmethod
    def _inside(cls, w, t, u, n_ex, degree=BINNED_DEGREE, per_octave=PER_OCTAVE):
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 1 <= degree <= 12:
            raise ArgumentError("BinnedSums", "degree", degree, "an integer from 1 to 12")
        base = MarginalSums._inside(w, t, u, n_ex)
        hist = base.hist if per_octave == PER_OCTAVE else ForceHistogram.of(w, per_octave=per_octave)
        pos = w[w > 0]
        nodes = _nodes(degree)
        W = np.zeros((hist.counts.size, degree + 1))
        for s in range(0, pos.size, cls._CHUNK):
            p = pos[s:s + cls._CHUNK]
            k = ForceHistogram.bins(p, per_octave)
            lo = np.exp2(k / per_octave)
            hi = np.exp2((k + 1) / per_octave)
            L = _basis((p - lo) / (hi - lo), nodes)
            idx = k - hist.offset
            for j in range(degree + 1):
                W[:, j] += np.bincount(idx, weights=L[:, j], minlength=W.shape[0])
        return cls(base.n, base.mean, base.m2, n_ex, t, u, hist, base.rel_m2, W, degree)

    def _with(self, n, mean, m2, exc, hist, other, rel):
        if (other.degree, other.hist.per_octave) != (self.degree, self.hist.per_octave):
            raise DataError(f"cannot merge binned statistics of degree/bins per octave "
                            f"{self.degree}/{self.hist.per_octave} and {other.degree}/"
                            f"{other.hist.per_octave}", reason="mismatch")
        # W's rows are the histogram's bins: aligned on the same union of offsets
        _, W = _aligned(self.hist.offset, self.W, other.hist.offset, other.W)
        return BinnedSums(n, mean, m2, exc, self.threshold, self.upper, hist, rel, W,
                          self.degree)

    def occupied(self):
        """``(nodes, weights)`` of the occupied bins: the ``(m, K + 1)`` node positions in
        force units and their ``W`` rows (empty bins left out)."""
        keep = self.hist.counts > 0
        k = self.hist.offset + np.flatnonzero(keep)
        P = self.hist.per_octave
        lo, hi = np.exp2(k / P), np.exp2((k + 1) / P)
        x = lo[:, None] + (hi - lo)[:, None] * _nodes(self.degree)[None, :]
        return x, self.W[keep]

    def logsum(self, g, *, zero=None):
        """``sum_i g(x_i)`` from the bins: ``g`` maps an array of forces ``(N,)`` to values
        of shape ``(..., N)``; ``zero`` is ``g(0)`` (shape ``(...)``), needed when the
        histogram has zeros. Exact for ``g`` polynomial of degree ``<= K`` in each bin; else
        within the remainder of :func:`interpolation_bound` per observation."""
        x, w = self.occupied()
        v = np.asarray(g(x.ravel()), dtype=float)
        with np.errstate(invalid="ignore"):
            out = v @ w.ravel()
        if self.hist.zeros:
            if zero is None:
                raise ArgumentError("BinnedSums.logsum", "zero", None,
                                    f"g(0) (the histogram has {self.hist.zeros} zeros)")
            out = out + self.hist.zeros * np.asarray(zero, dtype=float)
        return out

    @property
    def nodes_count(self) -> int:
        """Nodes an evaluation of :meth:`logsum` visits (``(K + 1)`` per occupied bin)."""
        return int((self.hist.counts > 0).sum()) * (self.degree + 1)
