"""maxforce: maximum-entropy statistics of contact forces in frictional granular media.

The public names only; each lives in a module named for what it holds.
"""
from __future__ import annotations

__version__ = "0.1.0"

from .errors import MaxforceError, NoMaxentSolution, FitError, BoundaryFitWarning
from .marginal import maxent_marginal
from .fitting import fit_marginal, MarginalFit, marginal_loglike
from .joint import coulomb_joint
from .jointfit import fit_joint, JointFit, joint_loglike
from .contacts import Contacts
from .registry import load, iter_load
from . import sources  # maxforce.sources.available()
from .scene import Scene
from . import scenes
from .ensemble import simulate, simulate_ensemble
from . import paper  # the source paper's claims as functions
from .reporting import report  # the function; its package is maxforce.reporting
from . import families
from .forms import qmodel, radjai_roux, blair, exponential
from . import bayes
from .compare import compare, Comparison  # noqa: E402  (the function shadows the module name)
from . import jointext
from .jointext import edge_mixture

__all__ = [
    "__version__",
    "MaxforceError",
    "NoMaxentSolution",
    "FitError",
    "BoundaryFitWarning",
    "maxent_marginal",
    "fit_marginal",
    "MarginalFit",
    "marginal_loglike",
    "coulomb_joint",
    "fit_joint",
    "JointFit",
    "joint_loglike",
    "Contacts",
    "load",
    "iter_load",
    "sources",
    "Scene",
    "scenes",
    "simulate",
    "simulate_ensemble",
    "paper",
    "report",
    "families",
    "qmodel",
    "radjai_roux",
    "blair",
    "exponential",
    "bayes",
    "compare",
    "Comparison",
    "jointext",
    "edge_mixture",
]
