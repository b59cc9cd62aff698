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
