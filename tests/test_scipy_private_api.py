"""The private scipy.stats API maxforce's distributions build on, pinned (issue 14, part 4).

maxforce uses, from ``scipy.stats._distn_infrastructure``: ``rv_continuous_frozen`` (the
base of :class:`~maxforce.marginal.MaxentMarginalFrozen`, constructed as
``rv_continuous_frozen(dist, *args, **kwds)`` with ``.dist``, ``.args``, ``.kwds``) and
``_ShapeInfo(name, integrality, domain, inclusive)`` (the ``_shape_info`` hook); and, on
``rv_continuous``, the hooks ``_updated_ctor_param`` (how a family with extra constructor
arguments survives ``freeze``/copies) and ``_parse_args``. A scipy upgrade that changes any
of these fails here, loudly, before it can change a number.
"""
from __future__ import annotations

import inspect

import numpy as np
import scipy
from scipy import stats
from scipy.stats import _distn_infrastructure as di

from maxforce import coulomb_joint, maxent_marginal
from maxforce.marginal import MaxentMarginalFrozen


def test_the_private_names_exist_with_the_signatures_used():
    assert hasattr(di, "rv_continuous_frozen"), f"scipy {scipy.__version__}: no rv_continuous_frozen"
    assert hasattr(di, "_ShapeInfo"), f"scipy {scipy.__version__}: no _ShapeInfo"
    params = list(inspect.signature(di._ShapeInfo).parameters)
    assert params[:4] == ["name", "integrality", "domain", "inclusive"], params
    si = di._ShapeInfo("lb", False, (0, np.inf), (True, False))
    assert si.name == "lb" and not si.integrality and si.domain == [0, np.inf]
    assert si.inclusive == (True, False)
    for hook in ("_updated_ctor_param", "_parse_args", "_shape_info", "_argcheck", "_munp"):
        assert hasattr(maxent_marginal, hook), f"scipy {scipy.__version__}: no {hook}"
    assert "random_state" in dir(stats.rv_continuous)   # the public property maxforce reads


def test_frozen_marginal_is_scipy_frozen_and_routes_through_the_family():
    d = maxent_marginal(-0.65, 0.58, scale=2.0)
    assert isinstance(d, MaxentMarginalFrozen) and isinstance(d, di.rv_continuous_frozen)
    assert d.dist is not maxent_marginal or d.args == (-0.65, 0.58)
    assert d.kwds == {"scale": 2.0}
    # a method maxforce does not override goes through scipy's frozen machinery to the family
    assert float(d.median()) == float(maxent_marginal.median(-0.65, 0.58, scale=2.0))
    assert float(d.cdf(1.0)) == float(maxent_marginal.cdf(1.0, -0.65, 0.58, scale=2.0))


def test_extra_constructor_arguments_survive_scipy_copies():
    fam = maxent_marginal.with_tolerance(1e-6, 3)
    frozen = fam(-0.65, 0.58)
    assert frozen.dist.rtol == 1e-6 and frozen.dist.maxiter == 3
    n = coulomb_joint.from_moments(1.35, 1.8, 1.17, 3.2, rtol=1e-10).marginal("n")
    assert n.dist.rtol == 1e-10
    assert n.dist.freeze(*n.args).dist.rtol == 1e-10


def test_shape_info_is_what_scipy_reads():
    info = maxent_marginal._shape_info()
    assert [s.name for s in info] == ["la", "lb"]
    # scipy's own generic fit machinery reads the domains
    assert info[1].domain == [0, np.inf]
