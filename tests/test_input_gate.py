"""One input gate for the inference layer (issue 22, part 1): the families' windows and fits,
and through them ``bayes.sample`` and ``compare``, honour masks (left out and counted),
refuse complex input, and refuse (fn, ft) rows where a marginal family is asked."""
import warnings

import numpy as np
import pytest

import maxforce
from maxforce import bayes, families
from maxforce.errors import ArgumentError, FitError

X = maxforce.maxent_marginal(-0.65, 0.58).rvs(300, random_state=np.random.default_rng(5))


@pytest.mark.parametrize("name", ["maxent", "exponential", "q-model", "radjai-roux", "blair"])
def test_masked_entries_are_left_out_and_counted(name):
    fam = families.get(name)
    m = np.zeros(X.size, bool)
    m[::7] = True
    xm = np.ma.array(np.where(m, 1e6, X), mask=m)     # masked values far out: they must not count
    w, ref = fam.window(xm), fam.window(X[~m])
    assert w.n == ref.n == int((~m).sum()) and w.n_excluded == int(m.sum())
    np.testing.assert_array_equal(w.x, ref.x)
    f, fr = fam.fit(xm), fam.fit(X[~m])
    assert f.loglike == pytest.approx(fr.loglike, rel=1e-9)
    np.testing.assert_allclose(f.stderr, fr.stderr, rtol=1e-6)
    assert f.n_excluded == fr.n_excluded + int(m.sum())


def test_all_masked_is_a_clear_error_not_a_fit():
    xm = np.ma.array(X, mask=np.ones(X.size, bool))
    with pytest.raises(FitError):
        families.get("maxent").window(xm)
    with pytest.raises(FitError):
        bayes.sample("maxent", xm, steps=50, progress=False)


@pytest.mark.parametrize("bad, what", [(X.astype(complex), "dtype"), (np.array(["1", "2", "3"]), "dtype"),
                                       (np.column_stack([X, 0.2 * X]), "shape")])
@pytest.mark.parametrize("name", ["maxent", "q-model"])
def test_complex_text_and_rows_are_refused(bad, what, name):
    with pytest.raises(ArgumentError, match=what):
        families.get(name).window(bad)
    with pytest.raises(ArgumentError, match=what):
        bayes.sample(name, bad, steps=50, progress=False)
    with pytest.raises(ArgumentError, match=what):
        maxforce.compare(bad, ["exponential", name if name != "exponential" else "maxent"], loo=False,
                         bootstrap=0)


