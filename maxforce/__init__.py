"""maxforce: maximum-entropy statistics of contact forces in frictional granular media.

The public names only; each lives in a module named for what it holds. They are imported
when first used (PEP 562, module ``__getattr__``): ``import maxforce`` itself loads only
:mod:`maxforce.errors`, so the command line's ``--help`` and tools that need one name do
not pay for scipy.stats, numba, arviz or matplotlib (benchmarks/bench_import.py).
``from maxforce import *`` and ``dir(maxforce)`` see every name of ``__all__``.
"""
from __future__ import annotations

import importlib
import importlib.util

__version__ = "0.1.0"

from .errors import (MaxforceError, NoMaxentSolution, FitError, BoundaryFitWarning,
                     ArgumentError, ConvergenceError, DataError, SourceError)

# the deprecated module path maxforce/compare.py shares the name of the function
# maxforce.compare: loaded now (it is two lines) so that a later ``import maxforce.compare``
# finds it in sys.modules and does not rebind the package's attribute to the module; the
# attribute itself is then left to __getattr__ (the function)
from . import compare as _compare_path  # noqa: E402,F401
del compare  # noqa: F821

#: ``{public name: (module, attribute or None for the module itself)}``
_LAZY = {
    "maxent_marginal": ("maxforce.marginal", "maxent_marginal"),
    "fit_marginal": ("maxforce.fitting", "fit_marginal"),
    "MarginalFit": ("maxforce.fitting", "MarginalFit"),
    "MarginalStats": ("maxforce.fitting", "MarginalStats"),
    "marginal_loglike": ("maxforce.fitting", "marginal_loglike"),
    "coulomb_joint": ("maxforce.joint", "coulomb_joint"),
    "fit_joint": ("maxforce.jointfit", "fit_joint"),
    "JointFit": ("maxforce.jointfit", "JointFit"),
    "JointStats": ("maxforce.jointfit", "JointStats"),
    "joint_loglike": ("maxforce.jointfit", "joint_loglike"),
    "Contacts": ("maxforce.contacts", "Contacts"),
    "load": ("maxforce.registry", "load"),
    "iter_load": ("maxforce.registry", "iter_load"),
    "sources": ("maxforce.sources", None),
    "Scene": ("maxforce.scene", "Scene"),
    "scenes": ("maxforce.scenes", None),
    "simulate": ("maxforce.ensemble", "simulate"),
    "simulate_ensemble": ("maxforce.ensemble", "simulate_ensemble"),
    "paper": ("maxforce.paper", None),
    "report": ("maxforce.reporting", "report"),
    "families": ("maxforce.families", None),
    "qmodel": ("maxforce.families.qmodel", "qmodel"),
    "radjai_roux": ("maxforce.families.radjai_roux", "radjai_roux"),
    "blair": ("maxforce.families.blair", "blair"),
    "exponential": ("maxforce.families.exponential", "exponential"),
    "weibull": ("maxforce.families.weibull", "weibull"),
    "bayes": ("maxforce.bayes", None),
    "compare": ("maxforce.comparison", "compare"),
    "Comparison": ("maxforce.comparison", "Comparison"),
    "comparison": ("maxforce.comparison", None),
    "studies": ("maxforce.studies", None),
    "edge_mixture": ("maxforce.families.edge", "edge_mixture"),
    "log_joint": ("maxforce.families.logjoint", "log_joint"),
    "gof": ("maxforce.gof", None),
    "conclusions": ("maxforce.conclusions", None),
}

#: modules whose import registers something the names above rely on: loaded with the
#: first of them (the histogram method of ``fit_marginal``, :mod:`maxforce.histfit`)
_WITH = ("maxforce.families", "maxforce.histfit")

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
] + list(_LAZY)


def _load(name):
    for m in _WITH:
        importlib.import_module(m)
    mod, attr = _LAZY[name]
    obj = importlib.import_module(mod)
    return obj if attr is None else getattr(obj, attr)


def __getattr__(name):
    """The public names of ``__all__``, imported on first use (PEP 562)."""
    if name in _LAZY:
        obj = _load(name)
        globals()[name] = obj
        return obj
    if not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        # a submodule (maxforce.marginal, maxforce.registry, ...), as the eager package had them
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'maxforce' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
