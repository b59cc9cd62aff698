"""Invalid shape parameters of the literature forms raise, as every maxforce family does."""
from __future__ import annotations

import numpy as np

from ..errors import NotNormalizable


def _check_shapes(who, rule, ok, **shapes):
    """Invalid shape parameters raise :class:`~maxforce.errors.NotNormalizable` (the rule
    of every maxforce family, the maxent marginal's included) naming them, instead of
    scipy's ``nan``; returns the all-true array scipy's ``_argcheck`` expects."""
    if np.ma.isMaskedArray(ok) or any(np.ma.isMaskedArray(v) for v in shapes.values()):
        raise NotNormalizable(f"{who}: masked shape parameters are not supported (pass the "
                              "unmasked values, e.g. arr.compressed())", params=shapes)
    ok = np.asarray(ok, dtype=bool)
    if not ok.all():
        bad = {k: (np.broadcast_to(np.asarray(v, float), ok.shape)[~ok] if ok.ndim else float(v))
               for k, v in shapes.items()}
        bad = {k: (v.tolist() if np.ndim(v) else v) for k, v in bad.items()}
        vals = ", ".join(f"{k}={v}" for k, v in bad.items())
        raise NotNormalizable(f"{who}: {rule}; got {vals}", params=bad)
    return np.ones(ok.shape, dtype=bool)



class _CheckedFreeze:
    """Mixin: freezing checks the shapes at once (as the maxent marginal's constructor)."""

    def freeze(self, *args, **kwds):
        frozen = super().freeze(*args, **kwds)
        shapes, _, _ = self._parse_args(*args, **kwds)
        self._argcheck(*shapes)
        return frozen

