"""Unit invariance of every inference entry point (issue 22, part 2): the families' fits,
``bayes.sample``, ``compare`` and ``report`` of forces scaled by ``10^k``, ``k = -300..300``,
give the same numbers (to the fits' own tolerance; the sampler to its Monte Carlo error) as
the unscaled forces: force-valued results times ``10^k``, the log-likelihood (a density in
force units) less ``d k log 10`` per observation (``d`` its force dimensions: 1 for a force,
2 for ``(fn, ft)`` on the wedge, 1 for a contact scored on the Coulomb edge)."""
import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import maxforce
from maxforce import bayes, families

X = maxforce.maxent_marginal(-0.65, 0.58).rvs(200, random_state=np.random.default_rng(5))
_rng = np.random.default_rng(1)
FN = _rng.exponential(1.0, 300) + 0.05
FT = 0.3 * FN * _rng.uniform(size=300)
FT[:40] = 0.3 * FN[:40]                      # 40 contacts on the Coulomb edge
ROWS = np.column_stack([FN, FT])

#: reported values with the dimension of a force
FORCE_VALUED = {"scale", "mean_fn", "mean_ft"}
#: the relative tolerance of each fit: moment matching (maxent, joint) or Nelder-Mead + BFGS
#: (the generic fit: xatol 1e-10 in its unconstrained coordinates, fatol 1e-14 per force)
RTOL = {"maxent": 1e-9, "joint": 1e-8, "joint-banded": 1e-8, "joint-edge": 1e-8}

powers = st.integers(-300, 300)
SETTINGS = dict(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                phases=(Phase.explicit, Phase.generate), database=None)     # no shrinking: seconds


def _family(name):
    fam = families.get(name)
    if fam.base_measure == "force":
        return fam, X
    kw = {"interior": "joint-log"} if name == "joint-log-edge" else {}
    return type(fam)(mu=0.3, **kw), ROWS


def _dims(fam, win):
    """Force dimensions of the family's likelihood, summed over the observations."""
    if fam.base_measure == "force":
        return win.n
    if isinstance(fam, families.banded.BandedJointFamily):
        return 2 * win.n              # its fit's loglike is fit_joint's (no band term)
    n_edge = int(win.cache["edge"].sum()) if "edge" in win.cache else 0
    return 2 * win.n - n_edge


def _check_fit(name, e):
    fam, data = _family(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f0, f1 = fam.fit(data), fam.fit(data * 10.0**e)
    win = fam.window(data)
    rtol = RTOL.get(name, 1e-5)
    names = getattr(f0, "names", None) or tuple(f0.params)
    v0, v1 = np.array(f0.values, float), np.array(f1.values, float)
    for i, k in enumerate(names):
        ref = v0[i] * 10.0**e if k in FORCE_VALUED else v0[i]
        if not math.isfinite(v0[i]):
            assert not math.isfinite(v1[i]), (k, v1[i])
            continue
        if k in FORCE_VALUED:                     # compare in the unscaled unit
            assert v1[i] / 10.0**e == pytest.approx(v0[i], rel=rtol), k
        else:
            assert v1[i] == pytest.approx(ref, rel=rtol, abs=rtol * 1e-3), k
    shift = _dims(fam, win) * e * math.log(10.0)
    assert f1.loglike + shift == pytest.approx(f0.loglike, rel=1e-9, abs=1e-7)
    assert f1.converged == f0.converged
    assert f1.n == f0.n and f1.n_excluded == f0.n_excluded
    r0, r1 = getattr(f0, "repairs", None) or {}, getattr(f1, "repairs", None) or {}
    # (edge_rounded counts contacts within rounding of the limit: it depends on the rounding)
    assert {k: r1[k] for k in ("clipped", "dropped") if k in r1} == \
        {k: r0[k] for k in ("clipped", "dropped") if k in r0}


@settings(**SETTINGS)
@given(powers)
@pytest.mark.parametrize("name", ["maxent", "exponential", "q-model", "joint", "joint-edge"])
def test_family_fits_are_unit_invariant(name, e):
    _check_fit(name, e)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["weibull", "joint-banded", "radjai-roux", "blair", "joint-log",
                                  "joint-log-edge"])
@pytest.mark.parametrize("e", [-300, -123, 200, 300])
def test_family_fits_are_unit_invariant_slow(name, e):
    _check_fit(name, e)


