r"""Bayesian fits with emcee, returned as arviz ``InferenceData``, and their calibration.

:func:`sample` runs emcee's affine-invariant ensemble sampler (Foreman-Mackey et al. 2013)
on any :class:`~maxforce.families.Family` — the maxent marginal and the Coulomb-masked joint
of V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, *Force
Distributions in Frictional Granular Media* (Eqs. P and P2,a), and the literature's forms
of :mod:`maxforce.families` — with the windowed likelihood of the family (O(1) per step after
one pass over the data where the family has sufficient statistics). The walkers start in a
small ball (0.1 posterior sd) around the MLE, moved to the posterior mode by a few
Nelder–Mead steps (the same point unless the prior is informative). The chain length is
set by the integrated autocorrelation time ``tau`` (``steps="auto"``: at least ``n_tau = 50``
``tau`` long, checked as it runs); burn-in ``2 max(tau)`` and thinning ``max(1, min(tau)/2)``
follow from it and are recorded.

Walkers of one ensemble are not independent chains: the ``InferenceData`` has one "chain"
per independent ensemble (``chains=k``), its draws the kept steps of all walkers, and the
effective sample size from ``tau`` in ``attrs["ess_tau"]``; :func:`loo` passes the matching
relative efficiency ``reff`` to :func:`arviz.loo`. ``r_hat`` is meaningful with
``chains >= 2``.

:func:`calibrate` is simulation-based calibration (Talts et al. 2018): draw parameters from
the prior, data from the model, sample the posterior, and test that the ranks of the true
values among posterior draws are uniform (chi-square at the 1% level, the ECDF-difference
with simultaneous bands of Säilynoja et al. 2022) and that central credible intervals cover
the truth at their nominal rate.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from . import _checks
from . import families as _fam
from ._sampleattrs import SampleAttrs
from .errors import ArgumentError, ConvergenceError
from .families.base import PriorError, Window, _observed_cov

__all__ = ["sample", "loo", "calibrate", "SBCResult", "ConvergenceWarning", "FaceWarning",
           "PriorError", "plot_sbc", "SBC_PRIORS", "FACE_TOL", "FACE_PILE", "face_fractions", "reff",
           "SampleAttrs", "PREDICTIVE_DRAWS", "PREDICTIVE_MAX"]


#: A draw is "at" a face of the domain when the family's dimensionless distance to it
#: (:meth:`faces` of the joint families: ``w``, ``1 - w``, ``2 - kappa``, the normalizability
#: margin ``B/(B + A^2)``, the edge law's ``b/(b + a^2)``) is below this.
FACE_TOL = 0.01
#: The posterior "piles against" a face when at least this fraction of its draws is at it
#: (a posterior a few sd inside has ~0 there; one cut off by the face has a large fraction).
FACE_PILE = 0.05

#: The priors of the calibration study (docs/bayes.md, benchmarks/sbc.py, tests/test_sbc.py),
#: each family's ``sbc_prior`` declaration: data-independent (``unit = 1``), every draw a
#: sensible force distribution, broad against the posterior of a few hundred forces. The
#: joint's are on the multipliers of the mean-normalized forces, with ``mu = 1``
#: (``families.JointFamily(mu=1.0)``).
SBC_PRIORS = {name: fam.sbc_prior for name, fam in _fam.registered().items()
              if fam.sbc_prior is not None}


class ConvergenceWarning(UserWarning):
    """The chain is shorter than it should be: ``steps="auto"`` reached the step cap before
    the chain was ``n_tau`` autocorrelation times long (raise ``max_steps``), or a fixed
    ``steps`` gave a chain shorter than ``n_tau`` autocorrelation times (its spread and tails
    are not yet the posterior's: at 10 steps a maxent ``sd`` came out half the true one; give
    more steps or ``steps="auto"``).

    Attributes
    ----------
    tau : ndarray
        The integrated autocorrelation times (steps) per parameter at the cap.
    steps : int
        The length reached.
    needed : int
        ``n_tau * max(tau)``.
    """

    def __init__(self, message, *, tau=None, steps=None, needed=None):
        super().__init__(message)
        self.tau = tau
        self.steps = steps
        self.needed = needed


class FaceWarning(UserWarning):
    """The posterior piles against a face of the parameter domain (at least
    :data:`FACE_PILE` of the draws within :data:`FACE_TOL` of it): the data sit at the
    family's boundary, so its interior mean and intervals describe the cut, not the data. The
    message says what to do for that face.

    Attributes
    ----------
    family, face : str
    fraction : float
        Fraction of the draws within ``tol`` of the face.
    tol : float
    """

    def __init__(self, message, *, family=None, face=None, fraction=None, tol=None):
        super().__init__(message)
        self.family = family
        self.face = face
        self.fraction = fraction
        self.tol = tol


def face_fractions(fam, theta, win, tol=FACE_TOL):
    """``{face: fraction of the rows of theta within tol of it}`` over the family's faces
    (:meth:`~maxforce.families.Family.faces`; ``{}`` for a family without faces)."""
    if not fam.face_names:
        return {}
    theta = np.asarray(theta, dtype=float).reshape(-1, np.shape(theta)[-1])
    return {k: float(np.mean(np.asarray(d) < tol)) for k, d in fam.faces(theta, win).items()}


# --------------------------------------------------------------------------- priors
def _is_frozen(p):
    return hasattr(p, "logpdf") and hasattr(p, "support")


def _fast_logpdf(p):
    """``p.logpdf`` of a frozen scipy distribution without the per-call argument checks
    (a sampler calls it every step): the standardized ``_logpdf`` on the support."""
    try:
        shapes, loc, scale = p.dist._parse_args(*p.args, **p.kwds)
        lo, hi = (float(v) for v in p.support())
        std = p.dist._logpdf
        x0 = float(p.median())
        if not np.isclose(std((x0 - loc) / scale, *shapes) - np.log(scale), p.logpdf(x0)):
            return p.logpdf
    except Exception:   # not an rv_continuous: its own method
        return p.logpdf
    log_scale = math.log(scale)

    def logpdf(v):
        v = np.asarray(v, dtype=float)
        inside = (v >= lo) & (v <= hi)
        if inside.all():
            return std((v - loc) / scale, *shapes) - log_scale
        out = np.full(v.shape, -np.inf)
        out[inside] = std((v[inside] - loc) / scale, *shapes) - log_scale
        return out
    return logpdf


def _priors(fam, prior, win):
    """One log-density per parameter, the defaults replaced by ``prior`` entries."""
    pri = dict(fam.default_prior(win))
    if prior is not None:
        if not isinstance(prior, dict):
            raise PriorError(f"prior must be a dict {{name: frozen distribution or callable}} "
                             f"over {fam.param_names}; got {type(prior).__name__}",
                             name="<all>")
        unknown = set(prior) - set(fam.param_names)
        if unknown:
            raise PriorError(f"prior names {sorted(unknown)} are not parameters of "
                             f"{fam.name!r} ({', '.join(fam.param_names)})",
                             name=sorted(unknown)[0])
        pri.update(prior)
    out = []
    for i, name in enumerate(fam.param_names):
        p = pri[name]
        lo, hi = fam.bounds[i]
        if _is_frozen(p):
            slo, shi = (float(v) for v in p.support())
            if slo < lo or shi > hi:
                raise PriorError(
                    f"the prior of {name!r} ({p.dist.name}) has support [{slo:g}, {shi:g}], "
                    f"which leaves the domain ({lo:g}, {hi:g}) of {fam.name!r}; truncate it "
                    f"(e.g. scipy.stats.truncnorm) or pick a distribution on the domain",
                    name=name, support=(slo, shi), domain=(lo, hi))
            out.append(_fast_logpdf(p))
        elif callable(p):
            out.append(p)
        else:
            raise PriorError(f"the prior of {name!r} must be a scipy frozen distribution or a "
                             f"callable log-density; got {p!r}", name=name)
    return out, pri


def _log_prob(fam, win, logps, pri=None):
    """The log-posterior of all walkers at once, ``theta (m, k) -> (m,)`` (emcee's
    ``vectorize=True``): the parameters' log-priors summed by their closed forms
    (:func:`maxforce._vecprior.joint_log_prior`; ``pri`` the frozen priors by name) and the
    family's :meth:`~maxforce.families.Family.vectorized_loglike` on the rows inside the
    priors' support; ``-inf`` elsewhere and where the likelihood is ``nan``."""
    from ._vecprior import joint_log_prior
    priors = [None] * len(logps) if pri is None else [pri[n] for n in fam.param_names]
    log_prior = joint_log_prior(priors, logps)
    loglike = fam.vectorized_loglike(win)
    ninf = -np.inf

    def f(theta):
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        lp = log_prior(theta)
        ok = lp > ninf
        if ok.all():
            ll = np.asarray(loglike(theta), dtype=float)
            return np.where(np.isnan(ll), ninf, ll + lp)
        out = np.full(theta.shape[0], ninf)
        if ok.any():
            ll = np.asarray(loglike(theta[ok]), dtype=float)
            out[ok] = np.where(np.isnan(ll), ninf, ll + lp[ok])
        return out
    return f


