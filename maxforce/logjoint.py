"""Deprecated: the ``<log xn>`` extension of the joint (distribution and family) lives in
:mod:`maxforce.families.logjoint` now. ``maxforce.logjoint.X`` still works for one release,
with a DeprecationWarning; ``maxforce.log_joint`` is the public constructor."""
from ._deprecated import moved

__all__ = ["LogJoint", "log_joint", "LogJointFamily", "LogJointGap"]

__getattr__ = moved(__name__, ("maxforce.families.logjoint",))
