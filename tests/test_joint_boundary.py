"""Moments the Coulomb-masked joint cannot attain: the boundary maximum of the likelihood.

The reference is exact theory, not another solver: for a member ``lam_b`` on the boundary
(``B(u*) = 0`` with ``A(u*) > 0``) and moments ``m = <T>_{lam_b} + kappa n(u*)`` with
``kappa > 0`` and the face normal ``n(u) = (0, 1, 0, u^2, u)`` (order ln, lnn, lt, ltt, lc),
``lam_b`` satisfies the KKT conditions of ``min f(lam) = log Z + lam . m`` over the (convex)
domain, so it *is* the constrained minimum, and no member has the moments ``m``.
"""
import warnings

import numpy as np
import pytest

from maxforce import (BoundaryFitWarning, FitError, NoMaxentSolution, coulomb_joint, fit_joint,
                      joint_loglike)
from maxforce._angular import suff_mean_cov
from maxforce._jointdomain import in_domain
from maxforce._jointsolve import kkt_residual, active_face, solve_multipliers


def _normal(u):
    return np.array([0.0, 1.0, 0.0, u * u, u])


S = 2.0
# (name, lam_b, [(u, kappa), ...]): faces of the domain with slope S
FACES = [
    # one-sided tangency inside the wedge: B(u) = ltt (u - 0.8)^2
    ("tangent", np.array([1.6, 0.1 * 0.64, 0.3, 0.1, -0.16]), [(0.8, 0.05)]),
    # B(0) = 0 (lnn = 0), B > 0 on (0, S]
    ("edge_xn", np.array([1.8, 0.0, 0.2, 0.05, 0.1]), [(0.0, 0.04)]),
    # B(S) = 0, B > 0 on [0, S): lnn = -S (lc + ltt S)
    ("edge_coulomb", np.array([1.5, 0.2, 0.4, -0.02, -0.06]), [(S, 0.03)]),
    # the corner B = 0 everywhere (the wedge-exponential member), pushed along three normals
    ("corner", np.array([2.0, 0.0, 0.05, 0.0, 0.0]), [(0.0, 0.02), (1.0, 0.03), (S, 0.01)]),
]


@pytest.mark.parametrize("name,lam_b,push", FACES, ids=[f[0] for f in FACES])
def test_boundary_minimum_is_the_kkt_point(name, lam_b, push):
    lnn, ltt, lc = lam_b[1], lam_b[3], lam_b[4]
    for u, _ in push:
        assert abs(lnn + lc * u + ltt * u * u) < 1e-15       # on the face, by construction
    assert in_domain(*lam_b, S)
    m_b = suff_mean_cov((*lam_b, S))[0]
    m = m_b + sum(k * _normal(u) for u, k in push)
    lam, info = solve_multipliers(m, S, allow_boundary=True)
    assert info["boundary"] and not info["converged"]
    np.testing.assert_allclose(lam, lam_b, rtol=0, atol=1e-7)
    np.testing.assert_allclose(info["reached"], m_b, rtol=1e-7)
    assert kkt_residual(m - info["reached"], lam, S) < 1e-6      # the optimality certificate
    assert kkt_residual(-(m - info["reached"]), lam, S) == np.inf  # pointing inward: not one
    # the active face found at the solution contains the constructed directions
    ua, P = active_face(lam, S)
    for u, _ in push:
        assert np.min(np.abs(ua - u)) <= S / 400 + 1e-12
        assert np.max(np.abs(_normal(u) @ P)) < 1e-8
    # and from_moments says no member has these moments, naming the boundary member
    with pytest.raises(NoMaxentSolution, match="boundary of the domain") as e:
        coulomb_joint.from_moments(m[1], m[3], m[4], S, xn=m[0], xt=m[2])
    assert e.value.boundary


def test_interior_moments_still_solved_exactly():
    # pushing *inward* (kappa < 0) from the same member gives attainable moments
    lam_b = FACES[0][1]
    m = suff_mean_cov((*lam_b, S))[0] - 0.05 * _normal(0.8)
    lam, info = solve_multipliers(m, S, allow_boundary=True)
    assert info["converged"] and not info["boundary"]
    np.testing.assert_allclose(suff_mean_cov((*lam, S))[0], m, rtol=1e-10)


def _boundary_data(n, seed):
    """Samples of the tangent-face member plus contacts along its soft ray u* = 0.8."""
    lam_b = FACES[0][1]
    J = coulomb_joint(*lam_b, S)
    X = J.rvs(n, random_state=seed)
    rng = np.random.default_rng(seed + 1)
    k = n // 8
    r = rng.exponential(1.0, k) + rng.exponential(1.0, k)
    ray = np.column_stack([r, 0.8 * r])
    X = np.vstack([X, ray])
    mu = 0.5
    # forces with ft <= mu fn <=> xt <= S xn: Fn = xn, Ft = xt mu / S
    return X[:, 0], X[:, 1] * mu / S, mu


