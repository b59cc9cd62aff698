r"""PSIS-LOO that never holds a draws x n log-likelihood matrix: exact in column blocks, or
subsampled with a control variate for large n.

The leave-one-out expected log predictive density ``elpd_loo = sum_i elpd_i``,
``elpd_i = log p(y_i | y_-i)``, is estimated per observation by Pareto-smoothed importance
sampling (Vehtari, Gelman and Gabry 2017; the smoothing is :func:`arviz.psislw`): with the
posterior draws ``theta_s`` and ``l_si = log p(y_i | theta_s)``, ``w_si`` the smoothed
normalized weights of ``-l_si``,

.. math:: \widehat{elpd}_i = \log \sum_s w_{si} \exp(l_{si}).

:func:`loo` takes the pointwise log-likelihood as a *function* ``loglik(draws, idx)`` that
returns ``l_si`` for the observations ``idx`` only (shape ``(draws, len(idx))``), and

* **exact** (``observations=None``, or ``"auto"`` with ``n <= EXACT_MAX``): every column,
  ``block`` numbers at a time; the same numbers as :func:`arviz.loo` on the full matrix
  (to rounding), in memory bounded by ``block``;
* **subsampled** (an integer ``m``, or ``"auto"`` with ``n > EXACT_MAX``): the difference
  estimator with simple random sampling without replacement of Magnusson, Andersen,
  Jonasson and Vehtari, "Leave-one-out cross-validation for Bayesian model comparison in
  large data" (AISTATS 2020; their Eqs. 7-9, with the sign of Eq. 9's second term as in
  their supplement and in the R package ``loo``'s ``srs_diff_est``). The control variate
  is the point-wise log density at the posterior mean, ``pi_i = log p(y_i | theta_bar)``
  ("plpd", Magnusson et al. 2019, ICML), one draw over all ``n`` observations in chunks
  (or, ``approximation="sis"``, plain importance-sampling LOO over all ``n`` in blocks of
  all the draws: ``draws x n`` evaluations but no Pareto fit, and a far tighter control
  variate; or the caller's own values); PSIS runs on ``m`` observations ``j`` drawn at
  random, ``e_j = elpd_j - pi_j``:

  .. math::

     \widehat{elpd} &= \sum_{i=1}^n \pi_i + n\,\bar e, \\
     \mathrm{var}_{sub} &= n^2 (1 - m/n)\, s_e^2 / m, \\
     \widehat{\sigma^2_{tot}} &= \sum_i \pi_i^2 + \frac{n}{m}\sum_j (elpd_j^2 - \pi_j^2)
        - \frac{1}{n}\Bigl[(n \bar e)^2 - \mathrm{var}_{sub}
        + 2 \textstyle\sum\pi\, \widehat{elpd} - (\sum \pi)^2\Bigr],

  ``se = sqrt(sigma^2_tot)`` (the estimate of arviz's ``sqrt(n var(elpd_i))``) and
  ``subsampling_SE = sqrt(var_sub)`` (the error of the estimate from observing only ``m``
  of the ``n``; it is 0 when ``m = n``). ``p_loo`` is ``n`` times the mean of
  ``lppd_j - elpd_j`` over the subsample.

The result is an :class:`arviz.ELPDData` with arviz's fields (``elpd_loo, se, p_loo,
n_samples, n_data_points, warning, loo_i, pareto_k, scale = "log", good_k``) and
``subsampling_SE, subsample_size, subsample, elpd_loo_approx, p_loo_subsampling_SE,
method, approximation``. ``pareto_k`` covers the subsample only (an unreliable point outside it is not
seen). ``loo_i`` has all ``n`` entries: the PSIS values on the subsample and
``pi_i + mean(e)`` elsewhere, so that ``sum(loo_i) == elpd_loo`` and
:func:`arviz.compare` gives the difference estimator's ``elpd_diff`` for models on the
same subsample. :func:`compare` is :func:`arviz.compare` with its ``dse`` replaced by the
difference estimator's s.e. of ``elpd_diff`` (from the models' pointwise differences on
the *same* subsample, :func:`diff`) and the columns ``subsampling_se``,
``subsampling_dse`` added; on exact inputs it is :func:`arviz.compare`'s table itself.

Memory: ``loglik`` is called with all draws only on the subsample's indices (at most
``block // draws`` at a time) and with the one point estimate on chunks of ``chunk``
indices; the result holds two length-``n`` vectors (``loo_i`` and the control variate),
never ``draws x n`` numbers.
"""
from __future__ import annotations

