"""maxforce: maximum-entropy statistics of contact forces in frictional granular media.

The public names only; each lives in a module named for what it holds.
"""
from __future__ import annotations

__version__ = "0.1.0"

from .errors import (MaxforceError, NoMaxentSolution, FitError, BoundaryFitWarning,
                     ArgumentError, ConvergenceError, DataError, SourceError)
from .marginal import maxent_marginal
from . import families  # first: the fits import its base, its family modules the fits
from .fitting import fit_marginal, MarginalFit, MarginalStats, marginal_loglike
from . import histfit  # noqa: F401  (registers fit_marginal(method="histogram"))
from .joint import coulomb_joint
from .jointfit import fit_joint, JointFit, JointStats, joint_loglike
from .contacts import Contacts
from .registry import load, iter_load
from . import sources  # maxforce.sources.available()
from .scene import Scene
from . import scenes
from .ensemble import simulate, simulate_ensemble
from . import paper  # the source paper's claims as functions
from .reporting import report  # the function; its package is maxforce.reporting
from .families.exponential import exponential
from .families.qmodel import qmodel
from .families.radjai_roux import radjai_roux
from .families.blair import blair
from .families.weibull import weibull
from . import bayes
from . import compare as _compare_path  # noqa: F401  (the deprecated module path, loaded first)
from .comparison import compare, Comparison  # the function; its module is maxforce.comparison
from . import comparison, studies
from . import jointext  # noqa: F401  (deprecated path: maxforce.families.edge)
from .families.edge import edge_mixture
from .families.logjoint import log_joint

__all__ = [
    "__version__",
    "MaxforceError",
    "NoMaxentSolution",
    "FitError",
    "BoundaryFitWarning",
    "ArgumentError",
    "ConvergenceError",
    "DataError",
    "SourceError",
    "maxent_marginal",
    "fit_marginal",
    "MarginalFit",
    "MarginalStats",
    "marginal_loglike",
    "coulomb_joint",
    "fit_joint",
    "JointFit",
    "JointStats",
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
    "weibull",
    "bayes",
    "compare",
    "Comparison",
    "comparison",
    "studies",
    "edge_mixture",
    "log_joint",
]
