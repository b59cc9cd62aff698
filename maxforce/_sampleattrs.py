"""The keys of the ``attrs`` of :func:`maxforce.bayes.sample`'s ``InferenceData``: the
contract between the sampler and the report, defined once (a module of its own, so that
the report reads them without importing the sampler)."""
from __future__ import annotations

__all__ = ["SampleAttrs"]


class SampleAttrs:
    """The keys of ``InferenceData.attrs`` that :func:`sample` writes and the report
    (:func:`maxforce.report`) reads: one definition for both sides."""

    #: the family's name
    FAMILY = "family"
    #: the sampled coordinates (``param_names``), the order of ``TAU``'s columns
    PARAMETERS = "parameters"
    #: integrated autocorrelation times, one row per independent ensemble
    TAU = "tau"
    #: the chain's length in autocorrelation times
    N_TAU = "n_tau"
    #: independent ensembles (the posterior's "chain" dimension; r_hat needs >= 2)
    CHAINS = "chains"
    #: the face diagnostic (families with faces)
    FACES = "faces"
    FACE_FRACTION = "face_fraction"
    FACE_TOL = "face_tol"
    PILED_FACES = "piled_faces"
