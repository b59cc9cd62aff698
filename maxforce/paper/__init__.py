"""The source paper reproduced: its claims as functions of force snapshots
(:mod:`.claims`) and its protocol run and judged (:mod:`.protocol`); every public name of
both is here, so ``from maxforce import paper; paper.reproduce(...)`` reads as before.

V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source file carries no arXiv id).
"""
from . import claims, protocol
from .claims import *  # noqa: F401,F403
from .protocol import *  # noqa: F401,F403

__all__ = claims.__all__ + protocol.__all__
