"""The frozen joint laws share one interface: logpdf, rvs, moment(i, j), moments() with every
constraint that defines the family, coulomb_gap()."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

import maxforce

LAM, S = (0.9, 0.4, 0.5, 0.3, 0.2), 1.3


def _laws():
    return {"joint": maxforce.coulomb_joint(*LAM, S),
            "log": maxforce.log_joint(0.6, *LAM, S),
            "edge": maxforce.edge_mixture(0.25, *LAM, S, 0.8, 0.5)}


@pytest.mark.parametrize("name", ["joint", "log", "edge"])
def test_one_interface(name):
    d = _laws()[name]
    m = d.moments()
    assert {"xn", "xt", "xn2", "xt2", "xnxt"} <= set(m)
    for key, (i, j) in {"xn": (1, 0), "xt": (0, 1), "xn2": (2, 0), "xt2": (0, 2),
                        "xnxt": (1, 1)}.items():
        assert d.moment(i, j) == pytest.approx(m[key], rel=1e-12), key
    assert d.moment(0, 0) == pytest.approx(1.0, rel=1e-12)
    x = d.rvs(3000, random_state=np.random.default_rng(2))
    assert x.shape == (3000, 2) and np.all(x[:, 1] <= S * x[:, 0] * (1 + 1e-12))
    assert np.isfinite(d.logpdf(x[:5, 0], x[:5, 1])).all()
    # the sample mean of xn xt within 5 standard errors of moment(1, 1)
    v = x[:, 0] * x[:, 1]
    assert abs(v.mean() - d.moment(1, 1)) < 5 * v.std() / math.sqrt(v.size)
    g = d.coulomb_gap()
    assert float(g.mean()) == pytest.approx(m["xt"] - S * m["xn"], rel=1e-8)


def test_defining_constraints_are_in_moments():
    laws = _laws()
    assert "logxn" in laws["log"].moments()
    e = laws["edge"].moments()
    assert e["w"] == 0.25 and e["edge_xn"] == pytest.approx(float(laws["edge"].edge.moment(1)))
    c = maxforce.edge_mixture(0.25, *LAM, S, 0.8, 0.5, kappa=0.6).moments()
    assert c["logxn"] == pytest.approx(0.75 * laws["log"].moments()["logxn"] + 0.25 * float(
        laws["edge"].edge.expect(np.log)), rel=1e-8)


def test_higher_joint_moment_against_quadrature():
    d = _laws()["joint"]
    f = lambda xt, xn: xn ** 3 * xt * math.exp(float(d.logpdf(xn, xt)))  # noqa: E731
    ref, _ = integrate.dblquad(f, 0, 30, 0, lambda xn: S * xn, epsabs=0, epsrel=1e-10)
    assert d.moment(3, 1) == pytest.approx(ref, rel=1e-8)
