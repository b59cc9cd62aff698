"""Deprecated: the literature's forms live in :mod:`maxforce.families` now, one module per
form (:mod:`~maxforce.families.exponential`, :mod:`~maxforce.families.qmodel`,
:mod:`~maxforce.families.radjai_roux`, :mod:`~maxforce.families.blair`,
:mod:`~maxforce.families.weibull`). ``maxforce.forms.X`` still works for one release, with a
DeprecationWarning; ``maxforce.qmodel`` etc. are the public names."""
from ._deprecated import moved

__all__ = ["qmodel", "qmodel_gen", "radjai_roux", "radjai_roux_gen", "blair", "blair_gen",
           "exponential", "ExponentialFamily", "QModelFamily", "RadjaiRouxFamily",
           "BlairFamily"]

__getattr__ = moved(__name__, ("maxforce.families.exponential", "maxforce.families.qmodel",
                               "maxforce.families.radjai_roux", "maxforce.families.blair",
                               "maxforce.families._scaleform"))
