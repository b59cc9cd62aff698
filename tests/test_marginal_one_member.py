"""The marginal's log sf evaluated for one member over many forces (a fit's cdf on its data:
scipy hands the shapes broadcast to the forces) computes the member's regime and normalizer
once; the numbers are those of the element-wise path, in every regime."""
import numpy as np
import pytest

import maxforce
from maxforce._marginal_math import _log_sf, _one_member


@pytest.mark.parametrize("a, b", [(-0.65, 0.58), (2.0, 1e-6), (0.5, 0.5), (-50.0, 1.0),
                                  (1.0, 1e-300), (-3.0, 40.0)])
def test_one_member_equals_the_elementwise_path(a, b):
    x = np.concatenate([[0.0, 1e-12, 1e-6], np.geomspace(1e-4, 60.0, 400)])
    one = _log_sf(x, np.full(x.size, a), np.full(x.size, b))
    # one more element of another member sends the whole call down the element-wise path
    mixed = _log_sf(np.append(x, 1.0), np.append(np.full(x.size, a), a + 1.0),
                    np.append(np.full(x.size, b), b))
    np.testing.assert_array_equal(one, mixed[:-1])
    np.testing.assert_array_equal(one, _log_sf(x, a, b))


def test_the_frozen_distribution_takes_the_one_member_path():
    d = maxforce.maxent_marginal(-0.65, 0.58)
    x = d.rvs(1000, random_state=np.random.default_rng(0))
    ref = np.array([float(d.logsf(v)) for v in x[:50]])
    np.testing.assert_allclose(d.logsf(x)[:50], ref, rtol=1e-14, atol=0)


def test_one_member_test():
    assert _one_member(np.array(1.0), np.array([1.0]))
    assert _one_member(np.ones(3), np.ones(3))
    assert not _one_member(np.array([1.0, 2.0]), np.array([1.0, 2.0]))
    assert not _one_member(np.array([1.0, np.nan]), np.array([1.0, np.nan]))
    assert not _one_member(np.ones(0), np.ones(0))


@pytest.mark.parametrize("a, b", [(-0.65, 0.58), (2.0, 1e-6), (0.5, 0.0), (-50.0, 1.0),
                                  (1.0, 1e-300), (-3.0, 40.0)])
def test_the_family_sf_is_the_distributions_to_the_bit(a, b):
    """The maxent family's ``_logsf_full`` (the goodness of fit's PIT) calls the marginal's
    log sf directly, not through scipy's broadcasting: the same numbers as
    ``maxent_marginal.logsf``, 0 and inf included (inf was NaN on the lb = 0 face)."""
    from maxforce import families
    fam = families.get("maxent")
    x = np.concatenate([[0.0, 1e-300, np.inf],
                        maxforce.maxent_marginal(-0.65, 0.58).rvs(500, random_state=np.random.default_rng(1))])
    got = fam._logsf_full(x, np.array([a, b]), 1.3)
    np.testing.assert_array_equal(got, maxforce.maxent_marginal.logsf(x / 1.3, a, b))
    assert got[2] == -np.inf and got[0] == 0.0
    with pytest.raises(maxforce.MaxforceError):
        fam._logsf_full(x, np.array([a, -1.0]), 1.0)
