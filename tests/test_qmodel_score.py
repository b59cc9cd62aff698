"""The q-model's analytic score (the bootstrap's refit gradient) at every scale of the
forces: ``d log L / d s`` times ``s`` is scale-free, so it must agree at 1 and at 1e-240,
where ``s * s`` underflows (it raised ZeroDivisionError there), and with central
differences of the log-likelihood at scale 1."""
import numpy as np
import pytest

from maxforce import families


@pytest.mark.parametrize("scale", [1.0, 1e-240, 1e-300, 1e250])
def test_score_is_finite_and_scale_free(scale):
    fam = families.get("q-model")
    x = np.random.default_rng(1).gamma(2.0, 1.0, 300)
    th = np.array([1.7, 0.9])      # not the optimum: a gradient of order n
    ref_win = fam.window(x)
    _, g1 = fam.loglike_score(th, ref_win)
    win = fam.window(x * scale)
    _, g = fam.loglike_score(np.array([th[0], th[1] * scale]), win)
    assert np.all(np.isfinite(g))
    assert g[0] == pytest.approx(g1[0], rel=1e-9)
    assert g[1] * scale == pytest.approx(g1[1], rel=1e-9)
    if scale == 1.0:
        num = [(fam.loglike(th + e, ref_win) - fam.loglike(th - e, ref_win)) / (2 * e.sum())
               for e in (np.array([1e-6, 0.0]), np.array([0.0, 1e-6]))]
        assert g1 == pytest.approx(num, rel=1e-6)