def test_sampling_a_masked_array_is_sampling_its_unmasked_entries():
    m = np.zeros(X.size, bool)
    m[:100] = True
    xm = np.ma.array(np.where(m, 50.0, X), mask=m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = bayes.sample("exponential", xm, seed=3, steps=400, progress=False, predictive=False)
        b = bayes.sample("exponential", X[~m], seed=3, steps=400, progress=False, predictive=False)
    assert a.attrs["n"] == b.attrs["n"] == 200 and a.attrs["n_excluded"] == 100
    np.testing.assert_allclose(a.posterior["scale"].values, b.posterior["scale"].values, rtol=1e-12)


def test_joint_rows_with_a_masked_entry_are_left_out_and_counted():
    rng = np.random.default_rng(1)
    fn = rng.exponential(1.0, 400) + 0.05
    ft = 0.3 * fn * rng.uniform(size=400)
    rows = np.column_stack([fn, ft])
    mask = np.zeros_like(rows, bool)
    mask[::9, 1] = True
    fam = families.JointFamily(mu=0.3) if hasattr(families, "JointFamily") else families.get("joint")
    w = fam.window(np.ma.array(rows, mask=mask))
    keep = ~mask.any(axis=1)
    assert w.n == int(keep.sum()) and w.n_excluded == int((~keep).sum())
    with pytest.raises(ArgumentError, match="dtype"):
        fam.window(rows.astype(complex))


# ------------------------------------------------------------------ every argument (part 1)
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from scipy import stats  # noqa: E402

from maxforce.comparison import CompareError  # noqa: E402
from maxforce.errors import ConvergenceError  # noqa: E402

S = dict(steps=40, progress=False, predictive=False, log_likelihood=False)
BAD_SAMPLE = ([("steps", v) for v in (float("nan"), "foo", 10**12, 5, True, 1.5, None)]
              + [("chains", v) for v in (0, -1, 2**40, 1.5, "2")]
              + [("walkers", v) for v in (2**31, 1, 0, 3.5)]
              + [("draws", v) for v in (0, 1, 2.5)]
              + [("seed", v) for v in (-1, 1.5, "x")]
              + [("n_tau", v) for v in (float("nan"), -1, 0, "x")]
              + [("max_steps", v) for v in (0, 5, 10**13)]
              + [("progress", "x"), ("predictive", "yes"), ("log_likelihood", "foo"),
                 ("mle", [1.0]), ("mle", [float("nan"), 1.0]),
                 ("prior", {"la_s": stats.norm([0, 1], 1)})]
              + [("unit", v) for v in (1e-300, 0.0, float("nan"), -1.0, float("inf"), "x", 1e300)])


@pytest.mark.parametrize("name, value", BAD_SAMPLE, ids=[f"{k}={v!r:.20}" for k, v in BAD_SAMPLE])
def test_sample_refuses_every_bad_argument_by_name(name, value):
    """Each bad argument is an ArgumentError naming it and carrying the value, before any work
    (steps NaN/'foo' reached int(), 10**12 steps a 233 TiB allocation, chains=0 a numpy
    reduction, seed=-1 numpy's error, walkers=2**31 32 GiB, a vector prior an IndexError,
    unit=1e-300 'the MLE outside the prior's support')."""
    kw = {**S, name: value}
    if name == "max_steps":
        kw["steps"] = "auto"              # (the cap bounds only steps="auto")
    with pytest.raises(ArgumentError) as e:
        bayes.sample("maxent", X, **kw)
    assert e.value.name.startswith(name)
    if name != "prior":
        assert e.value.value is value or e.value.value == value or name == "unit"


def test_a_callable_prior_that_is_not_vectorized_is_refused():
    with pytest.raises(ArgumentError, match="la_s"):
        bayes.sample("maxent", X, prior={"la_s": lambda v: 0.0}, **S)


BAD_COMPARE = ([("alpha", v) for v in (float("nan"), 0, 1, "x")]
               + [("bootstrap", v) for v in (-1, 5, "x", 2.5, True, 10**9)]
               + [("seed", v) for v in (-1, 1.5, "x")]
               + [("loo", v) for v in ("x", 2)]
               + [("loo_observations", v) for v in (-5, 0, 2.5, "x")]
               + [("sample_kwargs", v) for v in (3, {"nope": 1}, {"steps": float("nan")},
                                                 {"chains": 0})]
               + [("models", "maxent")])


@pytest.mark.parametrize("name, value", BAD_COMPARE, ids=[f"{k}={v!r:.20}" for k, v in BAD_COMPARE])
def test_compare_refuses_every_bad_argument_before_any_fit(name, value, monkeypatch):
    from maxforce import comparison
    monkeypatch.setattr(comparison, "_fit_one", lambda *a: pytest.fail("fitted before the checks"))
    with pytest.raises(ArgumentError) as e:
        maxforce.compare(X, **{"loo": True, "bootstrap": 0, name: value})
    assert isinstance(e.value, CompareError)
    if name != "sample_kwargs":          # (there: the sampler's argument inside it)
        assert e.value.name == name


@pytest.mark.parametrize("name", ["maxent", "exponential", "q-model", "weibull", "joint"])
@pytest.mark.parametrize("unit", [1e-300, 0.0, float("nan"), -2.0, "x"])
def test_every_family_fit_refuses_a_bad_unit(name, unit):
    fam = families.get(name)
    data = X
    if fam.base_measure != "force":
        fam, data = families.JointFamily(mu=0.3), np.column_stack([X, 0.1 * X])
    with pytest.raises(ArgumentError, match="unit"):
        fam.fit(data, unit=unit)


@pytest.mark.parametrize("bad", ["x", [1.0, 2.0], True])
def test_a_threshold_that_is_not_one_number_is_a_fit_error(bad):
    with pytest.raises(FitError, match="threshold"):
        families.get("q-model").fit(X, threshold=bad)


def test_report_refuses_bad_arguments(tmp_path):
    fit = maxforce.fit_marginal(X)
    with pytest.raises(ArgumentError, match="title"):
        maxforce.report(fit, tmp_path / "a", title=3)
    with pytest.raises(ArgumentError, match="allow_symlink"):
        maxforce.report(fit, tmp_path / "b", allow_symlink="yes")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_convergence_error_is_a_runtime_error_not_a_value_error():
    assert issubclass(ConvergenceError, RuntimeError) and not issubclass(ConvergenceError, ValueError)


# ------------------------------------------------------------------ Coulomb violations
def _rows_over(k=5, factor=2.5):
    rng = np.random.default_rng(1)
    fn = rng.exponential(1.0, 300) + 0.05
    ft = 0.3 * fn * rng.uniform(size=300)
    ft[:40] = 0.3 * fn[:40]
    ft[40:40 + k] = factor * 0.3 * fn[40:40 + k]
    return np.column_stack([fn, ft])


@pytest.mark.parametrize("name", ["joint", "joint-edge", "joint-banded"])
def test_every_joint_family_counts_its_coulomb_violations(name):
    """Contacts at 2.5x the limit: put on the edge and counted in ``repairs`` (the edge
    mixture made them edge contacts without a count), in the fit, its message and the
    sampler's attrs; under on_violation='raise' a FitError; ft = inf never an edge contact."""
    cls = type(families.get(name))
    fam = cls(mu=0.3, on_violation="clip")
    f = fam.fit(_rows_over())
    assert f.repairs["clipped"] == 5 and f.repairs["dropped"] == 0
    assert "5 contact(s) beyond the Coulomb limit" in f.message
    w = fam.window(_rows_over())
    assert w.cache["repairs"]["clipped"] == 5
    drop = cls(mu=0.3, on_violation="drop").window(_rows_over())
    assert drop.cache["repairs"]["dropped"] == 5 and drop.n == 295
    with pytest.raises(FitError, match="Coulomb limit") as e:
        cls(mu=0.3, on_violation="raise").fit(_rows_over())
    assert e.value.values["count"] == 5
    r = _rows_over()
    r[3, 1] = np.inf
    with pytest.raises(FitError, match="finite") as e:
        fam.fit(r)
    assert e.value.reason == "nonfinite"


@pytest.mark.parametrize("seed", [None, 10])
def test_sample_attrs_carry_the_coulomb_count(seed):
    """seed 10: a walker rejected every proposal of the 20 steps (its autocorrelation 0/0,
    emcee's tau NaN, and sample raised ``int(NaN)`` in CI); now the chain is called short."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = bayes.sample(families.JointFamily(mu=0.3, on_violation="clip"), _rows_over(),
                         steps=20, progress=False, predictive=False, log_likelihood=False,
                         seed=seed)
    assert d.attrs["coulomb_clipped"] == 5
    assert np.all(np.isfinite(d.attrs["tau"]))


def test_a_walker_that_never_moved_makes_tau_the_chain_length():
    """emcee's estimate is NaN for a constant walker; ours is the chain's length for that
    parameter (it never decorrelated), the other parameters' tau unchanged."""
    import emcee
    from maxforce.bayes import _tau
    rng = np.random.default_rng(0)
    chain = rng.normal(size=(200, 8, 2))
    ref = emcee.autocorr.integrated_time(chain, tol=0, quiet=True)
    chain[:, 3, 0] = 0.5           # its mean exactly 0.5: a 0/0 autocorrelation
    with np.errstate(invalid="ignore", divide="ignore"):
        assert np.isnan(emcee.autocorr.integrated_time(chain, tol=0, quiet=True)[0])
    tau = _tau(chain)
    assert tau[0] == 200.0
    assert tau[1] == pytest.approx(ref[1], rel=1e-12)
    chain[:, 3, 0] = 0.1           # a mean with rounding: emcee returns a number, not NaN
    assert _tau(chain)[0] == 200.0


# ------------------------------------------------------------------ generated inputs (part 7)
dtypes = st.sampled_from(["float64", "float32", "int64", "complex128", "bool", "U3", "object"])
shapes = st.sampled_from(["n", "n1", "1n", "n2"])


@settings(max_examples=40, deadline=None, phases=(Phase.explicit, Phase.generate), database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(dtype=dtypes, shape=shapes, mask_every=st.integers(0, 5), name=st.sampled_from(
    ["maxent", "exponential", "q-model"]), scale=st.integers(-300, 300))
def test_generated_inputs_give_the_right_fit_or_a_clear_error(dtype, shape, mask_every, name, scale):
    """Arrays of every dtype and shape, masked or not, at any scale: the fit equals the fit of
    the unmasked real entries (float64, in the one shape that is a list of forces), or a
    clear maxforce error (ArgumentError for dtype and shape)."""
    x = (X[:60] * 10.0**scale)
    a = {"n": x, "n1": x[:, None], "1n": x[None, :], "n2": np.column_stack([x, x])}[shape]
    try:
        a = a.astype(dtype)
    except (ValueError, OverflowError, TypeError):
        return
    mask = np.zeros(a.shape, bool)
    if mask_every:
        mask.reshape(-1)[::mask_every + 1] = True
    am = np.ma.array(a, mask=mask) if mask_every else a
    fam = families.get(name)
    ok_dtype = dtype in ("float64", "float32", "int64")
    if not ok_dtype or shape == "n2":
        with pytest.raises(ArgumentError, match="dtype" if not ok_dtype else "shape"):
            fam.fit(am)
        return
    keep = ~mask.ravel()
    ref_x = np.asarray(a, dtype=float).ravel()[keep]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            ref = fam.fit(ref_x)
        except maxforce.MaxforceError as e:
            with pytest.raises(type(e)):
                fam.fit(am)
            return
        f = fam.fit(am)
    assert f.n == ref.n and f.n_excluded == ref.n_excluded + int(mask.sum())
    assert f.loglike == pytest.approx(ref.loglike, rel=1e-12, abs=1e-9)