def _sample(name, x, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return bayes.sample(name, x, steps=kw.pop("steps", 80), seed=2, progress=False,
                            predictive=False, log_likelihood=False, **kw)


@settings(**SETTINGS)
@given(powers)
@pytest.mark.parametrize("name", ["maxent", "q-model"])
def test_sample_is_unit_invariant(name, e):
    """The start (MLE, polished mode) to the fit's tolerance; the posterior mean and sd of
    every dimensionless parameter (and the scale over 10^k) within 5 Monte Carlo standard
    errors of the unscaled run's (the chains are chaotic: a start that differs at 1e-7 gives
    another chain after some steps); tau finite (it was NaN at 1e200: the FFT's squares)."""
    a, b = _sample(name, X), _sample(name, X * 10.0**e)
    fam = families.get(name)
    s = np.array([10.0**e if p in FORCE_VALUED else 1.0 for p in fam.param_names])
    np.testing.assert_allclose(np.array(b.attrs["mle"]) / s, a.attrs["mle"], rtol=1e-5, atol=1e-8)
    assert np.all(np.isfinite(b.attrs["tau"]))
    assert b.attrs["n"] == a.attrs["n"] and b.attrs["converged"] == a.attrs["converged"]
    for p, ess in zip(fam.param_names, a.attrs["ess_tau"]):
        scale = 10.0**e if p in FORCE_VALUED else 1.0
        d0 = a.posterior[p].values.ravel()
        d1 = b.posterior[p].values.ravel() / scale
        mcse = d0.std() / math.sqrt(ess)
        assert abs(d1.mean() - d0.mean()) < 5 * math.sqrt(2) * mcse + 1e-12, p
        assert d1.std() == pytest.approx(d0.std(), rel=0.3), p


@settings(**SETTINGS)
@given(powers)
def test_compare_is_unit_invariant(e):
    """The MLE path of compare: the same AIC differences, Vuong statistics and p-values, the
    same ranking, at every scale."""
    models = ["exponential", "maxent", "q-model"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = maxforce.compare(X, models, loo=False, bootstrap=0)
        b = maxforce.compare(X * 10.0**e, models, loo=False, bootstrap=0)
    assert [r["model"] for r in a.rows] == [r["model"] for r in b.rows]
    for ra, rb in zip(a.rows, b.rows):
        assert rb["d_aic"] == pytest.approx(ra["d_aic"], rel=1e-6, abs=1e-6)
        assert rb["loglike"] + X.size * e * math.log(10.0) == pytest.approx(ra["loglike"], rel=1e-9)
    for pa, pb in zip(a.pairs, b.pairs):
        assert pb["z"] == pytest.approx(pa["z"], rel=1e-5, abs=1e-6, nan_ok=True)
        assert pb["p_value"] == pytest.approx(pa["p_value"], rel=1e-5, abs=1e-8, nan_ok=True)
        assert pb["winner"] == pa["winner"]


@pytest.mark.slow
@pytest.mark.parametrize("e", [-300, 200])
def test_compare_with_loo_is_unit_invariant_slow(e):
    models = ["exponential", "maxent"]
    kw = dict(loo=True, bootstrap=0, seed=3, sample_kwargs={"steps": 400})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = maxforce.compare(X, models, **kw)
        b = maxforce.compare(X * 10.0**e, models, **kw)
    assert [r["model"] for r in a.rows] == [r["model"] for r in b.rows]
    for ra, rb in zip(a.rows, b.rows):
        shift = X.size * e * math.log(10.0)
        assert rb["elpd_loo"] + shift == pytest.approx(ra["elpd_loo"], abs=3 * ra["se"] / 10 + 0.5)


@settings(max_examples=2, deadline=None, phases=(Phase.explicit, Phase.generate), database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(powers)
def test_report_is_unit_invariant(tmp_path_factory, e):
    """A report of a fit of scaled forces is written (no overflow in the figures or the
    tables) and its results.json holds the same dimensionless numbers (la, lb) and the scale
    times 10^k."""
    f0 = maxforce.fit_marginal(X)
    f1 = maxforce.fit_marginal(X * 10.0**e)
    out = []
    for f, x in ((f0, X), (f1, X * 10.0**e)):
        d = tmp_path_factory.mktemp("rep")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            maxforce.report({"fit": f, "forces": x}, d / "r")
        out.append(json.loads((d / "r" / "results.json").read_text()))
    nums = [_numbers(o) for o in out]
    assert nums[0].keys() == nums[1].keys()
    for k, v0 in nums[0].items():
        v1 = nums[1][k]
        if isinstance(v0, float) and math.isfinite(v0) and k.endswith(("/la", "/lb")):
            assert v1 == pytest.approx(v0, rel=1e-9), k
        if isinstance(v0, float) and math.isfinite(v0) and k.endswith("/scale"):
            assert v1 / 10.0**e == pytest.approx(v0, rel=1e-9), k


def _numbers(obj, prefix=""):
    out = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(_numbers(v, f"{prefix}/{k}"))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.update(_numbers(v, f"{prefix}/{i}"))
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        out[prefix] = float(obj)
    return out
