r"""Goodness of fit with a calibrated p-value: does a fitted form fit the data at all?

:func:`gof` tests a form fitted by maximum likelihood against the data it was fitted to by
a *parametric bootstrap* of an EDF statistic: data sets of the observed size drawn from the
fitted form on the window, the form **refitted to each** and the statistic recomputed
against the refitted form. Refitting is what makes the p-value calibrated: the statistic of
a form fitted to its own data is smaller than against a fixed law (the fit follows the
data), so the tables of a fixed-law test (scipy's ``kstest``) make a fitted form look better
than it is (Stephens 1974; Babu and Rao 2004). The p-value is
``(1 + #{T* >= T}) / (1 + B)`` over the ``B`` replicates that refitted.

The statistics, from the probability-integral transform ``u_i = F_w(x_(i))`` of the sorted
observations under the form renormalized on the window ``[t, u)``,
``F_w(x) = (S(t) - S(x)) / (S(t) - S(u))``, computed in log space from the family's
``log S`` (both tails exact where ``u`` is within rounding of 0 or 1):

* ``"ad"`` (default), Anderson–Darling:
  ``A^2 = -n - (1/n) sum_i (2i - 1) [log u_i + log(1 - u_(n+1-i))]``, weighted to the tails,
  where the forms differ;
* ``"ks"``, Kolmogorov–Smirnov: ``D = max_i max(i/n - u_i, u_i - (i - 1)/n)``.

``u`` and ``1 - u`` are kept at or above ``1e-300`` so that an observation exactly at the
threshold (a zero force with no threshold) gives a large but finite ``A^2``.

Refits are the cheap ones, :meth:`~maxforce.families.Family.mle`: a family with a fit on
sufficient statistics uses it (the maxent marginal: :func:`~maxforce.fit_marginal`'s moment
matching on the window's two statistics); the generic forms a Nelder–Mead search started at
the parameters the replicate was drawn from, without the observed information and the
certificates of :meth:`~maxforce.families.Family.fit` (not needed for the statistic). scipy's own ``scipy.stats.goodness_of_fit`` does the same for scipy
distributions on ``[0, inf)`` with scipy's generic fit; it has no detection window and does
not know the families' fits, hence this module.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import families as _fam
from ._special import log1mexp
from .errors import ArgumentError, MaxforceError

__all__ = ["gof", "GofResult", "edf_statistic", "GOF_REPLICATES", "STATISTICS"]

#: the default number of bootstrap replicates (p-values resolve 1/100)
GOF_REPLICATES = 99
#: the parametric bootstraps' data sets (this test's and :func:`maxforce.compare`'s
#: references') are drawn ahead of their refits at most this many numbers at a time (so
#: the replicates can go to an executor together without holding ``count x n`` numbers)
_DRAW_BLOCK = 1 << 23
#: the EDF statistics :func:`gof` knows
STATISTICS = ("ad", "ks")
_U_LO = 1e-300


@dataclass(frozen=True)
class GofResult:
    """The result of :func:`gof`.

    Attributes
    ----------
    family : str
        The form tested.
    statistic : str
        ``"ad"`` (Anderson–Darling ``A^2``) or ``"ks"`` (Kolmogorov–Smirnov ``D``).
    value : float
        The statistic of the data against the fitted form.
    p_value : float
        The parametric-bootstrap p-value ``(1 + #{T* >= T}) / (1 + B)``, ``B`` the replicates
        that refitted (``replicates - failed``).
    replicates, failed : int
        Replicates drawn, and those whose refit failed (left out of ``B``; said here).
    n : int
        Observations in the window.
    theta : ndarray
        The fitted parameters (the family's coordinates) the replicates were drawn from.
    seconds : float
        Wall time of the replicates.
    null : ndarray
        The replicates' statistics (``nan`` where the refit failed): the null law of
        ``value``.
    """

    family: str
    statistic: str
    value: float
    p_value: float
    replicates: int
    failed: int
    n: int
    theta: np.ndarray
    seconds: float
    null: np.ndarray = field(default=None, repr=False, compare=False)

    def rejects(self, alpha=0.05) -> bool:
        """The form is rejected at level ``alpha`` (``p_value < alpha``)."""
        return bool(self.p_value < alpha)

    @property
    def name(self) -> str:
        """The statistic's name as a person reads it."""
        return {"ad": "Anderson-Darling A^2", "ks": "Kolmogorov-Smirnov D"}[self.statistic]

    def to_dict(self) -> dict:
        return dict(family=self.family, statistic=self.statistic, value=self.value,
                    p_value=self.p_value, replicates=self.replicates, failed=self.failed,
                    n=self.n, seconds=self.seconds)

    def __str__(self):
        return (f"{self.family}: {self.name} = {self.value:.4g}, parametric-bootstrap p = "
                f"{self.p_value:.3g} ({self.replicates - self.failed} refitted replicates"
                + (f", {self.failed} failed" if self.failed else "") + f"; n = {self.n})")


def _log_pit(fam, theta, win):
    """``(log u, log(1 - u))`` of the sorted window observations under the form at ``theta``
    renormalized on the window (module docstring)."""
    x = np.sort(np.asarray(win.x, dtype=float))
    theta = np.asarray(theta, dtype=float)
    t, up = win.threshold, win.upper
    with np.errstate(all="ignore"):
        ls_x = np.asarray(fam._logsf_full(x, theta, win.unit), dtype=float)
        ls_t = float(fam._logsf_full(np.asarray(t, dtype=float), theta, win.unit)) if t > 0 else 0.0
        ls_u = (float(fam._logsf_full(np.asarray(up, dtype=float), theta, win.unit))
                if math.isfinite(up) else -math.inf)
        log_mass = ls_t + float(log1mexp(ls_u - ls_t)) if math.isfinite(ls_u) else ls_t
        ls_x = np.minimum(ls_x, ls_t)
        log_u = ls_t + log1mexp(ls_x - ls_t) - log_mass
        log_1mu = (ls_x + (log1mexp(ls_u - ls_x) if math.isfinite(ls_u) else 0.0)) - log_mass
    log_u = np.clip(np.nan_to_num(log_u, nan=-np.inf), math.log(_U_LO), 0.0)
    log_1mu = np.clip(np.nan_to_num(log_1mu, nan=-np.inf), math.log(_U_LO), 0.0)
    return log_u, log_1mu


def edf_statistic(log_u, log_1mu, statistic="ad"):
    """The EDF statistic of sorted probability-integral transforms given as ``log u`` and
    ``log(1 - u)`` (ascending ``u``): Anderson–Darling ``A^2`` (``"ad"``) or
    Kolmogorov–Smirnov ``D`` (``"ks"``); the formulas of the module docstring."""
    log_u = np.asarray(log_u, dtype=float)
    log_1mu = np.asarray(log_1mu, dtype=float)
    n = log_u.size
    i = np.arange(1, n + 1)
    if statistic == "ad":
        return float(-n - np.sum((2 * i - 1) * (log_u + log_1mu[::-1])) / n)
    u = np.exp(log_u)
    return float(max(np.max(i / n - u), np.max(u - (i - 1) / n)))


def _theta_hat(fam, x, t, u, start):
    """The MLE on a replicate, cheaply (:meth:`~maxforce.families.Family.mle`, from the
    parameters it was drawn from): ``(theta, window)``."""
    win = fam.window(x, t, u)
    return np.asarray(fam.mle(win, () if start is None else [start]), dtype=float), win


def _replicate(fam, x, t, u, theta, statistic):
    """One replicate's statistic: ``fam`` refitted on the data set ``x`` (from ``theta``),
    its EDF statistic; ``nan`` where the refit failed. A module-level function of plain
    arguments, so any executor can run it."""
    try:
        th, w = _theta_hat(fam, x, t, u, theta)
        return edf_statistic(*_log_pit(fam, th, w), statistic)
    except MaxforceError:
        return math.nan


def gof(model, data, threshold=None, upper=None, *, statistic="ad",
        replicates=GOF_REPLICATES, seed=0, fit=None, executor=None) -> GofResult:
    """Parametric-bootstrap goodness of fit of a form fitted to ``data`` (module docstring).

    Parameters
    ----------
    model : str or Family
        A marginal form (:func:`maxforce.families.get`; the maxent marginal on its closed
        domain, as :func:`~maxforce.compare` fits it).
    data : array_like, Contacts or Window
        Force magnitudes (``fn`` of ``Contacts``), or the family's window of them.
    threshold, upper : float, optional
        The window ``[threshold, upper)`` (ignored for a ``Window``).
    statistic : {"ad", "ks"}
        Anderson–Darling (default) or Kolmogorov–Smirnov.
    replicates : int
        Bootstrap replicates, at least 19.
    seed : int
        Seed of the replicates' draws.
    fit : FitResult, optional
        The form's fit to these data (else fitted here).
    executor : Executor, optional
        Runs the replicates' refits (anything with ``submit(fn, *args)``: a
        :class:`concurrent.futures.Executor`, a dask ``Client``). The data sets are drawn
        here, in order, from the one seeded generator, so the result is the same whatever
        runs them.

    Returns
    -------
    GofResult

    Raises
    ------
    ArgumentError
        A joint family (no one-dimensional EDF), an unknown ``statistic``, fewer than 19
        replicates.
    """
    fam = _fam.get(model).comparable()
    if fam.base_measure != "force":
        raise ArgumentError("gof", "model", fam.name, "a marginal form (a density of one "
                            "force component); the joint families have no one-dimensional EDF")
    if statistic not in STATISTICS:
        raise ArgumentError("gof", "statistic", statistic, f"one of {', '.join(STATISTICS)}")
    if (isinstance(replicates, bool) or not isinstance(replicates, (int, np.integer))
            or replicates < 19):
        raise ArgumentError("gof", "replicates", replicates, "an integer >= 19 (p-values "
                            "resolve 1/(replicates + 1))")
    win = data if isinstance(data, _fam.Window) else fam.window(data, threshold, upper)
    if fit is None:
        fit = fam.fit(win)
    theta = np.asarray(fam.theta_of(fit, win), dtype=float)
    t0 = time.perf_counter()
    value = edf_statistic(*_log_pit(fam, theta, win), statistic)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x60F]))
    t, u = win.threshold, (win.upper if math.isfinite(win.upper) else None)
    count = int(replicates)
    draws = np.full(count, np.nan)
    block = max(1, _DRAW_BLOCK // max(win.n, 1))
    for r0 in range(0, count, block):
        xs = [fam.rvs(theta, win.n, rng, win) for _ in range(r0, min(count, r0 + block))]
        if executor is None:
            vals = [_replicate(fam, x, t, u, theta, statistic) for x in xs]
        else:
            vals = [f.result() for f in [executor.submit(_replicate, fam, x, t, u, theta,
                                                         statistic) for x in xs]]
        draws[r0:r0 + len(xs)] = vals
    failed = int(np.count_nonzero(np.isnan(draws)))
    ok = draws[np.isfinite(draws)]
    tol = 1e-9 * (1.0 + abs(value))
    p = float((1 + np.count_nonzero(ok >= value - tol)) / (1 + ok.size))
    return GofResult(family=fam.name, statistic=statistic, value=value, p_value=p,
                     replicates=int(replicates), failed=failed, n=win.n, theta=theta,
                     seconds=time.perf_counter() - t0, null=draws)