def test_fit_joint_returns_the_boundary_maximum_and_warns():
    fn, ft, mu = _boundary_data(20000, 3)
    with pytest.warns(BoundaryFitWarning, match="boundary of the domain") as rec:
        F = fit_joint(fn, ft, mu)
    w = rec[0].message
    assert F.on_boundary and F.converged and F.direction is not None
    assert w.direction == pytest.approx(F.direction) and w.reached.shape == (5,)
    # the data are broader along the ray than the family: the model misses the moments,
    # and the maximum is a maximum over the domain
    assert not np.allclose(F.reached, F.stats.means, rtol=1e-4)
    rng = np.random.default_rng(0)
    worse = 0
    for _ in range(40):
        lam = F.natural + 2e-3 * rng.standard_normal(5) * np.abs(F.natural).max()
        ll = joint_loglike(lam, F.stats)
        assert ll < F.loglike
        worse += np.isfinite(ll)
    assert worse >= 10                       # enough of the perturbations stay in the domain
    # the covariance has no spread across the active face (the normal is pinned)
    ua, _ = active_face(np.array(F.dist.params[:5]), F.dist.slope)
    nrm = _normal(float(np.median(ua)))
    C = F.cov[:5, :5]
    assert nrm @ C @ nrm <= 1e-9 * np.trace(C)
    assert np.all(np.isfinite(F.stderr)) and np.all(F.stderr[[0, 2]] > 0)
    # the other policies
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        G = fit_joint(fn, ft, mu, boundary="allow")
    assert G.on_boundary and np.allclose(G.natural, F.natural)
    with pytest.raises(FitError, match="boundary") as e:
        fit_joint(fn, ft, mu, boundary="raise")
    assert e.value.reason == "boundary" and e.value.values["reached"].shape == (5,)
    with pytest.raises(ValueError, match="boundary"):
        fit_joint(fn, ft, mu, boundary="no")
    # the truncated likelihood (detection threshold) has the same boundary maximum, nearly
    T = fit_joint(fn, ft, mu, threshold=0.1, boundary="allow")
    assert T.on_boundary and T.direction == pytest.approx(F.direction, rel=1e-2)


def test_interior_fit_is_not_flagged():
    lam = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2)
    X = lam.rvs(20000, random_state=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        F = fit_joint(X[:, 0], X[:, 1] * 0.5 / lam.slope, 0.5)
    assert not F.on_boundary and F.direction is None and F.reached is None


from hypothesis import assume, given, settings, strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(ltt=st.floats(0.05, 1.0), frac=st.floats(0.1, 0.9), ln=st.floats(0.5, 3.0),
       lt=st.floats(-0.3, 2.0), kappa=st.floats(0.005, 0.1), s=st.floats(0.5, 4.0))
def test_random_tangent_faces(ltt, frac, ln, lt, kappa, s):
    """Random one-sided tangencies B(u) = ltt (u - u*)^2 pushed outward along n(u*)."""
    u = frac * s
    assume(ln + lt * u > 0.05)              # A(u*) > 0: the boundary member is normalizable
    lam_b = np.array([ln, ltt * u * u, lt, ltt, -2.0 * ltt * u])
    for _ in range(8):                     # B(u*) = 0 exactly may round to -1e-17: nudge lnn
        if in_domain(*lam_b, s):
            break
        lam_b[1] = np.nextafter(lam_b[1], np.inf)
    assert in_domain(*lam_b, s)
    m = suff_mean_cov((*lam_b, s))[0] + kappa * _normal(u)
    lam, info = solve_multipliers(m, s, allow_boundary=True)
    assert info["boundary"]
    np.testing.assert_allclose(lam, lam_b, rtol=0, atol=1e-6 * max(1.0, np.abs(lam_b).max()))


def test_real_dem_contacts_sit_on_the_boundary(shared_data):
    """The shared 2D DEM snapshot (1024 frictional disks, mu = 0.1; 28 % of its contacts
    slide, i.e. sit exactly on the Coulomb edge) is outside what the family attains: its
    likelihood maximum is on the face lnn = 0, certified by the KKT conditions."""
    import maxforce
    from conftest import shared_dataset

    p = shared_dataset(shared_data, "rigidlibrary_sim_frictional_disks_2d") / "Contact5000.dat"
    (c,) = maxforce.load("table", p, names="I J nx ny fullmobi fn fts fte".split(), fn="fn",
                         ft="fts", sliding="fullmobi", mu=0.1)
    keep = c.fn > 0
    with pytest.warns(BoundaryFitWarning, match="xn axis"):
        F = fit_joint(c.fn[keep], c.ft[keep], 0.1)
    assert F.on_boundary and F.direction == 0.0
    lam, s = F.natural, F.stats.slope
    assert abs(lam[1]) < 1e-9 * abs(lam[0])                     # lnn = 0: B(0) = 0
    assert kkt_residual(np.array(F.stats.means) - F.reached, lam, s) < 1e-6
    assert 0.25 < np.mean(c.sliding[keep]) < 0.31
