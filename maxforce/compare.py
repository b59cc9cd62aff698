"""Deprecated module path: the model comparison lives in :mod:`maxforce.comparison` (the
function :func:`maxforce.compare` shadowed this module's name), the recovery study in
:mod:`maxforce.studies`. ``from maxforce.compare import X`` still works for one release,
with a DeprecationWarning."""
from ._deprecated import moved

__getattr__ = moved(__name__, ("maxforce.comparison", "maxforce.studies"))
