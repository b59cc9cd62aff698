"""Exceptions of maxforce: each says what was wrong with which input, and carries the numbers."""
from __future__ import annotations

__all__ = ["MaxforceError", "NoMaxentSolution", "FitError"]


class MaxforceError(ValueError):
    """Base class: bad input or an impossible request (a ``ValueError``)."""


class NoMaxentSolution(MaxforceError):
    """No maximum-entropy density on the support has the requested moments.

    Attributes
    ----------
    sigma2 : float or ndarray
        The offending normalized variance(s) (``var / mean**2``), when known.
    """

    def __init__(self, message: str, *, sigma2=None):
        super().__init__(message)
        self.sigma2 = sigma2


class FitError(MaxforceError):
    """The data cannot be fitted as asked.

    Attributes
    ----------
    reason : str
        A short machine-readable tag (``"nonfinite"``, ``"negative"``, ``"too_few"``,
        ``"constant"``, ``"cv_too_large"``, ...).
    values : dict
        The numbers that caused it (counts, mean, variance, indices).
    """

    def __init__(self, message: str, *, reason: str, **values):
        super().__init__(message)
        self.reason = reason
        self.values = values
