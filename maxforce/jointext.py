"""Deprecated: the edge-atom mixture of the joint (distribution and family) lives in
:mod:`maxforce.families.edge` now, the paper's joint on its base measure in
:mod:`maxforce.families.banded` and the ``<log xn>`` extension in
:mod:`maxforce.families.logjoint`. ``maxforce.jointext.X`` still works for one release,
with a DeprecationWarning; ``maxforce.edge_mixture`` and ``maxforce.log_joint`` are the
public constructors."""
from ._deprecated import moved

__all__ = ["EDGE_TOL", "edge_contacts", "edge_mixture", "EdgeMixture", "EdgeGap",
           "EdgeMixtureFamily", "BandedJointFamily", "EdgeMixtureFit",
           "LogJoint", "log_joint", "LogJointFamily", "LogJointGap"]

__getattr__ = moved(__name__, ("maxforce.families.edge", "maxforce.families.banded",
                               "maxforce.families.logjoint"))
