r"""One home per statistical model: the families of force distributions.

:mod:`~maxforce.families.base` holds the protocol (:class:`Family`), :class:`Window`,
:class:`FitResult`, the unit maps, :class:`Nesting` and the registry; it imports no family.
Each family is one module here, holding its family class and declaring its own facts (what
it nests in and where, whether it is a scale family, its base measure, its faces and their
advice, its default and calibration priors), registered by name with the class decorator
:func:`register`:

========================  ===============================================  =============
name                      model                                            module
========================  ===============================================  =============
``maxent``                the maxent marginal (Eq. P)                      ``maxent``
``joint``                 the Coulomb-masked joint (Eq. P2,a)              ``joint``
``exponential``           ``exp(-x)``                                      ``exponential``
``q-model``               the q-model (Eq. 3)                              ``qmodel``
``radjai-roux``           Radjai–Roux (Eqs. 1-2)                           ``radjai_roux``
``blair``                 Blair et al. (Eq. 4)                             ``blair``
``weibull``               the Weibull law (the worked example of a form)   ``weibull``
``joint-log``             the joint with ``<log xn>``                      ``logjoint``
``joint-edge``            the joint with an atom on the Coulomb edge       ``edge``
``joint-log-edge``        both                                             ``edge``
``joint-banded``          the joint on the edge mixture's base measure     ``banded``
========================  ===============================================  =============

Where the big numerical code lives: the literature's forms' scipy distributions, the
``<log xn>`` extension's and the edge mixture's frozen laws are in their family's module;
the maxent marginal (:mod:`maxforce.marginal` with its ``_*`` kernels, its statistics and
fit in :mod:`maxforce.fitting`) and the joint (:mod:`maxforce.joint`, its kernels, and
:mod:`maxforce.jointfit`) stay where they are, and their family modules import them.

Each family declares its one additive statistics type (``stats_type``: :class:`MarginalSums`,
:class:`QModelSums`, :class:`BinnedSums` or none), built from forces and merged by ``+``
(:mod:`maxforce.families._sums`).

Adding a family is one module here (it is found and imported by this package): a
:class:`Family` subclass decorated with :func:`register` (see docs/families.md).
"""
from __future__ import annotations

import importlib
import pkgutil

from . import base
from .base import (NESTED, FitResult, FormFit, Family, Nesting, PriorError, Window,
                   _as_forces, _check_window, _observed_cov, available, check_window, get,
                   force_natural, information_criteria, joint_normalized,
                   normalized_multipliers, register, registered, window_natural)
from ._sums import BinnedSums, ForceHistogram, MarginalSums, interpolation_bound
from .maxent import MaxentClosed, MaxentFamily
from .joint import JointFamily
from .exponential import ExponentialFamily
from .qmodel import QModelFamily, QModelSums
from .radjai_roux import RadjaiRouxFamily
from .blair import BlairFamily
from .logjoint import LogJointFamily
from .edge import EdgeMixtureFamily, EdgeMixtureFit
from .banded import BandedJointFamily

__all__ = ["FitResult", "FormFit", "Family", "Window", "PriorError", "Nesting", "NESTED",
           "register", "registered", "get", "available", "information_criteria",
           "check_window", "force_natural", "window_natural", "normalized_multipliers",
           "joint_normalized", "MaxentFamily", "MaxentClosed", "JointFamily",
           "ExponentialFamily", "QModelFamily", "RadjaiRouxFamily", "BlairFamily",
           "LogJointFamily", "EdgeMixtureFamily", "EdgeMixtureFit", "BandedJointFamily",
           "MarginalSums", "QModelSums", "BinnedSums", "ForceHistogram", "interpolation_bound"]

# every other public module of the package is a family module: import it (it registers)
_KNOWN = {"base", "maxent", "joint", "exponential", "qmodel", "radjai_roux", "blair",
          "logjoint", "edge", "banded"}
for _m in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    if not _m.startswith("_") and _m not in _KNOWN:
        importlib.import_module(f"{__name__}.{_m}")
# and every registered family class is a name of the package
for _cls, _ in list(base._REGISTRY.values()):
    if _cls.__name__ not in globals():
        globals()[_cls.__name__] = _cls
        __all__.append(_cls.__name__)