import math
import numbers
import warnings

import numpy as np
from scipy.special import logsumexp

from ._checks import check_positive_int, check_random_state, check_real
from .errors import ArgumentError

__all__ = ["loo", "compare", "diff", "subsample", "point_loglik", "sis_loglik", "EXACT_MAX",
           "DEFAULT_OBSERVATIONS", "BLOCK", "CHUNK"]

#: ``observations="auto"`` is exact PSIS-LOO up to this many observations.
EXACT_MAX = 5000
#: ``observations="auto"`` subsamples this many observations above :data:`EXACT_MAX`.
DEFAULT_OBSERVATIONS = 1000
#: At most this many log-likelihood numbers (draws x observations) per call of ``loglik``
#: with all the draws (8 MB of float64; the peak is a few times that, with the copies
#: PSIS makes and the function's own temporaries).
BLOCK = 1 << 20
#: Observations per call of ``loglik`` at the one point estimate (the control variate).
CHUNK = 1 << 16

_WHO = "loo"


# --------------------------------------------------------------------------- arguments
def _check_loglik(loglik, who=_WHO):
    if not callable(loglik):
        raise ArgumentError(who, "loglik", loglik,
                            "a function (draws, indices) -> array of shape (draws, "
                            "len(indices)) of pointwise log-likelihoods")
    return loglik


def _check_draws(draws, who=_WHO):
    """``(S, k)`` float draws from ``(S,)``, ``(S, k)`` or ``(chains, draws, k)``."""
    try:
        a = np.asarray(draws, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(who, "draws", f"<{type(draws).__name__}>",
                            "an array of real numbers of shape (draws, k) or "
                            "(chains, draws, k)") from None
    if a.ndim == 1:
        a = a[:, None]
    elif a.ndim == 3:
        a = a.reshape(-1, a.shape[-1])
    if a.ndim != 2 or a.shape[1] < 1:
        raise ArgumentError(who, "draws", f"<array of shape {np.shape(draws)}>",
                            "an array of shape (draws,), (draws, k) or (chains, draws, k)")
    if a.shape[0] < 10:
        raise ArgumentError(who, "draws", f"<array of shape {np.shape(draws)}>",
                            "at least 10 posterior draws (PSIS fits a Pareto tail to the "
                            "largest weights; arviz's good_k = 1 - 1/log10(draws))")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)
        raise ArgumentError(who, "draws", f"<array with {rows.size} non-finite draw(s)>",
                            "finite numbers",
                            message=f"{who}: draws has {rows.size} draw(s) with NaN or "
                                    f"infinite values (first at row {rows[0]}); drop them "
                                    "before computing LOO")
    return a


def _check_n(n, who=_WHO):
    return check_positive_int(n, who, "n", lo=2)


def _check_indices(obs, n, who=_WHO):
    try:
        idx = np.asarray(obs)
    except (TypeError, ValueError):
        idx = np.asarray([], dtype=float)
    if idx.ndim != 1 or idx.size < 2 or idx.dtype.kind not in "iu":
        raise ArgumentError(who, "observations", f"<{type(obs).__name__} of shape "
                            f"{np.shape(obs)}>", "None, 'auto', an integer 2 <= m <= n, or a "
                            "1-D array of at least 2 distinct integer indices in [0, n)")
    idx = np.sort(idx.astype(np.int64))
    if idx[0] < 0 or idx[-1] >= n or np.any(np.diff(idx) == 0):
        raise ArgumentError(who, "observations", f"<indices in [{idx[0]}, {idx[-1]}]>",
                            f"distinct integer indices in [0, n = {n})")
    return idx


