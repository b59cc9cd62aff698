"""fit_joint: recovery, threshold truncation, uncertainties, Coulomb violations, loglike."""
import math

import numpy as np
import pytest

from maxforce import FitError, coulomb_joint, fit_joint, joint_loglike

TRUE = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)   # paper-like, unit means
MU = 0.5
CN = 7.0
CT = CN * MU / TRUE.slope                                 # so that Ft <= mu Fn <=> xt <= s xn


def _data(n, seed):
    X = TRUE.rvs(n, random_state=seed)
    return CN * X[:, 0], CT * X[:, 1]


@pytest.fixture(scope="module")
def big():
    return _data(60000, 7)


def test_recovers_multipliers_within_errors(big):
    fn, ft = big
    F = fit_joint(fn, ft, MU)
    assert F.converged and F.n == fn.size and F.n_excluded == 0
    true = [*TRUE.params[:5], TRUE.slope, CN, CT]
    est = [*F.multipliers.values(), F.slope, F.mean_fn, F.mean_ft]
    z = (np.array(est) - true) / F.stderr
    assert np.all(np.abs(z) < 4.5), z
    # the model reproduces the sample moments (moment matching = MLE)
    m = F.dist.moments()
    assert m["xn"] == pytest.approx(1, rel=1e-10) and m["xt"] == pytest.approx(1, rel=1e-10)
    xn, xt = fn / fn.mean(), ft / ft.mean()
    assert m["xnxt"] == pytest.approx(np.mean(xn * xt), rel=1e-10)
    assert F.mean_fn == pytest.approx(fn.mean(), rel=1e-12)


def test_loglike_is_the_force_density_and_is_maximal(big):
    fn, ft = big
    F = fit_joint(fn, ft, MU)
    direct = F.dist.logpdf(fn / F.mean_fn, ft / F.mean_ft).sum() - F.n * math.log(F.mean_fn * F.mean_ft)
    assert F.loglike == pytest.approx(direct, rel=1e-10)
    assert F.aic == pytest.approx(10 - 2 * F.loglike)
    rng = np.random.default_rng(0)
    for _ in range(5):
        lam = F.natural + 1e-3 * rng.standard_normal(5) * np.abs(F.natural)
        assert joint_loglike(lam, F.stats) < F.loglike


def test_standard_errors_are_calibrated():
    # spread of 24 replicate fits against the reported standard errors
    est, ses = [], []
    for seed in range(24):
        fn, ft = _data(3000, 100 + seed)
        F = fit_joint(fn, ft, MU)
        est.append([*F.multipliers.values(), F.slope])
        ses.append(F.stderr[:6])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(ses, axis=0)
    assert np.all((ratio > 0.55) & (ratio < 1.6)), ratio


def test_threshold_truncated_likelihood(big):
    fn, ft = big
    thr = 0.3 * CN
    F = fit_joint(fn, ft, MU, threshold=thr)
    assert F.n_excluded == int((fn < thr).sum()) > 0
    true = [*TRUE.params[:5], TRUE.slope, CN, CT]
    est = [*F.multipliers.values(), F.slope, F.mean_fn, F.mean_ft]
    z = (np.array(est) - true) / F.stderr
    assert np.all(np.abs(z) < 4.5), z
    # ignoring the threshold biases the normal mean upwards by many standard errors
    keep = fn >= thr
    naive = fit_joint(fn[keep], ft[keep], MU)
    assert (naive.mean_fn - CN) / naive.stderr[6] > 10


def test_coulomb_violations_are_never_silent():
    fn, ft = _data(2000, 3)
    ft = ft.copy()
    ft[:5] = MU * fn[:5] * 1.1
    ft[5] = MU * fn[5] * (1 + 1e-12)           # rounding: on the edge, counted
    with pytest.raises(FitError) as ei:
        fit_joint(fn, ft, MU)
    assert ei.value.reason == "coulomb_violation" and ei.value.values["count"] == 5
    c = fit_joint(fn, ft, MU, on_violation="clip")
    assert c.repairs == {"clipped": 5, "dropped": 0, "edge_rounded": 1} and c.n == 2000
    d = fit_joint(fn, ft, MU, on_violation="drop")
    assert d.repairs["dropped"] == 5 and d.n == 1995
    assert "clipped=5" in str(c)


@pytest.mark.parametrize("fn,ft,reason", [
    ([1.0, np.nan] * 10, [0.1] * 20, "nonfinite"),
    ([1.0, -1.0] * 10, [0.1, 0.0] * 10, "negative"),
    ([1.0] * 20, [-0.1] * 20, "negative"),
    ([1.0] * 5, [0.1] * 5, "too_few"),
    ([1.0, 2.0] * 10, [0.0] * 20, "constant"),
])
def test_bad_input(fn, ft, reason):
    with pytest.raises(FitError) as ei:
        fit_joint(fn, ft, MU)
    assert ei.value.reason == reason


def test_order_knob_of_the_fit(big):
    """``order=n`` fits with the n-point angular rule: the model's moments match the data
    under that rule exactly, and the multipliers converge to the default's as n grows
    (measured on these data: n = 4 -> 0.15 relative, 8 -> 6e-6, 16 and 64 -> 1.4e-13)."""
    fn, ft = big
    ref = np.array(list(fit_joint(fn, ft, MU).multipliers.values()))
    errs = {}
    for n in (4, 8, 16):
        F = fit_joint(fn, ft, MU, order=n)
        assert F.dist.order == n and F.converged
        m = F.dist.moments()               # computed with the same n-point rule
        xt = ft / ft.mean()
        assert m["xn"] == pytest.approx(1, rel=1e-10)
        assert m["xt2"] == pytest.approx(np.mean(xt * xt), rel=1e-10)
        errs[n] = np.max(np.abs(np.array(list(F.multipliers.values())) / ref - 1))
    assert errs[16] < 1e-11 < errs[8] < 1e-3 * errs[4]
    with pytest.raises(ValueError, match="order"):
        fit_joint(fn, ft, MU, order=0)


def test_from_moments_order_knob():
    J16 = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2, order=16)
    m = J16.moments()
    assert J16.order == 16
    assert [m["xn"], m["xn2"], m["xt"], m["xt2"], m["xnxt"]] == pytest.approx(
        [1, 1.35, 1, 1.8, 1.17], rel=1e-10)
    np.testing.assert_allclose(J16.params, TRUE.params, rtol=1e-9)
