r"""The paper's joint (Eq. 28) scored on the edge mixture's base measure: ``"joint-banded"``.

An edge contact (``ft >= mu fn (1 - tol)``) is scored by the density of ``fn`` times the
probability of its ``ft`` band (:mod:`maxforce.families.edge`), so that its likelihood is
comparable with the edge mixture's; otherwise the paper's joint
(:class:`~maxforce.families.joint.JointFamily`).
"""
from __future__ import annotations

from .._edgeband import EDGE_TOL, band_window
from .base import Nesting, register
from .joint import JointFamily

__all__ = ["BandedJointFamily"]


@register("joint-banded", aliases=("joint_banded",))
class BandedJointFamily(JointFamily):
    """The paper's joint (Eq. 28) scored on the edge mixture's base measure.

    Identical to :class:`~maxforce.families.JointFamily` (same fit, same posterior) except
    that an edge contact (``ft >= mu fn (1 - tol)``) is scored by the probability density of
    ``fn`` times the probability of its ``ft`` band: ``log p_2(fn, mu fn) + log(tol mu fn)``
    (the band's width), so that its likelihood is comparable with the mixture's. Registered
    as ``"joint-banded"``, its name everywhere (a comparison's rows, the sampler's attrs);
    until this release its ``name`` was ``"joint"``, the paper's joint's registry name, which
    :meth:`Comparison.pair <maxforce.comparison.Comparison.pair>` still accepts for it for
    one release with a ``DeprecationWarning`` (``former_names``). ``kappa = 0`` of the
    ``<log xn>`` family scored by the same band (``joint-log``, its default ``tol``)."""

    name = "joint-banded"
    #: names this family had before (accepted for it, with a DeprecationWarning, one release)
    former_names = ("joint",)
    nested_in = {"joint-log": Nesting(1, "regular", "kappa = 0")}
    description = "the joint scored on the edge mixture's base measure (edge contacts by band)"
    base_measure = "wedge+edge"
    sbc_prior = None

    def __init__(self, mu=None, *, tol=EDGE_TOL, on_violation="clip"):
        super().__init__(mu, on_violation=on_violation)
        self.edge_tol = float(tol)

    def window(self, data, threshold=None, upper=None, unit=None):
        win = super().window(data, threshold, upper, unit)
        band_window(win, self.edge_tol)
        return win

    def loglike(self, theta, win):
        return super().loglike(theta, win) + win.cache["band_sum"]

    def pointwise(self, theta, win):
        return super().pointwise(theta, win) + win.cache["band"]