def _check_vector(v, n, who, name):
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(who, name, f"<{type(v).__name__}>", f"{n} real numbers") from None
    if a.shape != (n,):
        raise ArgumentError(who, name, f"<array of shape {a.shape}>", f"an array of shape ({n},)")
    if not np.isfinite(a).all():
        raise ArgumentError(who, name, f"<array with {int((~np.isfinite(a)).sum())} non-"
                            "finite value(s)>", "finite numbers")
    return a


def _call(loglik, theta, idx, who=_WHO):
    """``loglik(theta, idx)`` as a float array, its shape and finiteness checked."""
    out = np.asarray(loglik(theta, idx), dtype=float)
    want = (theta.shape[0], idx.size)
    if out.shape != want:
        raise ArgumentError(who, "loglik", f"<function returning shape {out.shape}>",
                            f"a function returning shape (draws, len(indices)) = {want}")
    if not np.isfinite(out).all():
        bad = np.argwhere(~np.isfinite(out))[0]
        raise ArgumentError(
            who, "loglik", "<function returning non-finite values>", "finite log-likelihoods",
            message=f"{who}: loglik returned {int((~np.isfinite(out)).sum())} non-finite "
                    f"value(s) (first: draw {bad[0]}, observation {idx[bad[1]]}: "
                    f"{out[tuple(bad)]}); a draw that gives an observation zero density "
                    "(or NaN) leaves PSIS-LOO undefined: check the draws are inside the "
                    "model's domain and the observations inside its support")
    return out


# --------------------------------------------------------------------------- pieces
def subsample(n, m, seed=None):
    """``m`` distinct observation indices of ``range(n)`` drawn uniformly without
    replacement (sorted): the simple random sample of the difference estimator. Pass the
    same array as ``observations=`` to every model that is to be compared."""
    n = _check_n(n, "subsample")
    m = check_positive_int(m, "subsample", "m", lo=2, hi=n)
    rng = check_random_state(seed, "subsample")
    return np.sort(rng.choice(n, size=m, replace=False).astype(np.int64))


def point_loglik(loglik, point, n, *, chunk=CHUNK):
    """The control variate ``pi_i = log p(y_i | point)`` for ``i < n``: ``loglik`` at the
    one parameter vector ``point`` (shape ``(k,)``) on ``chunk`` observations at a time
    ("plpd" of Magnusson et al. 2019). Returns shape ``(n,)``."""
    who = "point_loglik"
    _check_loglik(loglik, who)
    n = _check_n(n, who)
    chunk = check_positive_int(chunk, who, "chunk")
    th = np.asarray(point, dtype=float).reshape(1, -1)
    if not np.isfinite(th).all():
        raise ArgumentError(who, "point", point, "finite numbers")
    out = np.empty(n)
    for a in range(0, n, chunk):
        idx = np.arange(a, min(a + chunk, n), dtype=np.int64)
        out[a:a + idx.size] = _call(loglik, th, idx, who)[0]
    return out


