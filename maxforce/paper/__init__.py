"""The source paper reproduced: its numbers (:mod:`.numbers`), its claims as functions of
force snapshots (:mod:`.claims`), the statistics of the fixed criteria (:mod:`.criteria`),
the registry of claims that judges a reproduction (:mod:`.registry`), and its protocol run
(:mod:`.protocol`); every public name is here, so ``from maxforce import paper;
paper.reproduce(...)`` reads as before.

V. S. Akella, M. M. Bandi, H. G. E. Hentschel, I. Procaccia and S. Roy, "Force
Distributions in Frictional Granular Media" (the source file carries no arXiv id).
"""
from . import claims, criteria, numbers, protocol, registry
from .claims import *  # noqa: F401,F403
from .criteria import *  # noqa: F401,F403
from .numbers import *  # noqa: F401,F403
from .protocol import *  # noqa: F401,F403
from .registry import *  # noqa: F401,F403

__all__ = list(dict.fromkeys(claims.__all__ + numbers.__all__ + criteria.__all__ + registry.__all__
                             + protocol.__all__))