# --------------------------------------------------------------------------- sampling
def _ball(theta0, sd, nw, rng, logp, name):
    k = theta0.size
    out = np.empty((nw, k))
    need = np.arange(nw)
    scale = 0.1
    for _ in range(200):
        cand = theta0 + scale * sd * rng.standard_normal((need.size, k))
        good = np.isfinite(logp(cand))
        out[need[good]] = cand[good]
        need = need[~good]
        if need.size == 0:
            return out
        scale *= 0.7
    raise ConvergenceError(f"sample({name!r}): could not start the walkers inside the domain "
                        f"and the prior's support around the MLE {theta0.tolist()} (is the MLE "
                        "outside the prior's support?)", what="walker start", mle=theta0.tolist())


#: Draws per chain of the posterior predictive (evenly spaced over the kept draws).
PREDICTIVE_DRAWS = 200
#: The most numbers the posterior predictive holds (8 bytes each: 160 MB): where
#: ``chains x PREDICTIVE_DRAWS x n`` would exceed it the draws are thinned to fit, and where
#: even one draw per chain (``chains x n``) would, it is not drawn
#: (``attrs["predictive_off"]`` says so).
PREDICTIVE_MAX = 2e7


def _predictive_draws(kept, n, chains):
    """Draws per chain of the posterior predictive: ``PREDICTIVE_DRAWS`` (at most the
    ``kept`` draws), fewer where ``chains x draws x n`` numbers would exceed
    ``PREDICTIVE_MAX``, 0 where one draw per chain would."""
    return int(min(kept, PREDICTIVE_DRAWS, PREDICTIVE_MAX // max(1, n * chains)))


def _tau(chain):
    """emcee's integrated autocorrelation times of ``chain`` (steps, walkers, k), each
    parameter divided by a power of two near its largest value first (tau does not depend on
    it; the FFT's squares of a scale at 1e200 overflowed to a NaN tau)."""
    import emcee
    chain = np.asarray(chain, dtype=float)
    chain = chain / _checks.pow2_scales(np.max(np.abs(chain), axis=(0, 1)))
    tau = np.asarray(emcee.autocorr.integrated_time(chain, tol=0, quiet=True), dtype=float)
    # a walker that never moved on a parameter (every proposal rejected: likely on a short
    # chain) has a 0/0 autocorrelation and made emcee's tau NaN (then int(NaN) in the burn-in).
    # Its chain has not decorrelated in its whole length: tau is taken as that length (the
    # chain is then reported short, converged = 0), never as the moving walkers' alone.
    stuck = np.any(np.ptp(chain, axis=0) == 0, axis=0) | ~np.isfinite(tau)
    return np.where(stuck, np.maximum(np.nan_to_num(tau, nan=0.0), float(chain.shape[0])), tau)


def _run_one(fam, win, logp, theta0, sd, nw, steps, max_steps, n_tau, rng, progress):
    import emcee
    sampler = emcee.EnsembleSampler(nw, theta0.size, logp, vectorize=True)
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31 - 1))).get_state()
    state = _ball(theta0, sd, nw, rng, logp, fam.name)
    t0 = time.perf_counter()
    capped = False
    if steps == "auto":
        chunk = 100 * max(1, theta0.size // 2)
        while True:
            state = sampler.run_mcmc(state, chunk, progress=progress)
            N = sampler.iteration
            tau = _tau(sampler.get_chain())
            if N >= n_tau * float(np.max(tau)):
                break
            if N >= max_steps:
                capped = True
                break
            want = int(math.ceil(n_tau * float(np.max(tau)) * 1.1)) - N
            chunk = int(min(max(want, 100), max_steps - N))
    else:
        steps = int(steps)
        if steps < 10:
            raise ArgumentError("sample", "steps", steps, "'auto' or an integer >= 10",
                                message=f"sample: steps must be 'auto' or an integer >= 10; got {steps}")
        sampler.run_mcmc(state, steps, progress=progress)
        tau = _tau(sampler.get_chain())
    return sampler, tau, time.perf_counter() - t0, capped


def sample(model, data, *, threshold=None, prior=None, walkers=None, steps="auto", seed=None,
           progress=True, chains=1, upper=None, unit=None, max_steps=20_000, n_tau=50,
           log_likelihood="auto", predictive=True, draws=None, mle=None):
    """Sample the posterior of a family's parameters given force data.

    Parameters
    ----------
    model : Family or str
        ``"maxent"``, ``"exponential"``, ``"q-model"``, ``"radjai-roux"``, ``"blair"``,
        ``"joint"``, the joint's extensions ``"joint-log"``, ``"joint-edge"``,
        ``"joint-log-edge"``, ``"joint-banded"`` (:func:`maxforce.families.get`) or a
        :class:`~maxforce.families.Family` (e.g. ``families.JointFamily(mu=0.5)`` for raw
        ``(fn, ft)`` rows).
    data : array_like, Contacts or list of them
        Raw force magnitudes (marginal forms: the normal forces ``fn`` of ``Contacts``); the
        joint takes ``Contacts`` (with ``mu``) or ``(n, 2)`` rows.
    threshold, upper : float, optional
        The detection window ``[threshold, upper)``: the likelihood is renormalized there.
    prior : dict, optional
        ``{name: scipy frozen distribution or callable log-density}`` replacing the family's
        defaults (:meth:`~maxforce.families.Family.default_prior`, documented there and in
        docs/bayes.md). A frozen prior whose support leaves the parameter's domain raises
        :class:`PriorError` here.
    walkers : int, optional
        Walkers per ensemble (default ``max(16, 4 k)``, even).
    steps : "auto" or int
        ``"auto"``: run until the chain is ``n_tau`` integrated autocorrelation times long
        (checked as it goes), at most ``max_steps`` (then a :class:`ConvergenceWarning`
        with ``tau`` and the length reached, and ``attrs["converged"] = 0``).
    seed : int or Generator, optional
    progress : bool
        emcee's progress bar (tqdm).
    chains : int
        Independent ensembles (for ``r_hat``); each is run to ``steps``.
    unit : float or (float, float), optional
        The fixed force unit of unit-relative parameters (default: the mean in the window).
    log_likelihood : "auto" or bool
        Store the pointwise log-likelihood (``draws x n`` numbers; ``"auto"``: when that is
        at most 5e7, else a warning says how to get it).
    predictive : bool
        Store ``posterior_predictive``: for :data:`PREDICTIVE_DRAWS` (200) evenly spaced
        draws per chain, a data set of the observed size drawn on the window
        (:meth:`~maxforce.families.Family.rvs_many`, all draws at once). Bounded: at most
        :data:`PREDICTIVE_MAX` (2e7) numbers, fewer draws where ``chains x 200 x n`` would
        exceed it (e.g. 10 per chain at 2e6 forces), none where ``chains x n`` exceeds it
        (``attrs["predictive_off"]`` says so); ``attrs["predictive_draws"]`` lists the draws
        used.
    draws : int, optional
        Keep at most this many draws per chain (walkers x steps), thinning further than
        ``tau / 2``; tau and the ESS still come from the whole chain. The knob for the size of
        the pointwise log-likelihood (``draws x n`` numbers), e.g. for LOO on many contacts.
    mle : array_like, optional
        The maximum-likelihood ``theta`` (``param_names``) already fitted on these data: the
        walkers start from it instead of a refit (e.g. :func:`maxforce.compare`).

    Returns
    -------
    arviz.InferenceData
        ``posterior``: the reported parameters (names as the fits name them) and the sampled
        ones; ``log_likelihood["obs"]`` (per observation, computed once from the kept draws);
        ``posterior_predictive``, ``observed_data``, ``sample_stats`` (``lp``,
        ``acceptance_fraction`` of each draw's walker) and ``attrs`` (``tau``, ``n_tau``,
        ``burn``, ``thin``, ``steps``, ``ess_tau``, ``converged``, ``sampling_time``, ...;
        for the joint families ``faces``, ``face_fraction`` (of the draws within
        ``face_tol`` = :data:`FACE_TOL` of each face of the domain) and ``piled_faces``, with
        a :class:`FaceWarning` for each piled face; and ``coulomb_clipped``,
        ``coulomb_dropped``, ``coulomb_edge_rounded``, the window's Coulomb repairs,
        :func:`~maxforce.families.joint.coulomb_repairs`).

    Raises
    ------
    ArgumentError
        Any argument it cannot take, before any work (:func:`maxforce._checks.check_sample_args`:
        ``steps`` ``"auto"`` or an integer >= 10, ``max_steps`` >= 10, ``walkers`` in
        ``[2 k, 100000]``, ``chains`` in ``[1, 1000]``, the chains within 2 GiB, ``n_tau`` in
        ``(0, 1e6]``, ``draws`` >= 2, ``seed`` ``None``/integer >= 0/``SeedSequence``/
        ``Generator``, booleans, a prior with array arguments or a callable prior that is not
        vectorized); ``unit`` not finite > 0 or more than a factor 1e6 from the window's mean
        force; data of the wrong dtype or shape (the family's window).
    FitError
        Data the family cannot fit (NaN, negative, too few, a bad window).
    PriorError
        A prior that is not a proper density inside the parameter's domain.
    """
    import arviz as az
    fam = _fam.get(model)
    # every argument checked before any work (maxforce._checks; the data by the family's window)
    _checks.check_sample_args(fam.k, walkers=walkers, steps=steps, seed=seed, progress=progress,
                              chains=chains, max_steps=max_steps, n_tau=n_tau,
                              log_likelihood=log_likelihood, predictive=predictive, draws=draws,
                              mle=mle)
    _checks.check_prior_shapes(prior, fam.param_names)
    win = data if isinstance(data, Window) else fam.window(data, threshold, upper, unit)
    logps, pri = _priors(fam, prior, win)
    _checks.check_callable_priors(logps, fam.param_names, fam._safe(win))
    if draws is not None and (isinstance(draws, bool) or not isinstance(draws, (int, np.integer))
                              or draws < 1):
        raise ArgumentError("sample", "draws", draws, "None or a whole number >= 1")
    logp = _log_prob(fam, win, logps, pri)
    theta0 = np.asarray(fam.theta_of(fam.fit(win), win) if mle is None else mle, dtype=float)
    k = theta0.size
    if theta0.shape != (fam.k,):
        raise ArgumentError("sample", "mle", mle, f"{fam.k} values ({', '.join(fam.param_names)})")
    if not np.isfinite(logp(theta0[None])[0]):
        # a fit on the boundary (e.g. Blair's c -> 0): start just inside the prior
        inside = np.array([float(pri[n].median()) if _is_frozen(pri[n]) else theta0[i]
                           for i, n in enumerate(fam.param_names)])
        theta0 = inside
    # an informative prior can move the mode far from the MLE: polish to the posterior mode.
    # The polish and the curvature are taken in z = theta / p, p a power of two per parameter
    # near |theta0| (exact), so that the start does not depend on the force unit of
    # force-valued parameters (a scale at 1e200 had a Hessian of 1e-400 and a NaN tau)
    from scipy import optimize
    p2 = _checks.pow2_scales(theta0)
    logz = lambda z: logp(np.asarray(z)[None] * p2)[0]  # noqa: E731
    neg = lambda z: -float(logz(z))  # noqa: E731
    z0 = theta0 / p2
    f0 = neg(z0)
    r = optimize.minimize(lambda z: min(neg(z), 1e300), z0, method="Nelder-Mead",
                          options=dict(maxiter=100 * k, xatol=1e-7, fatol=1e-7))
    if np.isfinite(r.fun) and r.fun < f0:
        z0 = np.asarray(r.x, dtype=float)
    theta0 = z0 * p2
    cov, ok = _observed_cov(lambda z: float(logz(z)), z0, lambda z: bool(np.isfinite(logz(z))))
    sd = p2 * (np.sqrt(np.diag(cov)) if ok else 1e-2 * np.maximum(np.abs(z0), 1e-2))
    nw = int(walkers) if walkers is not None else max(16, 4 * k)
    nw += nw % 2
    if nw < 2 * k:
        raise ArgumentError("sample", "walkers", nw, "at least twice the number of parameters",
                            message=f"sample: need at least {2 * k} walkers for {k} parameters; got {nw}")
    chains = int(chains)
    ss = np.random.SeedSequence(seed if not isinstance(seed, np.random.Generator)
                                else int(seed.integers(2**63)))
    rngs = [np.random.default_rng(s) for s in ss.spawn(chains + 1)]
    runs = [_run_one(fam, win, logp, theta0, sd, nw, steps, max_steps, n_tau, rngs[c], progress)
            for c in range(chains)]
    taus = np.array([r[1] for r in runs])
    tau_max = float(taus.max())
    burn = int(math.ceil(2.0 * tau_max))
    thin = max(1, int(0.5 * float(taus.min())))
    lengths = [r[0].iteration for r in runs]
    if any(r[3] for r in runs):
        L = min(lengths)
        warnings.warn(ConvergenceWarning(
            f"sample({fam.name!r}): the step cap max_steps={max_steps} was reached with the "
            f"chain {L} steps long, {L / tau_max:.1f} autocorrelation times (tau = "
            f"{np.round(taus.max(axis=0), 1).tolist()} steps); n_tau={n_tau} needs "
            f"{int(n_tau * tau_max)}: raise max_steps", tau=taus.max(axis=0), steps=L,
            needed=int(n_tau * tau_max)), stacklevel=2)
    short = steps != "auto" and min(lengths) < n_tau * tau_max
    if short:
        L = min(lengths)
        warnings.warn(ConvergenceWarning(
            f"sample({fam.name!r}): steps={L} is {L / tau_max:.1f} autocorrelation times (tau = "
            f"{np.round(taus.max(axis=0), 1).tolist()} steps, itself underestimated on a short "
            f"chain), fewer than n_tau={n_tau}: the posterior's spread is not yet measured "
            f"(converged = 0); give at least {int(n_tau * tau_max)} steps, or steps='auto'",
            tau=taus.max(axis=0), steps=L, needed=int(n_tau * tau_max)), stacklevel=2)
    if burn >= min(lengths) - 2:
        burn = min(lengths) // 2
    if draws is not None:
        thin = max(thin, int(math.ceil((min(lengths) - burn) * nw / int(draws))))
    ch = [r[0].get_chain(discard=burn, thin=thin) for r in runs]
    lpk = [r[0].get_log_prob(discard=burn, thin=thin) for r in runs]
    D = min(c.shape[0] for c in ch)
    # (chain, draw = step * walkers + walker, k)
    theta = np.stack([c[:D].reshape(D * nw, k) for c in ch])
    lp = np.stack([v[:D].reshape(D * nw) for v in lpk])
    acc = np.stack([np.tile(r[0].acceptance_fraction, D) for r in runs])
    post = {f"{n}": theta[..., i] for i, n in enumerate(fam.param_names)}
    rep = fam.reported(theta, win)
    post.update({n: np.asarray(v) for n, v in rep.items() if n not in post})
    faces = face_fractions(fam, theta, win)
    piled = [f for f, v in faces.items() if v >= FACE_PILE]
    for f in piled:
        warnings.warn(FaceWarning(
            f"sample({fam.name!r}): the posterior piles against the face {f} of the domain: "
            f"{faces[f]:.0%} of the draws are within {FACE_TOL:g} of it (its mean and "
            f"intervals describe the cut); {fam.face_advice.get(f, 'the data sit on the boundary')}",
            family=fam.name, face=f, fraction=faces[f], tol=FACE_TOL), stacklevel=2)
    K = SampleAttrs
    face_attrs = ({K.FACES: list(faces), K.FACE_FRACTION: list(faces.values()),
                   K.FACE_TOL: FACE_TOL, K.PILED_FACES: piled} if faces else {})
    kept_steps = np.array([min(lengths) - burn] * chains)
    ess = {n: float(np.sum(kept_steps * nw / taus[:, i])) for i, n in enumerate(fam.param_names)}
    M = theta.shape[0] * theta.shape[1]
    groups = {}
    n = win.n
    obs = win.x
    # a window of statistics (maxforce.mapreduce under --scheduler): the likelihood is the
    # statistics'; what needs observations (the pointwise log-likelihood, the predictive, the
    # observed data) is on its x, a uniform random subsample of the n observations
    sub = {} if win.complete else {"subsample": int(obs.shape[0])}
    n = n if win.complete else int(obs.shape[0])
    dims = {"obs": ["obs_id"] + (["component"] if obs.ndim == 2 else [])}
    coords = {"obs_id": np.arange(n)}
    if obs.ndim == 2:
        coords["component"] = ["fn", "ft"]
    want_ll = (M * n <= 5e7) if log_likelihood == "auto" else bool(log_likelihood)
    if log_likelihood == "auto" and not want_ll:
        warnings.warn(f"sample: the pointwise log-likelihood would hold {M} draws x {n} "
                      f"observations ({M * n * 8 / 1e9:.1f} GB); not stored. Pass "
                      "log_likelihood=True to store it, or fewer steps / more thinning",
                      stacklevel=2)
    if want_ll:
        flat = theta.reshape(M, k)
        block = max(1, int(2e6 // n))
        pw = np.concatenate([fam.pointwise(flat[i:i + block], win) for i in range(0, M, block)])
        groups["log_likelihood"] = {"obs": pw.reshape(chains, D * nw, n)}
    pred_attrs = {}
    npd = _predictive_draws(D * nw, n * (obs.shape[1] if obs.ndim == 2 else 1), chains)
    if predictive and npd == 0:
        predictive = False
        pred_attrs["predictive_off"] = (
            f"{chains} chain(s) x {n} observations exceed PREDICTIVE_MAX = "
            f"{PREDICTIVE_MAX:g} numbers for even one draw: no posterior_predictive")
    if predictive and n == 0:
        predictive = False
        pred_attrs["predictive_off"] = ("a window of statistics without a subsample: no "
                                        "posterior_predictive")
    if predictive:
        idx = np.unique(np.linspace(0, D * nw - 1, npd).astype(int))
        rng = rngs[-1]
        pp = np.stack([fam.rvs_many(theta[c, idx], n, rng, win) for c in range(chains)])
        groups["posterior_predictive"] = {"obs": pp}
        pred_attrs["predictive_draws"] = idx.tolist()
        coords_pp = {"draw": idx}
    attrs = {K.FAMILY: fam.name, K.PARAMETERS: list(fam.param_names), K.TAU: taus.tolist(),
             K.N_TAU: float(min(lengths) / tau_max), K.CHAINS: chains}
    attrs.update(
        reported=list(fam.reported_names), tau_max=tau_max,
        n_tau_target=float(n_tau), burn=burn, thin=thin, steps=min(lengths), walkers=nw,
        ess_tau=[ess[p] for p in fam.param_names],
        # converged: the chain is n_tau autocorrelation times long (steps="auto" without the
        # cap, or fixed steps that long)
        converged=int(not any(r[3] for r in runs) and not short),
        sampling_time=float(sum(r[2] for r in runs)),
        acceptance_fraction=float(np.mean([r[0].acceptance_fraction for r in runs])),
        threshold=float(win.threshold), upper=float(win.upper),
        unit=list(np.atleast_1d(win.unit).astype(float)), n=win.n, n_excluded=win.n_excluded,
        **sub,
        mle=theta0.tolist(), **pred_attrs, **face_attrs,
        **{f"coulomb_{k}": v for k, v in win.cache.get("repairs", {}).items()})
    idata = az.from_dict(posterior=post, sample_stats={"lp": lp, "acceptance_fraction": acc},
                         observed_data={"obs": obs}, dims=dims, coords=coords, attrs=attrs,
                         log_likelihood=groups.get("log_likelihood"))
    if predictive:
        pp_idata = az.from_dict(posterior_predictive=groups["posterior_predictive"],
                                dims=dims, coords={**coords, **coords_pp})
        idata.extend(pp_idata)
    return idata


def loo(idata, **kwargs):
    """PSIS-LOO (:func:`arviz.loo`) with ``reff`` from the autocorrelation times.

    ``reff = mean ESS(tau) / draws``: emcee's walkers are correlated, so arviz's own
    estimate from the draws (which treats the flattened walkers as one chain) is not used.
    """
    import arviz as az
    kwargs.setdefault("pointwise", True)
    return az.loo(idata, reff=reff(idata), **kwargs)


def reff(idata) -> float:
    """PSIS-LOO's relative efficiency ``mean ESS(tau) / draws`` of a :func:`sample` result
    (clipped to ``[1e-3, 1]``), the ``reff`` of :func:`loo` and :func:`maxforce.loo.loo`."""
    ess = np.asarray(idata.attrs["ess_tau"], dtype=float)
    post = idata.posterior
    S = post.sizes["chain"] * post.sizes["draw"]
    return float(min(1.0, max(float(np.mean(ess)) / S, 1e-3)))


# --------------------------------------------------------------------------- SBC
@dataclass
class SBCResult:
    """Simulation-based calibration of one family (:func:`calibrate`).

    Attributes
    ----------
    names : tuple
        The parameters.
    ranks : ndarray, shape (simulations, k)
        Rank of each true value among ``draws`` posterior draws (0 .. draws).
    draws : int
    covered : ndarray of bool, shape (simulations, k)
        Whether the central ``level`` credible interval held the truth.
    level : float
    chi2_p : ndarray
        Chi-square p-value of the rank histogram (``bins`` bins) per parameter.
    bins : int
    band_ok : ndarray of bool
        The ECDF of the fractional ranks lies inside the 99% simultaneous band.
    wall_time : float
        Seconds for the whole run.
    truths : ndarray
    """

    names: tuple
    ranks: np.ndarray
    draws: int
    covered: np.ndarray
    level: float
    chi2_p: np.ndarray
    bins: int
    band_ok: np.ndarray
    wall_time: float
    truths: np.ndarray
    tau_max: np.ndarray = field(default=None)

    @property
    def coverage(self):
        return self.covered.mean(axis=0)

    def flagged(self, alpha=0.01):
        """Miscalibrated: a chi-square p below ``alpha`` or the ECDF outside its band, for
        any parameter."""
        return bool(np.any(self.chi2_p < alpha) or not np.all(self.band_ok))

    def __str__(self):
        rows = [f"  {n:8s} chi2 p = {p:.3g}, band {'ok' if b else 'OUT'}, "
                f"{100 * self.level:.0f}% coverage {c:.3f}"
                for n, p, b, c in zip(self.names, self.chi2_p, self.band_ok, self.coverage)]
        return (f"SBC: {self.ranks.shape[0]} simulations, {self.draws} draws, "
                f"{self.wall_time:.1f} s\n" + "\n".join(rows))


def _draw_prior(fam, prior, rng, win):
    for _ in range(10_000):
        th = np.array([float(prior[n].rvs(random_state=rng)) for n in fam.param_names])
        if fam.admissible(th, win):
            return th
    raise PriorError("calibrate: 10000 prior draws and none in the domain", name=tuple(fam.param_names))


def calibrate(model, prior, *, simulations=200, n=500, threshold=None, fit_threshold="same",
              draws=99, steps="auto", walkers=None, level=0.9, bins=None, unit=1.0, seed=None,
              max_steps=20_000, progress=False):
    """Simulation-based calibration (Talts et al. 2018) of :func:`sample` for one family.

    Each of ``simulations`` runs draws true parameters from ``prior`` (a dict of frozen
    distributions over ``param_names``, in the fixed ``unit``), ``n`` observations from the
    model on ``[threshold, inf)``, samples the posterior with that prior (``fit_threshold``:
    the threshold the likelihood is told — ``"same"``, or e.g. ``None`` to ignore it, a
    deliberately wrong likelihood) and ranks the truth among ``draws`` evenly spaced
    posterior draws. For the joint pass ``families.JointFamily(mu)``.

    Returns
    -------
    SBCResult
        Rank statistics, chi-square p-values (``bins`` bins, default ``min(10, S // 10)``
        with ``draws + 1`` divisible by it), the 99% simultaneous ECDF band check
        (:func:`arviz.stats.ecdf_utils.ecdf_confidence_band`) and interval coverage.
    """
    from arviz.stats.ecdf_utils import ecdf_confidence_band
    fam = _fam.get(model)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    tmpl = fam.template_window(threshold, unit)
    ft = threshold if fit_threshold == "same" else fit_threshold
    k = len(fam.param_names)
    ranks = np.zeros((simulations, k), dtype=int)
    covered = np.zeros((simulations, k), dtype=bool)
    truths = np.zeros((simulations, k))
    taus = np.zeros(simulations)
    lo_q, hi_q = (1 - level) / 2, 1 - (1 - level) / 2
    for s in range(simulations):
        th = _draw_prior(fam, prior, rng, tmpl)
        x = fam.rvs(th, n, rng, tmpl)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            idata = sample(fam, x, threshold=ft, prior=prior, walkers=walkers, steps=steps,
                           seed=rng, progress=progress, unit=unit, max_steps=max_steps,
                           log_likelihood=False, predictive=False)
        post = np.stack([idata.posterior[p].values.ravel() for p in fam.param_names], axis=-1)
        sel = post[np.linspace(0, post.shape[0] - 1, draws).astype(int)]
        ranks[s] = (sel < th).sum(axis=0)
        q = np.quantile(post, [lo_q, hi_q], axis=0)
        covered[s] = (q[0] <= th) & (th <= q[1])
        truths[s] = th
        taus[s] = idata.attrs["tau_max"]
    if bins is None:
        bins = max(2, min(10, simulations // 10))
        while (draws + 1) % bins:
            bins -= 1
    per = (draws + 1) // bins
    chi2_p = np.empty(k)
    band_ok = np.empty(k, dtype=bool)
    ev = np.linspace(0, 1, min(draws + 1, 50) + 1)[1:-1]
    lower, upper = ecdf_confidence_band(simulations, ev, ev, prob=0.99, method="optimized",
                                        rvs=lambda size, random_state=None:
                                        stats.uniform.rvs(size=size, random_state=random_state),
                                        random_state=np.random.default_rng(1))
    for i in range(k):
        hist = np.bincount(ranks[:, i] // per, minlength=bins)[:bins]
        chi2_p[i] = stats.chisquare(hist).pvalue
        u = (ranks[:, i] + 0.5) / (draws + 1)
        ecdf = (u[:, None] <= ev[None, :]).mean(axis=0)
        band_ok[i] = bool(np.all((ecdf >= lower - 1e-12) & (ecdf <= upper + 1e-12)))
    return SBCResult(names=fam.param_names, ranks=ranks, draws=draws, covered=covered,
                     level=level, chi2_p=chi2_p, bins=bins, band_ok=band_ok,
                     wall_time=time.perf_counter() - t0, truths=truths, tau_max=taus)


def plot_sbc(result: SBCResult, axes=None, prob=0.99):
    """ECDF-difference plots of the fractional ranks with simultaneous bands
    (:func:`arviz.plot_ecdf`), one panel per parameter; returns the axes."""
    import arviz as az
    import matplotlib.pyplot as plt
    k = len(result.names)
    if axes is None:
        _, axes = plt.subplots(1, k, figsize=(3.2 * k, 2.8), squeeze=False)
        axes = axes[0]
    for i, ax in enumerate(axes):
        u = (result.ranks[:, i] + 0.5) / (result.draws + 1)
        az.plot_ecdf(u, eval_points=np.linspace(0.0, 1.0, 101), cdf=stats.uniform(0, 1).cdf,
                     difference=True, confidence_bands=True,
                     ci_prob=prob, ax=ax, rvs=lambda size, random_state=None:
                     stats.uniform.rvs(size=size, random_state=random_state),
                     random_state=np.random.default_rng(1))
        ax.set_title(f"{result.names[i]}: chi2 p = {result.chi2_p[i]:.2g}", fontsize=9)
    return axes