def sis_loglik(loglik, draws, n, *, block=BLOCK):
    """The control variate ``-log mean_s exp(-l_si)`` for ``i < n``: plain importance
    sampling LOO without smoothing (Magnusson et al. 2019's "sis" approximation), from
    ``loglik`` at all the draws on ``block // draws`` observations at a time. It costs
    ``draws x n`` log-likelihood evaluations (vectorized, no per-observation Pareto fit)
    and far less than PSIS on every observation; it tracks PSIS much more closely than the
    point estimate's ``plpd``. Returns shape ``(n,)``."""
    who = "sis_loglik"
    _check_loglik(loglik, who)
    draws = _check_draws(draws, who)
    n = _check_n(n, who)
    block = check_positive_int(block, who, "block")
    S = draws.shape[0]
    cols = max(1, block // S)
    out = np.empty(n)
    logS = math.log(S)
    for a in range(0, n, cols):
        idx = np.arange(a, min(a + cols, n), dtype=np.int64)
        out[a:a + idx.size] = logS - logsumexp(-_call(loglik, draws, idx, who), axis=0)
    return out


def _psis(loglik, draws, idx, reff, block):
    """PSIS-LOO of the columns ``idx``: ``elpd_j, lppd_j, k_j`` (:func:`arviz.psislw`'s
    numbers, vectorized over the columns: :func:`maxforce._psis.psislw`), ``block // draws``
    columns per call of ``loglik``."""
    from ._psis import psislw
    S = draws.shape[0]
    cols = max(1, block // S)
    elpd = np.empty(idx.size)
    lppd = np.empty(idx.size)
    k = np.empty(idx.size)
    logS = math.log(S)
    for a in range(0, idx.size, cols):
        sl = slice(a, min(a + cols, idx.size))
        llT = _call(loglik, draws, idx[sl]).T          # (columns, draws): psislw's layout
        lw, kk = psislw(-llT, reff)
        lw += llT
        elpd[sl] = logsumexp(lw, axis=1)
        lppd[sl] = logsumexp(llT, axis=1) - logS
        k[sl] = kk
    return elpd, lppd, k


def _srs_diff(approx, y, idx):
    """The difference estimator under SRS without replacement (Magnusson et al. 2020,
    Eqs. 7-9): ``(estimate of sum y, its total s.e. sqrt(sigma^2_tot), subsampling s.e.)``
    from the control variate ``approx`` (all ``n``) and the values ``y`` at ``idx``."""
    N, m = approx.size, y.size
    am = approx[idx]
    e = y - am
    t_pi = float(np.sum(approx))
    t_pi2 = float(np.dot(approx, approx))
    t_e = N * float(np.mean(e))
    t_eps = N * float(np.mean(y * y - am * am))
    est = t_pi + t_e
    v_sub = N * N * (1.0 - m / N) * float(np.var(e, ddof=1)) / m if m < N else 0.0
    v_tot = (t_pi2 + t_eps) - (t_e * t_e - v_sub + 2.0 * t_pi * est - t_pi * t_pi) / N
    return est, math.sqrt(max(v_tot, 0.0)), math.sqrt(max(v_sub, 0.0))


def _elpd_data(**fields):
    from arviz import ELPDData
    order = ["elpd_loo", "se", "p_loo", "n_samples", "n_data_points", "warning", "loo_i",
             "pareto_k", "scale", "good_k", "subsampling_SE", "subsample_size", "subsample",
             "elpd_loo_approx", "p_loo_subsampling_SE", "method", "approximation"]
    return ELPDData(data=[fields[k] for k in order], index=order)


def _dataarray(values, coords, name):
    import xarray as xr   # arviz's own data structure
    return xr.DataArray(values, dims=["obs_id"], coords={"obs_id": coords}, name=name)


# --------------------------------------------------------------------------- LOO
def loo(loglik, draws, n, *, observations="auto", reff=1.0, point=None, approximation=None,
        seed=None, block=BLOCK, chunk=CHUNK):
    """PSIS-LOO of ``n`` observations from a pointwise log-likelihood function: exact in
    blocks, or the difference estimator on a random subsample (module docstring; Magnusson
    et al. 2020, Eqs. 7-9).

    Parameters
    ----------
    loglik : callable
        ``loglik(theta, idx)`` with ``theta`` of shape ``(S, k)`` (rows of ``draws``, or the
        one point estimate, ``S = 1``) and ``idx`` a 1-D int64 array of observation indices
        in ``[0, n)``; returns ``log p(y_i | theta_s)``, shape ``(S, len(idx))``, finite.
    draws : array_like
        Posterior draws, ``(S, k)``, ``(chains, draws, k)`` (flattened chain-major, as
        arviz stacks them) or ``(S,)`` for one parameter (passed on as ``(S, 1)``).
    n : int
        The number of observations (>= 2).
    observations : "auto", None, int, array of int or ELPDData
        ``None``: exact. An integer ``2 <= m <= n``: a simple random sample of ``m``
        observations (``m = n`` is exact). An index array, or the result of an earlier
        call (its ``subsample``): those observations (the *same* subsample for every model
        to be compared, :func:`compare`). ``"auto"``: exact up to :data:`EXACT_MAX`
        observations, else :data:`DEFAULT_OBSERVATIONS` of them.
    reff : float
        Relative MCMC efficiency ``ESS / S`` (as :func:`arviz.loo`'s ``reff``), in (0, 1]
        up to rounding; :func:`maxforce.bayes.loo` takes it from the autocorrelation times.
    point : array_like, optional
        The parameter vector of the control variate (shape ``(k,)``); default the posterior
        mean of ``draws``.
    approximation : "plpd", "sis" or array_like
        The control variate: ``"plpd"`` (default, also ``None``) ``log p(y_i | point)``
        (:func:`point_loglik`, ``n`` evaluations); ``"sis"`` plain importance-sampling LOO
        (:func:`sis_loglik`, ``draws x n`` evaluations in blocks, a far better control
        variate: docs/compare.md, "LOO at scale"); or the ``n`` values themselves, when
        the caller has them in closed form (``point`` is then unused).
    seed : None, int, SeedSequence or Generator
        For drawing the subsample.
    block : int
        At most this many numbers (draws x observations) per call of ``loglik`` with all
        the draws (default :data:`BLOCK`).
    chunk : int
        Observations per call of ``loglik`` at ``point`` (default :data:`CHUNK`).

    Returns
    -------
    arviz.ELPDData
        ``elpd_loo, se, p_loo, n_samples, n_data_points, warning, loo_i`` (``n`` values;
        subsampled: the PSIS values on the subsample, ``pi_i + mean(e)`` elsewhere, summing
        to ``elpd_loo``), ``pareto_k`` (the subsample's), ``scale = "log"``, ``good_k``,
        and ``subsampling_SE`` (0 when exact), ``subsample_size``, ``subsample`` (the
        indices), ``elpd_loo_approx`` (the control variate; exact: the PSIS values),
        ``p_loo_subsampling_SE``, ``method`` (``"exact"`` or ``"diff_srs"``) and
        ``approximation`` (the control variate: ``"plpd"``, ``"sis"``, ``"given"``;
        ``"exact"`` when exact).

    Raises
    ------
    ArgumentError
        ``loglik`` not callable or returning the wrong shape or non-finite values; ``draws``
        not an array of at least 10 finite draws; ``n`` not an integer >= 2;
        ``observations`` outside ``[2, n]`` or not distinct indices in ``[0, n)``; ``reff``
        not in (0, 1]; ``point`` or ``approximation`` of the wrong shape or non-finite.

    Warns
    -----
    UserWarning
        arviz's "Estimated shape parameter of Pareto distribution is greater than good_k"
        when some (subsampled) observation has ``k > good_k``: its PSIS estimate is
        unreliable.
    """
    _check_loglik(loglik)
    draws = _check_draws(draws)
    n = _check_n(n)
    reff = check_real(reff, _WHO, "reff", lo=0.0, hi=1.0 + 1e-9, lo_open=True)
    block = check_positive_int(block, _WHO, "block")
    chunk = check_positive_int(chunk, _WHO, "chunk")
    if approximation is None or isinstance(approximation, str):
        kind = "plpd" if approximation is None else approximation
        if kind not in ("plpd", "sis"):
            raise ArgumentError(_WHO, "approximation", approximation,
                                "'plpd', 'sis' or an array of n control-variate values")
    else:
        kind, given = "given", _check_vector(approximation, n, _WHO, "approximation")
    from arviz import ELPDData
    if isinstance(observations, ELPDData):
        observations = observations["subsample"]
    if observations is None:
        idx = None
    elif isinstance(observations, str):
        if observations != "auto":
            raise ArgumentError(_WHO, "observations", observations,
                                "None, 'auto', an integer 2 <= m <= n, or an index array")
        idx = None if n <= EXACT_MAX else subsample(n, min(DEFAULT_OBSERVATIONS, n), seed)
    elif isinstance(observations, numbers.Integral) and not isinstance(observations, bool):
        m = check_positive_int(observations, _WHO, "observations", lo=2, hi=n)
        idx = None if m == n else subsample(n, m, seed)
    else:
        idx = _check_indices(observations, n)
        if idx.size == n:
            idx = None
    S = draws.shape[0]
    good_k = min(1.0 - 1.0 / math.log10(S), 0.7)

    if idx is None:                                       # exact, in blocks
        all_idx = np.arange(n, dtype=np.int64)
        elpd, lppd, k = _psis(loglik, draws, all_idx, reff, block)
        est = float(elpd.sum())
        se = math.sqrt(n * float(np.var(elpd)))
        p_loo = float(lppd.sum()) - est
        loo_i = elpd
        approx = elpd
        sub_se = p_sub_se = 0.0
        idx = all_idx
        method = kind = "exact"
    else:
        m = idx.size
        if kind == "sis":
            approx = sis_loglik(loglik, draws, n, block=block)
        elif kind == "given":
            approx = given
        else:
            pt = draws.mean(axis=0) if point is None else np.asarray(point, dtype=float)
            if pt.shape != (draws.shape[1],) or not np.isfinite(pt).all():
                raise ArgumentError(_WHO, "point", point,
                                    f"{draws.shape[1]} finite numbers (one parameter vector)")
            approx = point_loglik(loglik, pt, n, chunk=chunk)
        elpd, lppd, k = _psis(loglik, draws, idx, reff, block)
        est, se, sub_se = _srs_diff(approx, elpd, idx)
        p = lppd - elpd
        p_loo = n * float(np.mean(p))
        p_sub_se = n * math.sqrt((1.0 - m / n) * float(np.var(p, ddof=1)) / m)
        loo_i = approx + float(np.mean(elpd - approx[idx]))
        loo_i[idx] = elpd
        method = "diff_srs"
    nbad = int(np.sum(k > good_k))
    if nbad:
        warnings.warn(
            f"Estimated shape parameter of Pareto distribution is greater than {good_k:.2f} "
            f"for {nbad} of the {idx.size} observations PSIS ran on (max k = "
            f"{float(np.max(k)):.2f}): their PSIS-LOO estimates are unreliable; the model "
            "may be too far from those observations", UserWarning, stacklevel=2)
    return _elpd_data(
        elpd_loo=est, se=se, p_loo=p_loo, n_samples=S, n_data_points=n, warning=bool(nbad),
        loo_i=_dataarray(loo_i, np.arange(n), "loo_i"),
        pareto_k=_dataarray(k, idx, "pareto_shape"), scale="log", good_k=good_k,
        subsampling_SE=sub_se, subsample_size=int(idx.size), subsample=idx,
        elpd_loo_approx=approx, p_loo_subsampling_SE=p_sub_se, method=method,
        approximation=kind)


# --------------------------------------------------------------------------- comparison
def _is_ours(e):
    return "elpd_loo_approx" in e and "subsample" in e


def _as_ours(e, name, who):
    """An arviz ``loo`` result (pointwise) as an exact one of ours."""
    from arviz import ELPDData
    if not isinstance(e, ELPDData) or "loo_i" not in e or e.index[0] != "elpd_loo":
        raise ArgumentError(who, "elpds", f"<{name!r}: {type(e).__name__}>",
                            "a dict of PSIS-LOO results (maxforce.loo.loo, or arviz.loo "
                            "with pointwise=True)")
    if _is_ours(e):
        return e
    v = np.asarray(e["loo_i"], dtype=float).ravel()
    extra = {"subsampling_SE": 0.0, "subsample_size": v.size,
             "subsample": np.arange(v.size, dtype=np.int64), "elpd_loo_approx": v}
    return ELPDData(data=list(e.values) + list(extra.values()),
                    index=list(e.index) + list(extra))


def _common_subsample(elpds, who):
    subs = {name: e["subsample"] for name, e in elpds.items()
            if int(e["subsample_size"]) < int(e["n_data_points"])}
    if not subs:
        return None
    (first, ref), *rest = subs.items()
    for name, s in rest:
        if s.shape != ref.shape or not np.array_equal(s, ref):
            raise ArgumentError(
                who, "elpds", f"<{first!r} and {name!r} subsampled differently>",
                "models subsampled at the same observations",
                message=f"{who}: {first!r} and {name!r} were subsampled at different "
                        "observations, so their elpd_diff has no difference estimator: "
                        f"compute every model with observations=<{first!r}'s result> (or "
                        "one index array from maxforce.loo.subsample)")
    return ref


def diff(a, b, observations=None):
    """``elpd_a - elpd_b`` by the difference estimator on the same subsample (Magnusson et
    al. 2020, Eqs. 7-9 applied to ``d_i = elpd_i^a - elpd_i^b`` with the control variate
    ``pi_i^a - pi_i^b``): returns ``(elpd_diff, se, subsampling_se)``; ``se`` estimates
    ``sqrt(n var(d_i))`` (arviz's ``dse``). ``observations``: the indices where both are
    known (default: the subsample of whichever is subsampled; all ``n`` when both are
    exact)."""
    who = "diff"
    a, b = _as_ours(a, "a", who), _as_ours(b, "b", who)
    n = int(a["n_data_points"])
    if int(b["n_data_points"]) != n:
        raise ArgumentError(who, "b", f"<{int(b['n_data_points'])} observations>",
                            f"a result on the same {n} observations as a")
    if observations is None:
        idx = _common_subsample({"a": a, "b": b}, who)
        idx = np.arange(n, dtype=np.int64) if idx is None else idx
    else:
        idx = _check_indices(observations, n, who)
    da = np.asarray(a["loo_i"]).ravel()
    db = np.asarray(b["loo_i"]).ravel()
    approx = np.asarray(a["elpd_loo_approx"]) - np.asarray(b["elpd_loo_approx"])
    return _srs_diff(approx, da[idx] - db[idx], idx)


def compare(elpds, *, method="stacking", **kwargs):
    """:func:`arviz.compare` of :func:`loo` results (and/or arviz's own pointwise ``loo``):
    the same table (``rank, elpd_loo, p_loo, elpd_diff, weight, se, dse, warning, scale``,
    best first) with ``elpd_diff`` and ``dse`` from the difference estimator on the models'
    common subsample (:func:`diff` against the best) and two columns added:
    ``subsampling_se`` (each model's ``subsampling_SE``) and ``subsampling_dse`` (of
    ``elpd_diff``). On exact inputs the numbers are :func:`arviz.compare`'s.

    ``method`` and ``kwargs`` go to :func:`arviz.compare` (the weights: stacking uses
    ``loo_i``, which away from the subsample is the control variate plus the mean
    residual).

    Raises
    ------
    ArgumentError
        ``elpds`` is not a dict of PSIS-LOO results on the same number of observations, or
        two subsampled models were subsampled at different observations.
    """
    import arviz as az
    who = "compare"
    if not isinstance(elpds, dict) or not elpds:
        raise ArgumentError(who, "elpds", elpds, "a non-empty dict {name: loo result}")
    ours = {name: _as_ours(e, name, who) for name, e in elpds.items()}
    ns = {name: int(e["n_data_points"]) for name, e in ours.items()}
    if len(set(ns.values())) > 1:
        raise ArgumentError(who, "elpds", f"<observations per model: {ns}>",
                            "results on the same observations")
    idx = _common_subsample(ours, who)
    with warnings.catch_warnings():   # arviz's own pandas deprecations: nothing to act on
        warnings.filterwarnings("ignore", message=".*inplace keyword")
        table = az.compare(ours, ic="loo", method=method, **kwargs)
    best = table.index[0]
    sub, dsub, d, dse = [], [], [], []
    for name in table.index:
        sub.append(float(ours[name]["subsampling_SE"]))
        if name == best:
            d.append(0.0)
            dse.append(0.0)
            dsub.append(0.0)
            continue
        est, se, s = diff(ours[best], ours[name], idx)
        d.append(est)
        dse.append(se)
        dsub.append(s)
    if idx is not None:             # exact inputs: arviz's numbers as they are
        table["elpd_diff"] = d
        table["dse"] = dse
    table["subsampling_se"] = sub
    table["subsampling_dse"] = dsub
    return table
