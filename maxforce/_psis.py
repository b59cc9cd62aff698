r"""Pareto-smoothed importance sampling of many columns at once (:func:`psislw`).

:func:`arviz.psislw` smooths each observation's log importance weights in a Python loop
(``_psislw``, then ``_gpdfit`` and ``_gpinv``: ~1.7 ms per observation at 2000 draws, 10 s
of :func:`maxforce.compare`'s PSIS-LOO of five forms on 1000 observations each). This is the
same algorithm (Vehtari, Simpson, Gelman, Yao & Gabry, "Pareto smoothed importance
sampling", JMLR 25(72), 2024; arviz's implementation step for step) on a block of columns
with numpy's axis operations: the tail of the ``M = ceil(min(S/5, 3 sqrt(S/r_eff)))``
largest weights, Zhang & Stephens' empirical-Bayes fit of the generalized Pareto to it
(``30 + sqrt(M)`` grid points, the weak prior on ``k``), the tail replaced by the fitted
quantiles at ``(j - 1/2)/M``, truncated at the largest raw weight, normalized. A column
whose tail is not ``M`` values strictly above the cutoff (ties, or the cutoff at the
smallest normal number) or has at most 4 goes to arviz's own ``_psislw``, so every column
gets arviz's numbers to rounding (tests/test_psis.py).
"""
from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from .errors import ArgumentError

__all__ = ["psislw"]

_PRIOR_BS = 3.0
_PRIOR_K = 10.0
_EPS = np.finfo(float).eps
#: the most numbers of the Pareto fit's ``rows x grid x tail`` array held at once
_FIT_BLOCK = 1 << 21


def _gpdfit_rows(ary):
    """Zhang & Stephens' estimate ``(k, sigma)`` of the generalized Pareto for every row of
    ``ary`` (``(C, M)``, each row sorted ascending, positive): arviz's ``_gpdfit``."""
    C, n = ary.shape
    m = 30 + int(n ** 0.5)
    b = 1.0 - np.sqrt(m / (np.arange(1, m + 1, dtype=float) - 0.5))          # (m,)
    b = b[None, :] / (_PRIOR_BS * ary[:, int(n / 4 + 0.5) - 1])[:, None]
    b = b + (1.0 / ary[:, -1])[:, None]                                         # (C, m)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        k = np.log1p(-b[:, :, None] * ary[:, None, :]).mean(axis=2)             # (C, m)
        ls = n * (np.log(-(b / k)) - k - 1.0)
        w = 1.0 / np.exp(ls[:, None, :] - ls[:, :, None]).sum(axis=2)
    w = np.where(w >= 10 * _EPS, w, 0.0)          # arviz drops the negligible weights
    w = w / w.sum(axis=1, keepdims=True)
    b_post = np.sum(b * w, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_post = np.log1p(-b_post[:, None] * ary).mean(axis=1)
        sigma = -k_post / b_post
    return (n * k_post + _PRIOR_K * 0.5) / (n + _PRIOR_K), sigma


def _gpinv_rows(p, k, sigma):
    """The generalized Pareto's quantiles ``p`` (``(M,)``, inside (0, 1)) at every row's
    ``(k, sigma)``: arviz's ``_gpinv``; ``nan`` where ``sigma <= 0``."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        small = np.abs(k) < _EPS
        ks = np.where(small, 1.0, k)[:, None]
        x = np.where(small[:, None], -np.log1p(-p)[None, :],
                     np.expm1(-ks * np.log1p(-p)[None, :]) / ks)
        x = x * sigma[:, None]
    return np.where((sigma > 0)[:, None], x, np.nan)


def psislw(log_weights, reff=1.0):
    """Smoothed, normalized log weights and Pareto ``k`` of each row of ``log_weights``
    (``(C, S)``: observations x draws, arviz's layout): :func:`arviz.psislw` with
    ``normalize=True``, vectorized over the rows (module docstring). Returns ``(lw, k)``,
    shapes ``(C, S)`` and ``(C,)``."""
    x = np.array(log_weights, dtype=float, copy=True)
    if x.ndim != 2:
        raise ArgumentError("psislw", "log_weights", f"<array of shape {x.shape}>",
                            "a 2-d array (observations x draws)")
    C, S = x.shape
    cutoff_ind = -int(np.ceil(min(S / 5.0, 3 * (S / reff) ** 0.5))) - 1
    M = -cutoff_ind - 1
    cutoffmin = np.log(np.finfo(float).tiny)
    x -= np.max(x, axis=1, keepdims=True)
    order = np.argsort(x, axis=1)
    xs = np.take_along_axis(x, order, axis=1)
    xcut = np.maximum(xs[:, S + cutoff_ind], cutoffmin)
    k = np.full(C, np.inf)
    regular = (np.sum(x > xcut[:, None], axis=1) == M) & (M > 4)
    rows = np.flatnonzero(regular)
    if rows.size:
        ecut = np.exp(xcut[rows])
        ary = np.exp(xs[rows, S - M:]) - ecut[:, None]
        per = max(1, _FIT_BLOCK // (M * (30 + int(M ** 0.5))))
        kr, sig = np.empty(rows.size), np.empty(rows.size)
        for a in range(0, rows.size, per):
            kr[a:a + per], sig[a:a + per] = _gpdfit_rows(ary[a:a + per])
        k[rows] = kr
        fin = np.isfinite(kr)
        if fin.any():
            r = rows[fin]
            sti = np.arange(0.5, M) / M
            with np.errstate(divide="ignore", invalid="ignore"):
                tail = np.log(_gpinv_rows(sti, kr[fin], sig[fin]) + ecut[fin, None])
            sub = x[r]
            np.put_along_axis(sub, order[r, S - M:], tail, axis=1)
            sub[sub > 0] = 0.0
            x[r] = sub
    odd = np.flatnonzero(~regular)
    if odd.size:
        from arviz.stats.stats import _psislw
        for i in odd:
            x[i], k[i] = _psislw(x[i], cutoff_ind, cutoffmin, False)
    x -= logsumexp(x, axis=1, keepdims=True)
    return x, k
